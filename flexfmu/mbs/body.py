"""Bodies of the floating frame of reference formulation.

A body has a reference frame (position r, rotation matrix A) and m modal coordinates a;
a rigid body is the case m = 0. Velocities are w = [r_dot (global), omega (body axes),
a_dot]. The kinetic energy is exactly that of the reduced FE mass (see
:mod:`flexfmu.modal.invariants`):

    T = 1/2 wb^T Mb(a) wb,   wb = [A^T r_dot, omega, a_dot],
    Mb = [[m I,      Mvw(a),   St ],
          [Mvw^T,    J(a),     Mwa(a)],
          [St^T,     Mwa^T,    I  ]],
    Mvw(a) = A0 + sum_k a_k A_k,   Mwa(a) = Sr + sum_k a_k D_k.

Equations of motion: Kirchhoff's equations for the frame and Lagrange's for a
(e.g. Lamb, Hydrodynamics, art. 124; Shabana, Dynamics of Multibody Systems, ch. 5):

    d/dt(dT/dvb) + omega x dT/dvb = Fb
    d/dt(dT/domega) + omega x dT/domega + vb x dT/dvb = Mb_O
    d/dt(dT/da_dot) - dT/da = Qa - K a - D a_dot

A point mass lumped with its node's foreshortening (:class:`~flexfmu.modal.reduced_body.
NodeMass`, with stiffening) moves at vb + omega x p + (dp/da) a_dot = G w, G = [A^T,
-skew(p), dp/da] in body axes; it adds m G^T G to M and m G^T c to h, with c =
omega x (omega x p) + 2 omega x (dp/da a_dot) + (d/dt dp/da) a_dot, less the same of its
linear kinematics, which the invariants hold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..modal.invariants import Invariants
from ..modal.reduced_body import ReducedBody
from ..modal.stiffening import PAIRS
from .rotations import cross, skew


@dataclass(frozen=True, eq=False)
class BodyModel:
    """Constant data of one body.

    Attributes
    ----------
    name : str
    inv : Invariants of the body about its frame origin
    stiffness, damping : modal K (m,) diagonal and D (m, m)
    reduced : the ReducedBody of a flexible body (node shapes), None for a rigid body
    grounded : the frame is fixed to ground (a structure with its own supports)
    """

    name: str
    inv: Invariants
    stiffness: np.ndarray
    damping: np.ndarray
    reduced: ReducedBody | None = None
    grounded: bool = False

    @property
    def n_modes(self) -> int:
        return self.stiffness.size

    @property
    def n_dof(self) -> int:
        """Velocity coordinates of the body: 6 + m, or m when grounded."""
        return self.n_modes + (0 if self.grounded else 6)

    @classmethod
    def rigid(cls, name: str, mass: float, inertia: np.ndarray) -> "BodyModel":
        """Rigid body with its frame at the centre of mass, ``inertia`` (3, 3) about it."""
        z3 = np.zeros((3, 0))
        inv = Invariants(mass=float(mass), first_moment=np.zeros(3),
                         translation_rotation=np.zeros((3, 3)), inertia=np.asarray(inertia, float),
                         translation_coupling=z3, rotation_coupling=z3,
                         first_moment_q=np.zeros((0, 3, 3)), inertia_q=np.zeros((0, 3, 3)),
                         inertia_qq=np.zeros((0, 0, 3, 3)), rotation_coupling_q=np.zeros((0, 3, 0)))
        return cls(name, inv, np.zeros(0), np.zeros((0, 0)))

    @classmethod
    def flexible(cls, body: ReducedBody, *, grounded: bool = False) -> "BodyModel":
        return cls(body.name, body.invariants, body.stiffness, body.damping, body, grounded)

    # --- mass blocks ------------------------------------------------------------------

    def __post_init__(self):
        """Flattened invariants for the mode sums below (sum_k a_k X_k = a @ X_flat), and
        whether the body is rigid with its frame at the centre of mass: then M is constant
        and the coupling terms vanish identically, so they are not evaluated."""
        inv, m = self.inv, self.n_modes
        at_centre = m == 0 and not self.grounded and not np.any(inv.first_moment) and \
            not np.any(inv.translation_rotation)
        constant = None
        if at_centre:
            constant = np.zeros((6, 6))
            constant[:3, :3], constant[3:, 3:] = inv.mass * np.eye(3), inv.inertia
            constant.setflags(write=False)
        object.__setattr__(self, "_constant_mass", constant)
        csym = inv.inertia_qq + inv.inertia_qq.transpose(1, 0, 2, 3)   # symmetric in k, l
        flat = {"_A": inv.first_moment_q.reshape(m, 9),
                "_B": (inv.inertia_q + inv.inertia_q.transpose(0, 2, 1)).reshape(m, 9),
                "_C": csym.reshape(m, m * 9),
                "_D": inv.rotation_coupling_q.reshape(m, 3 * m)}
        for name, value in flat.items():
            object.__setattr__(self, name, value)

    def mode_sum_tables(self) -> tuple:
        """The flattened invariants of the mode sums: A_k (m, 9), B_k + B_k^T (m, 9),
        C_kl + C_lk (m, 9 m), D_k (m, 3 m) (as the plant image stores them)."""
        return self._A, self._B, self._C, self._D

    def blocks(self, a: np.ndarray):
        """Mvw (3, 3), J (3, 3), Mwa (3, m) and dJ/da_k (m, 9: each 3 x 3 flattened) at
        modal coordinates a."""
        inv, m = self.inv, self.n_modes
        quadratic = (a @ self._C).reshape(m, 9)
        Mvw = inv.translation_rotation + (a @ self._A).reshape(3, 3)
        J = inv.inertia + (a @ (self._B + 0.5 * quadratic)).reshape(3, 3)
        Mwa = inv.rotation_coupling + (a @ self._D).reshape(3, m)
        return Mvw, J, Mwa, self._B + quadratic

    @property
    def node_masses(self) -> tuple:
        """The point masses lumped with their nodes' foreshortening (with stiffening)."""
        return self.reduced.node_masses if self.reduced is not None else ()

    def _node_mass_maps(self, nm, A, a, w=None):
        """(G, c) of a NodeMass at its second-order and at its linear position: the body-axes
        velocity map (3, n_dof) and, given w, the velocity-product acceleration c (3,)."""
        om = np.zeros(3) if self.grounded or w is None else w[3:6]
        ad = None if w is None else w[-self.n_modes:]
        out = []
        for p, dp, rate in ((nm.position(a), nm.jacobian(a), True),
                            (nm.point + nm.phi @ a, nm.phi, False)):
            G = dp if self.grounded else np.hstack([A.T, -skew(p), dp])
            c = None
            if w is not None:
                v = dp @ ad
                c = cross(om, cross(om, p)) + 2 * cross(om, v)
                if rate:
                    c = c - (nm.H @ ad) @ ad                 # (d/dt dp/da) a_dot
            out.append((G, c))
        return out

    def _node_mass_matrix(self, A, a) -> np.ndarray:
        """The node masses' m (G^T G - G0^T G0), (n_dof, n_dof)."""
        extra = np.zeros((self.n_dof, self.n_dof))
        for nm in self.node_masses:
            (G, _), (G0, _) = self._node_mass_maps(nm, A, a)
            extra += nm.mass * (G.T @ G - G0.T @ G0)
        return extra

    def mass_matrix(self, A: np.ndarray, a: np.ndarray, blocks=None) -> np.ndarray:
        """Mass matrix (n_dof, n_dof) for the velocities w = [r_dot, omega, a_dot];
        ``blocks``: those of :meth:`blocks` at a, if already at hand."""
        m = self.n_modes
        if self.grounded:
            return np.eye(m) + self._node_mass_matrix(A, a)
        if self._constant_mass is not None:
            return self._constant_mass
        Mvw, J, Mwa, _ = self.blocks(a) if blocks is None else blocks
        M = np.zeros((6 + m, 6 + m))
        M[0, 0] = M[1, 1] = M[2, 2] = self.inv.mass
        M[:3, 3:6] = A @ Mvw
        M[:3, 6:] = A @ self.inv.translation_coupling
        M[3:6, 3:6] = J
        M[3:6, 6:] = Mwa
        M[range(6, 6 + m), range(6, 6 + m)] = 1.0
        M[3:, :3] = M[:3, 3:].T
        M[6:, 3:6] = Mwa.T
        return M + self._node_mass_matrix(A, a) if self.node_masses else M

    def inertia_forces(self, A: np.ndarray, a: np.ndarray, w: np.ndarray,
                       blocks=None) -> np.ndarray:
        """Quadratic velocity terms h (n_dof,) with M w_dot + h = generalized forces."""
        m = self.n_modes
        extra = np.zeros(self.n_dof)
        for nm in self.node_masses:
            (G, c), (G0, c0) = self._node_mass_maps(nm, A, a, w)
            extra += nm.mass * (G.T @ c - G0.T @ c0)
        if self.grounded:
            return extra
        if self._constant_mass is not None:           # Euler's equations: omega x J omega
            om = w[3:6]
            return np.concatenate([np.zeros(3), cross(om, self.inv.inertia @ om)])
        Mvw, J, Mwa, dJ = self.blocks(a) if blocks is None else blocks
        St = self.inv.translation_coupling
        rd, om, ad = w[:3], w[3:6], w[6:]
        vb = A.T @ rd
        Mvw_dot = (ad @ self._A).reshape(3, 3)
        J_dot = (ad @ dJ).reshape(3, 3)
        Mwa_dot = (ad @ self._D).reshape(3, m)
        p_v_rot = Mvw @ om + St @ ad                     # dT/dvb without the m vb part
        p_w = Mvw.T @ vb + J @ om + Mwa @ ad
        dT_da = (self._A @ (vb[:, None] * om).ravel() + dJ @ (0.5 * om[:, None] * om).ravel()
                 + self._D @ (om[:, None] * ad).ravel())
        h = np.empty(6 + m)
        h[:3] = A @ (Mvw_dot @ om + cross(om, p_v_rot))
        h[3:6] = (-Mvw.T @ cross(om, vb) + Mvw_dot.T @ vb + J_dot @ om + Mwa_dot @ ad
                  + cross(om, p_w) + cross(vb, p_v_rot))
        h[6:] = -St.T @ cross(om, vb) + Mwa_dot.T @ om - dT_da
        return h + extra

    def natural_modes(self):
        """Undamped natural frequencies [Hz] of the body on its own (free-floating, or on
        its supports when grounded) at a = 0, rigid-body zeros left out, and their damping
        ratios phi^T D phi / (2 omega) (exact for proportional damping such as beta K).
        With modes M-orthogonal to the rigid motions these are the modal values; after
        lumping they are not."""
        m = self.n_modes
        if m == 0:
            return np.zeros(0), np.zeros(0)
        K, D = np.diag(self.stiffness), self.damping
        if not self.grounded:                       # the frame's six coordinates first
            K, D = (np.zeros((self.n_dof, self.n_dof)) for _ in range(2))
            K[6:, 6:], D[6:, 6:] = np.diag(self.stiffness), self.damping
        omega2, phi = sla.eigh(K, self.mass_matrix(np.eye(3), np.zeros(m)))
        omega2, phi = omega2[-m:], phi[:, -m:]                 # the elastic ones
        omega = np.sqrt(np.maximum(omega2, 0.0))
        zeta = np.einsum("ik,ij,jk->k", phi, D, phi) / (2 * np.maximum(omega, 1e-300))
        return omega / (2 * np.pi), zeta

    def kinetic_energy(self, A, a, w) -> float:
        return 0.5 * float(w @ self.mass_matrix(A, a) @ w)

    # --- gravity and elastic forces ---------------------------------------------------

    def first_moment(self, a: np.ndarray) -> np.ndarray:
        """S(a) = S0 + St a [kg m], body axes."""
        return self.inv.first_moment + self.inv.translation_coupling @ a

    def gravity_forces(self, r, A, a, g) -> np.ndarray:
        """Generalized gravity from V = -g . (m r + A S(a))."""
        m = self.n_modes
        if self._constant_mass is not None:
            return np.concatenate([self.inv.mass * g, np.zeros(3)])
        gb = A.T @ g
        extra = np.zeros(self.n_dof)
        for nm in self.node_masses:
            (G, _), (G0, _) = self._node_mass_maps(nm, A, a)
            extra += nm.mass * (G - G0).T @ gb
        if self.grounded:
            return self.inv.translation_coupling.T @ gb + extra
        f = np.empty(6 + m)
        f[:3] = self.inv.mass * g
        f[3:6] = cross(self.first_moment(a), gb)
        f[6:] = self.inv.translation_coupling.T @ gb
        return f + extra

    def gravity_potential(self, r, A, a, g) -> float:
        foreshortening = sum(nm.mass * (nm.position(a) - nm.point - nm.phi @ a)
                             for nm in self.node_masses)
        return -float(g @ (self.inv.mass * r + A @ (self.first_moment(a) + foreshortening)))

    def stiffening_forces(self, A, a, w, w_dot, g) -> np.ndarray:
        """-(sum_c s_c G_c) a (m,): the first-order geometric stiffening of the reduced
        body's load cases (:mod:`flexfmu.modal.stiffening`) at the intensities of the
        frame's motion: its acceleration minus gravity and angular acceleration (body
        axes, from w_dot) and the products omega_i omega_j."""
        st = self.reduced.stiffening
        s = np.zeros(12)
        if self.grounded:
            s[:3] = -A.T @ g
        else:
            om = w[3:6]
            s[:3] = A.T @ (w_dot[:3] - g)
            s[3:6] = w_dot[3:6]
            s[6:] = [om[i] * om[j] for i, j in PAIRS]
        return -np.tensordot(s, st.inertial, axes=1) @ a

    def elastic_forces(self, a, ad) -> np.ndarray:
        """-K a - D a_dot on the modal rows."""
        return -self.stiffness * a - self.damping @ ad

    def elastic_energy(self, a) -> float:
        return 0.5 * float(a @ (self.stiffness * a))
