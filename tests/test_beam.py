"""3D Euler-Bernoulli beam element against analytic beam theory."""

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.optimize import brentq

from conftest import loglog_slope
from flexfmu.fe import BeamSection, fix, nodal_load, node_at, solve_static, straight_beam
from flexfmu.fe.beam import BeamGroup
from flexfmu.modal.eigen import normal_modes

L = 2.0


def planar(model):
    """Keep only bending along Y (uy, rz): the analytic families are planar."""
    return fix(model, model.node_set("all"), ["ux", "uz", "rx", "ry"])


def simply_supported(model):
    model = fix(model, model.node_set("start"), ["uy"])
    return fix(model, model.node_set("end"), ["uy"])


def ss_omega(n, EI, rhoA, r2=0.0):
    """Simply supported Euler-Bernoulli (r2 = 0) or Rayleigh beam (r2 = I/A) [rad/s]."""
    k = n * np.pi / L
    return np.sqrt(EI * k**4 / (rhoA * (1.0 + r2 * k**2)))


def cantilever_beta_l(count):
    """Roots of cos(bL) cosh(bL) = -1."""
    f = lambda x: np.cos(x) * np.cosh(x) + 1.0
    return np.array([brentq(f, (n - 0.5) * np.pi - 0.5, (n - 0.5) * np.pi + 0.5)
                     for n in range(1, count + 1)])


# Per-mode bounds on the relative frequency error of 20 cubic Hermite elements with
# consistent mass: about twice the errors seen (which grow as (n h)^4 with the mode number
# n). The consistent mass makes them Rayleigh-Ritz upper bounds, so each error is also > 0:
# a 0.2 % error in the density (0.1 % in every frequency) fails both.
SIMPLY_SUPPORTED_BOUNDS = np.array([1e-6, 1.5e-5, 7e-5, 2.2e-4, 5.5e-4])   # seen 4.2e-7 .. 2.6e-4
CANTILEVER_BOUNDS = np.array([2e-7, 5e-6, 3.5e-5, 1.3e-4, 3.5e-4])       # seen 5.4e-8 .. 1.7e-4


def assert_converged_from_above(f, exact, bounds):
    error = f / exact - 1
    assert np.all(error > 0) and np.all(error < bounds), error


def test_simply_supported_frequencies_euler_bernoulli(steel, thin_section):
    beam = straight_beam([0, 0, 0], [L, 0, 0], 20, thin_section, steel, rotary_inertia=False)
    f = normal_modes(simply_supported(planar(beam)), 5).omega2 ** 0.5
    EI, rhoA = steel.youngs_modulus * thin_section.iz, steel.density * thin_section.area
    assert_converged_from_above(f, ss_omega(np.arange(1, 6), EI, rhoA), SIMPLY_SUPPORTED_BOUNDS)
    assert EI == pytest.approx(1725.0) and rhoA == pytest.approx(7.7)


def test_simply_supported_frequencies_with_rotary_inertia(steel, thin_section):
    beam = straight_beam([0, 0, 0], [L, 0, 0], 20, thin_section, steel, rotary_inertia=True)
    f = normal_modes(simply_supported(planar(beam)), 5).omega2 ** 0.5
    s = thin_section
    exact = ss_omega(np.arange(1, 6), steel.youngs_modulus * s.iz, steel.density * s.area,
                     r2=s.iz / s.area)
    assert_converged_from_above(f, exact, SIMPLY_SUPPORTED_BOUNDS)


def test_cantilever_frequencies(steel, thin_section):
    beam = straight_beam([0, 0, 0], [L, 0, 0], 20, thin_section, steel, rotary_inertia=False)
    clamped = fix(planar(beam), beam.node_set("start"))
    f = normal_modes(clamped, 5).omega2 ** 0.5
    bl = cantilever_beta_l(5)
    exact = bl**2 / L**2 * np.sqrt(steel.youngs_modulus * thin_section.iz
                                   / (steel.density * thin_section.area))
    assert bl[0] == pytest.approx(1.8751040687, rel=1e-9)
    assert_converged_from_above(f, exact, CANTILEVER_BOUNDS)


def test_frequency_convergence_is_fourth_order(steel, thin_section):
    """Cubic Hermite elements with consistent mass: eigenvalue error O(h^4)."""
    counts = np.array([4, 8, 16])
    EI, rhoA = steel.youngs_modulus * thin_section.iz, steel.density * thin_section.area
    exact = ss_omega(3, EI, rhoA)
    err = []
    for n in counts:
        beam = straight_beam([0, 0, 0], [L, 0, 0], int(n), thin_section, steel,
                             rotary_inertia=False)
        err.append(normal_modes(simply_supported(planar(beam)), 3).omega2[2] ** 0.5 / exact - 1)
    err = np.array(err)
    assert np.all(err > 0)                                 # consistent mass: upper bounds
    assert abs(loglog_slope(L / counts, err) - 4.0) < 0.3


