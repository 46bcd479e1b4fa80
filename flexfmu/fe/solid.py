"""20-node hexahedron (serendipity brick, ANSYS SOLID186), for imported solid bodies.

The model's stiffness and mass come from the file the body is read from (an ANSYS .full);
this element gives what the assembled matrices cannot: the stresses of a displacement
field (stress recovery at the element centres) and their geometric stiffness, for
geometric stiffening (:mod:`flexfmu.modal.stiffening`). Its own stiffness is there to
check that the elements and material describe the same model as the file
(:func:`assembled_stiffness`).

- Shape functions: quadratic serendipity (Zienkiewicz & Taylor, The Finite Element Method,
  vol. 1, sec. 6.5), nodes in ANSYS order: corners I J K L (bottom) and M N O P (top),
  then mid-edge nodes Q R S T (IJ JK KL LI), U V W X (MN NO OP PM), Y Z A B (IM JN KO LP).
- Integration: 2 x 2 x 2 Gauss points, the uniform reduced integration of SOLID186 under
  its default KEYOPT(2) = 0 (ANSYS Element Reference, SOLID186).
- Geometric stiffness of the stress sigma: K_G,ab = int (grad N_a)^T sigma (grad N_b) dV I_3
  (Cook, Malkus, Plesha & Witt, Concepts and Applications of FEA, 4th ed., sec. 18.2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..errors import InputError
from .material import require_positive

_CORNERS = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                     [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], float)
_EDGES = ((0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4),
          (0, 4), (1, 5), (2, 6), (3, 7))
NATURAL = np.vstack([_CORNERS, [(_CORNERS[i] + _CORNERS[j]) / 2 for i, j in _EDGES]])
_G = 1.0 / np.sqrt(3.0)
GAUSS = np.array([[a, b, c] for a in (-_G, _G) for b in (-_G, _G) for c in (-_G, _G)])  # weights 1
_VOIGT = ((0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (0, 2))       # xx yy zz xy yz xz


def shape_gradients(point: np.ndarray) -> np.ndarray:
    """dN_a/dxi_j (20, 3) of the 20 shape functions at a natural ``point`` (3,)."""
    x = np.asarray(point, float)
    c = NATURAL
    lin = 1.0 + c * x                                  # (20, 3): 1 + xi_a xi per direction
    quad = 1.0 - x**2                                  # (3,): for the mid-edge nodes' free axis
    grad = np.zeros((20, 3))
    corner_sum = (c[:8] * x).sum(axis=1) - 2.0
    for j in range(3):
        others = np.prod(np.delete(lin[:8], j, axis=1), axis=1)
        grad[:8, j] = c[:8, j] * others * (corner_sum + lin[:8, j]) / 8.0
    for a in range(8, 20):
        free = int(np.flatnonzero(c[a] == 0)[0])
        factors = [quad[d] if d == free else lin[a, d] for d in range(3)]
        for j in range(3):
            d_factor = -2.0 * x[j] if j == free else c[a, j]
            grad[a, j] = d_factor * np.prod([factors[d] for d in range(3) if d != j]) / 4.0
    return grad


_GRADIENTS = np.stack([shape_gradients(p) for p in GAUSS])      # (8, 20, 3)
_CENTRE = shape_gradients(np.zeros(3))[None]                      # (1, 20, 3)


def isotropic_elasticity(E: float, nu: float) -> np.ndarray:
    """Isotropic D (6, 6) [Pa] of Young's modulus E [Pa] and Poisson ratio nu, Voigt order
    xx yy zz xy yz xz with engineering shears."""
    lam, mu = E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))
    D = np.zeros((6, 6))
    D[:3, :3] = lam
    D[range(3), range(3)] += 2 * mu
    D[range(3, 6), range(3, 6)] = mu
    return D


@dataclass(frozen=True)
class SolidGroup:
    """20-node hexahedra of one isotropic material (its density is the mass matrix's).

    Attributes
    ----------
    connectivity : ndarray, shape (E, 20)  node indices in ANSYS SOLID186 order
    youngs_modulus : float [Pa]
    poisson_ratio : float, in (-1, 0.5)
    """

    connectivity: np.ndarray
    youngs_modulus: float
    poisson_ratio: float

    kind = "solid"

    def __post_init__(self):
        object.__setattr__(self, "youngs_modulus",
                           require_positive(self.youngs_modulus, "youngs_modulus"))
        if not -1.0 < self.poisson_ratio < 0.5:
            raise InputError("must lie in (-1, 0.5)", field="poisson_ratio",
                             value=self.poisson_ratio)

    @property
    def elasticity(self) -> np.ndarray:
        """D (6, 6) [Pa]."""
        return isotropic_elasticity(self.youngs_modulus, self.poisson_ratio)

    def _gradients(self, coords, natural=_GRADIENTS):
        """Global shape gradients (E, g, 20, 3) [1/m] and Jacobian determinants (E, g)
        [m^3] at the points of ``natural`` (g, 20, 3) (default: the Gauss points)."""
        X = coords[self.connectivity]                                  # (E, 20, 3)
        J = np.einsum("gaj,eai->egji", natural, X)                     # dx_i / dxi_j
        det = np.linalg.det(J)
        if np.any(det <= 0.0):
            bad = int(np.argwhere(det <= 0.0)[0, 0])
            raise InputError("solid element is inverted or degenerate (Jacobian <= 0)",
                             field=f"element {bad}", value=float(det.min()))
        return np.einsum("gaj,egij->egai", natural, np.linalg.inv(J)), det

    def _strains(self, grad, u):
        """Voigt strains (E, g, 6, k) at the points of ``grad`` (E, g, 20, 3) of nodal
        translations ``u`` (E, 20, 3, k)."""
        du = np.einsum("egaj,eaik->egijk", grad, u)                   # du_i / dx_j
        return np.stack([du[:, :, i, j] + (du[:, :, j, i] if i != j else 0.0)
                         for i, j in _VOIGT], axis=2)

    def element_stiffness(self, coords) -> np.ndarray:
        """Element stiffness (E, 60, 60) [N/m], DOFs (ux, uy, uz) node by node."""
        grad, det = self._gradients(coords)
        E = self.connectivity.shape[0]
        unit = np.eye(60).reshape(20, 3, 60)
        B = self._strains(grad, np.broadcast_to(unit, (E, 20, 3, 60)))  # (E, 8, 6, 60)
        return np.einsum("egsi,st,egtj,eg->eij", B, self.elasticity, B, det,
                         optimize=True)

    def _stresses(self, coords, u_elem, natural=_GRADIENTS):
        """Voigt stresses sigma = D B u (E, g, 6, k) [Pa] at the points of ``natural`` of each
        column of ``u_elem`` (E, 120, k; six DOFs per node, translations used), with the
        global gradients and Jacobian determinants there (:meth:`_gradients`)."""
        grad, det = self._gradients(coords, natural)
        u = u_elem.reshape(u_elem.shape[0], 20, 6, -1)[:, :, :3]
        return np.einsum("st,egtk->egsk", self.elasticity, self._strains(grad, u)), grad, det

    def stress_shapes(self, coords, u_elem):
        """Stresses at the element centre for each displacement column: dict with
        ``solid_stress`` (E, 6, m) [Pa], Voigt order xx yy zz xy yz xz, of the element
        displacements ``u_elem`` (E, 120, m; six DOFs per node, translations used)."""
        return {"solid_stress": self._stresses(coords, u_elem, _CENTRE)[0][:, 0]}

    def geometric_stiffness(self, coords, u_elem) -> np.ndarray:
        """k_ab (E, 20, 20, k) [N/m] of each column of ``u_elem`` (E, 120, k; six DOFs per
        node, translations used): int (grad N_a)^T sigma (grad N_b) dV of its stress
        sigma = D B u; the element's geometric stiffness is k_ab I_3 per node pair."""
        stress, grad, det = self._stresses(coords, u_elem)
        sigma = np.zeros(stress.shape[:2] + (3, 3, stress.shape[3]))
        for s, (i, j) in enumerate(_VOIGT):
            sigma[:, :, i, j] = sigma[:, :, j, i] = stress[:, :, s]
        return np.einsum("egaj,egjlk,egbl,eg->eabk", grad, sigma, grad, det, optimize=True)

    def geometric_stiffening(self, coords, u_elem, phi_elem):
        """sum_e phi_e^T K_G(sigma_e,c) phi_e (k, m, m) of the stress of each column c of
        the element displacements ``u_elem`` (E, 120, k), on the element mode shapes
        ``phi_elem`` (E, 120, m), six DOFs per node."""
        E = self.connectivity.shape[0]
        phi = phi_elem.reshape(E, 20, 6, -1)[:, :, :3]
        return np.einsum("eabk,eaim,ebin->kmn", self.geometric_stiffness(coords, u_elem),
                         phi, phi, optimize=True)


def von_mises(stress: np.ndarray) -> np.ndarray:
    """sqrt(((sx - sy)^2 + (sy - sz)^2 + (sz - sx)^2) / 2 + 3 (txy^2 + tyz^2 + txz^2)) over
    axis -2 of (..., 6, m), Voigt order xx yy zz xy yz xz [Pa]."""
    s = np.moveaxis(stress, -2, 0)
    normal = ((s[0] - s[1]) ** 2 + (s[1] - s[2]) ** 2 + (s[2] - s[0]) ** 2) / 2
    return np.sqrt(normal + 3 * (s[3] ** 2 + s[4] ** 2 + s[5] ** 2))


def assemble(k: np.ndarray, connectivity: np.ndarray, rows: np.ndarray,
             n_dof: int) -> sp.csr_matrix:
    """Element matrices ``k`` (E, 60, 60) assembled into ``n_dof`` rows, ``rows`` (N, 3) the
    model rows of each node's ux, uy, uz (-1: absent, dropped)."""
    dof = rows[connectivity].reshape(k.shape[0], 60)
    i = np.broadcast_to(dof[:, :, None], k.shape)
    j = np.broadcast_to(dof[:, None, :], k.shape)
    keep = (i >= 0) & (j >= 0)
    return sp.csr_matrix((k[keep], (i[keep], j[keep])), shape=(n_dof, n_dof))


def assembled_stiffness(group: SolidGroup, coords: np.ndarray, rows: np.ndarray,
                        n_dof: int) -> sp.csr_matrix:
    """The group's stiffness in the model's rows (:func:`assemble`)."""
    return assemble(group.element_stiffness(coords), group.connectivity, rows, n_dof)
