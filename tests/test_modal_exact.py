"""Exact modal integration of structures fixed to ground against the general path."""

from dataclasses import replace

import numpy as np
import pytest

from conftest import SCENARIOS
from flexfmu.errors import InputError
from flexfmu.integrate.modal_exact import ModalExact, eligible
from flexfmu.scene import load_scene
from flexfmu.sim.plant import build_plant
from flexfmu.sim.run import simulate
from reference import beam_centre_step


def with_method(scene, method, end, **solver):
    return replace(scene, solver=replace(scene.solver, method=method, **solver),
                   output=replace(scene.output, end_time=end))


@pytest.mark.parametrize("name", ["beam_static.toml", "beam_harmonic.toml", "plate_gravity.toml",
                                  "plate_gravity_harmonic.toml"])
def test_agrees_with_the_converged_general_path(name):
    """Against the coordinate-partitioned ODE path at rtol 1e-12 (time-discretization
    error far below the tolerance), the same plant: to 1e-6 of the peak."""
    scene = load_scene(SCENARIOS / name)
    plant = build_plant(scene)
    end = 0.05 if "beam" in name else 0.01
    exact = simulate(with_method(scene, "modal_exact", end), plant=plant)
    general = simulate(with_method(scene, "DOP853", end, rtol=1e-12, atol=1e-16), plant=plant)
    for key, ref in general.values.items():
        assert np.abs(exact.values[key] - ref).max() < 1e-6 * np.abs(ref).max(), key


def test_b1_against_the_exact_series():
    scene = load_scene(SCENARIOS / "beam_static.toml")
    r = simulate(with_method(scene, "modal_exact", 1.0))
    ref = beam_centre_step(r.t)
    assert np.abs(r.values["uy_center"] - ref).max() < 1e-3 * np.abs(ref).max()


def test_delayed_step_and_state_round_trip(tmp_path):
    text = (SCENARIOS / "beam_static.toml").read_text().replace(
        'signal = { type = "step", value = -100.0 }', 'signal = { type = "step", value = -100.0, t0 = 0.0125 }')
    path = tmp_path / "b.toml"
    path.write_text(text)
    scene = load_scene(path)
    plant = build_plant(scene)
    exact = simulate(with_method(scene, "modal_exact", 0.05), plant=plant)
    general = simulate(with_method(scene, "DOP853", 0.05, rtol=1e-12, atol=1e-16), plant=plant)
    assert np.all(exact.values["uy_center"][exact.t < 0.0125] == 0.0)
    # 1e-5 here: the ODE reference has to step across the load's discontinuity
    assert np.abs(exact.values["uy_center"] - general.values["uy_center"]).max() < \
        1e-5 * np.abs(general.values["uy_center"]).max()
    integ = ModalExact(plant.system, plant.q0, plant.w0)
    integ.advance_to(0.02)
    saved = integ.get_state()
    integ.advance_to(0.04)
    first = integ.get_state()
    integ.set_state(saved)
    integ.advance_to(0.04)
    assert np.array_equal(first.x, integ.get_state().x)


def test_refuses_systems_it_does_not_solve_exactly():
    plant = build_plant(load_scene(SCENARIOS / "pendulum_free.toml"))
    assert "fixed to ground" in eligible(plant.system)
    with pytest.raises(InputError, match="does not apply"):
        ModalExact(plant.system, plant.q0, plant.w0)
