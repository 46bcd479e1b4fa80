"""Warn when a flexible body leaves the small-deformation range of linear FFRF, or spins
fast enough to need the geometric stiffening a run leaves out."""

from __future__ import annotations

import warnings

import numpy as np

from ..mbs.system import System
from .stiffening_need import NEED, spin_diagonals, spin_stiffening

LINEAR_RANGE = 0.1      # largest nodal deflection / body size that linear FFRF is trusted for
ROTATION_RANGE = 0.2    # largest elastic nodal rotation [rad]: sin and 1 - cos within 1 % and 2 %


class DeformationWarning(UserWarning):
    """Deformation beyond the range where linear modal superposition holds."""


class StiffeningWarning(UserWarning):
    """A spin whose centrifugal tension stiffens a body that the run keeps linear."""


class DeformationWatch:
    """Checks each flexible body's largest nodal deflection against ``LINEAR_RANGE`` times
    its size (the diagonal of its node bounding box) and its largest elastic nodal rotation
    against ``ROTATION_RANGE`` (where the linear kinematics, and the first-order stiffening
    with them, stop holding), and warns once per body. In a run without stiffening it also
    warns once per floating body whose spin between samples adds ``NEED`` or more to a
    mode's stiffness (:mod:`flexfmu.sim.stiffening_need`)."""

    def __init__(self, system: System, limit: float = LINEAR_RANGE,
                 rotation: float = ROTATION_RANGE):
        self.bodies = [(b, body) for b, body in enumerate(system.bodies) if body.n_modes]
        self.size = {b: float(np.linalg.norm(np.ptp(body.reduced.coords, axis=0)))
                     for b, body in self.bodies}
        # max over nodes of |phi_k| and |psi_k|: sum_k |a_k| bound_k bounds them cheaply
        self.bound = {b: np.linalg.norm(body.reduced.modes_t, axis=1).max(axis=0)
                      for b, body in self.bodies}
        self.bound_r = {b: np.linalg.norm(body.reduced.modes_r, axis=1).max(axis=0)
                        for b, body in self.bodies}
        self.limit, self.rotation = limit, rotation
        self.warned: set[int] = set()
        # without stiffening: the spin's share of each mode's stiffness, from the turn of
        # the body's axes between samples (the last one kept for the next call)
        self.spin = {} if system.stiffening else {
            b: (body.name, body.reduced.frequencies_hz, d) for b, body in self.bodies
            if not body.grounded and (d := spin_diagonals(body.reduced)) is not None}
        self.last: dict[int, tuple] = {}

    def _beyond_bound(self, b: int, a: np.ndarray) -> np.ndarray:
        """Where the cheap bounds pass a limit, for a (k, m) or (m,)."""
        return (np.abs(a) @ self.bound[b] > self.limit * self.size[b]) | \
            (np.abs(a) @ self.bound_r[b] > self.rotation)

    def check_motion(self, motion) -> None:
        """:meth:`check` at every instant of a :class:`~flexfmu.sim.motion.Motion`: the
        cheap bound on all of them at once."""
        for b in list(self.spin):
            self._check_spin(b, motion.t, motion.A[:, b])
        for b, body in self.bodies:
            if b in self.warned:
                continue
            a = motion.a[b]
            for k in np.flatnonzero(self._beyond_bound(b, a)):
                self._check_body(float(motion.t[k]), b, body, a[k])
                if b in self.warned:
                    break

    def check(self, t: float, q) -> None:
        for b in list(self.spin):
            self._check_spin(b, np.array([t]), q.A[b][None])
        for b, body in self.bodies:
            if b in self.warned or not self._beyond_bound(b, q.a[b]):
                continue
            self._check_body(t, b, body, q.a[b])

    def _check_body(self, t: float, b: int, body, a: np.ndarray) -> None:
        """The exact largest nodal deflection and rotation of body b at modal coordinates a."""
        deflection = float(np.linalg.norm(body.reduced.modes_t @ a, axis=1).max())
        rotation = float(np.linalg.norm(body.reduced.modes_r @ a, axis=1).max())
        beyond = []
        if deflection > self.limit * self.size[b]:
            beyond.append(f"nodal deflection {deflection:.3g} m exceeds {self.limit:.0%} of "
                          f"its size {self.size[b]:.3g} m")
        if rotation > self.rotation:
            beyond.append(f"elastic nodal rotation {rotation:.3g} rad exceeds "
                          f"{self.rotation:g} rad")
        if beyond:
            self.warned.add(b)
            warnings.warn(DeformationWarning(
                f"body {body.name!r} at t = {t:.4g} s: {' and '.join(beyond)}; linear FFRF "
                "(small deformation) results are no longer reliable"), stacklevel=4)

    def _check_spin(self, b: int, t: np.ndarray, A: np.ndarray) -> None:
        """Body b's angular velocity (body axes) between consecutive samples at times t
        (k,) with rotations A (k, 3, 3), from A_(k-1)^T A_k = exp(skew(omega dt)); warn
        once where its centrifugal cases add NEED or more to a mode's stiffness."""
        if b not in self.spin:
            return
        if b in self.last:
            t, A = np.concatenate([[self.last[b][0]], t]), np.concatenate([self.last[b][1], A])
        if t.size:
            self.last[b] = (t[-1], A[-1:])
        if t.size < 2:
            return
        R = np.einsum("kji,kjl->kil", A[:-1], A[1:])
        dt = np.diff(t)[:, None]
        omega = 0.5 * np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0],
                                R[:, 1, 0] - R[:, 0, 1]], axis=1) / np.where(dt > 0, dt, np.inf)
        name, frequencies, diagonals = self.spin[b]
        ratio = spin_stiffening(diagonals, omega)
        beyond = np.flatnonzero(ratio.max(axis=1) >= NEED)
        if beyond.size:
            k = beyond[0]
            mode = int(np.argmax(ratio[k]))
            del self.spin[b]                  # once per body
            warnings.warn(StiffeningWarning(
                f"body {name!r} at t = {t[k + 1]:.4g} s: its spin of "
                f"{np.linalg.norm(omega[k]):.3g} rad/s adds {ratio[k, mode]:.0%} to the "
                f"stiffness of its mode {mode + 1} ({frequencies[mode]:.3g} Hz), which this "
                "run leaves out: set [solver] stiffening = true"), stacklevel=4)
