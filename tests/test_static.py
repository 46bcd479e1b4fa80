"""Static equilibrium solver against analytic statics and the PID steady state."""

import numpy as np
import pytest

from flexfmu.errors import SolverError
from flexfmu.fe import node_at, solve_static
from flexfmu.integrate.static import static_equilibrium
from flexfmu.scene import load_scene
from flexfmu.sim.plant import build_plant
from flexfmu.sim.run import simulate

from conftest import SCENARIOS, scenario_variant


def test_beam_static_deflection_from_the_modal_model():
    """B1 load held: 10 modes give F L^3 / (48 EI) to the modal truncation (< 0.1 %)."""
    plant = build_plant(load_scene(SCENARIOS / "beam_static.toml"))
    q, _ = static_equilibrium(plant.system, plant.q0, t=0.0)
    w = plant.measure(q, np.zeros(plant.system.n), {})["uy_center"]
    assert w == pytest.approx(-100 * 2.0**3 / (48 * 1725.0), rel=1e-3)


def test_static_torque_reproduces_the_pid_steady_state(tmp_path):
    """The torque the PID settles on, applied statically, holds the tip at 0.05 m."""
    tau = simulate(load_scene(SCENARIOS / "pendulum_pid.toml")).values["motor_torque"][-1]
    plant = build_plant(load_scene(SCENARIOS / "pendulum_free.toml"))
    q, lam = static_equilibrium(plant.system, plant.q0, inputs={"motor_torque": tau})
    assert plant.measure(q, np.zeros(plant.system.n), {"motor_torque": tau})["tip_y"] == \
        pytest.approx(0.05, abs=1e-6)
    assert np.abs(plant.system.constraints(q)[0]).max() < 1e-10


def test_no_equilibrium_is_reported():
    plant = build_plant(load_scene(SCENARIOS / "pendulum_free.toml"))
    with pytest.raises(SolverError, match="static equilibrium"):
        static_equilibrium(plant.system, plant.q0, inputs={"motor_torque": 5e4})


def test_static_initial_state(tmp_path):
    """S1 started from static equilibrium under gravity stays there (seen to 4e-20 m). The
    start is the full FE model's static deflection to the 40 modes' truncation (seen
    -1.3e-4 of it), which is Timoshenko's 0.00126 q a^4 / D = -5.02e-5 m to the mesh."""
    path = scenario_variant(tmp_path, "plate_gravity.toml",
                            ("rho_inf = 1.0", 'rho_inf = 1.0\ninitial_state = "static"'),
                            ("end_time = 0.1", "end_time = 0.01"))
    scene = load_scene(path)
    r = simulate(scene)
    uz = r.values["uz_center"]
    model = scene.bodies["plate"].model
    gravity = np.zeros(model.n_dof)
    gravity[model.dof_table[:, 2]] = -9.81
    full = solve_static(model, model.mass @ gravity)[model.dof_table[node_at(model, [0.5, 0.5, 0.0]), 2]]
    assert uz[0] == pytest.approx(full, rel=5e-4)
    assert uz[0] == pytest.approx(0.00126 * -7700 * 0.01 * 9.81 / 18956.0, rel=0.01)
    assert np.abs(uz - uz[0]).max() < 1e-9 * abs(uz[0])
