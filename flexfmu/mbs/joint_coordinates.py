"""Joint (minimal) coordinates for the tree part of a system.

A joint whose two markers are rigidly attached to their bodies (ground, a rigid body, or a
flexible-body node where every mode vanishes: a frame attached there, see
:attr:`flexfmu.modal.reduced_body.Reduction.frame`) makes its child body's frame an
explicit function of the parent's frame and the joint's own coordinates theta (k of them):

    A_c = A_p R exp(skew(H_w theta)),    r_c = r_p + A_p (s_p + d) - A_c s_c,
    d = d_0 + H_t theta,

with R the relative rotation, d the markers' offset (parent axes), s_p and s_c the marker
points in body axes, H_w (3, k) the rotation axes in child axes and H_t (3, k) the sliding
axes in parent axes (revolute: z, spherical: I, prismatic: z, fixed: none). Such joints
are taken from ground outwards; the velocities of all bodies are then w = G(q) v and
w_dot = G v_dot + c(q, v), with v the joint rates, the modal rates and the velocities of
the bodies left free, and the equations of motion are those of the DAE projected on v
(the velocity transformation; Jerkovsky, J. Guidance and Control 1 (1978) 173-182):

    G^T M G v_dot = G^T (Q - h - M c) - (Phi_q G)^T lambda,     Phi(q) = 0,

with only the constraints of the joints that close loops left in Phi. The joint equations
hold identically, so no multipliers and no drift come from them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .assembly import independent_rows
from .joints import JointKind
from .rotations import cross, expm_so3, skew
from .system import Configuration, System, solve_index1

_Z = np.array([[0.0], [0.0], [1.0]])


@dataclass(frozen=True)
class TreeJoint:
    """A joint that places body ``child`` relative to ``parent`` (-1: ground).

    s_p : (3,) parent marker point, parent axes (global on ground) [m]
    s_c : (3,) child marker point, child axes [m]
    rotation_axes : (3, k) H_w, child axes; sliding_axes : (3, k) H_t, parent axes
    columns : slice of v holding its coordinates
    """

    name: str
    parent: int
    child: int
    s_p: np.ndarray
    s_c: np.ndarray
    rotation_axes: np.ndarray
    sliding_axes: np.ndarray
    columns: slice


def _axes(kind: JointKind, child_frame: np.ndarray, parent_frame: np.ndarray):
    """(H_w, H_t), each (3, k), of a joint kind: the markers' common z axis in child or
    parent axes."""
    if kind is JointKind.REVOLUTE:
        return child_frame @ _Z, np.zeros((3, 1))
    if kind is JointKind.SPHERICAL:
        return np.eye(3), np.zeros((3, 3))
    if kind is JointKind.PRISMATIC:
        return np.zeros((3, 1)), parent_frame @ _Z
    return np.zeros((3, 0)), np.zeros((3, 0))                    # FIXED


def rigidly_attached(system: System, marker_index: int) -> bool:
    """Whether a marker moves with its body's frame alone (no modal motion)."""
    mk = system.markers[marker_index]
    if mk.body < 0 or mk.node is None:
        return True
    body = system.bodies[mk.body]
    if body.n_modes == 0:
        return True
    return not (np.any(body.reduced.modes_t[mk.node]) or np.any(body.reduced.modes_r[mk.node]))


def tree_joints(system: System) -> list:
    """(joint, parent marker, child marker) of the joints to ground and, from them
    outwards, to bodies already placed, that can carry their child in joint coordinates:
    rigidly attached markers, no prescribed motion, a floating child placed once. Parents
    come before their children; the joints left over close loops."""
    kinds = (JointKind.REVOLUTE, JointKind.SPHERICAL, JointKind.PRISMATIC, JointKind.FIXED)
    placed, chosen, taken = {-1}, [], set()
    grown = True
    while grown:
        grown = False
        for joint in system.joints:
            if joint.name in taken or joint.kind not in kinds or joint.motion is not None:
                continue
            bi, bj = (system.markers[m].body for m in (joint.marker_i, joint.marker_j))
            if (bi in placed) == (bj in placed):
                continue
            parent, child = (joint.marker_i, joint.marker_j) if bi in placed else \
                (joint.marker_j, joint.marker_i)
            if system.bodies[system.markers[child].body].grounded:
                continue
            if not (rigidly_attached(system, parent) and rigidly_attached(system, child)):
                continue
            chosen.append((joint, parent, child))
            taken.add(joint.name)
            placed.add(system.markers[child].body)
            grown = True
    return chosen


