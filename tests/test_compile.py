"""The compile step: each shortcut against the general path on the same scene."""

from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

from flexfmu.integrate.generalized_alpha import GeneralizedAlpha
from flexfmu.integrate.modal_exact import ModalExact
from flexfmu.mbs.body import BodyModel
from flexfmu.modal.invariants import inertia_invariants
from flexfmu.modal.lumped import lump_point_mass
from flexfmu.modal.reduced_body import Reduction, reduce
from flexfmu.scene import load_scene
from flexfmu.scene.dynamics import SensorSpec
from flexfmu.sim.plant import build_plant
from flexfmu.sim.run import make_integrator, simulate
from conftest import SCENARIOS, scenario_variant

TIP_MASS, TIP_INERTIA = 50.0, 0.05 * np.eye(3)


def with_point_mass(model, node):
    """The FE model with the tip mass on ``node``'s six DOFs, as an independent route."""
    extra = np.zeros(model.n_dof)
    rows = model.dof_table[node]
    extra[rows[:3]] = TIP_MASS
    mass = model.mass + sp.csr_matrix(sp.diags(extra))
    mass = mass.tolil()
    mass[np.ix_(rows[3:], rows[3:])] = mass[np.ix_(rows[3:], rows[3:])].toarray() + TIP_INERTIA
    return replace(model, mass=mass.tocsr())


def dof_shapes(model, body):
    """The reduced body's modes as FE DOF vectors (n, m)."""
    out = np.zeros((model.n_dof, body.n_modes))
    table = model.dof_table
    out[table[:, :3].ravel()] = body.modes_t.reshape(-1, body.n_modes)
    out[table[:, 3:].ravel()] = body.modes_r.reshape(-1, body.n_modes)
    return out


@pytest.fixture(scope="module")
def beam():
    return load_scene(SCENARIOS / "pendulum_free.toml").bodies["pendulum"].model


def test_lumped_body_with_every_mode_has_the_frequencies_of_the_fe_model_with_the_mass(beam):
    tip = beam.n_nodes - 1
    full = reduce(beam, Reduction(interface=(0, tip), n_modes=beam.n_dof - 12))
    assert full.n_modes == beam.n_dof - 6
    lumped = lump_point_mass(full, tip, TIP_MASS, TIP_INERTIA)
    model = with_point_mass(beam, tip)
    exact = np.sqrt(sla.eigh(model.stiffness.toarray(), model.mass.toarray(),
                             eigvals_only=True)[6:]) / (2 * np.pi)
    # free-floating: the frame's motion couples in through the lumped mass
    assert np.allclose(BodyModel.flexible(lumped).natural_modes()[0], exact, rtol=1e-8)
    # the new coordinates are orthonormal in the new mass and diagonalise K
    shapes = dof_shapes(beam, lumped)
    assert np.allclose(shapes.T @ model.mass @ shapes, np.eye(lumped.n_modes), atol=1e-9)
    assert np.allclose(shapes.T @ model.stiffness @ shapes, np.diag(lumped.stiffness),
                       rtol=1e-9, atol=1e-9 * lumped.stiffness.max())


def test_lumped_invariants_are_those_of_the_fe_model_with_the_mass(beam):
    tip = beam.n_nodes - 1
    body = reduce(beam, Reduction(interface=(0, tip), n_modes=4))
    lumped = lump_point_mass(body, tip, TIP_MASS, TIP_INERTIA)
    direct = inertia_invariants(with_point_mass(beam, tip), dof_shapes(beam, lumped))
    for name in ("mass", "first_moment", "translation_rotation", "inertia", "translation_coupling",
                 "rotation_coupling", "first_moment_q", "inertia_q", "inertia_qq",
                 "rotation_coupling_q"):
        got, want = getattr(lumped.invariants, name), getattr(direct, name)
        assert np.allclose(got, want, rtol=1e-10, atol=1e-10 * np.abs(want).max()), name
    assert lumped.invariants.mass == pytest.approx(7700 * 2 * 0.1 * 0.01 + TIP_MASS, rel=1e-12)
    assert lumped.invariants.first_moment[0] == pytest.approx(15.4 * 1.0 + TIP_MASS * 2.0, rel=1e-12)


def test_welded_tip_mass_is_lumped_and_agrees_with_the_weld_constraint():
    scene = load_scene(SCENARIOS / "pendulum_free.toml")
    scene = replace(scene, output=replace(scene.output, end_time=0.5, interval=0.01),
                    solver=replace(scene.solver, step=2.5e-4))
    lumped = build_plant(scene)
    welded = build_plant(replace(scene, solver=replace(scene.solver, shortcuts=False)))
    assert len(lumped.shortcuts) == 1 and "tip_mass" in lumped.shortcuts[0]
    assert (welded.system.n - lumped.system.n, welded.system.n_constraints
            - lumped.system.n_constraints) == (6, 6)
    a, b = simulate(scene, plant=lumped), simulate(scene, plant=welded)
    # the one modelling difference is the lumped inertia's orientation; seen: 6.5e-8 m
    for k in ("tip_x", "tip_y"):
        assert np.abs(a.values[k] - b.values[k]).max() < 1e-6 * 2.0, k


@pytest.mark.parametrize("edit", [
    # a sensor off the node: the rigid body's own extent matters
    ('body = "tip_mass"\nat = [2.0, 0.0, 0.0]\ncomponent = "x"',
     'body = "tip_mass"\nat = [2.0, 0.05, 0.0]\ncomponent = "x"'),
    # the rigid body's centre of mass off the node
    ("position = [2.0, 0.0, 0.0]", "position = [2.0, 0.0, 0.01]"),
])
def test_rigid_body_that_is_more_than_a_point_on_the_node_stays_welded(tmp_path, edit):
    plant = build_plant(load_scene(scenario_variant(tmp_path, "pendulum_free.toml", edit)))
    assert plant.shortcuts == () and len(plant.system.bodies) == 2


def test_weld_with_a_reaction_sensor_stays():
    scene = load_scene(SCENARIOS / "pendulum_free.toml")
    scene = replace(scene, sensors=scene.sensors + (
        SensorSpec("weld_force", "reaction", joint="tip_weld", component="y"),))
    plant = build_plant(scene)
    assert plant.shortcuts == () and "weld_force" in plant.sensors


def test_auto_method_integrates_linear_structures_exactly():
    beam = build_plant(load_scene(SCENARIOS / "beam_static.toml"))
    pendulum = build_plant(load_scene(SCENARIOS / "pendulum_free.toml"))
    assert beam.scene.solver.method == pendulum.scene.solver.method == "auto"
    assert isinstance(make_integrator(beam), ModalExact)
    assert isinstance(make_integrator(pendulum), GeneralizedAlpha)


def test_damping_ratios_of_the_lumped_body_are_those_of_beta_k():
    """D = beta K stays stiffness-proportional on the free-floating body, so each natural
    mode's ratio is beta omega / 2, whatever the lumping did to the modal basis."""
    body = build_plant(load_scene(SCENARIOS / "pendulum_free.toml")).system.bodies[0]
    f, zeta = body.natural_modes()
    assert np.allclose(zeta, 1e-3 * 2 * np.pi * f / 2, rtol=1e-9)
