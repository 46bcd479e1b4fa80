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
[[M + gamma'/beta' (D + C) + K/beta', Phi_q^T], [Phi_q, 0]] (beta' = (1 - alpha_m) /
(h^2 beta (1 - alpha_f)), gamma' = gamma / (h beta); C the velocity dependence of the
velocity-product forces where the system provides it), the constraint rows scaled so that
the matrix stays well conditioned for small h. Its LU factors are reused over iterations
and steps (a chord method) and renewed when convergence slows or h changes; from
``SPARSE_FROM`` unknowns on it is factored sparse (SuperLU), below that dense (LAPACK).
Newton stops when the increment, or the remaining error it predicts, rate / (1 - rate)
|delta| with the contraction rate of this step or of one of the last ten (Hairer & Wanner,
Solving ODEs II, sec. IV.8), is below ``newton_tol``: most steps then need one iteration.

A held input that changes between steps (a zero-order-hold controller) is a jump in the
forcing: the change of the index-1 accelerations it causes (at the same q, w, t) is added
to w_dot and to a. Without that the accelerations carried over belong to the old input,
and the error of a PID loop sampled every few steps falls only as h. It is evaluated at
the step's last Newton iterate, one Newton increment (a correction of the predictor) away
from q, with the marker states, mass matrix and constraint Jacobian formed there: on P3
that changes the jump by under 1e-6 of it and the tip by 2e-12 m, and saves forming them
again (about a sixth of a step).

With a ``tolerance`` the step size is controlled by the local error estimate of Zienkiewicz
& Xie (Earthquake Eng. Struct. Dyn. 20 (1991) 871-887) for Newmark-type methods,
e = h^2 (beta - 1/6) (w_dot_{n+1} - w_dot_n), measured in the q increments.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.linalg import lapack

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
    inputs: dict = field(default_factory=dict)   # the held inputs w_dot and acc belong to
    newton_rate: float = float("nan")   # last measured Newton contraction |d_k| / |d_k-1|
    rate_age: int = 0                   # steps since it was measured
    q_eval: Configuration | None = None  # the last Newton iterate's positions (None at t0)

    def copy(self) -> "IntegratorState":
        return IntegratorState(self.t, self.q.copy(), self.w.copy(), self.w_dot.copy(),
                               self.acc.copy(), self.lam.copy(), dict(self.inputs),
                               self.newton_rate, self.rate_age,
                               None if self.q_eval is None else self.q_eval.copy())


def coefficients(rho_inf: float):
    """alpha_m, alpha_f, gamma, beta for spectral radius rho_inf at infinity
    (Chung & Hulbert 1993, second order, maximal high-frequency damping)."""
    if not (0.0 <= rho_inf <= 1.0):
        raise InputError("must lie in [0, 1]", field="rho_inf", value=rho_inf)
    am = (2 * rho_inf - 1) / (rho_inf + 1)
    af = rho_inf / (rho_inf + 1)
    gamma = 0.5 + af - am
    return am, af, gamma, 0.25 * (gamma + 0.5) ** 2


def check_settings(**settings: float) -> None:
    """Raise InputError for a setting (step [s], rho_inf, newton_tol) out of its range."""
    for name, value in settings.items():
        if name == "rho_inf":
            coefficients(value)
        elif not (np.isfinite(value) and value > 0):
            raise InputError("must be finite and > 0", field=name, value=value)


class GeneralizedAlpha:
    """Generalized-alpha integrator of a :class:`System`, fixed or error-controlled step.

    Parameters
    ----------
    system : System, or its JointCoordinates (then w0 and the state's velocities are the
        joint-coordinate ones)
    q0, w0 : consistent initial positions and velocities (see ``mbs.assembly``)
    step : float, time step h [s]; with a tolerance, the initial and largest step
    rho_inf : spectral radius at infinite frequency, 0 (most damping) .. 1 (none)
    newton_tol : tolerance on the Newton increment (in q units)
    tolerance : local error tolerance per step (q units, mixed absolute/relative), or None
        for a fixed step
    reuse_across_steps : keep the iteration matrix's LU from step to step (pays off when
        the system is large and a factorization costs more than a residual)
    inputs : dict of named input values, held over each step (zero-order hold)
    """

    SLOW_CONTRACTION = 0.1      # |delta_k| / |delta_k-1| above which the LU is renewed
    RATE_MAX_AGE = 10           # steps a measured contraction rate is trusted for
    MIN_STEP = 1e-9             # s
    HALVINGS = 6                # a failed fixed step is split in halves down to h / 2^6
    SPARSE_FROM = 300           # unknowns from which the iteration matrix is factored sparse

    def __init__(self, system: System, q0: Configuration, w0: np.ndarray, *, t0: float = 0.0,
                 step: float = 1e-3, rho_inf: float = 0.8, newton_tol: float = 1e-10,
                 max_iterations: int = 30, tolerance: float | None = None,
                 reuse_across_steps: bool = False, inputs: dict | None = None):
        check_settings(step=step, rho_inf=rho_inf, newton_tol=newton_tol)
        if tolerance is not None and not (np.isfinite(tolerance) and tolerance > 0):
            raise InputError("must be finite and > 0", field="tolerance", value=tolerance)
        self.system = system
        self.h = self.h_max = float(step)
        self.tolerance = tolerance
        self.reuse_across_steps = reuse_across_steps
        self.am, self.af, self.gamma, self.beta = coefficients(rho_inf)
        self.newton_tol = newton_tol
        self.max_iterations = max_iterations
        self.inputs = dict(inputs or {})
        self.n_steps = self.n_iterations = self.n_factorizations = self.n_rejected = 0
        self._stiffness, self._damping = system.modal_matrices()
        self._stiffening = getattr(system, "stiffening", False)   # System, not JointCoordinates
        self._lu = None                 # (solve, h) of the iteration matrix
        self._evaluated = None          # (q, marker states, M, Phi_q) of the last iterate
        w_dot, lam = system.accelerations(q0, np.asarray(w0, float), t0, self.inputs)
        self.state = IntegratorState(t0, q0.copy(), np.asarray(w0, float).copy(), w_dot,
                                     w_dot.copy(), lam, dict(self.inputs))

    # --- public interface -------------------------------------------------------------

    @property
    def t(self) -> float:
        return self.state.t

    def get_state(self) -> IntegratorState:
        return self.state.copy()

    def set_state(self, state: IntegratorState) -> None:
        self.state = state.copy()

    # A diverging Newton iteration overflows on the way to the finiteness checks that end
    # it with a SolverError: numpy's warnings about it would only bury that message.
    _quiet = np.errstate(over="ignore", invalid="ignore", divide="ignore")

    @_quiet
    def advance_to(self, t_end: float) -> None:
        """Step until t_end; the last step is shortened to land on it. Held inputs that
        changed since the last step shift the accelerations by the jump they cause."""
        if self.inputs != self.state.inputs:     # a jump in the forcing (zero-order hold)
            s = self.state
            at, evaluated = s.q if s.q_eval is None else s.q_eval, None
            if self._evaluated is not None and self._evaluated[0] is at:
                evaluated = self._evaluated[1:]        # else formed again (after set_state)
            d_w_dot, d_lam = self.system.input_jump(at, s.w, s.t, s.inputs, self.inputs,
                                                    evaluated)
            s.w_dot, s.acc, s.lam = s.w_dot + d_w_dot, s.acc + d_w_dot, s.lam + d_lam
            s.inputs = dict(self.inputs)
        while self.state.t < t_end - 1e-12 * max(1.0, abs(t_end)):
            remaining = t_end - self.state.t
            if self.tolerance is None:
                self._fixed_step(min(self.h, remaining), 0)
            else:
                self._controlled_step(remaining)

    @_quiet
    def step(self, h: float | None = None) -> None:
        """One step of size h (default: the set step). Raises SolverError on failure."""
        self.state, _ = self._attempt(self.h if h is None else float(h))
        self.n_steps += 1

    # --- the method -------------------------------------------------------------------

    def _fixed_step(self, h: float, halvings: int) -> None:
        """A fixed step of size h; where Newton fails (or its matrix is singular), the two
        halves instead, each split again where it fails, up to HALVINGS times (counted in
        n_rejected); past that the failure of the shortest step is raised."""
        try:
            self.step(h)
        except SolverError:
            if halvings == self.HALVINGS:
                raise
            self.n_rejected += 1
            self._fixed_step(0.5 * h, halvings + 1)
            self._fixed_step(0.5 * h, halvings + 1)

    def _controlled_step(self, remaining: float) -> None:
        while True:
            h = min(self.h, remaining)
            try:
                new, err = self._attempt(h)
            except SolverError:
                err, new = np.inf, None
            if err <= 1.0:
                self.state = new
                self.n_steps += 1
                grow = 2.0 if err == 0 else min(2.0, 0.9 * err ** (-1.0 / 3.0))
                if h == self.h:                   # not a step shortened to hit t_end
                    self.h = min(self.h_max, h * max(1.0, grow))
                return
            self.n_rejected += 1
            self.h = h * (0.25 if not np.isfinite(err) else max(0.2, 0.9 * err ** (-1.0 / 3.0)))
            if self.h < self.MIN_STEP:
                raise SolverError(f"t = {self.state.t:.6g} s: step size fell below "
                                  f"{self.MIN_STEP:g} s (error {err:.3g} times the tolerance)")

    def _attempt(self, h: float):
        """Solve one step of size h from the current state; returns (new state, error
        estimate relative to the tolerance, 0 without one). The state is left unchanged."""
        sys_, s = self.system, self.state
        am, af, gamma, beta = self.am, self.af, self.gamma, self.beta
        t1 = s.t + h
        bprime = (1 - am) / (h * h * beta * (1 - af))
        acc_part = s.w + h * (0.5 - beta) * s.acc

        def kinematics(dq):
            acc = (dq - acc_part) / (h * beta)
            w = s.w + h * (1 - gamma) * s.acc + h * gamma * acc
            w_dot = ((1 - am) * acc + am * s.acc - af * s.w_dot) / (1 - af)
            return acc, w, w_dot

        acc0 = (s.w_dot - am * s.acc) / (1 - am)     # predictor: w_dot_{n+1} = w_dot_n
        dq = acc_part + h * beta * acc0
        lam = s.lam.copy()
        n = sys_.n
        scale = 1.0 + np.abs(h * dq).max()
        previous = None
        # contraction rates predict the remaining error only with a matrix fresh each step
        # (an aging one slows the iteration from one increment to the next)
        use_rate = not self.reuse_across_steps
        trusted = use_rate and s.rate_age < self.RATE_MAX_AGE
        rate, age = (s.newton_rate, s.rate_age + 1) if trusted else (float("nan"), 0)
        if not self.reuse_across_steps:
            self._lu = None
        for it in range(self.max_iterations):
            acc, w, w_dot = kinematics(dq)
            q = sys_.retract(s.q, h * dq)
            states = sys_.marker_states(q)
            M, f = sys_.mass_and_forces(q, w, t1, self.inputs, states)
            phi, J = sys_.constraints(q, states, t1, self.inputs)
            self._evaluated = (q, states, M, J)
            res = M @ w_dot - f + J.T @ lam
            if self._stiffening:       # in the residual, not in the iteration matrix
                res -= sys_.stiffening_forces(q, w, w_dot, lam, t1, self.inputs)
            if not np.isfinite(res.sum() + phi.sum()):     # a NaN or inf anywhere
                raise SolverError(f"t = {t1:.6g} s: non-finite residual in Newton iteration {it}")
            if self._lu is None or self._lu[1] != h:
                self._factorize(M, J, h, bprime, t1, sys_.convective_damping(q, w))
            delta = self._lu[0](-np.concatenate([res / bprime, phi]))
            self.n_iterations += 1
            dq = dq + delta[:n] / h
            lam = lam + bprime * delta[n:]
            size = np.abs(delta[:n]).max()
            if previous is not None and use_rate:
                rate, age = size / previous, 0
            # remaining error about rate / (1 - rate) |delta| (Hairer & Wanner, Solving ODEs
            # II, sec. IV.8): with the last step's rate a first increment can already do
            tol = self.newton_tol * scale
            if size <= tol or (rate < self.SLOW_CONTRACTION and rate / (1 - rate) * size <= tol):
                break
            if previous is not None and size > self.SLOW_CONTRACTION * previous:
                self._lu = None                    # stale iteration matrix: renew it
            previous = size
        else:
            self._lu = None
            raise SolverError(f"t = {t1:.6g} s: Newton did not converge in "
                              f"{self.max_iterations} iterations (step {h:.3g} s)")
        acc, w, w_dot = kinematics(dq)
        if not np.isfinite(w.sum() + w_dot.sum() + lam.sum()):
            raise SolverError(f"t = {t1:.6g} s: the step produced non-finite values")
        err = 0.0
        if self.tolerance is not None:
            e = h * h * abs(beta - 1.0 / 6.0) * (w_dot - s.w_dot)
            err = float(np.abs(e).max() / (self.tolerance * (1.0 + np.abs(h * dq).max())))
        return IntegratorState(t1, sys_.retract(s.q, h * dq), w, w_dot, acc, lam, s.inputs,
                               rate, age, self._evaluated[0]), err

    def _factorize(self, M, J, h, bprime, t, convective=None):
        gprime = self.gamma / (h * self.beta)
        n, nc = self.system.n, J.shape[0]
        damping = self._damping if convective is None else self._damping + convective
        K = np.zeros((n + nc, n + nc))
        K[:n, :n] = M + (gprime / bprime) * damping + self._stiffness / bprime
        K[:n, n:] = J.T
        K[n:, :n] = J
        if K.shape[0] >= self.SPARSE_FROM:            # large and block-sparse: SuperLU
            try:
                solve = spla.splu(sp.csc_matrix(K)).solve
            except RuntimeError:
                solve = None
        else:                                         # LAPACK getrf / getrs directly
            lu, piv, info = lapack.dgetrf(K, overwrite_a=True)
            solve = None if info else (lambda b: lapack.dgetrs(lu, piv, b)[0])
        if solve is None:
            raise SolverError(f"t = {t:.6g} s: singular iteration matrix at h = {h:.3g} s "
                              "(redundant or inconsistent constraints)")
        self._lu = (solve, h)
        self.n_factorizations += 1