class JointCoordinates:
    """A :class:`System` in joint coordinates for its tree joints (see the module text).

    It offers what the integrators use of a System, with velocities v in place of w:
    ``n``, ``retract``, ``marker_states``, ``mass_and_forces``, ``constraints``,
    ``accelerations``, ``input_jump``, ``modal_matrices``, ``convective_damping``, and
    ``full_velocities`` / ``reduced_velocities`` to and from the velocities of all bodies.
    """

    def __init__(self, system: System, tree: list, q: Configuration):
        """``tree``: (joint, parent marker, child marker) as :func:`tree_joints` gives;
        ``q``: an assembled configuration, at which the equations of the joints left over
        that the tree makes redundant are found and dropped."""
        self.full = system
        names = {joint.name for joint, _, _ in tree}
        self.rest = System(system.bodies, system.markers,
                           [j for j in system.joints if j.name not in names],
                           system.loads, system.gravity)
        placing = {system.markers[child].body: (joint, system.markers[parent],
                                                system.markers[child])
                   for joint, parent, child in tree}
        axes, first, width = {}, {}, 0      # first: the column of v each body starts at
        for b, body in enumerate(system.bodies):
            first[b] = width
            if b in placing:
                joint, parent_mk, child_mk = placing[b]
                axes[b] = _axes(joint.kind, child_mk.frame, parent_mk.frame)
                width += axes[b][0].shape[1] + body.n_modes
            else:
                width += body.n_dof
        self.n = width
        # the parts of G that do not depend on q: free bodies and modal rates
        self._G0 = np.zeros((system.n, width))
        for b, body in enumerate(system.bodies):
            o, col = system.offsets[b], first[b]
            if b in placing:
                k, m = axes[b][0].shape[1], body.n_modes
                self._G0[o + 6:o + 6 + m, col + k:col + k + m] = np.eye(m)
            else:
                self._G0[o:o + body.n_dof, col:col + body.n_dof] = np.eye(body.n_dof)
        self._free = {b for b in range(len(system.bodies)) if b not in placing}
        self.tree = []                       # in the order given: parents first
        for joint, parent, child in tree:
            parent_mk, child_mk = system.markers[parent], system.markers[child]
            b = child_mk.body
            rot, slide = axes[b]
            self.tree.append(TreeJoint(joint.name, parent_mk.body, b,
                                       np.asarray(parent_mk.point, float),
                                       np.asarray(child_mk.point, float), rot, slide,
                                       slice(first[b], first[b] + rot.shape[1])))
        # joints to ground at their child's frame origin: G is constant and c = 0 (the
        # child's angular velocity is the joint's own, and its origin does not move)
        self._last, self._G = None, None
        if all(tj.parent < 0 and not np.any(tj.s_c) for tj in self.tree):
            self._G = self._velocity_map([(np.eye(3), np.eye(3), np.eye(3), np.zeros(3))
                                          for _ in self.tree])
        self.rest.active_rows = independent_rows(self.constraints(q)[1])

    # --- kinematics -------------------------------------------------------------------

    def _frames(self, q: Configuration, tj: TreeJoint):
        """Parent A, child A, the relative rotation R and offset d (parent axes)."""
        if tj.parent < 0:
            r_p, A_p = np.zeros(3), np.eye(3)
        else:
            r_p, A_p = q.r[tj.parent], q.A[tj.parent]
        A_c = q.A[tj.child]
        d = A_p.T @ (q.r[tj.child] + A_c @ tj.s_c - r_p - A_p @ tj.s_p)
        return A_p, A_c, A_p.T @ A_c, d

    def _at(self, q: Configuration):
        """The frames of each tree joint and G at q, for the last q asked (the integrators
        make a new Configuration for each new position)."""
        if self._last is None or self._last[0] is not q:
            frames = [self._frames(q, tj) for tj in self.tree]
            self._last = (q, frames, self._G if self._G is not None else
                          self._velocity_map(frames))
        return self._last[1], self._last[2]

    def velocity_map(self, q: Configuration) -> np.ndarray:
        """G (n_full, n) with w = G v."""
        return self._G if self._G is not None else self._at(q)[1]

    def _velocity_map(self, frames) -> np.ndarray:
        G = self._G0.copy()
        no_parent = np.zeros((3, self.n))
        for tj, (A_p, A_c, R, d) in zip(self.tree, frames):
            o = self.full.offsets[tj.child]
            if tj.parent < 0:
                Gr_p = Gw_p = no_parent
            else:
                op = self.full.offsets[tj.parent]
                Gr_p, Gw_p = G[op:op + 3], G[op + 3:op + 6]
            Gw = R.T @ Gw_p
            Gw[:, tj.columns] += tj.rotation_axes
            Gr = Gr_p - A_p @ skew(tj.s_p + d) @ Gw_p + A_c @ skew(tj.s_c) @ Gw
            Gr[:, tj.columns] += A_p @ tj.sliding_axes
            G[o:o + 3], G[o + 3:o + 6] = Gr, Gw
        return G

    def convective(self, q: Configuration, w: np.ndarray, v: np.ndarray) -> np.ndarray:
        """c (n_full,): w_dot at v_dot = 0 (the velocity-product part of w_dot)."""
        c = np.zeros(self.full.n)
        if self._G is not None:
            return c
        for tj, (A_p, A_c, R, d) in zip(self.tree, self._at(q)[0]):
            o = self.full.offsets[tj.child]
            om = w[o + 3:o + 6]
            theta_dot = v[tj.columns]
            Om, d_dot = tj.rotation_axes @ theta_dot, tj.sliding_axes @ theta_dot
            if tj.parent < 0:
                om_p = cr_p = cw_p = np.zeros(3)
            else:
                op = self.full.offsets[tj.parent]
                om_p, cr_p, cw_p = w[op + 3:op + 6], c[op:op + 3], c[op + 3:op + 6]
            cw = R.T @ cw_p + cross(om, Om)
            arm = tj.s_p + d
            c[o + 3:o + 6] = cw
            c[o:o + 3] = cr_p + A_p @ (cross(cw_p, arm) + cross(om_p, cross(om_p, arm))
                                       + 2 * cross(om_p, d_dot)) \
                - A_c @ (cross(cw, tj.s_c) + cross(om, cross(om, tj.s_c)))
        return c

    def convective_damping(self, q: Configuration, v: np.ndarray):
        """G^T M dc/dv (n, n): how the velocity-product forces change with v, for the
        iteration matrix (None when c = 0). Without it Newton contracts only by about
        gamma h |omega| per iteration, and a chain of links needs two iterations a step."""
        if self._G is not None:
            return None
        G = self.velocity_map(q)
        w = G @ v
        dc = np.zeros((self.full.n, self.n))
        for tj, (A_p, A_c, R, d) in zip(self.tree, self._at(q)[0]):
            o = self.full.offsets[tj.child]
            om, Gw = w[o + 3:o + 6], G[o + 3:o + 6]
            theta_dot = v[tj.columns]
            Om, d_dot = tj.rotation_axes @ theta_dot, tj.sliding_axes @ theta_dot
            H_w, H_t = np.zeros((3, self.n)), np.zeros((3, self.n))
            H_w[:, tj.columns], H_t[:, tj.columns] = tj.rotation_axes, tj.sliding_axes
            if tj.parent < 0:
                om_p, Gw_p, dcr_p, dcw_p = np.zeros(3), *(np.zeros((3, self.n)),) * 3
            else:
                op = self.full.offsets[tj.parent]
                om_p, Gw_p = w[op + 3:op + 6], G[op + 3:op + 6]
                dcr_p, dcw_p = dc[op:op + 3], dc[op + 3:op + 6]
            dcw = R.T @ dcw_p + skew(om) @ H_w - skew(Om) @ Gw
            arm = tj.s_p + d
            dc[o + 3:o + 6] = dcw
            dc[o:o + 3] = dcr_p + A_p @ (-skew(arm) @ dcw_p + _double_cross_rate(om_p, arm) @ Gw_p
                                         + 2 * (skew(om_p) @ H_t - skew(d_dot) @ Gw_p)) \
                - A_c @ (-skew(tj.s_c) @ dcw + _double_cross_rate(om, tj.s_c) @ Gw)
        M, _ = self.rest.mass_and_forces(q, None, 0.0, {})
        return G.T @ M @ dc

    def full_velocities(self, q: Configuration, v: np.ndarray) -> np.ndarray:
        return self.velocity_map(q) @ v

    def reduced_velocities(self, q: Configuration, w: np.ndarray) -> np.ndarray:
        """v with G v = w, for w consistent with the tree joints."""
        return np.linalg.lstsq(self.velocity_map(q), w, rcond=None)[0]

    def retract(self, q: Configuration, dv: np.ndarray) -> Configuration:
        """q moved by the increments dv: free bodies and modes as in System.retract, then
        each tree body from its parent's new frame (A_c = A_p R exp(H_w dtheta))."""
        if self._G is not None:          # joints to ground at frame origins: G dv exactly
            return self.full.retract(q, self._G @ dv)
        out = self.full.retract(q, self._G0 @ dv, frames=self._free)
        for tj in self.tree:
            _, _, R, d = self._frames(q, tj)
            step = dv[tj.columns]
            if tj.parent < 0:
                r_p, A_p = np.zeros(3), np.eye(3)
            else:
                r_p, A_p = out.r[tj.parent], out.A[tj.parent]
            A_c = A_p @ R @ expm_so3(tj.rotation_axes @ step)
            # one polar step back onto SO(3): R = A_p^T A_c carries the parent's round-off
            # into the child, and with it an orthogonality error growing with each step
            A_c = 1.5 * A_c - 0.5 * A_c @ (A_c.T @ A_c)
            d = tj.sliding_axes @ (tj.sliding_axes.T @ d + step)    # only along the slides
            out.A[tj.child] = A_c
            out.r[tj.child] = r_p + A_p @ (tj.s_p + d) - A_c @ tj.s_c
        return out

    def marker_states(self, q: Configuration, which=None):
        return self.rest.marker_states(q, which)

    # --- dynamics ---------------------------------------------------------------------

    def mass_and_forces(self, q: Configuration, v, t: float, inputs, states=None):
        """G^T M G and G^T (Q - h - M c) (None for v = None)."""
        G = self.velocity_map(q)
        if v is None:
            M, _ = self.rest.mass_and_forces(q, None, t, inputs, states)
            return G.T @ M @ G, None
        w = G @ v
        M, f = self.rest.mass_and_forces(q, w, t, inputs, states)
        return G.T @ M @ G, G.T @ (f - M @ self.convective(q, w, v))

    def constraints(self, q: Configuration, states=None, t: float = 0.0, inputs=None):
        """Phi and Phi_q G of the joints left as constraints."""
        phi, J = self.rest.constraints(q, states, t, inputs)
        return phi, J @ self.velocity_map(q)

    def accelerations(self, q: Configuration, v: np.ndarray, t: float, inputs, states=None):
        """v_dot and lambda of the projected index-1 form (Phi_q G v_dot = -J_dot w -
        Phi_tt - Phi_q c)."""
        states = self.marker_states(q) if states is None else states
        G = self.velocity_map(q)
        w = G @ v
        M, f = self.rest.mass_and_forces(q, w, t, inputs, states)
        c = self.convective(q, w, v)
        _, J = self.rest.constraints(q, states, t, inputs)
        g = np.zeros(J.shape[0])
        if J.shape[0]:
            jdot = self.rest.rate_along(q, w, lambda qq: self.rest.constraints(qq, t=t,
                                                                              inputs=inputs)[1])
            g = -(jdot @ w + self.rest.constraint_time_derivatives(t, inputs)[1] + J @ c)
        return solve_index1(G.T @ M @ G, J @ G, G.T @ (f - M @ c), g, t)

    def input_jump(self, q: Configuration, v: np.ndarray, t: float, before: dict, after: dict,
                   evaluated=None):
        """As System.input_jump, projected: the change of G^T Q_loads alone; ``evaluated``:
        (marker states, G^T M G, Phi_q G) at q when at hand."""
        if evaluated is None:
            states = self.marker_states(q)
            evaluated = (states, self.mass_and_forces(q, None, t, after)[0],
                         self.constraints(q, states, t, after)[1])
        states, M, J = evaluated
        G = self.velocity_map(q)
        w = G @ v
        dQ = self.rest.load_forces(q, w, t, after, states) - \
            self.rest.load_forces(q, w, t, before, states)
        return solve_index1(M, J, G.T @ dQ, np.zeros(J.shape[0]), t)

    def modal_matrices(self):
        """Modal stiffness and damping (n, n): the modal rates pass through G unchanged."""
        K, D = self.full.modal_matrices()
        return self._G0.T @ K @ self._G0, self._G0.T @ D @ self._G0


def _double_cross_rate(om: np.ndarray, s: np.ndarray) -> np.ndarray:
    """d/d omega of omega x (omega x s) = omega (omega . s) - s |omega|^2."""
    return np.outer(om, s) + (om @ s) * np.eye(3) - 2 * np.outer(s, om)
