"""Where a scene needs geometric stiffening, and the choice of ``[solver] stiffening``.

A body spinning at omega feels the centrifugal tension of its own mass and of the masses
lumped into it; on mode k it adds (sum_c s_c G_c)_kk to the modal stiffness omega_k^2
(s_c = omega_i omega_j, the centrifugal cases of :mod:`flexfmu.modal.stiffening`); gravity
and forces at interface nodes add theirs through the acceleration and unit-force cases.
Where that is NEED of omega_k^2 or more, linear FFRF misses a visible part of the body's
stiffness (R4, spun at 4 rad/s, more than doubles its first mode's). ``"auto"`` (the
default) turns stiffening on where the scene's prescribed spins, its gravity or its
applied forces (their largest value over the run, in the bodies' axes at t = 0) reach
that; the run warns (:class:`flexfmu.sim.watch.DeformationWatch`) where a spin it could
not foresee does.
"""

from __future__ import annotations

import numpy as np

from ..mbs.joints import JointKind
from ..mbs.signals import Input
from ..modal.reduced_body import ReducedBody
from ..modal.stiffening import CASES, PAIRS

NEED = 0.05                     # relative change of a mode's stiffness that calls for it
SPIN_CASES = slice(CASES.index("omega_xx"), CASES.index("omega_xx") + len(PAIRS))
SAMPLES = 2001                  # instants of a prescribed motion searched for its top rate


def _diagonals(cases: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    """(c, m): the diagonals of stacked (c, m, m) cases over omega_k^2."""
    return np.diagonal(cases, axis1=1, axis2=2) / stiffness


def _comparable(body: ReducedBody) -> bool:
    """Whether the body has stiffening terms and elastic stiffness to weigh them against."""
    return body.stiffening is not None and body.n_modes > 0 and bool(np.all(body.stiffness > 0))


def spin_diagonals(body: ReducedBody) -> np.ndarray | None:
    """(6, m): the diagonals of the centrifugal cases over omega_k^2, or None where the
    body has no stiffening terms (or no elastic stiffness to compare with)."""
    return _diagonals(body.stiffening.inertial[SPIN_CASES], body.stiffness) \
        if _comparable(body) else None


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


def _top_value(signal, end_time: float) -> float | None:
    """The largest |value| of a load's signal over [0, end_time]; None for an input,
    which the scene does not know."""
    if isinstance(signal, Input):
        return None
    return max(abs(float(signal(t, {}))) for t in np.linspace(0.0, end_time, SAMPLES))


def _stresses(scene, name: str, body: ReducedBody):
    """(what, stiffness share (m,)) of what the scene foresees on a floating or grounded
    body: each prescribed revolute spin at its top rate, gravity, and each force applied
    at an interface node at its top value."""
    st, end = body.stiffening, scene.output.end_time
    if not body.supported:
        for j in scene.joints:
            if j.motion is not None and j.kind is JointKind.REVOLUTE:
                rate = _top_rate(j.motion, end)
                axis = np.asarray(j.axis, float) / np.linalg.norm(j.axis)
                yield (f"joint {j.name!r} spins up to {rate:.3g} rad/s",
                       spin_stiffening(spin_diagonals(body), rate * axis))
    g = np.asarray(scene.gravity, float)
    if g.any():
        yield (f"gravity {np.linalg.norm(g):.3g} m/s^2",
               np.abs(-g @ _diagonals(st.inertial[:3], body.stiffness)))
    for load in scene.loads:
        if load.kind != "force" or load.where is None or load.where.body != name:
            continue
        node = int(np.argmin(np.linalg.norm(body.coords - np.asarray(load.where.at), axis=1)))
        H, value = st.node_terms(node), _top_value(load.signal, end)
        if H is not None and value:
            force = value * np.asarray(load.direction, float) / np.linalg.norm(load.direction)
            yield (f"load {load.name!r} of up to {value:.3g} N",
                   np.abs(force @ _diagonals(H, body.stiffness)))


def choose_stiffening(scene, bodies: dict) -> tuple[bool, str]:
    """Whether the plant carries stiffening, and why in words. ``bodies``: name ->
    ReducedBody of the flexible bodies (masses lumped in). With ``"auto"``: on where what
    the scene foresees (:func:`_stresses`) changes a mode's stiffness by NEED or more, as
    long as every flexible body has the terms; off otherwise, and said so."""
    setting = scene.solver.stiffening
    if setting != "auto":
        return setting, "stiffening on, as the scene asks" if setting else ""
    worst = (0.0, "", "", 0)
    for name, body in bodies.items():
        if not _comparable(body):
            continue
        for what, share in _stresses(scene, name, body):
            k = int(np.argmax(share))
            if share[k] > worst[0]:
                worst = (float(share[k]), what, name, k)
    share, what, name, k = worst
    if share < NEED:
        return False, ("stiffening left out: no prescribed spin, gravity or applied force "
                       f"changes a flexible body's modes by {NEED:.0%} (the run warns where "
                       "its spin does)")
    lacking = [n for n, b in bodies.items() if b.n_modes and b.stiffening is None]
    if lacking:
        return False, (f"stiffening left out, although {what}: body {lacking[0]!r} has no "
                       "stiffening terms (built-in beams and shells carry them, and ANSYS "
                       "bodies given their SOLID186 elements)")
    return True, (f"stiffening on: {what}, which changes the stiffness of mode {k + 1} "
                  f"({bodies[name].frequencies_hz[k]:.3g} Hz) of body {name!r} by {share:.0%}")
