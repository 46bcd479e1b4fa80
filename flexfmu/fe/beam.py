"""3D Euler-Bernoulli beam element: 2 nodes, 12 DOFs (u, v, w, rx, ry, rz at each node).

Stiffness and consistent mass with rotary inertia are those of Przemieniecki,
Theory of Matrix Structural Analysis (1968), eqs. 5.116 and 11.42; torsional inertia
uses the polar moment Ip = Iy + Iz. The lumped option is HRZ lumping (Hinton, Rock &
Zienkiewicz 1976): the consistent diagonal scaled to keep each direction's mass.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .frames import beam_frames, node_dof_rotation, to_global
from .material import Material
from .section import BeamSection

# Local DOF indices of the two bending planes: (v1, rz1, v2, rz2) and (w1, ry1, w2, ry2);
# the sign s flips the coupling terms, since rz = +dv/dx but ry = -dw/dx.
_PLANE_XY = ([1, 5, 7, 11], +1.0)
_PLANE_XZ = ([2, 4, 8, 10], -1.0)
_AXIAL = [0, 6]
_TORSION = [3, 9]


# In the three tables below, "0 * L" (c) broadcasts a constant entry over the E elements.

def _bending_stiffness(L, s):
    """EI-free Hermite bending stiffness times L^3, shape (E, 4, 4)."""
    a = s * L
    c = 0 * L
    return np.array([[12 + c, 6 * a, -12 + c, 6 * a],
                     [6 * a, 4 * L**2, -6 * a, 2 * L**2],
                     [-12 + c, -6 * a, 12 + c, -6 * a],
                     [6 * a, 2 * L**2, -6 * a, 4 * L**2]]).transpose(2, 0, 1)


def _bending_translational_mass(L, s):
    """Consistent translational bending mass divided by rho A L / 420, shape (E, 4, 4)."""
    a = s * L
    c = 0 * L
    return np.array([[156 + c, 22 * a, 54 + c, -13 * a],
                     [22 * a, 4 * L**2, 13 * a, -3 * L**2],
                     [54 + c, 13 * a, 156 + c, -22 * a],
                     [-13 * a, -3 * L**2, -22 * a, 4 * L**2]]).transpose(2, 0, 1)


def _bending_rotary_mass(L, s):
    """Rotary inertia bending mass divided by rho I / (30 L), shape (E, 4, 4)."""
    a = s * L
    c = 0 * L
    return np.array([[36 + c, 3 * a, -36 + c, 3 * a],
                     [3 * a, 4 * L**2, -3 * a, -L**2],
                     [-36 + c, -3 * a, 36 + c, -3 * a],
                     [3 * a, -L**2, -3 * a, 4 * L**2]]).transpose(2, 0, 1)


def _put(target, idx, block):
    """Add ``block`` (E, n, n) into rows and columns ``idx`` of ``target`` (E, 12, 12)."""
    i = np.asarray(idx)
    target[:, i[:, None], i[None, :]] += block


def local_stiffness(L, section: BeamSection, material: Material):
    """Element stiffness in local axes, shape (E, 12, 12) [N/m, N, N m]."""
    E, G = material.youngs_modulus, material.shear_modulus
    k = np.zeros((L.size, 12, 12))
    bar = np.array([[1.0, -1.0], [-1.0, 1.0]])
    _put(k, _AXIAL, (E * section.area / L)[:, None, None] * bar)
    _put(k, _TORSION, (G * section.torsion_constant / L)[:, None, None] * bar)
    for (idx, s), inertia in ((_PLANE_XY, section.iz), (_PLANE_XZ, section.iy)):
        _put(k, idx, (E * inertia / L**3)[:, None, None] * _bending_stiffness(L, s))
    return k


def local_geometric_stiffness(L, section: BeamSection):
    """Geometric stiffness per newton of axial tension, local axes, shape (E, 12, 12)
    [1/m, 1, m]: in each bending plane P/(30 L) times the pattern of the rotary inertia
    (Przemieniecki, Theory of Matrix Structural Analysis, sec. 15.2), and in torsion
    P Ip/(A L) (the axial stress's torque on a twisted section)."""
    kg = np.zeros((L.size, 12, 12))
    bar = np.array([[1.0, -1.0], [-1.0, 1.0]])
    for idx, s in (_PLANE_XY, _PLANE_XZ):
        _put(kg, idx, (1.0 / (30.0 * L))[:, None, None] * _bending_rotary_mass(L, s))
    _put(kg, _TORSION, (section.polar_moment / (section.area * L))[:, None, None] * bar)
    return kg


def local_mass(L, section: BeamSection, material: Material, *, rotary_inertia: bool, lumped: bool):
    """Element mass in local axes, shape (E, 12, 12) [kg, kg m, kg m^2]."""
    rho = material.density
    m = np.zeros((L.size, 12, 12))
    bar = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0
    _put(m, _AXIAL, (rho * section.area * L)[:, None, None] * bar)
    _put(m, _TORSION, (rho * section.polar_moment * L)[:, None, None] * bar)
    for (idx, s), inertia in ((_PLANE_XY, section.iz), (_PLANE_XZ, section.iy)):
        block = (rho * section.area * L / 420.0)[:, None, None] * _bending_translational_mass(L, s)
        if rotary_inertia:
            block = block + (rho * inertia / (30.0 * L))[:, None, None] * _bending_rotary_mass(L, s)
        _put(m, idx, block)
    if lumped:
        m = _hrz_lumped(m, L, section, material)
    return m


def _hrz_lumped(m, L, section, material):
    """HRZ lumping: diagonal of the consistent matrix, scaled per direction so that
    each translation keeps the element mass and each rotation scales with it."""
    d = np.diagonal(m, axis1=1, axis2=2).copy()
    mass = material.density * section.area * L
    for trans, rot in (([0, 6], []), ([1, 7], [5, 11]), ([2, 8], [4, 10])):
        scale = mass / d[:, trans].sum(axis=1)
        d[:, trans + rot] *= scale[:, None]
    d[:, _TORSION] = (material.density * section.polar_moment * L / 2.0)[:, None]
    out = np.zeros_like(m)
    i = np.arange(12)
    out[:, i, i] = d
    return out


@dataclass(frozen=True)
class BeamGroup:
    """Beam elements sharing one section and material.

    Attributes
    ----------
    connectivity : ndarray, shape (E, 2)  node indices (rows of the model's coordinates)
    section, material : properties shared by the group
    orientation : ndarray, shape (3,)  vector in the local x-y plane (sets local y)
    rotary_inertia : include rho*I rotary inertia of the section in bending
    lumped : HRZ-lumped instead of consistent mass
    """

    connectivity: np.ndarray
    section: BeamSection
    material: Material
    orientation: np.ndarray
    rotary_inertia: bool = True
    lumped: bool = False

    kind = "beam"

    def _frames(self, coords):
        c = self.connectivity
        L, R = beam_frames(coords[c[:, 0]], coords[c[:, 1]], self.orientation)
        return L, node_dof_rotation(R, 2)

    def element_matrices(self, coords):
        """Global-frame element stiffness and mass, each shape (E, 12, 12)."""
        L, T = self._frames(coords)
        k = local_stiffness(L, self.section, self.material)
        m = local_mass(L, self.section, self.material,
                       rotary_inertia=self.rotary_inertia, lumped=self.lumped)
        return to_global(T, k), to_global(T, m)

    def geometric_stiffening(self, coords, u_elem, phi_elem):
        """sum_e phi_e^T K_G(N_e,c) phi_e (k, m, m): the geometric stiffness of the axial
        forces N = EA (u2 - u1) / L (tension positive) of each column c of the global-frame
        element displacements ``u_elem`` (E, 12, k), on the element mode shapes
        ``phi_elem`` (E, 12, m)."""
        L, T = self._frames(coords)
        local = np.einsum("eij,ejk->eik", T, u_elem)
        N = self.material.youngs_modulus * self.section.area * (local[:, 6] - local[:, 0]) / L[:, None]
        kg = to_global(T, local_geometric_stiffness(L, self.section))
        projected = np.einsum("eik,eij,ejl->ekl", phi_elem, kg, phi_elem, optimize=True)
        return np.einsum("ec,ekl->ckl", N, projected)

    def stress_shapes(self, coords, u_elem):
        """Fibre stresses at both element ends for each displacement column.

        Parameters
        ----------
        u_elem : ndarray, shape (E, 12, m)  global-frame element displacements

        Returns
        -------
        dict with ``beam_stress``: ndarray, shape (E, 2, 3, m), [Pa]: for end 1 and 2,
        the terms N/A, Mz cy/Iz and My cz/Iy of the fibre stress
        sigma(y, z) = N/A - Mz y/Iz + My z/Iy, with Mz = EIz v'' and My = -EIy w''.
        The largest fibre stress is the sum of their magnitudes (at a corner of a
        rectangle).
        """
        sec = self.section
        if sec.cy is None or sec.cz is None:
            return {}
        L, T = self._frames(coords)
        k = local_stiffness(L, sec, self.material)
        f = np.einsum("eij,ejk,ekm->eim", k, T, u_elem, optimize=True)
        # internal forces: minus the end force at node 1, plus the end force at node 2
        n = np.stack([-f[:, 0], f[:, 6]], axis=1)
        my = np.stack([-f[:, 4], f[:, 10]], axis=1)
        mz = np.stack([-f[:, 5], f[:, 11]], axis=1)
        s = np.stack([n / sec.area, mz * sec.cy / sec.iz, my * sec.cz / sec.iy], axis=2)
        return {"beam_stress": s}
