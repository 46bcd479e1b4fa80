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

from .rotations import skew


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


def evaluate(marker: Marker, body, r, A, a) -> MarkerState:
    """Marker kinematics on ``body`` (a BodyModel, or None for ground)."""
    if body is None:
        z = np.zeros((3, 0))
        return MarkerState(np.asarray(marker.point, float), marker.frame, z, np.zeros((3, 3, 0)), z)
    m = body.n_modes
    if marker.node is not None and m:
        phi = body.reduced.modes_t[marker.node]          # (3, m)
        psi = body.reduced.modes_r[marker.node]
        u = marker.point + phi @ a
        C = (np.eye(3) + skew(psi @ a)) @ marker.frame
    else:
        phi = psi = np.zeros((3, m))
        u, C = np.asarray(marker.point, float), marker.frame
    nb = body.n_dof
    Jp, Jr = np.zeros((3, nb)), np.zeros((3, nb))
    Ju = np.zeros((3, 3, nb))
    o = 0 if body.grounded else 6
    Jp[:, o:] = A @ phi
    Jr[:, o:] = A @ psi
    for i in range(3):
        Ju[i][:, o:] = -A @ skew(marker.frame[:, i]) @ psi
    if not body.grounded:
        Jp[:, :3] = np.eye(3)
        Jp[:, 3:6] = -A @ skew(u)
        Jr[:, 3:6] = A
        for i in range(3):
            Ju[i][:, 3:6] = -A @ skew(C[:, i])
    p = (np.zeros(3) if body.grounded else r) + A @ u
    return MarkerState(p, A @ C, Jp, Ju, Jr)
