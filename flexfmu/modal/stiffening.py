"""First-order geometric stiffening of a reduced body, from its FE model.

Linear floating-frame bodies miss the stiffness that the stress of the frame's motion
gives a body: a spinning blade's centrifugal tension, a pendulum's pull on its tip mass.
The first-order terms (the Standard Input Data's Ct, Cr, Oe and phi of order 1; Wallrapp
1994; Schwertassek & Wallrapp, Dynamik flexibler Mehrkoerpersysteme, sec. 6.4) come from
unit load cases, each computed once at reduction:

    the d'Alembert load of a unit intensity s_c of the frame's motion, F_c = -M v_c, with
    v_c the field of   a_i      (frame acceleration minus gravity, body axes): e_i
                       alpha_i  (angular acceleration): e_i x x
                       omega_i omega_j (centrifugal, xx yy zz xy yz xz): (E_ij - tr(E_ij) I) x
    and a unit force along body axis i at each interface node,

solved statically with the body held at its reference node (K u_c = F_c), whose axial
forces (beams) or membrane stress resultants (shells) give the geometric stiffness
K_G,c, projected on the modes: G_c = Phi^T K_G,c Phi. At run time the modal stiffness is
K + sum_c s_c(t) G_c, plus the unit-force cases weighed by the forces at the interface
nodes (joint reactions, applied forces; :meth:`flexfmu.mbs.system.System.stiffening_forces`).
An equilibrated set of loads (the motion's inertia with the joint
forces that cause it) stresses the body the same whichever node holds it; loads at the
reference node give no stress. Element groups without a geometric stiffness (imported
matrices) carry none.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..fe.model import FEModel
from .invariants import at_translations, rigid_rotations, translation_vectors

CASES = ("a_x", "a_y", "a_z", "alpha_x", "alpha_y", "alpha_z",
         "omega_xx", "omega_yy", "omega_zz", "omega_xy", "omega_yz", "omega_xz")
# the centrifugal cases' E_ij: omega omega^T = sum_c omega_i omega_j E_ij
PAIRS = ((0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (0, 2))


def centrifugal_fields(points: np.ndarray) -> np.ndarray:
    """(6, N, 3): (E_ij - tr(E_ij) I) x at ``points`` (N, 3) for the six products."""
    out = np.zeros((6, points.shape[0], 3))
    for c, (i, j) in enumerate(PAIRS):
        E = np.zeros((3, 3))
        E[i, j] = E[j, i] = 1.0
        out[c] = points @ (E - np.trace(E) * np.eye(3)).T
    return out


def case_fields(points: np.ndarray) -> np.ndarray:
    """(12, N, 3): the field v_c of each of CASES at ``points`` (N, 3) [m per unit s_c]."""
    N = points.shape[0]
    out = np.zeros((12, N, 3))
    for i in range(3):
        out[i, :, i] = 1.0
        e = np.zeros(3)
        e[i] = 1.0
        out[3 + i] = np.cross(e, points)
    out[6:] = centrifugal_fields(points)
    return out


@dataclass(frozen=True, eq=False)
class Stiffening:
    """G_c for the unit intensities of CASES, ``inertial`` (12, m, m) [kg], and for a unit
    force [N] along each body axis at the nodes ``nodes`` (k,), ``nodal`` (k, 3, m, m)
    [m]; modal stiffness K + sum_c s_c G_c."""

    inertial: np.ndarray
    nodal: np.ndarray
    nodes: np.ndarray

    def in_basis(self, V: np.ndarray) -> "Stiffening":
        """The same terms in the modal coordinates q' with q = V q'."""
        return Stiffening(np.einsum("ik,cij,jl->ckl", V, self.inertial, V),
                          np.einsum("ik,ncij,jl->nckl", V, self.nodal, V), self.nodes)

    def node_terms(self, node: int) -> np.ndarray | None:
        """H (3, m, m) of node index ``node``: G of a unit force along each body axis there,
        which is also the node's foreshortening u2_i = -q^T H_i q / 2; None if the node has
        no unit-force cases."""
        where = np.flatnonzero(self.nodes == node)
        return self.nodal[where[0]] if where.size else None

    def with_point_mass(self, H: np.ndarray, point: np.ndarray, mass: float) -> "Stiffening":
        """The terms with a point mass [kg] at ``point`` (3,) on a node with terms ``H``:
        its d'Alembert force -m v_c(point) per unit s_c of the frame's acceleration and
        angular acceleration acts at the node (what the stiffening-need check weighs; a run
        with stiffening moves the mass with the node's foreshortening instead,
        :class:`~flexfmu.modal.reduced_body.NodeMass`, which carries all its cases)."""
        fields = case_fields(np.asarray(point, float)[None, :])[:6, 0, :]    # (6, 3)
        added = np.zeros_like(self.inertial)
        added[:6] = -mass * np.einsum("ci,ikl->ckl", fields, H)
        return Stiffening(self.inertial + added, self.nodal, self.nodes)


def stiffening_terms(model: FEModel, modes: np.ndarray, reference: int | None,
                     interface: np.ndarray) -> Stiffening | None:
    """The first-order terms of ``model`` with mode shapes ``modes`` (n, m), held at node
    index ``reference`` (or on its own supports); None where no element group has a
    geometric stiffness or the body has no node to hold it at."""
    groups = [g for g in model.elements if hasattr(g, "geometric_stiffening")]
    if not groups or (reference is None and not model.fixed.any()):
        return None
    n = model.n_dof
    held = model.fixed.copy()
    if reference is not None and not model.fixed.any():
        held[model.dof_table[reference][model.dof_table[reference] >= 0]] = True
    free = np.flatnonzero(~held)
    M = model.mass.tocsr()
    centrifugal = at_translations(model, centrifugal_fields(model.coords).transpose(1, 2, 0))
    V = np.column_stack([translation_vectors(model), rigid_rotations(model), centrifugal])
    interface = np.asarray(interface, dtype=np.int64)
    nodal = np.zeros((n, 3 * interface.size))
    for k, node in enumerate(interface):
        for i in range(3):
            row = model.dof_table[node, i]
            if row >= 0:
                nodal[row, 3 * k + i] = 1.0
    loads = np.column_stack([-(M @ V), nodal])
    u = np.zeros_like(loads)
    K = model.stiffness.tocsc()[free][:, free]
    u[free] = spla.splu(sp.csc_matrix(K)).solve(loads[free])
    G = np.zeros((loads.shape[1], modes.shape[1], modes.shape[1]))
    for g in groups:
        G += g.geometric_stiffening(model.coords, model.element_values(g.connectivity, u),
                                    model.element_values(g.connectivity, modes))
    G = 0.5 * (G + G.transpose(0, 2, 1))
    m = modes.shape[1]
    return Stiffening(G[:12], G[12:].reshape(interface.size, 3, m, m), interface)
