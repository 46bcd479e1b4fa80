"""The coordinate-partitioned ODE path (scipy solvers) against generalized-alpha and an
independently integrated rigid pendulum."""

from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flexfmu.errors import InputError
from flexfmu.integrate.generalized_alpha import GeneralizedAlpha
from flexfmu.integrate.partitioned import PartitionedODE
from flexfmu.mbs.body import BodyModel
from flexfmu.mbs.joints import Joint, JointKind
from flexfmu.mbs.markers import Marker
from flexfmu.mbs.system import System
from flexfmu.scene import load_scene
from flexfmu.sim.plant import build_plant
from flexfmu.sim.run import simulate

from conftest import SCENARIOS, scenario_variant


def rigid_pendulum():
    body = BodyModel.rigid("bob", 2.0, np.diag([0.1, 0.2, 0.3]))
    system = System([body], [Marker(-1, np.zeros(3), np.eye(3)),
                             Marker(0, np.array([-1.0, 0, 0]), np.eye(3))],
                    [Joint("pin", JointKind.REVOLUTE, 0, 1)], gravity=np.array([0, -9.81, 0]))
    return system, system.initial_configuration([[1.0, 0, 0]])


@pytest.mark.parametrize("method", ["RK45", "DOP853", "Radau", "BDF", "LSODA"])
def test_every_method_on_a_rigid_pendulum(method):
    system, q0 = rigid_pendulum()
    ode = PartitionedODE(system, q0, np.zeros(6), method=method, rtol=1e-10, atol=1e-12)
    ode.advance_to(0.6)
    theta = np.arctan2(ode.q.r[0][1], ode.q.r[0][0])
    ref = solve_ivp(lambda t, y: [y[1], -2.0 * 9.81 * np.cos(y[0]) / (0.3 + 2.0)], [0, 0.6],
                    [0, 0], rtol=1e-12, atol=1e-12).y[0, -1]
    assert theta == pytest.approx(ref, abs=2e-7)
    assert ode.max_drift < 1e-10 and ode.n_rebase >= 1     # the swing passes the re-base angle


@pytest.fixture(scope="module")
def pendulum_by_generalized_alpha():
    """P1's plant and generalized-alpha's state at 0.05 and 0.1 s (h = 2.5e-5 s, rho_inf = 1;
    second order: its tip parts from DOP853's by 1.2e-10, 3.1e-11, 7.6e-12 m at 0.05 s
    for h = 1e-4, 5e-5, 2.5e-5 s)."""
    plant = build_plant(load_scene(SCENARIOS / "pendulum_free.toml"))
    ga = GeneralizedAlpha(plant.system, plant.q0, plant.w0, step=2.5e-5, rho_inf=1.0,
                          inputs=plant.inputs)
    states = {}
    for t in (0.05, 0.1):
        ga.advance_to(t)
        states[t] = ga.get_state()
    return plant, states


@pytest.mark.parametrize("method", ["RK45", "DOP853", "Radau", "BDF", "LSODA"])
def test_partitioned_path_agrees_with_generalized_alpha(method, pendulum_by_generalized_alpha):
    """The paper's coordinate partitioning (independent coordinates by QR of Phi_q,
    dependent ones by Newton on Phi = 0, scipy's integrator on the rest) against the
    index-3 DAE by generalized-alpha: two independent formulations of P1's first 0.1 s.
    Seen 8e-12 m for every method at rtol 1e-9, which is the time error of the reference;
    the bound is 4 times that."""
    plant, states = pendulum_by_generalized_alpha
    ode = PartitionedODE(plant.system, plant.q0, plant.w0, method=method, rtol=1e-9,
                         atol=1e-11, inputs=plant.inputs)
    for t, ga in states.items():
        ode.advance_to(t)
        tip_ga = plant.measure(ga.q, ga.w, plant.inputs)
        tip_ode = plant.measure(ode.q, ode.w, plant.inputs)
        assert max(abs(tip_ga[k] - tip_ode[k]) for k in ("tip_x", "tip_y")) < 3e-11
        assert np.abs(np.concatenate(ga.q.a) - np.concatenate(ode.q.a)).max() < 1e-9
    assert ode.max_drift < 1e-10


def test_scene_with_an_ode_method(tmp_path):
    """B1 for 0.2 s by DOP853 from its scenario file, against exact modal integration of
    the same model (exact in time): they agree to the ODE tolerance (1e-9 of the 0.0193 m
    peak asked; the bound is 1e-7 of it)."""
    path = scenario_variant(tmp_path, "beam_static.toml",
                            ("step = 1e-4                       # s\nrho_inf = 1.0",
                             'method = "DOP853"\nrtol = 1e-9\natol = 1e-12'),
                            ("end_time = 1.0", "end_time = 0.2"))
    scene = load_scene(path)
    assert scene.solver.method == "DOP853"
    ode = simulate(scene)
    exact = simulate(replace(scene, solver=replace(scene.solver, method="modal_exact")))
    assert np.array_equal(ode.t, exact.t)
    assert np.abs(ode.values["uy_center"] - exact.values["uy_center"]).max() < 1e-7 * 0.0193


def test_unknown_method():
    system, q0 = rigid_pendulum()
    with pytest.raises(InputError, match="method"):
        PartitionedODE(system, q0, np.zeros(6), method="Euler")
