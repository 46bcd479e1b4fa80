"""Applied loads: forces and torques at markers, joint motor torques, spring-dampers.

Each adds its generalized force to Q through the marker Jacobians (virtual power):
a force F at p contributes Jp^T F, a torque tau contributes Jr^T tau. All share
``apply(states, velocities, t, inputs, add)``: marker states, the velocity coordinates of
each marker's body, time, inputs, and ``add(marker, generalized force)``; and ``markers``,
the marker indices they read.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MarkerLoad:
    """A global force [N] (or, with ``torque``, a moment [N m]) at a marker: ``direction``
    (3,) per unit signal times signal(t)."""
    name: str
    marker: int
    direction: np.ndarray
    signal: object
    torque: bool = False

    @property
    def markers(self) -> tuple:
        return (self.marker,)

    def apply(self, states, velocities, t, inputs, add):
        st = states[self.marker]
        jacobian = st.Jr if self.torque else st.Jp
        add(self.marker, jacobian.T @ (self.signal(t, inputs) * self.direction))


@dataclass(frozen=True)
class JointMotor:
    """Torque signal(t) [N m] about the z axis of marker i, on the body of marker j,
    with the reaction on the body of marker i."""
    name: str
    marker_i: int
    marker_j: int
    signal: object

    @property
    def markers(self) -> tuple:
        return (self.marker_i, self.marker_j)

    def apply(self, states, velocities, t, inputs, add):
        si, sj = states[self.marker_i], states[self.marker_j]
        tau = self.signal(t, inputs) * si.C[:, 2]
        add(self.marker_j, sj.Jr.T @ tau)
        add(self.marker_i, -(si.Jr.T @ tau))


@dataclass(frozen=True)
class SpringDamper:
    """Linear spring-damper between two markers: stiffness [N/m], damping [N s/m],
    free length [m]."""
    name: str
    marker_i: int
    marker_j: int
    stiffness: float
    damping: float
    length: float

    @property
    def markers(self) -> tuple:
        return (self.marker_i, self.marker_j)

    def force(self, si, sj, vi, vj):
        d = sj.p - si.p
        L = float(np.linalg.norm(d))
        e = d / L if L > 0 else np.zeros(3)
        rate = float(e @ (sj.Jp @ vj - si.Jp @ vi))
        return (self.stiffness * (L - self.length) + self.damping * rate) * e, L

    def apply(self, states, velocities, t, inputs, add):
        si, sj = states[self.marker_i], states[self.marker_j]
        f, _ = self.force(si, sj, velocities[self.marker_i], velocities[self.marker_j])
        add(self.marker_i, si.Jp.T @ f)
        add(self.marker_j, -(sj.Jp.T @ f))

    def energy(self, states):
        L = float(np.linalg.norm(states[self.marker_j].p - states[self.marker_i].p))
        return 0.5 * self.stiffness * (L - self.length) ** 2
