"""4-node shell against Kirchhoff plate theory (scene S of SCENES.md)."""

import numpy as np
import pytest

from conftest import loglog_slope
from flexfmu.fe import build_model, fix, nodal_load, node_at, rectangular_plate, solve_static
from flexfmu.fe.shell import ShellGroup, von_mises
from flexfmu.modal.eigen import normal_modes, rigid_body_vectors

A, H = 1.0, 0.01
LEISSA = np.array([35.985, 73.394, 73.394, 108.22])   # clamped square plate, lambda = omega a^2 sqrt(rho h / D)


def flexural_rigidity(steel):
    return steel.youngs_modulus * H**3 / (12 * (1 - steel.poisson_ratio**2))


def clamped_plate(steel, n):
    plate = rectangular_plate([0, 0, 0], [A, A], [n, n], H, steel)
    return fix(plate, plate.node_set("boundary"))


def uniform_pressure(model, q, steel):
    """Consistent nodal loads of a pressure q [Pa] along +Z: M (unit uz field) q / (rho h)."""
    unit = np.zeros(model.n_dof)
    unit[model.dof_table[:, 2]] = 1.0
    f = model.mass @ unit * q / (steel.density * H)
    f[model.dof_table[:, 3:].ravel()] = 0.0
    return f


def centre_deflection(model, f):
    c = node_at(model, [A / 2, A / 2, 0])
    return solve_static(model, f)[model.dof_table[c, 2]]


def test_free_plate_has_exactly_six_zero_energy_modes(steel):
    plate = rectangular_plate([0, 0, 0], [A, 0.6], [4, 3], H, steel)
    R = rigid_body_vectors(plate)
    K = plate.stiffness
    assert np.abs(K @ R).max() < 1e-9 * abs(K).max()     # rigid motions are strain-free
    modes = normal_modes(plate, 3)
    assert modes.n_rigid == 6
    assert modes.frequencies_hz[0] > 1.0                  # no seventh (spurious) zero mode
    w = np.linalg.eigvalsh(K.toarray())
    assert np.sum(w < 1e-8 * w.max()) == 6


def test_uniform_load_centre_deflection(steel):
    q = -1000.0
    D = flexural_rigidity(steel)
    assert D == pytest.approx(18956, rel=1e-4)
    w = centre_deflection(clamped_plate(steel, 20), uniform_pressure(clamped_plate(steel, 20), q, steel))
    assert w / (0.00126 * q * A**4 / D) == pytest.approx(1.0, abs=0.01)


def test_point_load_centre_deflection(steel):
    P = -100.0
    plate = clamped_plate(steel, 20)
    c = node_at(plate, [A / 2, A / 2, 0])
    w = centre_deflection(plate, nodal_load(plate, c, uz=P))
    assert w / (0.00560 * P * A**2 / flexural_rigidity(steel)) == pytest.approx(1.0, abs=0.02)


def test_first_three_frequencies_against_leissa(steel):
    omega = normal_modes(clamped_plate(steel, 30), 3).omega2 ** 0.5
    lam = omega * A**2 * np.sqrt(steel.density * H / flexural_rigidity(steel))
    assert omega[0] == pytest.approx(564.6, rel=0.01)
    assert np.max(np.abs(lam / LEISSA[:3] - 1)) < 0.01


def test_mesh_convergence(steel):
    """Errors of frequency 1 and of the uniform-load deflection fall at about O(h^2); the
    rate is fitted on the coarse pair, where discretisation error dominates the small
    Reissner-Mindlin shear contribution that the finest mesh starts to resolve."""
    counts = np.array([8, 16, 32])
    D = flexural_rigidity(steel)
    f_err, w_err = [], []
    for n in counts:
        plate = clamped_plate(steel, int(n))
        lam = normal_modes(plate, 1).omega2[0] ** 0.5 * A**2 * np.sqrt(steel.density * H / D)
        f_err.append(abs(lam / LEISSA[0] - 1))
        w = centre_deflection(plate, uniform_pressure(plate, -1.0, steel))
        w_err.append(abs(w / (-0.00126532 * A**4 / D) - 1))
    assert abs(loglog_slope(A / counts[:2], f_err[:2]) - 2.0) < 0.3
    assert f_err[2] < f_err[1] < f_err[0] and f_err[2] < 2e-3
    assert w_err[2] < 3e-3 and w_err[1] < w_err[0]


