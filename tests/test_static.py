"""Static equilibrium solver against analytic statics and the PID steady state."""

from pathlib import Path

import numpy as np
import pytest

from flexfmu.errors import SolverError
from flexfmu.integrate.static import static_equilibrium
from flexfmu.scene import load_scene
from flexfmu.sim.plant import build_plant
from flexfmu.sim.run import simulate

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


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
    """S1 started from static equilibrium under gravity stays there."""
    text = (SCENARIOS / "plate_gravity.toml").read_text().replace(
        "rho_inf = 1.0", 'rho_inf = 1.0\ninitial_state = "static"').replace("end_time = 0.1", "end_time = 0.01")
    path = tmp_path / "plate.toml"
    path.write_text(text)
    r = simulate(load_scene(path))
    uz = r.values["uz_center"]
    assert uz[0] < -4e-5 and np.abs(uz - uz[0]).max() < 1e-6 * abs(uz[0]) + 1e-12
