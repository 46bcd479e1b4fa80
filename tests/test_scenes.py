"""The reference scenes of SCENES.md against exact and independent solutions."""

import csv
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from flexfmu.cli import main
from flexfmu.errors import InputError
from flexfmu.fe import node_at, solve_static
from flexfmu.scene import load_scene
from flexfmu.sim.plant import build_plant
from flexfmu.sim.run import simulate
from conftest import SCENARIOS, scenario_variant
from reference import beam_centre_harmonic, beam_centre_step, plate_full_newmark


def scene_variant(tmp_path, name, *replacements):
    return load_scene(scenario_variant(tmp_path, name, *replacements))


def peak_error(y, ref):
    return np.abs(y - ref).max() / np.abs(ref).max()


@pytest.mark.parametrize("name, exact, bound", [("beam_static.toml", beam_centre_step, 1e-3),
                                                ("beam_harmonic.toml", beam_centre_harmonic, 5e-4)])
def test_beam_against_exact_series(name, exact, bound):
    """The exact Euler-Bernoulli modal series (301 terms, tests/reference.py): the 10-mode,
    20-element model is off by the modes it leaves out and its element error (seen 5.5e-4
    and 3.6e-4 of the peak); the bounds sit just above."""
    r = simulate(load_scene(SCENARIOS / name))
    assert peak_error(r.values["uy_center"], exact(r.t)) < bound
    if name == "beam_static.toml":     # oscillates between 0 and twice F L^3 / (48 EI)
        assert r.values["uy_center"].min() == pytest.approx(2 * -9.662e-3, rel=0.01)


def test_beam_converges_with_modes_and_elements(tmp_path):
    errs = []
    for elements, count in ((4, 2), (8, 4), (20, 10)):
        scene = scene_variant(tmp_path, "beam_static.toml", ("elements = 20", f"elements = {elements}"),
                              ("count = 10", f"count = {count}"), ("end_time = 1.0", "end_time = 0.3"))
        r = simulate(scene)
        errs.append(peak_error(r.values["uy_center"], beam_centre_step(r.t)))
    assert errs[0] > errs[1] > errs[2]


@pytest.mark.parametrize("name, load, bound", [
    ("plate_gravity.toml", None, 5e-4),
    ("plate_gravity_harmonic.toml", lambda t: -100.0 * np.sin(300.0 * t), 5e-3)])
def test_plate_against_full_fe_integration(name, load, bound):
    """The 40-mode reduction against the full FE model under the same average-acceleration
    time integration (h = 1e-4 s): the reference is exact in space, not in time, so the
    plant runs generalized-alpha with rho_inf = 1 (that same scheme), not modal_exact. What
    is left is the modal truncation: seen 3.5e-4 (S1) and 3.9e-3 of the peak (S2, whose
    300 rad/s point load excites modes above the 40 retained); the bounds sit just above."""
    scene = load_scene(SCENARIOS / name)
    scene = replace(scene, solver=replace(scene.solver, method="generalized_alpha"))
    r = simulate(scene)
    ref = plate_full_newmark(scene.bodies["plate"].model, load)
    assert peak_error(r.values["uz_center"], ref) < bound


def test_plate_static_part_against_analytic():
    model = load_scene(SCENARIOS / "plate_gravity.toml").bodies["plate"].model
    uz = np.zeros(model.n_dof)
    uz[model.dof_table[:, 2]] = -9.81
    u = solve_static(model, model.mass @ uz)
    w = u[model.dof_table[node_at(model, [0.5, 0.5, 0.0]), 2]]
    D = 207e9 * 0.01**3 / (12 * (1 - 0.3**2))
    q = -7700 * 0.01 * 9.81
    assert w == pytest.approx(0.00126 * q / D, rel=0.01)


def test_free_pendulum_conserves_energy_without_damping(tmp_path):
    scene = scene_variant(tmp_path, "pendulum_free.toml",
                          ("damping = { beta = 1e-3 }", "damping = { beta = 0.0 }"),
                          ("rho_inf = 0.8", "rho_inf = 1.0"))
    text = Path(scene.file).read_text() + '''
[[sensors]]
name = "energy"
type = "energy"
[[sensors]]
name = "gravity"
type = "energy"
component = "gravity"
'''
    Path(scene.file).write_text(text)
    r = simulate(load_scene(scene.file))
    scale = np.abs(r.values["gravity"]).max()
    assert np.abs(r.values["energy"] - r.values["energy"][0]).max() / scale < 1e-5
    assert r.values["tip_y"].min() < -1.9        # it does swing through the bottom