def test_orientation_does_not_change_the_physics(steel):
    """The same plate rotated in space has the same frequencies (frame transformation)."""
    plate = rectangular_plate([0, 0, 0], [A, 0.5], [6, 3], H, steel)
    axis = np.array([1.0, 2.0, 3.0]) / np.sqrt(14)
    angle = 0.7
    Kx = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    Rm = np.eye(3) + np.sin(angle) * Kx + (1 - np.cos(angle)) * Kx @ Kx
    rotated = build_model(plate.coords @ Rm.T + [0.3, -0.2, 1.0],
                          [ShellGroup(plate.elements[0].connectivity, H, steel)],
                          node_sets=plate.node_sets)
    f0 = normal_modes(fix(plate, plate.node_set("x0")), 5).frequencies_hz
    f1 = normal_modes(fix(rotated, rotated.node_set("x0")), 5).frequencies_hz
    assert np.allclose(f0, f1, rtol=1e-9)


def test_centre_bending_stress(steel):
    """Clamped square plate under pressure: centre moment Mx = 0.0231 q a^2 (nu = 0.3,
    Timoshenko & Woinowsky-Krieger, Table 35), surface stress 6 M / h^2."""
    q = -1000.0
    plate = clamped_plate(steel, 40)
    u = solve_static(plate, uniform_pressure(plate, q, steel))
    group = plate.elements[0]
    conn = group.connectivity
    s = group.stress_shapes(plate.coords, u[plate.dof_table[conn].reshape(len(conn), -1)][:, :, None])
    stress = s["shell_stress"][..., 0]                  # (E, surface, component)
    centroid = plate.coords[conn].mean(axis=1)
    near = np.argsort(np.linalg.norm(centroid[:, :2] - 0.5, axis=1))[:4]
    sx_top = stress[near, 0, 0].mean()
    # q < 0 sags the plate: the top fibre (z = +h/2) at the centre is in compression
    assert sx_top == pytest.approx(6 * 0.0231 * q * A**2 / H**2, rel=0.02)
    assert np.allclose(stress[near, 1, 0], -stress[near, 0, 0], rtol=1e-6)   # pure bending
    # at the centre the square's symmetry makes Mx = My and the twist vanish, so the
    # von Mises stress equals the bending stress itself (seen to 2.3e-6)
    vm = von_mises(s["shell_stress"])[near, 0, 0]
    assert np.allclose(vm, np.abs(sx_top), rtol=1e-4)


def test_lumped_plate_mass(steel):
    """The lumped mass holds the plate's mass, and its clamped 10 x 10 plate has Leissa's
    omega_1 = 35.985 / a^2 sqrt(D / (rho h)) to 0.52 % (the consistent mass: 2.5 %, from
    above); the bound 1 % would catch a lost or doubled corner mass."""
    plate = rectangular_plate([0, 0, 0], [A, A], [10, 10], H, steel, lumped=True)
    assert plate.mass.diagonal()[plate.dof_table[:, 2]].sum() == pytest.approx(steel.density * H * A * A)
    f = normal_modes(fix(plate, plate.node_set("boundary")), 1).frequencies_hz[0]
    D = steel.youngs_modulus * H**3 / (12 * (1 - steel.poisson_ratio**2))
    leissa = 35.985 / A**2 * np.sqrt(D / (steel.density * H)) / (2 * np.pi)
    assert abs(f / leissa - 1) < 1e-2
