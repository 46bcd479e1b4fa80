"""Rotation utilities on SO(3)."""

from __future__ import annotations

import numpy as np

_I3 = np.eye(3)


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrix: skew(a) @ b = a x b."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def skew_columns(C: np.ndarray) -> np.ndarray:
    """(3, 3, 3) stack of skew(C[:, i]) for the columns of C."""
    S = np.zeros((3, 3, 3))
    S[:, 0, 1], S[:, 0, 2], S[:, 1, 2] = -C[2], C[1], -C[0]
    S[:, 1, 0], S[:, 2, 0], S[:, 2, 1] = C[2], -C[1], C[0]
    return S


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for 3-vectors (np.cross spends most of its time on axis handling)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def expm_so3(theta: np.ndarray) -> np.ndarray:
    """Rotation matrix exp(skew(theta)) by Rodrigues' formula (series near 0)."""
    t2 = float(theta @ theta)
    S = skew(theta)
    if t2 < 1e-12:
        a, b = 1.0 - t2 / 6.0, 0.5 - t2 / 24.0
    else:
        t = np.sqrt(t2)
        a, b = np.sin(t) / t, (1.0 - np.cos(t)) / t2
    return _I3 + a * S + b * (S @ S)


def right_jacobian_inverse(x: np.ndarray) -> np.ndarray:
    """J_r(x)^-1 with omega = J_r(x) x_dot for A = A_ref exp(skew(x)) (body-axes omega)."""
    t2 = float(x @ x)
    S = skew(x)
    if t2 < 1e-10:
        c = 1.0 / 12.0 + t2 / 720.0
    else:
        t = np.sqrt(t2)
        c = 1.0 / t2 - (1.0 + np.cos(t)) / (2.0 * t * np.sin(t))
    return np.eye(3) + 0.5 * S + c * (S @ S)


def orthonormalize(A: np.ndarray) -> np.ndarray:
    """Nearest rotation matrix (polar decomposition), to stop round-off drift."""
    u, _, vt = np.linalg.svd(A)
    return u @ vt


def frame_from_axis(axis) -> np.ndarray:
    """Rotation matrix whose third column is the unit ``axis``."""
    z = np.asarray(axis, float)
    z = z / np.linalg.norm(z)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])
