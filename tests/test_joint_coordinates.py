"""Joint coordinates for tree joints, against the DAE in absolute coordinates on the same
scenes, and their kinematics against finite differences."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from flexfmu.errors import InputError
from flexfmu.mbs.joint_coordinates import tree_joints
from flexfmu.scene import load_scene
from flexfmu.sim.plant import build_plant
from flexfmu.sim.run import simulate

from conftest import SCENARIOS, scenario_variant

SCENES = Path(__file__).parent / "scenes"


def with_solver(scene, **changes):
    return replace(scene, solver=replace(scene.solver, **changes))


def differences(scene, steps, sensors):
    """max |joint - absolute| of each sensor at each step size."""
    out = []
    for h in steps:
        joint = simulate(with_solver(scene, step=h, coordinates="joint"))   # in Python
        absolute = simulate(with_solver(scene, step=h, coordinates="absolute", kernel="python"))
        assert joint.max_constraint_residual < 1e-12      # the tree joints hold exactly
        out.append([np.abs(joint.values[k] - absolute.values[k]).max() for k in sensors])
    return np.array(out)


def test_four_bar_loop_closes_on_the_tree_and_agrees_with_the_dae():
    """Three joints become the tree (3 coordinates instead of 18), the fourth closes the
    loop with the 2 of its equations the tree leaves independent. Both discretisations
    converge to one solution: their difference falls as h^2 and is below 1e-6 of the
    swing at h = 2.5e-4 s."""
    scene = load_scene(SCENES / "fourbar.toml")
    scene = replace(scene, output=replace(scene.output, end_time=0.5))
    plant = build_plant(with_solver(scene, coordinates="joint"))
    assert plant.integrated.n == 3 and plant.integrated.rest.active_rows.size == 2
    assert [s.split("'")[1] for s in plant.shortcuts] == ["A", "B", "C"]
    sensors = ["crank_angle", "rocker_angle"]
    swing = np.ptp(simulate(scene).values["crank_angle"])
    d = differences(with_solver(scene, newton_tol=1e-13), [5e-4, 2.5e-4], sensors)
    assert np.all(d[0] / d[1] > 3.5)
    assert d[1].max() < 1e-6 * swing


def test_spatial_chain_with_ball_hinge_and_slider_agrees_with_the_dae():
    """Ball joint, tilted revolute and prismatic joint, all off the bodies' centres of mass:
    5 coordinates instead of 18 and 13 equations. The two paths' difference falls as h^2
    and is below 1e-6 of the chain's 2.2 m reach at h = 2.5e-4 s."""
    scene = load_scene(SCENES / "spatial_chain.toml")
    scene = replace(scene, output=replace(scene.output, end_time=0.5))
    plant = build_plant(scene)
    assert plant.integrated.n == 5 and len(plant.shortcuts) == 3
    d = differences(scene, [5e-4, 2.5e-4], ["slider_x", "slider_y", "slider_z"])
    assert np.all(d[0] / d[1] > 3.5)
    assert d[1].max() < 1e-6 * 2.2


@pytest.fixture(scope="module")
def chain():
    plant = build_plant(load_scene(SCENES / "spatial_chain.toml"))
    jc = plant.integrated
    rng = np.random.default_rng(3)
    q = jc.retract(plant.q0, 0.3 * rng.normal(size=jc.n))      # a general configuration
    return plant.system, jc, q, rng.normal(size=jc.n)


def test_velocity_map_is_the_derivative_of_the_joint_kinematics(chain):
    system, jc, q, v = chain
    G, eps = jc.velocity_map(q), 1e-6
    plus, minus = jc.retract(q, eps * v), jc.retract(q, -eps * v)
    w = G @ v
    for b in range(len(system.bodies)):
        o = system.offsets[b]
        r_dot = (plus.r[b] - minus.r[b]) / (2 * eps)
        W = q.A[b].T @ (plus.A[b] - minus.A[b]) / (2 * eps)      # skew(omega), body axes
        assert np.allclose(r_dot, w[o:o + 3], atol=1e-8)
        assert np.allclose([W[2, 1], W[0, 2], W[1, 0]], w[o + 3:o + 6], atol=1e-8)
    _, J = system.constraints(q)
    assert np.abs(J @ G).max() < 1e-13                          # the joints do no work