def test_torque_driven_swing_range():
    """SCENES.md P2: it swings between about -51 and +11 degrees."""
    r = simulate(load_scene(SCENARIOS / "pendulum_torque.toml"))
    angle = np.degrees(r.values["motor_angle"])
    assert angle.min() == pytest.approx(-51.0, abs=1.5)
    assert angle.max() == pytest.approx(11.0, abs=1.5)


def tip_deviation(a, b) -> float:
    return max(float(np.abs(a.values[k] - b.values[k]).max()) for k in ("tip_x", "tip_y"))


def test_torque_driven_tip_against_a_substructured_beam(tmp_path):
    """P2's tip against an independent model of the same beam: five flexible segments
    welded end to end (benchmarks/frames.py), each deforming five times less about its own
    frame, so the terms linear FFRF leaves out (second order in the deformation) shrink:
    the chain converges (4 against 5 segments: seen 1.4e-6 m) to the geometrically
    nonlinear swing. The one-body model is off by its second-order terms (seen 4.6e-5 m);
    the bound 1e-4 m is one a rigid beam fails (seen 4.7e-4 m), so the test sees the
    flexibility that the swing range cannot."""
    from benchmarks.frames import segmented
    runs = {}
    for n in (4, 5):
        path = tmp_path / f"segments_{n}.toml"
        path.write_text(segmented(n, attached=False))
        runs[n] = simulate(load_scene(path))
    assert tip_deviation(runs[4], runs[5]) < 5e-6
    assert tip_deviation(simulate(load_scene(SCENARIOS / "pendulum_torque.toml")), runs[5]) < 1e-4
    rigid = scene_variant(tmp_path, "pendulum_torque.toml",
                          ("youngs_modulus = 207e9", "youngs_modulus = 207e15"))
    assert tip_deviation(simulate(rigid), runs[5]) > 1e-4


def test_pid_holds_the_tip_height():
    r = simulate(load_scene(SCENARIOS / "pendulum_pid.toml"))
    late = r.t >= 8.0
    assert np.abs(r.values["tip_y"][late] - 0.05).max() < 1e-6
    # steady torque = static moment of beam and tip mass at the held angle
    theta = np.arcsin(0.05 / 2.0)
    moment = (7700 * 1e-3 * 2.0 * 9.81 * 1.0 + 50 * 9.81 * 2.0) * np.cos(theta)
    assert r.values["motor_torque"][-1] == pytest.approx(moment, rel=2e-3)
    assert r.values["tip_y"].min() < -0.05       # the initial drop before the loop catches it


def test_run_command_writes_the_csv_contract(tmp_path):
    scene = scene_variant(tmp_path, "pendulum_torque.toml", ("end_time = 5.0", "end_time = 0.05"))
    assert main(["run", scene.file, "--out", str(tmp_path / "out"), "--plot"]) == 0
    rows = list(csv.reader((tmp_path / "out" / "pendulum_torque.csv").open()))
    assert rows[0] == ["t", "tip_x", "tip_y", "tip_z", "motor_angle"]
    t = np.array([float(r[0]) for r in rows[1:]])
    assert t[0] == 0.0 and np.allclose(np.diff(t), 1e-3) and len(t) == 51
    assert (tmp_path / "out" / "pendulum_torque_sensors.png").stat().st_size > 10_000
    assert (tmp_path / "out" / "pendulum_torque_path_tip_x.png").exists()


def test_simulate_uses_the_solver_of_the_scene_it_is_given():
    """A plant built once serves scenes that differ in solver settings only."""
    scene = load_scene(SCENARIOS / "beam_static.toml")
    scene = replace(scene, output=replace(scene.output, end_time=0.05),
                    solver=replace(scene.solver, method="generalized_alpha"))
    plant = build_plant(scene)
    fine = simulate(scene, plant=plant)
    coarse = simulate(replace(scene, solver=replace(scene.solver, step=1e-3)), plant=plant)
    assert np.abs(fine.values["uy_center"] - coarse.values["uy_center"]).max() > 1e-6


def test_frame_outside_the_interface_is_named(tmp_path):
    path = scenario_variant(tmp_path, "pendulum_free.toml",
                            ('interface = ["start", "end"]',
                             'interface = ["end"]\nframe = "start"'))
    with pytest.raises(InputError, match="frame.*must name one node of the interface"):
        load_scene(path)
