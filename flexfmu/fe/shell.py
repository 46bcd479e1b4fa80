"""4-node flat shell: membrane + plate bending + drilling stabilisation, 24 DOFs.

- Membrane: bilinear plane-stress quadrilateral, 2x2 Gauss.
- Bending: Reissner-Mindlin plate with the MITC4 assumed transverse shear strains
  (Bathe & Dvorkin, Int. J. Numer. Meth. Eng. 21 (1985) 367-383), which removes shear
  locking, so thin plates (here h/a = 0.01) converge to the Kirchhoff solution.
- Drilling: the penalty of Hughes & Brezzi (1989) on theta_z - (dv/dx - du/dy)/2 at the
  2x2 Gauss points, scaled by a small factor of G h; it leaves rigid rotations
  strain-free, so a free shell keeps exactly six rigid-body modes.
- Mass: consistent, rho h N^T N for translations and rho h^3/12 N^T N for the three
  rotations; or row-sum lumped.

Local axes: x along edge 1-2, z the normal from the diagonals' cross product.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .frames import node_dof_rotation, to_global
from .material import Material, require_positive

_XI = np.array([-1.0, 1.0, 1.0, -1.0])
_ETA = np.array([-1.0, -1.0, 1.0, 1.0])
_G = 1.0 / np.sqrt(3.0)
_GAUSS = [(-_G, -_G), (_G, -_G), (_G, _G), (-_G, _G)]   # weights all 1
SHEAR_CORRECTION = 5.0 / 6.0
DRILLING_FACTOR = 1e-3
U, V, W, RX, RY, RZ = range(6)


def _shape(xi, eta):
    """N, dN/dxi, dN/deta at one point, each shape (4,)."""
    n = 0.25 * (1 + _XI * xi) * (1 + _ETA * eta)
    return n, 0.25 * _XI * (1 + _ETA * eta), 0.25 * _ETA * (1 + _XI * xi)


def shell_frames(xyz: np.ndarray, *, warp_tol: float = 1e-6):
    """Local axes R (E, 3, 3) and in-plane node coordinates (E, 4, 2) of flat quads."""
    c = xyz.mean(axis=1)
    n = np.cross(xyz[:, 2] - xyz[:, 0], xyz[:, 3] - xyz[:, 1])
    area2 = np.linalg.norm(n, axis=1)
    if np.any(area2 <= 0.0):
        raise InputError("degenerate shell element (zero area)", field="element",
                         value=int(np.argmax(area2 <= 0.0)))
    ez = n / area2[:, None]
    e12 = xyz[:, 1] - xyz[:, 0]
    ex = e12 - np.sum(e12 * ez, axis=1)[:, None] * ez
    ex /= np.linalg.norm(ex, axis=1)[:, None]
    ey = np.cross(ez, ex)
    R = np.stack([ex, ey, ez], axis=1)
    local = np.einsum("eij,enj->eni", R, xyz - c[:, None, :])
    size = np.sqrt(0.5 * area2)
    warp = np.abs(local[:, :, 2]).max(axis=1) / size
    if np.any(warp > warp_tol):
        bad = int(np.argmax(warp))
        raise InputError("shell element is not flat (warped quad)", field=f"element {bad}",
                         value=float(warp[bad]))
    return R, local[:, :, :2]


def _jacobian(xy, dn_dxi, dn_deta):
    """J (E, 2, 2) = [[x_xi, y_xi], [x_eta, y_eta]]."""
    return np.stack([dn_dxi @ xy, dn_deta @ xy], axis=1)


def _covariant_shear(xy, xi, eta, which):
    """Row B (E, 24) of the covariant transverse shear strain gamma_xi (which=0) or
    gamma_eta (which=1) at one point, from w and beta = (theta_y, -theta_x)."""
    n, dxi, deta = _shape(xi, eta)
    dn = (dxi, deta)[which]
    tangent = dn @ xy                                    # (E, 2): x_,s and y_,s
    b = np.zeros((xy.shape[0], 24))
    b[:, W::6] = dn
    b[:, RY::6] = tangent[:, 0:1] * n
    b[:, RX::6] = -tangent[:, 1:2] * n
    return b


def _strain_operators(xy, xi, eta):
    """Membrane, curvature, MITC4 shear and drilling operators at one point, and det J."""
    n, dxi, deta = _shape(xi, eta)
    J = _jacobian(xy, dxi, deta)
    detj = np.linalg.det(J)
    if np.any(detj <= 0.0):
        raise InputError("shell element is inverted or badly shaped (det J <= 0)",
                         field="element", value=int(np.argmax(detj <= 0.0)))
    Jinv = np.linalg.inv(J)
    dn = Jinv @ np.stack([dxi, deta])                    # (E, 2, 4): dN/dx, dN/dy
    dx, dy = dn[:, 0], dn[:, 1]
    e = xy.shape[0]
    bm = np.zeros((e, 3, 24))
    bm[:, 0, U::6] = dx
    bm[:, 1, V::6] = dy
    bm[:, 2, U::6] = dy
    bm[:, 2, V::6] = dx
    bb = np.zeros((e, 3, 24))
    bb[:, 0, RY::6] = dx
    bb[:, 1, RX::6] = -dy
    bb[:, 2, RY::6] = dy
    bb[:, 2, RX::6] = -dx
    # MITC4 tying: gamma_xi from edge midpoints A (0, 1), C (0, -1);
    # gamma_eta from D (1, 0), B (-1, 0)
    g_xi = 0.5 * (1 + eta) * _covariant_shear(xy, 0.0, 1.0, 0) \
        + 0.5 * (1 - eta) * _covariant_shear(xy, 0.0, -1.0, 0)
    g_eta = 0.5 * (1 + xi) * _covariant_shear(xy, 1.0, 0.0, 1) \
        + 0.5 * (1 - xi) * _covariant_shear(xy, -1.0, 0.0, 1)
    bs = Jinv @ np.stack([g_xi, g_eta], axis=1)          # Cartesian gamma_xz, gamma_yz
    bd = np.zeros((e, 24))
    bd[:, RZ::6] = n
    bd[:, V::6] -= 0.5 * dx
    bd[:, U::6] += 0.5 * dy
    return bm, bb, bs, bd, detj, n


def plane_stress(material: Material) -> np.ndarray:
    """Plane-stress elasticity C, shape (3, 3) [Pa], for (sx, sy, txy) from (ex, ey, gxy)."""
    E, nu = material.youngs_modulus, material.poisson_ratio
    return E / (1 - nu**2) * np.array([[1, nu, 0], [nu, 1, 0], [0, 0, (1 - nu) / 2]])


def local_matrices(xy, thickness: float, material: Material, *, lumped: bool):
    """Local stiffness and mass, each shape (E, 24, 24)."""
    h, rho, G = thickness, material.density, material.shear_modulus
    C = plane_stress(material)
    e = xy.shape[0]
    k = np.zeros((e, 24, 24))
    m = np.zeros((e, 24, 24))
    inertia = np.array([rho * h] * 3 + [rho * h**3 / 12.0] * 3)
    for xi, eta in _GAUSS:
        bm, bb, bs, bd, detj, n = _strain_operators(xy, xi, eta)
        w = detj[:, None, None]
        k += w * (h * np.einsum("eki,kl,elj->eij", bm, C, bm)
                  + h**3 / 12.0 * np.einsum("eki,kl,elj->eij", bb, C, bb)
                  + SHEAR_CORRECTION * G * h * np.einsum("eki,ekj->eij", bs, bs)
                  + DRILLING_FACTOR * G * h * np.einsum("ei,ej->eij", bd, bd))
        nn = np.outer(n, n)
        for c in range(6):
            m[:, c::6, c::6] += w * inertia[c] * nn
    if lumped:
        lumped_diag = m.sum(axis=2)
        m = np.zeros_like(m)
        i = np.arange(24)
        m[:, i, i] = lumped_diag
    return k, m


@dataclass(frozen=True)
class ShellGroup:
    """Flat 4-node shell elements of one thickness and material.

    Attributes
    ----------
    connectivity : ndarray, shape (E, 4)  node indices, counter-clockwise seen from +normal
    thickness : float [m]
    material : Material
    lumped : row-sum lumped instead of consistent mass
    """

    connectivity: np.ndarray
    thickness: float
    material: Material
    lumped: bool = False

    kind = "shell"

    def __post_init__(self):
        object.__setattr__(self, "thickness", require_positive(self.thickness, "thickness"))

    def element_matrices(self, coords):
        """Global-frame element stiffness and mass, each shape (E, 24, 24)."""
        R, xy = shell_frames(coords[self.connectivity])
        k, m = local_matrices(xy, self.thickness, self.material, lumped=self.lumped)
        T = node_dof_rotation(R, 4)
        return to_global(T, k), to_global(T, m)

    def geometric_stiffening(self, coords, u_elem, phi_elem):
        """sum_e phi_e^T K_G(N_e,c) phi_e (k, m, m): the plate geometric stiffness
        int (grad w)^T [[Nx, Nxy], [Nxy, Ny]] grad w dA of the membrane stress resultants
        N = h C eps_m (2x2 Gauss) of each column c of the global-frame element displacements
        ``u_elem`` (E, 24, k), on the element mode shapes ``phi_elem`` (E, 24, m); only the
        deflection w normal to the element carries it (the in-plane terms are of order
        N / (E h) smaller)."""
        R, xy = shell_frames(coords[self.connectivity])
        T = node_dof_rotation(R, 4)
        ul = np.einsum("eij,ejk->eik", T, u_elem)
        wl = np.einsum("eij,ejm->eim", T, phi_elem)[:, W::6]               # (E, 4, m)
        C = self.thickness * plane_stress(self.material)
        out = np.zeros((u_elem.shape[2], phi_elem.shape[2], phi_elem.shape[2]))
        for xi, eta in _GAUSS:
            bm, _, _, _, detj, _ = _strain_operators(xy, xi, eta)
            N = np.einsum("kl,eli,eic->ekc", C, bm, ul) * detj[:, None, None]   # (E, 3, k)
            wx = np.einsum("en,enm->em", bm[:, 0, U::6], wl)                # dw/dx per mode
            wy = np.einsum("en,enm->em", bm[:, 1, V::6], wl)
            out += np.einsum("ec,ek,el->ckl", N[:, 0], wx, wx)
            out += np.einsum("ec,ek,el->ckl", N[:, 1], wy, wy)
            out += np.einsum("ec,ek,el->ckl", N[:, 2], wx, wy)
            out += np.einsum("ec,ek,el->ckl", N[:, 2], wy, wx)
        return out

    def stress_shapes(self, coords, u_elem):
        """Surface stresses at the element centre for each displacement column.

        Parameters
        ----------
        u_elem : ndarray, shape (E, 24, m)  global-frame element displacements

        Returns
        -------
        dict with ``shell_stress``: ndarray, shape (E, 2, 3, m), [Pa]: (sx, sy, txy) in
        the element axes on the top (+h/2) and bottom (-h/2) surface.
        """
        R, xy = shell_frames(coords[self.connectivity])
        ul = np.einsum("eij,ejm->eim", node_dof_rotation(R, 4), u_elem)
        bm, bb, _, _, _, _ = _strain_operators(xy, 0.0, 0.0)
        C = plane_stress(self.material)
        membrane = np.einsum("eki,eim->ekm", bm, ul)
        curvature = np.einsum("eki,eim->ekm", bb, ul)
        half = self.thickness / 2.0
        surfaces = np.stack([membrane + half * curvature, membrane - half * curvature], axis=1)
        return {"shell_stress": np.einsum("kl,eslm->eskm", C, surfaces)}


def von_mises(stress: np.ndarray) -> np.ndarray:
    """Plane-stress von Mises sqrt(sx^2 - sx sy + sy^2 + 3 txy^2) over axis -2 of (..., 3, m)."""
    sx, sy, txy = stress[..., 0, :], stress[..., 1, :], stress[..., 2, :]
    return np.sqrt(sx**2 - sx * sy + sy**2 + 3 * txy**2)
