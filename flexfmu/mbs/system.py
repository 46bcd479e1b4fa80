"""The multibody system: bodies, markers, joints, loads; the DAE of paper eq. 14

    M(q) w_dot + h(q, w) = Q(q, w, t) - Phi_q^T lambda,     Phi(q) = 0,

with q = (r, A, a) per body on the Lie group R^3 x SO(3) x R^m and w = (r_dot, omega, a_dot).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import lapack

from ..errors import SolverError
from .body import BodyModel
from .joints import EQUATIONS as EQUATIONS_OF
from .joints import Joint, JointKind, coordinate, n_equations, primitives
from .loads import MarkerLoad
from .markers import Marker, MarkerKinematics
from .rotations import expm_so3


@dataclass
class Configuration:
    """Positions of all bodies: r (nb, 3), A (nb, 3, 3), a (list of (m_b,))."""

    r: np.ndarray
    A: np.ndarray
    a: list

    def copy(self) -> "Configuration":
        return Configuration(self.r.copy(), self.A.copy(), [x.copy() for x in self.a])


@dataclass
class System:
    bodies: list[BodyModel]
    markers: list[Marker] = field(default_factory=list)
    joints: list[Joint] = field(default_factory=list)
    loads: list = field(default_factory=list)
    gravity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    stiffening: bool = False     # the flexible bodies' first-order geometric stiffening

    def __post_init__(self):
        sizes = [b.n_dof for b in self.bodies]
        self.offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        self._slices = [slice(int(a), int(b)) for a, b in zip(self.offsets, self.offsets[1:])]
        self._gravity_on = bool(np.any(self.gravity))
        self.n = int(self.offsets[-1])
        self.n_constraints = sum(n_equations(j) for j in self.joints)
        self.active_rows = np.arange(self.n_constraints)   # reduced by redundancy removal
        self._kinematics = [MarkerKinematics(mk, self.bodies[mk.body] if mk.body >= 0 else None)
                            for mk in self.markers]
        used = {i for jt in self.joints for i in (jt.marker_i, jt.marker_j)}
        used |= {i for ld in self.loads for i in ld.markers}
        self.dynamic_markers = sorted(used)       # the markers the equations of motion use
        self.stress_points = self._stress_points() if self.stiffening else []

    def _stress_points(self) -> list:
        """The forces that stress a body at its interface nodes, (body, H (3, m, m), first
        constraint row of the joint's coincident point or -1, sign, force load or None):
        a joint's reaction (the force on marker j's body is +lambda of its dx, dy, dz rows,
        on marker i's body -lambda) and an applied force at a node marker."""
        points, row = [], 0
        for joint in self.joints:
            if joint.kind is not JointKind.PRISMATIC:           # dx, dy, dz come first
                for marker, sign in ((joint.marker_i, -1.0), (joint.marker_j, 1.0)):
                    H = self.node_terms(marker)
                    if H is not None and np.any(H):
                        points.append((self.markers[marker].body, H, row, sign, None))
            row += n_equations(joint)
        for load in self.loads:
            if isinstance(load, MarkerLoad) and not load.torque:
                H = self.node_terms(load.marker)
                if H is not None and np.any(H):
                    points.append((self.markers[load.marker].body, H, -1, 1.0, load))
        return points

    def node_terms(self, marker: int) -> np.ndarray | None:
        """H (3, m, m) of a marker's node when stiffening is on: the unit-force cases of
        its body there (:meth:`flexfmu.modal.stiffening.Stiffening.node_terms`), else None."""
        mk = self.markers[marker]
        if not self.stiffening or mk.body < 0 or mk.node is None:
            return None
        st = self.bodies[mk.body].reduced.stiffening
        return None if st is None else st.node_terms(mk.node)

    def point_rows(self, row: int) -> list[int]:
        """The active indices of the constraint rows row, row + 1, row + 2 (a joint's dx,
        dy, dz), -1 for one removed as redundant."""
        where = np.searchsorted(self.active_rows, [row, row + 1, row + 2])
        return [int(k) if k < self.active_rows.size and self.active_rows[k] == row + i else -1
                for i, k in enumerate(where)]

    # --- configuration ----------------------------------------------------------------

    def initial_configuration(self, positions=None) -> Configuration:
        """Frames at ``positions`` (nb, 3) (default: origin), identity rotations, a = 0."""
        nb = len(self.bodies)
        r = np.zeros((nb, 3)) if positions is None else np.asarray(positions, float).copy()
        return Configuration(r, np.tile(np.eye(3), (nb, 1, 1)),
                             [np.zeros(b.n_modes) for b in self.bodies])

    def body_slice(self, b: int) -> slice:
        return self._slices[b]

    def retract(self, q: Configuration, dq: np.ndarray, frames=None) -> Configuration:
        """q composed with the increment dq (n,): r + dr, A exp(dtheta), a + da; the
        frames of the bodies ``frames`` only (default: all), the modes of all."""
        out = q.copy()
        for b, body in enumerate(self.bodies):
            d = dq[self.body_slice(b)]
            if body.grounded or (frames is not None and b not in frames):
                out.a[b] = q.a[b] + d[-body.n_modes:] if body.n_modes else q.a[b]
                continue
            out.r[b] = q.r[b] + d[:3]
            out.A[b] = q.A[b] @ expm_so3(d[3:6])
            out.a[b] = q.a[b] + d[6:]
        return out

    # --- kinematics -------------------------------------------------------------------

    def marker_states(self, q: Configuration, which=None):
        """MarkerState of each marker in ``which`` (default: the dynamic markers), None for
        the others."""
        states = [None] * len(self.markers)
        for i in (self.dynamic_markers if which is None else which):
            states[i] = self._kinematics[i].state(q)
        return states

    def full_velocities(self, q: Configuration, w: np.ndarray) -> np.ndarray:
        """The velocities of all bodies from the integrated ones: w itself here (see
        :class:`flexfmu.mbs.joint_coordinates.JointCoordinates`, which integrates fewer)."""
        return w

    def reduced_velocities(self, q: Configuration, w: np.ndarray) -> np.ndarray:
        """The integrated velocities from those of all bodies: w itself here."""
        return w

    def marker_position(self, q: Configuration, i: int) -> np.ndarray:
        """Global position (3,) [m] of marker i."""
        return self._kinematics[i].position(q)

    def marker_velocity_blocks(self, w: np.ndarray):
        """Velocity coordinates of each marker's body (empty on ground)."""
        return [w[self.body_slice(mk.body)] if mk.body >= 0 else np.zeros(0) for mk in self.markers]

    def constraints(self, q: Configuration, states=None, t: float = 0.0, inputs=None):
        """Phi (nc,) and its Jacobian Phi_q (nc, n) at time t (prescribed motions)."""
        states = self.marker_states(q) if states is None else states
        phi = np.zeros(self.n_constraints)
        J = np.zeros((self.n_constraints, self.n))
        row = 0
        for joint in self.joints:
            mi, mj = self.markers[joint.marker_i], self.markers[joint.marker_j]
            si, sj = states[joint.marker_i], states[joint.marker_j]
            blocks = primitives(joint.kind, si, sj)
            if joint.motion is not None:
                value, Ji, Jj = coordinate(joint.kind, si, sj)
                error = value - joint.motion(t, inputs or {})
                if joint.kind is JointKind.REVOLUTE:   # the angle is known modulo 2 pi
                    error = math.remainder(error, 2 * math.pi)
                blocks.append((np.array([error]), Ji[None, :], Jj[None, :]))
            for values, Ji, Jj in blocks:
                k = values.size
                phi[row:row + k] = values
                if mi.body >= 0:
                    J[row:row + k, self.body_slice(mi.body)] += Ji
                if mj.body >= 0:
                    J[row:row + k, self.body_slice(mj.body)] += Jj
                row += k
        return phi[self.active_rows], J[self.active_rows]

    def constraint_time_derivatives(self, t: float, inputs=None):
        """Phi_t and Phi_tt (active rows): minus the first and second time derivatives of
        the prescribed motions."""
        dt, dtt = np.zeros(self.n_constraints), np.zeros(self.n_constraints)
        row = 0
        for joint in self.joints:
            row += len(EQUATIONS_OF[joint.kind])
            if joint.motion is not None:
                dt[row], dtt[row] = -joint.motion.rate(t), -joint.motion.curvature(t)
                row += 1
        return dt[self.active_rows], dtt[self.active_rows]

    # --- dynamics ---------------------------------------------------------------------

    def mass_matrix(self, q: Configuration) -> np.ndarray:
        return self.mass_and_forces(q, None, 0.0, {})[0]

    def forces(self, q: Configuration, w: np.ndarray, t: float, inputs, states=None) -> np.ndarray:
        """Q - h: applied, gravity, elastic and damping forces minus inertia terms."""
        return self.mass_and_forces(q, w, t, inputs, states)[1]

    def mass_and_forces(self, q: Configuration, w, t: float, inputs, states=None):
        """M (n, n) and Q - h (n,) (None for w = None), each body's mass blocks formed once."""
        M = np.zeros((self.n, self.n))
        f = None if w is None else np.zeros(self.n)
        gravity = self._gravity_on
        for b, body in enumerate(self.bodies):
            s = self.body_slice(b)
            blocks = None if body.grounded or body.n_modes == 0 else body.blocks(q.a[b])
            M[s, s] = body.mass_matrix(q.A[b], q.a[b], blocks)
            if w is None:
                continue
            wb = w[s]
            fb = -body.inertia_forces(q.A[b], q.a[b], wb, blocks)
            if gravity:
                fb += body.gravity_forces(q.r[b], q.A[b], q.a[b], self.gravity)
            if body.n_modes:
                fb[-body.n_modes:] += body.elastic_forces(q.a[b], wb[-body.n_modes:])
            f[s] += fb
        if w is None:
            return M, None
        return M, f + self.load_forces(q, w, t, inputs, states)

    def stiffening_forces(self, q: Configuration, w: np.ndarray, w_dot: np.ndarray,
                          lam: np.ndarray | None = None, t: float = 0.0,
                          inputs=None) -> np.ndarray:
        """The geometric stiffening forces (n,) on the modal rows at velocities w,
        accelerations w_dot and multipliers lam, at time t (zero when stiffening is off):
        the frame's motion and the forces at interface nodes (joint reactions, applied
        forces). They depend on the accelerations and multipliers, so the integrators add
        them to the residual of the step."""
        f = np.zeros(self.n)
        if not self.stiffening:
            return f
        for b, body in enumerate(self.bodies):
            if body.n_modes:
                s = self.body_slice(b)
                f[s.stop - body.n_modes:s.stop] = body.stiffening_forces(
                    q.A[b], q.a[b], w[s], w_dot[s], self.gravity)
        for b, H, row, sign, load in self.stress_points:
            if load is not None:
                force = load.signal(t, inputs or {}) * np.asarray(load.direction, float)
            elif lam is None:
                continue
            else:
                force = sign * np.array([lam[k] if k >= 0 else 0.0 for k in self.point_rows(row)])
            m = self.bodies[b].n_modes
            stop = self.body_slice(b).stop
            f[stop - m:stop] -= np.einsum("i,ikl,l->k", q.A[b].T @ force, H, q.a[b])
        return f

    def load_forces(self, q: Configuration, w, t: float, inputs, states=None) -> np.ndarray:
        """The applied loads' generalized forces Q_loads (n,)."""
        states = self.marker_states(q) if states is None else states
        f = np.zeros(self.n)

        def add(marker_index, gen):
            body = self.markers[marker_index].body
            if body >= 0:
                f[self.body_slice(body)] += gen

        velocities = self.marker_velocity_blocks(w)
        for load in self.loads:
            load.apply(states, velocities, t, inputs, add)
        return f

    def rate_along(self, q: Configuration, w: np.ndarray, fn):
        """d/dt fn(q(t)) for q moving with velocities w: central differences on the group."""
        eps = 1e-7 / max(1.0, np.abs(w).max())
        return (fn(self.retract(q, eps * w)) - fn(self.retract(q, -eps * w))) / (2 * eps)

    def accelerations(self, q: Configuration, w: np.ndarray, t: float, inputs, states=None):
        """w_dot and lambda of the index-1 form
        [[M, Phi_q^T], [Phi_q, 0]] [w_dot; lambda] = [Q - h; -J_dot w - Phi_tt]."""
        states = self.marker_states(q) if states is None else states
        M, f = self.mass_and_forces(q, w, t, inputs, states)
        _, J = self.constraints(q, states, t, inputs)
        if J.shape[0] == 0:
            jdot_w = np.zeros(0)
        else:
            jdot = self.rate_along(q, w, lambda qq: self.constraints(qq, t=t, inputs=inputs)[1])
            jdot_w = jdot @ w + self.constraint_time_derivatives(t, inputs)[1]
        w_dot, lam = solve_index1(M, J, f, -jdot_w, t)
        if self.stiffening:        # the stiffening at the accelerations without it: the
            # first-order term's own first order (one fixed-point pass)
            stiffening = self.stiffening_forces(q, w, w_dot, lam, t, inputs)
            w_dot, lam = solve_index1(M, J, f + stiffening, -jdot_w, t)
        return w_dot, lam

    def input_jump(self, q: Configuration, w: np.ndarray, t: float, before: dict, after: dict,
                   evaluated=None):
        """Change (d w_dot, d lambda) of the accelerations when held inputs jump from
        ``before`` to ``after`` at fixed q, w, t: the index-1 system with the change of the
        load forces alone (M, Phi_q and J_dot w stay as they are). ``evaluated``: the
        (marker states, M, Phi_q) at q when at hand."""
        if evaluated is None:
            states = self.marker_states(q)
            evaluated = (states, self.mass_matrix(q), self.constraints(q, states, t, after)[1])
        states, M, J = evaluated
        dQ = self.load_forces(q, w, t, after, states) - self.load_forces(q, w, t, before, states)
        return solve_index1(M, J, dQ, np.zeros(J.shape[0]), t)

    def convective_damping(self, q: Configuration, w: np.ndarray):
        """The velocity dependence of the velocity-product forces for the iteration matrix:
        None here (in absolute coordinates it is the gyroscopic part alone, left out)."""
        return None

    def modal_matrices(self):
        """Constant modal stiffness K and damping D (n, n) on the modal rows."""
        K, D = np.zeros((self.n, self.n)), np.zeros((self.n, self.n))
        for b, body in enumerate(self.bodies):
            m = body.n_modes
            if m:
                s = slice(self.offsets[b + 1] - m, self.offsets[b + 1])
                K[s, s] = np.diag(body.stiffness)
                D[s, s] = body.damping
        return K, D

    def energy(self, q: Configuration, w: np.ndarray) -> dict:
        """Kinetic, gravitational and elastic energy [J] (and spring energy)."""
        kin = grav = ela = 0.0
        for b, body in enumerate(self.bodies):
            wb = w[self.body_slice(b)]
            kin += body.kinetic_energy(q.A[b], q.a[b], wb)
            grav += body.gravity_potential(q.r[b], q.A[b], q.a[b], self.gravity)
            ela += body.elastic_energy(q.a[b])
        states = self.marker_states(q)
        ela += sum(l.energy(states) for l in self.loads if hasattr(l, "energy"))
        return {"kinetic": kin, "gravity": grav, "elastic": ela, "total": kin + grav + ela}


def solve_index1(M, J, f, g, t):
    """[[M, J^T], [J, 0]] [x; y] = [f; g] (M x = f without constraints), by LAPACK gesv."""
    n, nc = M.shape[0], J.shape[0]
    K = np.zeros((n + nc, n + nc))
    K[:n, :n], K[:n, n:], K[n:, :n] = M, J.T, J
    _, _, sol, info = lapack.dgesv(K, np.concatenate([f, g]))
    if info:
        raise SolverError(f"t = {t:.6g} s: singular [[M, J^T], [J, 0]]: redundant "
                          "constraints or a body without mass")
    return sol[:n], sol[n:]
