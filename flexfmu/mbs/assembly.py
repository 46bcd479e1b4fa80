"""Assembly analysis at t = 0: redundant constraints, consistent positions and velocities."""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from ..errors import SolverError
from .system import Configuration, System


def equation_labels(system: System) -> list[str]:
    return [f"{j.name}.{eq}" for j in system.joints for eq in j.equations]


def independent_rows(J: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Indices (sorted) of a maximal independent set of the rows of J: QR with column
    pivoting of J^T."""
    if J.shape[0] == 0:
        return np.zeros(0, dtype=int)
    _, R, piv = sla.qr(J.T, mode="economic", pivoting=True)
    d = np.abs(np.diag(R))
    rank = int(np.sum(d > tol * max(d.max(), 1.0)))
    return np.sort(piv[:rank])


def remove_redundant(system: System, q: Configuration, *, tol: float = 1e-9) -> list[str]:
    """Keep a maximal independent set of constraint equations (rank of Phi_q by QR with
    column pivoting of Phi_q^T); returns the labels of the removed equations."""
    system.active_rows = np.arange(system.n_constraints)
    _, J = system.constraints(q)
    if J.shape[0] == 0:
        return []
    keep = independent_rows(J, tol)
    labels = equation_labels(system)
    removed = [labels[i] for i in sorted(set(range(J.shape[0])) - set(keep.tolist()))]
    system.active_rows = keep
    return removed


def _open_joints(labels, phi, tol) -> str:
    worst = {}
    for label, value in zip(labels, np.abs(phi)):
        joint = label.split(".")[0]
        worst[joint] = max(worst.get(joint, 0.0), float(value))
    open_ = sorted(((v, j) for j, v in worst.items() if v > tol), reverse=True)
    return ", ".join(f"{j} ({v:.3g})" for v, j in open_)


def assemble(system: System, q: Configuration, w: np.ndarray, *, t: float = 0.0, inputs=None,
             tol: float = 1e-10, max_iterations: int = 50):
    """Positions with Phi(q) = 0 (minimum-norm Gauss-Newton corrections) and velocities
    projected onto Phi_q w = 0. Raises SolverError naming the worst equation if the
    joints cannot all be closed."""
    labels = [equation_labels(system)[i] for i in system.active_rows]
    for _ in range(max_iterations):
        phi, J = system.constraints(q, t=t, inputs=inputs)
        if phi.size == 0 or np.abs(phi).max() <= tol:
            break
        dq = np.linalg.lstsq(J, -phi, rcond=None)[0]
        q = system.retract(q, dq)
    else:
        raise SolverError("the scene cannot be assembled: joint locations or axes are "
                          f"inconsistent; after {max_iterations} corrections these stay open "
                          "(largest first): " + _open_joints(labels, phi, tol))
    _, J = system.constraints(q, t=t, inputs=inputs)
    if J.shape[0]:                  # J w = -Phi_t: project onto the prescribed velocities
        phi_t, _ = system.constraint_time_derivatives(t, inputs)
        w = w - J.T @ np.linalg.solve(J @ J.T, J @ w + phi_t)
    return q, w
