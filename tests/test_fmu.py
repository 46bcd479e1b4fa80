"""The pendulum plant as an FMU, driven by fmpy and by a C host, against the in-process
solver."""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

import fmpy
from conftest import SCENARIOS, scenario_variant
from flexfmu.scene import load_scene
from flexfmu.sim.plant import build_plant
from flexfmu.sim.run import make_integrator, simulate
from fmu_build.build import build_fmu

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))
from pid_with_fmpy import closed_loop  # noqa: E402


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    return str(build_fmu(SCENARIOS / "pendulum_free.toml",
                         tmp_path_factory.mktemp("fmu") / "pendulum.fmu"))


@pytest.fixture(scope="module")
def unzipped(fmu, tmp_path_factory):
    return extract(fmu, unzipdir=str(tmp_path_factory.mktemp("unzipped")))


@pytest.fixture(scope="module")
def pid_reference():
    return simulate(load_scene(SCENARIOS / "pendulum_pid.toml"))


def instance(unzipped, name="p"):
    md = read_model_description(unzipped)
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    return s, {v.name: v.valueReference for v in md.modelVariables}


def steps(s, vr, torque, n, h=1e-3, t0=0.0):
    out = []
    for k in range(n):
        s.setReal([vr["motor_torque"]], [torque])
        s.doStep(t0 + k * h, h)
        out.append(s.getReal([vr["tip_x"], vr["tip_y"]]))
    return out


def close(s):
    s.terminate()
    s.freeInstance()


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
    assert "9.25, 28.61" in page and "lumped into" in page
    assert "numpy" in page and "motor_torque" in page and "fmi2Discard" in page
    assert "resources/plant/pendulum.npz" in names and "resources/flexfmu/fe/beam.py" in names
    assert [n for n in names if n.startswith("binaries/")] == ["binaries/linux64/pendulum_free.so"]


def test_closed_pid_loop_matches_the_in_process_solver(fmu, pid_reference):
    t, y, tau = closed_loop(fmu, 10.0)                   # extracts a copy of its own
    assert np.array_equal(pid_reference.t, t)
    assert np.abs(y - pid_reference.values["tip_y"]).max() < 1e-9
    assert abs(y[-1] - 0.05) < 1e-6


def test_open_loop_through_simulate_fmu(unzipped):
    """P2's torque as an input table: against the plant driven in-process with the same
    zero-order hold (the value at the start of each communication step; fmpy also sets
    it during initialization, so the initial accelerations include it)."""
    h, end = 1e-3, 1.0
    times = np.arange(int(round(end / h)) + 1) * h
    signal = np.array(list(zip(times, 1000 + 300 * np.sin(3 * times))),
                      dtype=[("time", float), ("motor_torque", float)])
    res = simulate_fmu(unzipped, stop_time=end, step_size=h, output_interval=h, input=signal,
                       output=["tip_x", "tip_y"])
    plant = build_plant(load_scene(SCENARIOS / "pendulum_free.toml"))
    plant.inputs["motor_torque"] = 1000.0
    integ = make_integrator(plant)
    ref = []
    for t in times:
        s = integ.state
        ref.append(plant.measure(s.q, s.w, integ.inputs, t)["tip_y"])
        integ.inputs["motor_torque"] = 1000 + 300 * np.sin(3 * t)
        integ.advance_to(t + h)
    assert np.allclose(res["time"], times)
    assert np.abs(res["tip_y"] - np.array(ref)).max() < 1e-9
    assert res["tip_y"].max() > 0.1                      # the torque does lift it


def test_state_get_set_and_serialize_are_bit_identical(unzipped):
    s, vr = instance(unzipped)
    steps(s, vr, 800.0, 50)
    state = s.getFMUstate()
    first = steps(s, vr, 800.0, 50, t0=0.05)
    s.setFMUstate(state)
    again = steps(s, vr, 800.0, 50, t0=0.05)
    s.setFMUstate(s.deSerializeFMUstate(s.serializeFMUstate(state)))
    restored = steps(s, vr, 800.0, 50, t0=0.05)
    assert first == again == restored
    s.freeFMUstate(state)
    close(s)


def test_two_instances_are_independent(unzipped):
    a, vr = instance(unzipped, "a")
    b, _ = instance(unzipped, "b")
    ya, yb = [], []
    for k in range(100):
        ya += steps(a, vr, 1200.0, 1, t0=k * 1e-3)
        yb += steps(b, vr, -300.0, 1, t0=k * 1e-3)
    close(a)
    c, _ = instance(unzipped, "c")
    assert ya == steps(c, vr, 1200.0, 100) and ya != yb
    close(b)
    close(c)


