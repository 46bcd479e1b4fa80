"""Numerical stability: long runs, large steps, extreme loads."""

import csv
from dataclasses import replace

import numpy as np
import pytest

from flexfmu.cli import main
from flexfmu.integrate.generalized_alpha import GeneralizedAlpha
from flexfmu.scene import load_scene
from flexfmu.sim.plant import build_plant
from flexfmu.sim.run import SimulationFailed, simulate
from flexfmu.sim.watch import DeformationWarning

from conftest import EXTREME_TORQUE, SCENARIOS
from conftest import scenario_variant as variant


def test_100_seconds_of_damped_free_swing_stay_bounded(tmp_path):
    """100 s at h = 10 ms. The tip stays on its 2 m circle to the beam's axial stretch under
    the tip's weight and centrifugal pull (F L / EA with EA = 2.07e8 N: seen 1.6e-5 m at
    most; the bound is 3 times that), never rises above its start and keeps the joint to
    round-off."""
    path = variant(tmp_path, "pendulum_free.toml", ("end_time = 3.0", "end_time = 100.0"),
                   ("step = 1e-3", "step = 1e-2"), ("interval = 1e-3", "interval = 1e-1"))
    scene = load_scene(path)
    plant = build_plant(scene)
    r = simulate(scene, plant=plant)
    radius = np.hypot(r.values["tip_x"], r.values["tip_y"])
    assert np.all(np.isfinite(radius))
    assert np.abs(radius - 2.0).max() < 5e-5
    assert r.values["tip_y"].max() < 1e-3                 # never above the start height
    assert r.max_constraint_residual < 1e-11              # seen 1.3e-13


def test_step_ten_times_the_highest_mode_period(tmp_path):
    """Stable at 10 periods of the highest retained mode, and still second order there."""
    scene = load_scene(SCENARIOS / "pendulum_free.toml")
    plant = build_plant(scene)
    fine = simulate(scene, plant=plant)                   # h = 1 ms
    h = 10.0 / plant.system.bodies[0].natural_modes()[0].max()
    errors = []
    for step in (h, h / 2):
        coarse = simulate(replace(scene, solver=replace(scene.solver, step=step),
                                  output=replace(scene.output, interval=step)), plant=plant)
        assert np.all(np.isfinite(coarse.values["tip_y"]))
        errors.append(np.abs(coarse.values["tip_y"]
                             - np.interp(coarse.t, fine.t, fine.values["tip_y"])).max())
    assert h > 1e-2 and errors[0] < 0.01                  # seen: 6.0e-4 m over the 3 s swing
    assert errors[0] / errors[1] == pytest.approx(4.0, abs=1.0)


def test_extreme_torque_stops_with_a_clear_error_not_nan(tmp_path):
    path = variant(tmp_path, "pendulum_torque.toml", EXTREME_TORQUE)
    with pytest.warns(DeformationWarning, match="pendulum"):
        with pytest.raises(SimulationFailed, match="did not converge|non-finite") as info:
            simulate(load_scene(path))
    partial = info.value.partial
    assert partial.t.size >= 2
    assert all(np.all(np.isfinite(v)) for v in partial.values.values())


