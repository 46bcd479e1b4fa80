"""Static equilibrium: Q(q, 0, t) - Phi_q^T lambda = 0, Phi(q) = 0, by Newton's method.

The tangent stiffness -dQ/dq is formed by finite differences on the Lie-group increments
(the systems are small: frame coordinates plus retained modes).
"""

from __future__ import annotations

import numpy as np

from ..errors import SolverError
from ..mbs.system import Configuration, System

FD_STEP = 1e-7          # finite-difference increment of the tangent [m, rad, modal]
MAX_STEP = 0.2          # largest Newton increment per iteration [m, rad, modal]


def static_equilibrium(system: System, q: Configuration, *, t: float = 0.0, inputs=None,
                       tol: float = 1e-10, max_iterations: int = 50):
    """Equilibrium positions and multipliers near ``q`` under the loads at time ``t``.

    Returns (q, lambda). Raises SolverError if Newton does not converge (no equilibrium
    nearby, e.g. a torque larger than gravity can balance).
    """
    inputs = dict(inputs or {})
    w0 = np.zeros(system.n)
    lam = np.zeros(system.active_rows.size)

    def residual(qq):
        phi, J = system.constraints(qq, t=t, inputs=inputs)
        forces = system.forces(qq, w0, t, inputs)
        if getattr(system, "stiffening", False):     # at rest: gravity and the loads
            forces = forces + system.stiffening_forces(qq, w0, w0, lam, t, inputs)
        return -forces + J.T @ lam, phi, J

    for _ in range(max_iterations):
        r, phi, J = residual(q)
        K = np.zeros((system.n, system.n))          # d(-Q + Phi_q^T lambda)/dq, lambda held
        for k in range(system.n):
            e = np.zeros(system.n)
            e[k] = FD_STEP
            K[:, k] = (residual(system.retract(q, e))[0] - r) / FD_STEP
        n, nc = system.n, phi.size
        A = np.zeros((n + nc, n + nc))
        A[:n, :n], A[:n, n:], A[n:, :n] = K, J.T, J
        try:
            delta = np.linalg.solve(A, -np.concatenate([r, phi]))
        except np.linalg.LinAlgError:
            raise SolverError("static equilibrium: singular tangent (a free mechanism with no "
                              "load path, or redundant constraints)") from None
        # limit the step: where the load's tangent vanishes (a pendulum held horizontal)
        # a full Newton step can leap to another branch
        scale = min(1.0, MAX_STEP / max(np.abs(delta[:n]).max(), 1e-300))
        q = system.retract(q, scale * delta[:n])
        lam = lam + scale * delta[n:]
        if scale == 1.0 and np.abs(delta[:n]).max() < tol:
            return q, lam
    raise SolverError(f"static equilibrium: Newton did not converge in {max_iterations} "
                      "iterations (no equilibrium near the initial configuration)")
