"""Joints as sets of constraint primitives (Haug, Computer-Aided Kinematics and Dynamics
of Mechanical Systems, 1989, sec. 3.3): each returns its values and the exact Jacobian
blocks for the two markers' bodies."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np


class JointKind(Enum):
    FIXED = "fixed"
    REVOLUTE = "revolute"          # rotation about the markers' common z axis
    SPHERICAL = "spherical"
    PRISMATIC = "prismatic"        # translation along the markers' common z axis


@dataclass(frozen=True)
class Joint:
    """A joint between marker i and marker j (indices into the system's markers);
    ``motion``: a signal that prescribes its coordinate (revolute angle [rad] about z_i,
    or prismatic offset [m] along z_i) as a function of time, or None."""

    name: str
    kind: JointKind
    marker_i: int
    marker_j: int
    motion: object = None

    @property
    def equations(self) -> list[str]:
        return EQUATIONS[self.kind] + (["motion"] if self.motion is not None else [])


def _coincident(si, sj):
    return si.p - sj.p, si.Jp, -sj.Jp


def _dot1(si, sj, a, b):
    """u_i[a] . u_j[b] = 0 (perpendicular axes)."""
    ua, ub = si.C[:, a], sj.C[:, b]
    return np.array([ua @ ub]), (ub @ si.Ju[a])[None, :], (ua @ sj.Ju[b])[None, :]


def _dot2(si, sj, a):
    """u_i[a] . (p_j - p_i) = 0 (no offset along an axis of marker i)."""
    ua, d = si.C[:, a], sj.p - si.p
    return (np.array([ua @ d]), (d @ si.Ju[a] - ua @ si.Jp)[None, :], (ua @ sj.Jp)[None, :])


_X, _Y, _Z = 0, 1, 2
_NO_RELATIVE_ROTATION = [(_Z, _X), (_Z, _Y), (_X, _Y)]


def primitives(kind: JointKind, si, sj):
    """List of (values, Ji, Jj) for a joint kind."""
    if kind is JointKind.SPHERICAL:
        return [_coincident(si, sj)]
    if kind is JointKind.REVOLUTE:
        return [_coincident(si, sj), _dot1(si, sj, _Z, _X), _dot1(si, sj, _Z, _Y)]
    if kind is JointKind.FIXED:
        return [_coincident(si, sj)] + [_dot1(si, sj, a, b) for a, b in _NO_RELATIVE_ROTATION]
    if kind is JointKind.PRISMATIC:
        return [_dot2(si, sj, _X), _dot2(si, sj, _Y)] + \
            [_dot1(si, sj, a, b) for a, b in _NO_RELATIVE_ROTATION]
    raise ValueError(f"no constraint primitives for {kind}")


_ROTATION_LOCKS = ["z_i.x_j", "z_i.y_j", "x_i.y_j"]
EQUATIONS = {
    JointKind.SPHERICAL: ["dx", "dy", "dz"],
    JointKind.REVOLUTE: ["dx", "dy", "dz", "z_i.x_j", "z_i.y_j"],
    JointKind.FIXED: ["dx", "dy", "dz"] + _ROTATION_LOCKS,
    JointKind.PRISMATIC: ["x_i.d", "y_i.d"] + _ROTATION_LOCKS,
}


def n_equations(joint: Joint) -> int:
    return len(joint.equations)


def coordinate(kind: JointKind, si, sj):
    """The joint coordinate and its exact Jacobian blocks (value, Ji, Jj):
    revolute: angle atan2(y_i . x_j, x_i . x_j); prismatic: offset z_i . (p_j - p_i)."""
    if kind is JointKind.REVOLUTE:
        xi, yi, xj = si.C[:, 0], si.C[:, 1], sj.C[:, 0]
        c, s = xi @ xj, yi @ xj
        r2 = c * c + s * s
        Ji = (c * (xj @ si.Ju[1]) - s * (xj @ si.Ju[0])) / r2
        Jj = (c * (yi @ sj.Ju[0]) - s * (xi @ sj.Ju[0])) / r2
        return float(np.arctan2(s, c)), Ji, Jj
    if kind is JointKind.PRISMATIC:
        zi, d = si.C[:, 2], sj.p - si.p
        return float(zi @ d), d @ si.Ju[2] - zi @ si.Jp, zi @ sj.Jp
    raise ValueError(f"{kind.value} joints have no single coordinate")


def revolute_angle(si, sj) -> float:
    """Rotation of marker j relative to marker i about z_i [rad]."""
    xi, yi, xj = si.C[:, 0], si.C[:, 1], sj.C[:, 0]
    return float(np.arctan2(yi @ xj, xi @ xj))