def test_bad_inputs_are_discarded_with_a_reason(unzipped):
    s, vr = instance(unzipped)
    good = steps(s, vr, 0.0, 5)[-1]
    for torque, h in ((float("nan"), 1e-3), (0.0, 0.0), (0.0, -1e-3)):
        s.setReal([vr["motor_torque"]], [torque])
        with pytest.raises(FMICallException) as info:
            s.doStep(0.005, h)
        assert info.value.status == 2                    # fmi2Discard
    assert s.getReal([vr["tip_x"], vr["tip_y"]]) == good  # outputs kept ...
    assert steps(s, vr, 0.0, 1, t0=0.005)[-1] != good     # ... and it goes on
    state = s.getFMUstate()
    with pytest.raises(FMICallException) as info:
        steps(s, vr, 1e6, 50, t0=0.006)                  # beyond what the solver can follow
    assert info.value.status == 2
    assert np.all(np.isfinite(s.getReal([vr["tip_x"], vr["tip_y"], vr["tip_z"]])))
    with pytest.raises(FMICallException):                # not where the FMU is
        s.setReal([vr["motor_torque"]], [0.0])
        s.doStep(0.5, 1e-3)
    s.setFMUstate(state)                                 # a host retries from a saved state
    assert np.all(np.isfinite(steps(s, vr, 0.0, 3, t0=0.006)))
    s.freeFMUstate(state)
    close(s)


def test_communication_step_sizes_converge(unzipped):
    tips = []
    for h in (5e-4, 1e-3, 1e-2):
        s, vr = instance(unzipped, f"h{h}")
        tips.append(steps(s, vr, 0.0, int(round(0.5 / h)), h=h)[-1])
        close(s)
    tips = np.array(tips)
    assert np.abs(tips - tips[1]).max() < 1e-5
    assert abs(tips[1][1]) > 0.1                          # it has swung


def test_reset_starts_over(unzipped):
    s, vr = instance(unzipped)
    first = steps(s, vr, 500.0, 30)
    s.reset()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    assert steps(s, vr, 500.0, 30) == first
    close(s)


def test_a_host_that_is_not_python(unzipped, pid_reference, tmp_path):
    """A C program (compiled here against fmpy's FMI 2.0 headers) dlopens the FMU binary
    and closes the P3 loop, with no LD_PRELOAD and an empty environment."""
    compiler = shutil.which("cc") or shutil.which("gcc")
    host = tmp_path / "pid_host"
    subprocess.run([compiler, "-O2", f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                    str(ROOT / "tests" / "c_host" / "pid_host.c"), "-o", str(host), "-ldl"],
                   check=True)
    model = read_model_description(unzipped).coSimulation.modelIdentifier
    proc = subprocess.run([str(host), unzipped, model, "10.0"], capture_output=True, text=True,
                          env={"PATH": "/usr/bin:/bin"}, timeout=600)
    assert proc.returncode == 0, proc.stderr
    t, y = np.loadtxt(proc.stdout.splitlines()).T
    assert np.array_equal(t, pid_reference.t)
    assert np.abs(y - pid_reference.values["tip_y"]).max() < 1e-9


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


def test_fmu_of_a_scene_in_joint_coordinates(tmp_path):
    """The pendulum with its frame on the hinge runs in joint coordinates, inside the FMU
    as in-process: the same tip to 1e-12 m, and its state round trip stays bit-identical."""
    interface = 'interface = ["start", "end"]'
    scene_file = scenario_variant(tmp_path, "pendulum_free.toml",
                                  (interface, interface + '\nframe = "start"'))
    plant = build_plant(load_scene(scene_file))
    assert plant.integrated is not plant.system
    unzipped = extract(str(build_fmu(scene_file, tmp_path / "hinged.fmu")),
                       unzipdir=str(tmp_path / "hinged"))
    s, vr = instance(unzipped)
    tips = steps(s, vr, 800.0, 100)
    state = s.getFMUstate()
    first = steps(s, vr, 800.0, 20, t0=0.1)
    s.setFMUstate(s.deSerializeFMUstate(s.serializeFMUstate(state)))
    assert steps(s, vr, 800.0, 20, t0=0.1) == first
    close(s)
    plant.inputs["motor_torque"] = 800.0
    integ = make_integrator(plant)
    ref = []
    for k in range(100):
        integ.advance_to((k + 1) * 1e-3)
        q, v = integ.state.q, integ.state.w
        ref.append(plant.measure(q, plant.integrated.full_velocities(q, v), integ.inputs)["tip_y"])
    assert np.abs(np.array(tips)[:, 1] - ref).max() < 1e-12
    assert abs(ref[-1]) > 1e-3