def test_a_fixed_step_too_long_for_a_stiff_chain_goes_on_in_halves_and_says_so(tmp_path):
    """P2's beam as eight welded segments of two elements each, ten times lighter: a
    1 ms step is too long for their stiffest motion, and Newton is thrown off in the first
    step. The step goes on as halves where it fails, in the kernel and the Python path
    alike (one step each; on the first steps the kernel's block LDL^T meets a pivot that
    is not positive, and it factors those matrices whole by LU, as Python does); the run warns
    with the count, and the tip is that of 0.1 ms steps (seen 1.4e-7 m; as with
    error-controlled steps, [solver] tolerance). Where even h / 64 fails, the error says
    what may pass."""
    from benchmarks.frames import segmented
    from flexfmu.sim.run import StepWarning
    path = tmp_path / "light_chain.toml"
    path.write_text(segmented(8, attached=False).replace("density = 7700.0", "density = 770.0")
                    .replace("end_time = 5.0", "end_time = 0.2"))
    scene = load_scene(path)
    runs = {}
    for kernel in ("native", "python"):
        with pytest.warns(StepWarning, match=r"1 fixed step\(s\) of 0\.001 s failed in "
                          r"Newton and went on as halves \(down to 1\.56e-05 s where "
                          r"needed\)") as seen:
            runs[kernel] = simulate(replace(scene, solver=replace(scene.solver, kernel=kernel)))
        assert len(seen) == 1
    short = simulate(replace(scene, solver=replace(scene.solver, step=1e-4)))
    controlled = simulate(replace(scene, solver=replace(scene.solver, tolerance=1e-4)))
    for run in (runs["native"], runs["python"], controlled):
        assert np.abs(run.values["tip_y"] - short.values["tip_y"]).max() < 1e-6
    hopeless = replace(scene, loads=tuple(replace(load, signal=replace(load.signal, offset=1e9))
                                          for load in scene.loads))
    with pytest.raises(SimulationFailed, match=r"; with fixed steps of 0\.001 s: a shorter "
                       r"\[solver\] step, or error-controlled steps \(\[solver\] "
                       r"tolerance\), may pass"):
        simulate(hopeless)


def test_a_large_elastic_twist_is_reported_though_nothing_deflects(tmp_path):
    """B with a 2 kN m torque about the beam axis at midspan: the section twists by about
    T L / (4 G J) = 0.4 rad with no deflection at all; the rotation check reports it."""
    path = variant(tmp_path, "beam_static.toml",
                   ('type = "force"', 'type = "torque"'),
                   ("direction = [0.0, 1.0, 0.0]", "direction = [1.0, 0.0, 0.0]"),
                   ('signal = { type = "step", value = -100.0 }', 'signal = { type = "step", value = 2000.0 }'),
                   ("end_time = 1.0", "end_time = 0.02"))
    with pytest.warns(DeformationWarning, match="elastic nodal rotation .* exceeds 0.2 rad") as seen:
        simulate(load_scene(path))
    assert not any("deflection" in str(w.message) for w in seen)


def test_failed_run_keeps_its_samples(tmp_path, capsys):
    path = variant(tmp_path, "pendulum_torque.toml", EXTREME_TORQUE)
    with pytest.warns(DeformationWarning):
        assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 1
    assert "samples so far" in capsys.readouterr().err
    rows = list(csv.reader((tmp_path / "out" / "pendulum_torque.csv").open()))
    assert rows[0][0] == "t" and len(rows) >= 3 and rows[-1][0].startswith("# partial: ")


def test_undamped_swing_keeps_its_energy_for_30_s(tmp_path):
    """No structural damping, rho_inf = 0.8, h = 5 ms: the swing's energy stays (the
    numerical dissipation acts on the stiff modes only; seen 0.018 J of the 1132 J swing
    scale at most, sampled every 0.1 s) and the constraints hold. With rho_inf = 1 this run
    breaks down after 8 to 15 s (benchmarks/stability.py)."""
    path = variant(tmp_path, "pendulum_free.toml",
                   ("damping = { beta = 1e-3 }", "damping = { beta = 0.0 }"))
    plant = build_plant(load_scene(path))
    integ = GeneralizedAlpha(plant.system, plant.q0, plant.w0, step=5e-3, rho_inf=0.8,
                             inputs=plant.inputs)
    e0 = plant.system.energy(plant.q0, plant.w0)["total"]
    worst = 0.0
    for k in range(1, 301):
        integ.advance_to(0.1 * k)
        s = integ.state
        worst = max(worst, abs(plant.system.energy(s.q, s.w)["total"] - e0))
    phi, _ = plant.system.constraints(integ.state.q, t=30.0, inputs=plant.inputs)
    scale = 50 * 9.81 * 2 + 15.4 * 9.81                   # J: m g L of tip and beam
    assert worst < 5e-5 * scale
    assert np.abs(phi).max() < 1e-9
