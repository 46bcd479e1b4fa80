"""Generalized coordinate partitioning (Wehage & Haug, J. Mech. Des. 104 (1982) 247-255),
the path of the paper: the DAE reduced to an ODE in the independent coordinates and
integrated by scipy's RK45, DOP853, Radau, BDF or LSODA.

Positions are increments x on the group from a reference configuration,
q = q_ref o exp(x); the velocity coordinates w are split by QR with column pivoting of
Phi_q into dependent (D) and independent (I) ones. The ODE state is y = [x_I, w_I]:
x_D follows from Phi(q) = 0 (Newton), w_D from Phi_q w = 0, and w_dot from
[[M, Phi_q^T], [Phi_q, 0]] [w_dot; lambda] = [Q - h; -J_dot w]. The reference and the
partition are renewed when a rotation increment grows past REBASE_ANGLE or the dependent
block loses conditioning.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.integrate as si
import scipy.linalg as sla

from ..errors import InputError, SolverError
from ..mbs.rotations import right_jacobian_inverse
from ..mbs.system import Configuration, System

METHODS = {"RK45": si.RK45, "DOP853": si.DOP853, "Radau": si.Radau, "BDF": si.BDF,
           "LSODA": si.LSODA}
REBASE_ANGLE = 0.5          # rad
CONDITION_GROWTH = 100.0


@dataclass
class Snapshot:
    """Time, positions and velocities: all the state a restart needs."""

    t: float
    q: Configuration
    w: np.ndarray

    def copy(self) -> "Snapshot":
        return Snapshot(self.t, self.q.copy(), self.w.copy())


class PartitionedODE:
    """Same interface as :class:`GeneralizedAlpha`: advance_to, get_state, set_state."""

    def __init__(self, system: System, q0: Configuration, w0, *, t0: float = 0.0,
                 method: str = "DOP853", rtol: float = 1e-8, atol: float = 1e-10,
                 max_step: float = np.inf, inputs=None):
        if method not in METHODS:
            raise InputError(f"must be one of {sorted(METHODS)}", field="method", value=method)
        self.system, self.method = system, method
        self.rtol, self.atol, self.max_step = rtol, atol, max_step
        self.inputs = dict(inputs or {})
        self.n_rhs = self.n_rebase = 0
        self.max_drift = 0.0
        self._restart(t0, q0, np.asarray(w0, float))

    # --- interface ----------------------------------------------------------------------

    @property
    def t(self) -> float:
        return self._t

    @property
    def state(self) -> Snapshot:
        return Snapshot(self._t, self.q, self.w)

    def get_state(self) -> Snapshot:
        return self.state.copy()

    def set_state(self, state: Snapshot) -> None:
        self._restart(state.t, state.q.copy(), state.w.copy())

    def advance_to(self, t_end: float) -> None:
        if self.inputs != self._inputs_at_start:        # a new held input: restart there
            self._restart(self._t, self.q, self.w)
        while self.solver.t < t_end:
            message = self.solver.step()
            if self.solver.status == "failed":
                raise SolverError(f"t = {self.solver.t:.6g} s: {self.method} failed ({message})")
            # re-base only short of t_end: a fresh solver has no dense output to sample
            # there; the next call checks again after its first step
            if self.solver.t < t_end and self._needs_rebase():
                _, q, w = self.full_state(self.solver.y, self.solver.t)
                self._restart(self.solver.t, q, w)
                self.n_rebase += 1
        y = self.solver.dense_output()(t_end) if self.solver.t != t_end else self.solver.y
        _, self.q, self.w = self.full_state(y, t_end)
        self._t = t_end
        phi, _ = self.system.constraints(self.q, t=t_end, inputs=self.inputs)
        self.max_drift = max(self.max_drift, float(np.abs(phi).max()) if phi.size else 0.0)

    # --- partition and reference ------------------------------------------------------

    def _restart(self, t, q, w):
        sys_ = self.system
        self.q_ref = q.copy()
        _, J = sys_.constraints(q, t=t, inputs=self.inputs)
        n, nc = sys_.n, J.shape[0]
        if nc:
            _, R, piv = sla.qr(J, mode="economic", pivoting=True)
            self.dep, self.ind = np.sort(piv[:nc]), np.sort(piv[nc:])
            self.cond0 = np.linalg.cond(J[:, self.dep])
        else:
            self.dep, self.ind, self.cond0 = np.zeros(0, int), np.arange(n), 1.0
        self._x_dep = np.zeros(self.dep.size)
        self.q, self.w, self._t = q.copy(), w.copy(), t
        self._inputs_at_start = dict(self.inputs)
        y0 = np.concatenate([np.zeros(self.ind.size), w[self.ind]])
        self.solver = METHODS[self.method](self.rhs, t, y0, np.inf, rtol=self.rtol,
                                           atol=self.atol, max_step=self.max_step)

    def _needs_rebase(self) -> bool:
        t = self.solver.t
        x = self._x_full(self.solver.y[:self.ind.size], t)
        for b, body in enumerate(self.system.bodies):
            if not body.grounded and np.abs(x[self.system.body_slice(b)][3:6]).max() > REBASE_ANGLE:
                return True
        if self.dep.size:
            _, J = self.system.constraints(self.system.retract(self.q_ref, x), t=t,
                                           inputs=self.inputs)
            if np.linalg.cond(J[:, self.dep]) > CONDITION_GROWTH * max(self.cond0, 1.0):
                return True
        return False

    def _tangent(self, x):
        """T (n, n) with q-increment = T dx at q_ref o exp(x) (J_r on rotation blocks)."""
        T = np.eye(self.system.n)
        for b, body in enumerate(self.system.bodies):
            if not body.grounded:
                o = self.system.offsets[b] + 3
                T[o:o + 3, o:o + 3] = np.linalg.inv(right_jacobian_inverse(x[o:o + 3]))
        return T

    def _x_full(self, x_ind, t):
        """Full increment with the dependent part solved from Phi(q, t) = 0 (Newton)."""
        x = np.zeros(self.system.n)
        x[self.ind] = x_ind
        x[self.dep] = self._x_dep
        for _ in range(25):
            q = self.system.retract(self.q_ref, x)
            phi, J = self.system.constraints(q, t=t, inputs=self.inputs)
            if phi.size == 0 or np.abs(phi).max() < 1e-12:
                break
            JT = J @ self._tangent(x)
            x[self.dep] -= np.linalg.solve(JT[:, self.dep], phi)
        else:
            raise SolverError("coordinate partitioning: dependent positions did not converge")
        self._x_dep = x[self.dep]
        return x

    def full_state(self, y, t):
        """(x, q, w) of the ODE state y at time t (Phi_q w = -Phi_t)."""
        k = self.ind.size
        x = self._x_full(y[:k], t)
        q = self.system.retract(self.q_ref, x)
        w = np.zeros(self.system.n)
        w[self.ind] = y[k:]
        if self.dep.size:
            _, J = self.system.constraints(q, t=t, inputs=self.inputs)
            phi_t, _ = self.system.constraint_time_derivatives(t, self.inputs)
            w[self.dep] = -np.linalg.solve(J[:, self.dep], J[:, self.ind] @ w[self.ind] + phi_t)
        return x, q, w

    def rhs(self, t, y):
        """The ODE's right-hand side at the state y = [x_I, w_I] (scipy's and the
        linearization's)."""
        self.n_rhs += 1
        sys_ = self.system
        try:
            x, q, w = self.full_state(y, t)
        except SolverError:
            # a trial stage the constraints cannot reach: NaN rejects the step (its error
            # norm is not below 1), and scipy retries it shorter
            return np.full(y.size, np.nan)
        w_dot, _ = sys_.accelerations(q, w, t, self.inputs)
        x_dot = np.linalg.solve(self._tangent(x), w)
        return np.concatenate([x_dot[self.ind], w_dot[self.ind]])
