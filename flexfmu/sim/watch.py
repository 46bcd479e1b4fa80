"""Warn when a flexible body leaves the small-deformation range of linear FFRF."""

from __future__ import annotations

import warnings

import numpy as np

from ..mbs.system import System

LINEAR_RANGE = 0.1      # largest nodal deflection / body size that linear FFRF is trusted for
ROTATION_RANGE = 0.2    # largest elastic nodal rotation [rad]: sin and 1 - cos within 1 % and 2 %


class DeformationWarning(UserWarning):
    """Deformation beyond the range where linear modal superposition holds."""


class DeformationWatch:
    """Checks each flexible body's largest nodal deflection against ``LINEAR_RANGE`` times
    its size (the diagonal of its node bounding box) and its largest elastic nodal rotation
    against ``ROTATION_RANGE`` (where the linear kinematics, and the first-order stiffening
    with them, stop holding), and warns once per body."""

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

    def _beyond_bound(self, b: int, a: np.ndarray) -> np.ndarray:
        """Where the cheap bounds pass a limit, for a (k, m) or (m,)."""
        return (np.abs(a) @ self.bound[b] > self.limit * self.size[b]) | \
            (np.abs(a) @ self.bound_r[b] > self.rotation)

    def check_motion(self, motion) -> None:
        """:meth:`check` at every instant of a :class:`~flexfmu.sim.motion.Motion`: the
        cheap bound on all of them at once."""
        for b, body in self.bodies:
            if b in self.warned:
                continue
            a = motion.a[b]
            for k in np.flatnonzero(self._beyond_bound(b, a)):
                self._check_body(float(motion.t[k]), b, body, a[k])
                if b in self.warned:
                    break

    def check(self, t: float, q) -> None:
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
