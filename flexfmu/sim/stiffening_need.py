"""Where a scene needs geometric stiffening, and the choice of ``[solver] stiffening``.

A body spinning at omega feels the centrifugal tension of its own mass and of the masses
lumped into it; on mode k it adds (sum_c s_c G_c)_kk to the modal stiffness omega_k^2
(s_c = omega_i omega_j, the centrifugal cases of :mod:`flexfmu.modal.stiffening`). Where
that is NEED of omega_k^2 or more, linear FFRF misses a visible part of the body's
stiffness (R4, spun at 4 rad/s, more than doubles its first mode's). ``"auto"`` (the
default) turns stiffening on where the scene's prescribed spins reach that; the run warns
(:class:`flexfmu.sim.watch.DeformationWatch`) where a spin it could not foresee does."""

from __future__ import annotations

import numpy as np

from ..mbs.joints import JointKind
from ..modal.reduced_body import ReducedBody
from ..modal.stiffening import CASES, PAIRS

NEED = 0.05                     # relative change of a mode's stiffness that calls for it
SPIN_CASES = slice(CASES.index("omega_xx"), CASES.index("omega_xx") + len(PAIRS))
SAMPLES = 2001                  # instants of a prescribed motion searched for its top rate


def spin_diagonals(body: ReducedBody) -> np.ndarray | None:
    """(6, m): the diagonals of the centrifugal cases over omega_k^2, or None where the
    body has no stiffening terms (or no elastic stiffness to compare with)."""
    st = body.stiffening
    if st is None or not body.n_modes or not np.all(body.stiffness > 0):
        return None
    return np.diagonal(st.inertial[SPIN_CASES], axis1=1, axis2=2) / body.stiffness


def spin_stiffening(diagonals: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """|(sum_c s_c G_c)_kk| / omega_k^2 (..., m) at body-axis angular velocities omega
    (..., 3) [rad/s], from :func:`spin_diagonals`."""
    omega = np.asarray(omega, float)
    products = np.stack([omega[..., i] * omega[..., j] for i, j in PAIRS], axis=-1)
    return np.abs(products @ diagonals)


def _top_rate(signal, end_time: float) -> float:
    """The largest |rate| [rad/s] of a prescribed joint angle over [0, end_time]."""
    times = np.linspace(0.0, end_time, SAMPLES)
    return max(abs(float(signal.rate(t))) for t in times)


def choose_stiffening(scene, bodies: dict) -> tuple[bool, str]:
    """Whether the plant carries stiffening, and why in words. ``bodies``: name ->
    ReducedBody of the flexible bodies (masses lumped in). With ``"auto"``: on where a
    prescribed revolute joint's top rate about its axis (in each body's axes at t = 0)
    stiffens a mode of a body by NEED or more, as long as every flexible body has the terms;
    off otherwise, and said so."""
    setting = scene.solver.stiffening
    if setting != "auto":
        return setting, "stiffening on, as the scene asks" if setting else ""
    spins = [(j.name, _top_rate(j.motion, scene.output.end_time),
              np.asarray(j.axis, float) / np.linalg.norm(j.axis))
             for j in scene.joints if j.motion is not None and j.kind is JointKind.REVOLUTE]
    worst = (0.0, "", "", 0, 0.0)
    for name, body in bodies.items():
        diagonals = None if body.supported else spin_diagonals(body)
        if diagonals is None:
            continue
        for joint, rate, axis in spins:
            ratio = spin_stiffening(diagonals, rate * axis)
            k = int(np.argmax(ratio))
            if ratio[k] > worst[0]:
                worst = (float(ratio[k]), name, joint, k, rate)
    ratio, body, joint, k, rate = worst
    if ratio < NEED:
        return False, ("stiffening left out: no prescribed spin stiffens a flexible body's "
                       f"modes by {NEED:.0%} (the run warns where its motion does)")
    lacking = [name for name, b in bodies.items() if b.n_modes and b.stiffening is None]
    if lacking:
        return False, (f"stiffening left out, although joint {joint!r} spins up to "
                       f"{rate:.3g} rad/s: body {lacking[0]!r} has no stiffening terms "
                       "(only built-in beam and shell elements carry them)")
    return True, (f"stiffening on: joint {joint!r} spins up to {rate:.3g} rad/s, which adds "
                  f"{ratio:.0%} to the stiffness of mode {k + 1} "
                  f"({bodies[body].frequencies_hz[k]:.3g} Hz) of body {body!r}")
