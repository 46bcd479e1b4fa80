"""Generalized-alpha for the index-3 DAE on a Lie group.

Arnold & Bruls, Multibody Syst. Dyn. 18 (2007) 185-202 (the method, with the pseudo-
acceleration a); Bruls, Cardona & Arnold, Mech. Mach. Theory 48 (2012) 121-137 (positions
updated on the group: A_{n+1} = A_n exp(h dq)). Per step, with dq the unknown increment:

    (1 - alpha_m) a_{n+1} + alpha_m a_n = (1 - alpha_f) w_dot_{n+1} + alpha_f w_dot_n
    w_{n+1}  = w_n + h (1 - gamma) a_n + h gamma a_{n+1}
    dq       = w_n + h (1/2 - beta) a_n + h beta a_{n+1}
    q_{n+1}  = q_n o exp(h dq)
    M(q) w_dot + h(q, w) - Q(q, w, t) + Phi_q^T lambda = 0,   Phi(q) = 0   at t_{n+1}.

Newton iterates on (dq, lambda) with the scaled iteration matrix
[[M + gamma'/beta' D + K/beta', Phi_q^T], [Phi_q, 0]] (beta' = (1 - alpha_m) /
(h^2 beta (1 - alpha_f)), gamma' = gamma / (h beta)), the constraint rows scaled so that
the matrix stays well conditioned for small h.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError, SolverError
from ..mbs.system import Configuration, System


@dataclass
class IntegratorState:
    """Everything the method carries from step to step (for FMU get/set state)."""

    t: float
    q: Configuration
    w: np.ndarray
    w_dot: np.ndarray
    acc: np.ndarray          # pseudo-acceleration a_n
    lam: np.ndarray

    def copy(self) -> "IntegratorState":
        return IntegratorState(self.t, self.q.copy(), self.w.copy(), self.w_dot.copy(),
                               self.acc.copy(), self.lam.copy())


def coefficients(rho_inf: float):
    """alpha_m, alpha_f, gamma, beta for spectral radius rho_inf at infinity
    (Chung & Hulbert 1993, second order, maximal high-frequency damping)."""
    if not (0.0 <= rho_inf <= 1.0):
        raise InputError("must lie in [0, 1]", field="rho_inf", value=rho_inf)
    am = (2 * rho_inf - 1) / (rho_inf + 1)
    af = rho_inf / (rho_inf + 1)
    gamma = 0.5 + af - am
    return am, af, gamma, 0.25 * (gamma + 0.5) ** 2


class GeneralizedAlpha:
    """Fixed-step generalized-alpha integrator of a :class:`System`.

    Parameters
    ----------
    system : System
    q0, w0 : consistent initial positions and velocities (see ``mbs.assembly``)
    step : float, time step h [s]
    rho_inf : spectral radius at infinite frequency, 0 (most damping) .. 1 (none)
    newton_tol : tolerance on the Newton increment (in q units)
    inputs : dict of named input values, held over each step (zero-order hold)
    """

    def __init__(self, system: System, q0: Configuration, w0: np.ndarray, *, t0: float = 0.0,
                 step: float = 1e-3, rho_inf: float = 0.8, newton_tol: float = 1e-10,
                 max_iterations: int = 30, inputs: dict | None = None):
        if not (np.isfinite(step) and step > 0):
            raise InputError("must be finite and > 0", field="step", value=step)
        self.system = system
        self.h = float(step)
        self.am, self.af, self.gamma, self.beta = coefficients(rho_inf)
        self.newton_tol = newton_tol
        self.max_iterations = max_iterations
        self.inputs = dict(inputs or {})
        self.n_steps = self.n_iterations = self.n_factorizations = 0
        self._stiffness, self._damping = self._modal_blocks()
        w_dot, lam = system.accelerations(q0, np.asarray(w0, float), t0, self.inputs)
        self.state = IntegratorState(t0, q0.copy(), np.asarray(w0, float).copy(), w_dot,
                                     w_dot.copy(), lam)

    # --- public interface -------------------------------------------------------------

    @property
    def t(self) -> float:
        return self.state.t

    def get_state(self) -> IntegratorState:
        return self.state.copy()

    def set_state(self, state: IntegratorState) -> None:
        self.state = state.copy()

    def advance_to(self, t_end: float) -> None:
        """Step until t_end; the last step is shortened to land on it."""
        while self.state.t < t_end - 1e-12 * max(1.0, abs(t_end)):
            self.step(min(self.h, t_end - self.state.t))

    def step(self, h: float | None = None) -> None:
        """One step of size h (default: the set step). Raises SolverError on failure."""
        h = self.h if h is None else float(h)
        sys_, s = self.system, self.state
        am, af, gamma, beta = self.am, self.af, self.gamma, self.beta
        t1 = s.t + h
        bprime = (1 - am) / (h * h * beta * (1 - af))
        gprime = gamma / (h * beta)
        acc_part = s.w + h * (0.5 - beta) * s.acc

        def kinematics(dq):
            acc = (dq - acc_part) / (h * beta)
            w = s.w + h * (1 - gamma) * s.acc + h * gamma * acc
            w_dot = ((1 - am) * acc + am * s.acc - af * s.w_dot) / (1 - af)
            return acc, w, w_dot

        # predictor: w_dot_{n+1} = 0
        acc0 = (af * s.w_dot - am * s.acc) / (1 - am)
        dq = acc_part + h * beta * acc0
        lam = s.lam.copy()
        n = sys_.n
        scale = 1.0 + np.abs(h * dq).max()
        for it in range(self.max_iterations):
            acc, w, w_dot = kinematics(dq)
            q = sys_.retract(s.q, h * dq)
            states = sys_.marker_states(q)
            M = sys_.mass_matrix(q)
            phi, J = sys_.constraints(q, states, t1, self.inputs)
            res = M @ w_dot - sys_.forces(q, w, t1, self.inputs, states) + J.T @ lam
            if not (np.all(np.isfinite(res)) and np.all(np.isfinite(phi))):
                raise SolverError(f"t = {t1:.6g} s: non-finite residual in Newton iteration {it}")
            S = M + (gprime / bprime) * self._damping + self._stiffness / bprime
            nc = phi.size
            K = np.zeros((n + nc, n + nc))
            K[:n, :n] = S
            K[:n, n:] = J.T
            K[n:, :n] = J
            rhs = -np.concatenate([res / bprime, phi])
            try:
                delta = np.linalg.solve(K, rhs)
            except np.linalg.LinAlgError:
                raise SolverError(f"t = {t1:.6g} s: singular iteration matrix (redundant or "
                                  "inconsistent constraints)") from None
            self.n_iterations += 1
            self.n_factorizations += 1
            dq = dq + delta[:n] / h
            lam = lam + bprime * delta[n:]
            if np.abs(delta[:n]).max() <= self.newton_tol * scale:
                break
        else:
            raise SolverError(f"t = {t1:.6g} s: Newton did not converge in "
                              f"{self.max_iterations} iterations (step {h:.3g} s)")
        acc, w, w_dot = kinematics(dq)
        if not (np.all(np.isfinite(w)) and np.all(np.isfinite(w_dot)) and np.all(np.isfinite(lam))):
            raise SolverError(f"t = {t1:.6g} s: the step produced non-finite values")
        self.state = IntegratorState(t1, sys_.retract(s.q, h * dq), w, w_dot, acc, lam)
        self.n_steps += 1

    # --- helpers ----------------------------------------------------------------------

    def _modal_blocks(self):
        """Constant modal stiffness and damping placed on the system's modal rows."""
        n = self.system.n
        K, D = np.zeros((n, n)), np.zeros((n, n))
        for b, body in enumerate(self.system.bodies):
            m = body.n_modes
            if m:
                s = slice(self.system.offsets[b + 1] - m, self.system.offsets[b + 1])
                K[s, s] = np.diag(body.stiffness)
                D[s, s] = body.damping
        return K, D
