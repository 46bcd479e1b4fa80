"""The pendulum plant as an FMU, driven by fmpy, against the in-process solver."""

import multiprocessing
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.validation import validate_fmu

import fmu_cases

from conftest import SCENARIOS, scenario_variant
from flexfmu.scene import load_scene
from flexfmu.sim.plant import build_plant
from flexfmu.sim.run import make_integrator, simulate
from fmu_build.build import build_fmu

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    return str(build_fmu(SCENARIOS / "pendulum_free.toml",
                         tmp_path_factory.mktemp("fmu") / "pendulum.fmu"))


@pytest.fixture(scope="module")
def unzipped(fmu, tmp_path_factory):
    return extract(fmu, unzipdir=str(tmp_path_factory.mktemp("unzipped")))


def test_model_description(fmu):
    assert validate_fmu(fmu) == []
    md = read_model_description(fmu)
    cs = md.coSimulation
    assert not cs.needsExecutionTool and cs.canHandleVariableCommunicationStepSize
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    v = {x.name: x for x in md.modelVariables}
    assert v["motor_torque"].causality == "input" and v["motor_torque"].unit == "N.m"
    assert all(v[n].causality == "output" and v[n].unit == "m" for n in ("tip_x", "tip_y", "tip_z"))
    assert v["solver_step"].causality == "parameter" and v["solver_step"].unit == "s"
    assert all(x.description for x in md.modelVariables)
    assert md.defaultExperiment.stopTime == "3.0"
    with zipfile.ZipFile(fmu) as z:
        page = z.read("documentation/index.html").decode()
        names = z.namelist()
    assert "13.3" in page and "numpy" in page and "motor_torque" in page and "fmi2Discard" in page
    assert "resources/plant/pendulum.npz" in names and "resources/flexfmu/fe/beam.py" in names


def fresh(case, *args):
    """Run fmu_cases.<case>(*args) in a new process: one pythonfmu instance per process."""
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        return pool.apply(getattr(fmu_cases, case), args)


def test_closed_pid_loop_matches_the_in_process_solver(unzipped):
    t, y = map(np.array, fresh("closed_loop", unzipped, 10.0))
    ref = simulate(load_scene(SCENARIOS / "pendulum_pid.toml"))
    assert np.array_equal(ref.t, t)
    assert np.abs(y - ref.values["tip_y"]).max() < 1e-9
    assert abs(y[-1] - 0.05) < 1e-6


def test_open_loop_through_simulate_fmu(unzipped):
    """P2's torque as an input table: against the plant driven in-process with the same
    zero-order hold (the value at the start of each communication step; fmpy also sets
    it during initialization, so the initial accelerations include it)."""
    h, end = 1e-3, 1.0
    t, y = map(np.array, fresh("open_loop_table", unzipped, end, h))
    plant = build_plant(load_scene(SCENARIOS / "pendulum_free.toml"))
    plant.inputs["motor_torque"] = 1000.0
    integ = make_integrator(plant)
    ref = []
    for tk in t:
        s = integ.state
        ref.append(plant.measure(s.q, s.w, integ.inputs, tk)["tip_y"])
        integ.inputs["motor_torque"] = 1000 + 300 * np.sin(3 * tk)
        integ.advance_to(tk + h)
    assert np.allclose(t, np.arange(1001) * h)
    assert np.abs(y - np.array(ref)).max() < 1e-9
    assert y.max() > 0.1                                  # the torque does lift it


def test_state_get_set_and_serialize_are_bit_identical(unzipped):
    first, again, restored = fresh("state_round_trip", unzipped)
    assert first == again == restored and len(first) == 50


def test_bad_inputs_are_discarded_with_a_reason(unzipped):
    good, statuses, after, recovered, extreme, final = fresh("bad_inputs", unzipped)
    assert statuses == [2, 2, 2]                           # fmi2Discard: NaN input, h = 0, h < 0
    assert after == good and recovered != good             # outputs kept, then it goes on
    assert extreme == 2 and all(np.isfinite(final))        # 1e6 N m: discard, never NaN


def test_communication_step_sizes_converge(unzipped):
    tips = np.array([fresh("communication_step", unzipped, h, 0.5) for h in (5e-4, 1e-3, 1e-2)])
    assert np.abs(tips - tips[1]).max() < 1e-5
    assert abs(tips[1][1]) > 0.1                           # it has swung


def test_reset_starts_over(unzipped):
    first, second = fresh("reset", unzipped)
    assert first == second


def test_example_script(fmu, tmp_path):
    out = tmp_path / "tip.png"
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / "pid_with_fmpy.py"), fmu,
                           "--end", "0.2", "--out", str(out)], capture_output=True, text=True,
                          check=True)
    assert "tip_y(0.2 s)" in proc.stdout and out.stat().st_size > 10_000


def test_build_errors(tmp_path, capsys):
    from fmu_build.__main__ import main
    assert main([str(SCENARIOS / "pendulum_free.toml"), "-o", str(tmp_path / "x.zip")]) == 2
    assert "must end in .fmu" in capsys.readouterr().err
    bad = scenario_variant(tmp_path, "pendulum_free.toml", ("elements = 20", "elements = 0"))
    assert main([str(bad), "-o", str(tmp_path / "x.fmu")]) == 2
