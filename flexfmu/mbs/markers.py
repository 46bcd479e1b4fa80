"""Markers: frames attached to a body point or to a flexible-body node.

On a node the marker moves with the modal deformation (linear FFRF):
    position  u = x_k + Phi_k a,            global p = r + A u
    axes      c_i(a) = (I + skew(Psi_k a)) c0_i,  global A c_i
The Jacobians below are the exact derivatives of these expressions with respect to the
body increments (dr, dtheta (body axes), da), so that constraint forces do no work.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .rotations import skew, skew_columns

_I3 = np.eye(3)


@dataclass(frozen=True)
class Marker:
    """A frame on body ``body`` (index in the system, -1 for ground).

    point : (3,) body-axes position [m] (the node position for node markers)
    frame : (3, 3) axes in body axes (columns)
    node : node index in the body's reduced body, or None for a material point of a
        rigid body (or a ground point)
    """

    body: int
    point: np.ndarray
    frame: np.ndarray
    node: int | None = None


@dataclass
class MarkerState:
    """Marker position p (3,), axes C (3, 3) and Jacobians with respect to its body's
    velocity coordinates: Jp (3, nb) for p, Ju (3, 3, nb) for each axis column, Jr (3, nb)
    for the angular velocity. nb = 0 on ground."""

    p: np.ndarray
    C: np.ndarray
    Jp: np.ndarray
    Ju: np.ndarray
    Jr: np.ndarray


class MarkerKinematics:
    """Marker kinematics on ``body`` (a BodyModel, or None for ground), with the constant
    parts (node shapes, and the frame columns crossed with the rotation shapes) computed
    once. ``position`` and ``state`` read the marker's body from a Configuration."""

    def __init__(self, marker: Marker, body):
        self.point, self.frame = np.asarray(marker.point, float), marker.frame
        self.body, self.index = body, marker.body
        if body is None:
            z = np.zeros((3, 0))
            self.ground = MarkerState(self.point, self.frame, z, np.zeros((3, 3, 0)), z)
            return
        m = body.n_modes
        self.offset = 0 if body.grounded else 6
        self.on_node = marker.node is not None and m > 0
        if self.on_node:
            self.phi = body.reduced.modes_t[marker.node]          # (3, m)
            self.psi = body.reduced.modes_r[marker.node]
            # d(c_i)/da = -skew(c0_i) Psi for the frame columns c_i = (I + skew(Psi a)) c0_i
            self.frame_rates = -np.matmul(skew_columns(self.frame), self.psi)   # (3, 3, m)

    def _point(self, q):
        """(r, A, u): the body frame and the marker point in body axes."""
        b = self.index
        u = self.point + self.phi @ q.a[b] if self.on_node else self.point
        return q.r[b], q.A[b], u

    def position(self, q) -> np.ndarray:
        """The global position p alone (3,) [m]."""
        if self.body is None:
            return self.point
        r, A, u = self._point(q)
        return A @ u if self.body.grounded else r + A @ u

    def state(self, q) -> MarkerState:
        body = self.body
        if body is None:
            return self.ground
        nb, o = body.n_dof, self.offset
        r, A, u = self._point(q)
        Jp, Jr, Ju = np.zeros((3, nb)), np.zeros((3, nb)), np.zeros((3, 3, nb))
        if self.on_node:
            C = self.frame + skew(self.psi @ q.a[self.index]) @ self.frame
            Jp[:, o:] = A @ self.phi
            Jr[:, o:] = A @ self.psi
            Ju[:, :, o:] = np.matmul(A, self.frame_rates)
        else:
            C = self.frame
        if not body.grounded:
            Jp[:, :3] = _I3
            Jp[:, 3:6] = -A @ skew(u)
            Jr[:, 3:6] = A
            Ju[:, :, 3:6] = -np.matmul(A, skew_columns(C))
        p = A @ u if body.grounded else r + A @ u
        return MarkerState(p, A @ C, Jp, Ju, Jr)