def test_lumped_mass_converges_from_below(steel, thin_section):
    EI, rhoA = steel.youngs_modulus * thin_section.iz, steel.density * thin_section.area
    beam = straight_beam([0, 0, 0], [L, 0, 0], 40, thin_section, steel, rotary_inertia=False,
                         lumped=True)
    w = normal_modes(simply_supported(planar(beam)), 3).omega2 ** 0.5
    exact = ss_omega(np.arange(1, 4), EI, rhoA)
    assert np.all(w < exact) and np.max(1 - w / exact) < 5e-3
    assert beam.mass.diagonal()[beam.dof_table[:, 1]].sum() == pytest.approx(rhoA * L, rel=1e-12)
    off_diagonal = beam.mass - sp.diags(beam.mass.diagonal())
    assert abs(off_diagonal).max() == 0.0


def test_static_centre_deflection_exact(steel, thin_section):
    beam = straight_beam([0, 0, 0], [L, 0, 0], 20, thin_section, steel)
    beam = fix(beam, beam.node_set("start"), ["ux", "uy", "uz", "rx"])
    beam = fix(beam, beam.node_set("end"), ["uy", "uz", "rx"])
    centre = node_at(beam, [1.0, 0, 0])
    u = solve_static(beam, nodal_load(beam, centre, uy=-100.0))
    exact = -100.0 * L**3 / (48 * steel.youngs_modulus * thin_section.iz)
    assert exact == pytest.approx(-9.662e-3, rel=1e-4)
    assert u[beam.dof_table[centre, 1]] == pytest.approx(exact, rel=1e-10)


@pytest.mark.parametrize("axis", [np.array([1.0, 0, 0]), np.array([1.0, 2.0, -0.5])])
def test_both_bending_planes_and_arbitrary_orientation(steel, axis):
    """Tip deflections of a cantilever in any direction: P L^3 / (3 E I) about each axis."""
    section = BeamSection.rectangle(height_y=0.02, width_z=0.05)
    d = axis / np.linalg.norm(axis)
    up = np.cross(d, [0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 else np.array([1.0, 0, 0])
    beam = straight_beam([0, 0, 0], L * d, 8, section, steel, orientation=up)
    beam = fix(beam, beam.node_set("start"))
    tip = int(beam.node_set("end")[0])
    ey = up - (up @ d) * d
    ey /= np.linalg.norm(ey)
    ez = np.cross(d, ey)
    E = steel.youngs_modulus
    for direction, inertia in ((ey, section.iz), (ez, section.iy)):
        f = np.zeros(beam.n_dof)
        f[beam.dof_table[tip, :3]] = 10.0 * direction
        u = solve_static(beam, f)[beam.dof_table[tip, :3]]
        assert u @ direction == pytest.approx(10.0 * L**3 / (3 * E * inertia), rel=1e-10)
    f = np.zeros(beam.n_dof)
    f[beam.dof_table[tip, 3:]] = 5.0 * d                   # torque about the axis
    twist = solve_static(beam, f)[beam.dof_table[tip, 3:]] @ d
    assert twist == pytest.approx(5.0 * L / (steel.shear_modulus * section.torsion_constant), rel=1e-10)


def test_bending_stress_recovery(steel):
    """Cantilever with tip load P along y: Mz = EI v'' = P L at the root, so the stored
    bending term is P L c / I (tension at y = -c); zero at the tip; axial N / A."""
    section = BeamSection.rectangle(height_y=0.02, width_z=0.05)
    beam = fix(straight_beam([0, 0, 0], [L, 0, 0], 10, section, steel), [0])
    tip = int(beam.node_set("end")[0])
    u = solve_static(beam, nodal_load(beam, tip, uy=100.0, ux=1000.0))
    group: BeamGroup = beam.elements[0]
    conn = group.connectivity
    s = group.stress_shapes(beam.coords, u[beam.dof_table[conn].reshape(len(conn), -1)][:, :, None])
    stress = s["beam_stress"][..., 0]                      # (E, end, component)
    assert stress[0, 0, 1] == pytest.approx(100.0 * L * section.cy / section.iz, rel=1e-10)
    assert stress[-1, 1, 1] == pytest.approx(0.0, abs=1e-6 * abs(stress[0, 0, 1]))
    assert np.allclose(stress[:, :, 0], 1000.0 / section.area, rtol=1e-10)
    assert np.allclose(stress[:, :, 2], 0.0, atol=1e-6 * abs(stress[0, 0, 1]))


def test_torsion_and_section_constants():
    s = BeamSection.rectangle(height_y=0.1, width_z=0.01)
    assert s.area == pytest.approx(1e-3)
    assert s.iz == pytest.approx(8.3333e-7, rel=1e-4) and s.iy == pytest.approx(8.3333e-9, rel=1e-4)
    # against the exact series of Saint-Venant torsion of a rectangle a x b (Timoshenko &
    # Goodier, Theory of Elasticity, sec. 109): J = a b^3 / 3 (1 - 192 b / (pi^5 a)
    # sum_n odd tanh(n pi a / 2b) / n^5); the code's closed form is 2.7e-5 from it here
    a, b = 0.1, 0.01
    n = np.arange(1, 200, 2)
    series = a * b**3 / 3 * (1 - 192 / np.pi**5 * b / a * np.sum(np.tanh(n * np.pi * a / (2 * b)) / n**5))
    assert s.torsion_constant == pytest.approx(series, rel=1e-4)