def test_convective_terms_are_the_derivatives_of_the_velocity_map(chain):
    """c = d/dt (G v) at constant v, and the iteration matrix's G^T M dc/dv."""
    system, jc, q, v = chain
    eps = 1e-6
    w_plus = jc.velocity_map(jc.retract(q, eps * v)) @ v
    w_minus = jc.velocity_map(jc.retract(q, -eps * v)) @ v
    c = jc.convective(q, jc.velocity_map(q) @ v, v)
    assert np.abs(c).max() > 0.1
    assert np.allclose((w_plus - w_minus) / (2 * eps), c, atol=1e-8)

    def c_at(u):
        return jc.convective(q, jc.velocity_map(q) @ u, u)
    dc = np.column_stack([(c_at(v + eps * e) - c_at(v - eps * e)) / (2 * eps)
                          for e in np.eye(jc.n)])
    G = jc.velocity_map(q)
    M, _ = system.mass_and_forces(q, None, 0.0, {})
    assert np.allclose(jc.convective_damping(q, v), G.T @ M @ dc, atol=1e-7)


def test_thousands_of_steps_keep_the_joints_and_the_rotations_exact(chain):
    system, jc, _, _ = chain
    rng = np.random.default_rng(4)
    q = build_plant(load_scene(SCENES / "spatial_chain.toml")).q0
    for _ in range(4000):
        q = jc.retract(q, 1e-3 * rng.normal(size=jc.n))
    phi, _ = system.constraints(q)
    assert np.abs(phi).max() < 1e-13
    assert max(np.abs(A.T @ A - np.eye(3)).max() for A in q.A) < 1e-14


def test_pendulum_with_its_frame_on_the_hinge_runs_in_joint_coordinates(tmp_path):
    """With the frame attached at the root node the hinge is a joint to ground at the
    frame origin: `auto` takes it, G is constant, and the two discretisations coincide."""
    path = scenario_variant(tmp_path, "pendulum_free.toml",
                            ('interface = ["start", "end"]',
                             'interface = ["start", "end"]\nframe = "start"'),
                            ("end_time = 3.0", "end_time = 1.0"))
    scene = with_solver(load_scene(path), kernel="python")      # joint coordinates: Python
    plant = build_plant(scene)
    assert any("'motor' (revolute) in joint coordinates" in s for s in plant.shortcuts)
    assert plant.integrated.n == plant.system.n - 5 and plant.kernel is None
    joint = simulate(scene, plant=plant)
    absolute = simulate(with_solver(scene, coordinates="absolute"))
    for k in ("tip_x", "tip_y"):
        assert np.abs(joint.values[k] - absolute.values[k]).max() < 1e-12


def test_joints_on_moving_nodes_stay_constraints():
    """The mean-axis pendulum's root node moves with the modes: its hinge is no tree joint."""
    plant = build_plant(load_scene(SCENARIOS / "pendulum_free.toml"))
    assert tree_joints(plant.system) == [] and plant.integrated is plant.system


def test_unknown_coordinates_choice_is_named(tmp_path):
    path = scenario_variant(tmp_path, "pendulum_free.toml",
                            ("rho_inf = 0.8", 'rho_inf = 0.8\ncoordinates = "minimal"'))
    with pytest.raises(InputError, match="coordinates"):
        load_scene(path)


def test_flexible_pendulum_hinged_off_its_frame_origin_agrees_with_the_dae(tmp_path):
    """P1 moved 1 m along x, its frame attached at the hinge node, which is then 1 m from
    the frame origin: the velocity map depends on the swing angle and the body carries
    modes. Joint and absolute coordinates converge to one swing (difference ~ h^2)."""
    interface = 'interface = ["start", "end"]'
    path = scenario_variant(tmp_path, "pendulum_free.toml",
                            ("start = [0.0, 0.0, 0.0]", "start = [1.0, 0.0, 0.0]"),
                            ("end = [2.0, 0.0, 0.0]", "end = [3.0, 0.0, 0.0]"),
                            ("position = [2.0, 0.0, 0.0]", "position = [3.0, 0.0, 0.0]"),
                            ("at = [0.0, 0.0, 0.0]", "at = [1.0, 0.0, 0.0]"),
                            ("at = [2.0, 0.0, 0.0]", "at = [3.0, 0.0, 0.0]"),
                            (interface, interface + '\nframe = "start"'),
                            ("end_time = 3.0", "end_time = 0.5"))
    scene = load_scene(path)
    plant = build_plant(with_solver(scene, coordinates="joint"))
    assert plant.integrated.n == plant.system.n - 5 and plant.integrated._G is None
    d = differences(with_solver(scene, newton_tol=1e-13), [1e-3, 5e-4], ["tip_x", "tip_y"])
    assert np.all(d[0] / d[1] > 3.5)
    assert d[1].max() < 1e-6 * 2.0
