"""The coordinate-partitioned ODE path (scipy solvers) against generalized-alpha and an
independently integrated rigid pendulum."""

from pathlib import Path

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

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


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


def test_partitioned_path_agrees_with_generalized_alpha():
    plant = build_plant(load_scene(SCENARIOS / "pendulum_free.toml"))
    ga = GeneralizedAlpha(plant.system, plant.q0, plant.w0, step=1e-4, rho_inf=1.0,
                          inputs=plant.inputs)
    ode = PartitionedODE(plant.system, plant.q0, plant.w0, method="DOP853", rtol=1e-9,
                         atol=1e-11, inputs=plant.inputs)
    for t in (0.05, 0.1):
        ga.advance_to(t)
        ode.advance_to(t)
        tip_ga = plant.measure(ga.state.q, ga.state.w, plant.inputs)
        tip_ode = plant.measure(ode.q, ode.w, plant.inputs)
        assert max(abs(tip_ga[k] - tip_ode[k]) for k in ("tip_x", "tip_y")) < 1e-7
        assert np.abs(np.concatenate(ga.state.q.a) - np.concatenate(ode.q.a)).max() < 1e-6
    assert ode.max_drift < 1e-10


def test_scene_with_an_ode_method(tmp_path):
    text = (SCENARIOS / "beam_static.toml").read_text().replace(
        "step = 1e-4                       # s\nrho_inf = 1.0", 'method = "DOP853"\nrtol = 1e-9\natol = 1e-12'
    ).replace("end_time = 1.0", "end_time = 0.2")
    path = tmp_path / "beam.toml"
    path.write_text(text)
    ode = simulate(load_scene(path))
    ga = simulate(load_scene(SCENARIOS / "beam_static.toml"))
    n = ode.t.size
    assert np.abs(ode.values["uy_center"] - ga.values["uy_center"][:n]).max() < 2e-3 * 0.0193


def test_unknown_method():
    system, q0 = rigid_pendulum()
    with pytest.raises(InputError, match="method"):
        PartitionedODE(system, q0, np.zeros(6), method="Euler")
