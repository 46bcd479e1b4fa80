"""Element frames and the 6-DOF-per-node transformation."""

from __future__ import annotations

import numpy as np

from ..errors import InputError


def beam_frames(p1: np.ndarray, p2: np.ndarray, orientation: np.ndarray):
    """Local axes of straight beam elements.

    Parameters
    ----------
    p1, p2 : ndarray, shape (E, 3), [m]  end points
    orientation : ndarray, shape (3,) or (E, 3)  a vector in the local x-y plane
        (the direction of local y before orthogonalisation)

    Returns
    -------
    lengths : ndarray, shape (E,), [m]
    R : ndarray, shape (E, 3, 3)  rows are the local x, y, z axes in global components
    """
    d = p2 - p1
    lengths = np.linalg.norm(d, axis=1)
    if np.any(lengths <= 0.0):
        bad = int(np.argmax(lengths <= 0.0))
        raise InputError("beam element has zero length", field=f"element {bad}", value=float(lengths[bad]))
    ex = d / lengths[:, None]
    v = np.broadcast_to(np.asarray(orientation, float), ex.shape)
    ez = np.cross(ex, v)
    nz = np.linalg.norm(ez, axis=1)
    if np.any(nz <= 1e-8 * np.linalg.norm(v, axis=1)):
        raise InputError("orientation vector is parallel to the beam axis", field="orientation",
                         value=np.asarray(orientation).tolist())
    ez /= nz[:, None]
    ey = np.cross(ez, ex)
    return lengths, np.stack([ex, ey, ez], axis=1)


def node_dof_rotation(R: np.ndarray, n_nodes: int) -> np.ndarray:
    """Block-diagonal T, shape (E, 6n, 6n), with R on every 3x3 block: u_local = T u_global."""
    e = R.shape[0]
    T = np.zeros((e, 6 * n_nodes, 6 * n_nodes))
    for b in range(2 * n_nodes):
        T[:, 3 * b:3 * b + 3, 3 * b:3 * b + 3] = R
    return T


def to_global(T: np.ndarray, k_local: np.ndarray) -> np.ndarray:
    """T^T k T for a stack of element matrices."""
    return np.einsum("eji,ejk,ekl->eil", T, k_local, T, optimize=True)
