"""The pendulum plant as an FMU (native runtime, and the Python runtime where it differs),
driven by fmpy and by a C host, against the in-process solver."""

import shutil
import subprocess
import sys
import zipfile
from dataclasses import replace
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2LastSuccessfulTime, fmi2Terminated
from fmpy.validation import validate_fmu

import fmpy
from conftest import SCENARIOS, scenario_variant
from flexfmu.scene import load_scene
from flexfmu.sim.plant import build_plant
from flexfmu.sim.run import make_integrator, simulate
from fmu_build.build import build_fmu
from fmu_build.native_fmu import CFLAGS

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))
from pid_with_fmpy import closed_loop  # noqa: E402


FMI_HEADERS = Path(fmpy.__file__).parent / "c-code"
SANITIZERS = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all"]


@pytest.fixture(scope="module")
def compiler():
    found = shutil.which("cc") or shutil.which("gcc")
    if found is None:
        pytest.skip("no C compiler (cc or gcc) on this machine: FMUs cannot be built")
    return found


@pytest.fixture(scope="module")
def fmu(tmp_path_factory, compiler):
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
    # no direct feedthrough: the outputs depend on no input
    assert all(u.dependencies == [] for u in md.outputs)
    with zipfile.ZipFile(fmu) as z:
        page = z.read("documentation/index.html").decode()
        names = z.namelist()
        xml = ElementTree.fromstring(z.read("modelDescription.xml"))
    assert "lumped into" in page and "native kernel" in page
    assert "stiffening left out: no prescribed spin" in page       # and why
    assert "motor_torque" in page and "fmi2Discard" in page and "sources/" in page
    # what else the scenario hands over: the linear model and the body as SID
    assert "flexfmu linearize pendulum_free.toml --at static" in page and "ss(A, B, C, D)" in page
    assert "flexfmu export-sid pendulum_free.toml pendulum -o pendulum.sid" in page
    assert "resources/plant.img" in names
    assert [n for n in names if n.startswith("binaries/")] == ["binaries/linux64/pendulum_free.so"]
    listed = [f.get("name") for f in xml.iter("File")]
    assert set(listed) == {n[len("sources/"):] for n in names
                           if n.startswith("sources/") and n.endswith(".c")}
    assert "fmi2_kernel.c" in listed and "integrator.c" in listed


def test_documented_frequencies_against_the_fe_model(fmu):
    """The page's natural frequencies of the free-floating pendulum against an independent
    eigen-solve: the full FE beam (120 DOFs) with the 50 kg, 0.05 kg m^2 tip on its end
    node, free-free (9.2461 and 28.586 Hz). Craig-Bampton's 10 modes bound them from above
    (seen +0.007 % and +0.07 %); 0.2 % would catch a wrong tip mass or a lost mode."""
    import re
    import scipy.linalg as sla
    from flexfmu.fe import node_at
    model = load_scene(SCENARIOS / "pendulum_free.toml").bodies["pendulum"].model
    K, M = model.stiffness.toarray(), model.mass.toarray()
    tip = model.dof_table[node_at(model, [2.0, 0.0, 0.0])]
    M[tip[:3], tip[:3]] += 50.0
    M[tip[3:], tip[3:]] += 0.05
    omega2 = sla.eigh(K, M, eigvals_only=True)
    exact = np.sqrt(omega2[6:8]) / (2 * np.pi)            # past the six rigid-body zeros
    with zipfile.ZipFile(fmu) as z:
        page = z.read("documentation/index.html").decode()
    listed = re.search(r"<td>(\d+\.\d+(?:, \d+\.\d+)+)</td>", page).group(1)
    documented = np.array([float(x) for x in listed.split(", ")[:2]])
    assert np.all(documented >= np.round(exact, 2) - 0.005)
    assert np.all(np.abs(documented / exact - 1) < 2e-3)


def test_the_binary_needs_only_the_c_runtime(unzipped):
    """No libpython, no run path of this machine: what readelf -d lists is libc and libm."""
    binary = Path(unzipped) / "binaries" / "linux64" / "pendulum_free.so"
    dynamic = subprocess.run(["readelf", "-d", str(binary)], capture_output=True, text=True,
                             check=True).stdout
    needed = [line.split("[")[1].rstrip("]") for line in dynamic.splitlines() if "(NEEDED)" in line]
    assert sorted(needed) == ["libc.so.6", "libm.so.6"]
    assert "RPATH" not in dynamic and "RUNPATH" not in dynamic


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


def fresh_run(unzipped, torques, h=1e-3):
    """The tip after each step of a fresh instance fed ``torques``."""
    s, vr = instance(unzipped, "fresh")
    out = [steps(s, vr, torque, 1, h=h, t0=k * h)[0] for k, torque in enumerate(torques)]
    close(s)
    return out


def test_bad_inputs_are_discarded_with_a_reason(unzipped, capsys):
    """A NaN input, a zero or negative step and a step that does not start where the FMU
    is answer fmi2Discard with the reason logged, and leave the FMU where it was: the next
    step gives what a fresh instance gives, bit for bit."""
    s, vr = instance(unzipped)
    good = steps(s, vr, 0.0, 5)[-1]
    capsys.readouterr()
    for torque, t0, h, reason in ((float("nan"), 0.005, 1e-3, "input motor_torque is not finite"),
                                  (0.0, 0.005, 0.0, "must be finite and > 0"),
                                  (0.0, 0.005, -1e-3, "must be finite and > 0"),
                                  (0.0, 0.5, 1e-3, "but the FMU is at t = 0.005")):
        try:
            s.setReal([vr["motor_torque"]], [torque])
        except FMICallException:
            pass                                         # the NaN is refused with a warning
        with pytest.raises(FMICallException) as info:
            s.doStep(t0, h)
        assert info.value.status == 2                    # fmi2Discard
        assert reason in capsys.readouterr().out
    assert s.getReal([vr["tip_x"], vr["tip_y"]]) == good  # outputs kept
    assert steps(s, vr, 0.0, 1, t0=0.005) == fresh_run(unzipped, [0.0] * 6)[-1:]
    close(s)


def test_a_step_the_solver_cannot_take_rolls_back(unzipped, capsys):
    """A torque beyond what the solver can follow: fmi2Discard with the reason, finite
    outputs, and a host that restores a saved state and goes on with another input gets
    what a fresh instance fed those inputs gets, bit for bit."""
    s, vr = instance(unzipped)
    steps(s, vr, 0.0, 6)
    state = s.getFMUstate()
    with pytest.raises(FMICallException) as info:
        steps(s, vr, 1e9, 50, t0=0.006)
    assert info.value.status == 2 and "failed" in capsys.readouterr().out
    assert np.all(np.isfinite(s.getReal([vr["tip_x"], vr["tip_y"], vr["tip_z"]])))
    s.setFMUstate(state)
    after = steps(s, vr, 300.0, 3, t0=0.006)
    assert after == fresh_run(unzipped, [0.0] * 6 + [300.0] * 3)[-3:]
    s.freeFMUstate(state)
    close(s)


def test_steps_too_long_for_the_model_go_on_shorter_and_say_so(tmp_path, compiler, capsys):
    """P2's beam as eight light welded segments (test_stability): its 1 ms solver steps
    fail in Newton at the start and go on as halves inside fmi2DoStep, which answers
    fmi2OK, logs a warning saying so, and gives the in-process run's tip (the torque is
    the scene's own signal, 1000 + 300 sin 3t N m) to round-off."""
    from benchmarks.frames import segmented
    path = tmp_path / "light_chain.toml"
    path.write_text(segmented(8, attached=False).replace("density = 7700.0", "density = 770.0")
                    .replace("end_time = 5.0", "end_time = 0.05"))
    unzipped = extract(str(build_fmu(path, tmp_path / "light.fmu")),
                       unzipdir=str(tmp_path / "light"))
    s, vr = instance(unzipped)
    tips = []
    for k in range(50):
        s.doStep(k * 1e-3, 1e-3)
        tips.append(s.getReal([vr["tip_y"]])[0])
    log = capsys.readouterr().out
    assert "solver step(s) failed and were taken again shorter; a shorter solver_step" in log
    close(s)
    with pytest.warns(UserWarning, match="went on as halves"):
        inside = simulate(load_scene(path))
    assert np.abs(np.array(tips) - inside.values["tip_y"][1:]).max() < 1e-12


def test_rollback_with_another_input_equals_a_fresh_instance(unzipped):
    """get state, step, set state, step with another input: bit for bit what a fresh
    instance fed the second inputs gives (a state field left out of the state, such as the
    held inputs the accelerations belong to, would show here)."""
    s, vr = instance(unzipped)
    steps(s, vr, 800.0, 20)
    state = s.getFMUstate()
    steps(s, vr, 800.0, 10, t0=0.02)
    s.setFMUstate(state)
    again = steps(s, vr, 1200.0, 10, t0=0.02)
    assert again == fresh_run(unzipped, [800.0] * 20 + [1200.0] * 10)[-10:]
    s.freeFMUstate(state)
    close(s)


def test_communication_step_sizes(unzipped):
    """With the solver step at 1 ms, communication steps of 1 ms and 10 ms take the same
    solver steps (a held input of 0): the same tip to round-off. Steps of 0.5 ms make the
    solver step 0.5 ms too: a second-order change of the swing (seen 3.7e-7 m)."""
    tips = []
    for h in (5e-4, 1e-3, 1e-2):
        s, vr = instance(unzipped, f"h{h}")
        tips.append(steps(s, vr, 0.0, int(round(0.5 / h)), h=h)[-1])
        close(s)
    tips = np.array(tips)
    assert np.abs(tips[2] - tips[1]).max() < 1e-12
    assert 1e-8 < np.abs(tips[0] - tips[1]).max() < 1e-5
    assert abs(tips[1][1]) > 0.1                          # it has swung


def test_solver_parameters_set_through_fmi(unzipped):
    """solver_step, solver_rho_inf and solver_newton_tol set before initialization ends
    are the ones the plant steps with: as in-process with the same settings."""
    md = read_model_description(unzipped)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="set")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.setReal([vr["solver_step"], vr["solver_rho_inf"], vr["solver_newton_tol"]],
              [2.5e-4, 0.5, 1e-12])
    s.exitInitializationMode()
    assert s.getReal([vr["solver_step"], vr["solver_rho_inf"]]) == [2.5e-4, 0.5]
    tips = steps(s, vr, 0.0, 100)
    close(s)
    scene = load_scene(SCENARIOS / "pendulum_free.toml")
    scene = replace(scene, output=replace(scene.output, end_time=0.1),
                    solver=replace(scene.solver, step=2.5e-4, rho_inf=0.5, newton_tol=1e-12))
    reference = simulate(scene)
    assert np.abs(np.array(tips)[:, 1] - reference.values["tip_y"][1:]).max() < 1e-12
    default = simulate(replace(scene, solver=replace(scene.solver, step=1e-3, rho_inf=0.8)))
    assert np.abs(default.values["tip_y"] - reference.values["tip_y"]).max() > 1e-9


def test_reset_starts_over(unzipped):
    s, vr = instance(unzipped)
    first = steps(s, vr, 500.0, 30)
    s.reset()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    assert steps(s, vr, 500.0, 30) == first
    close(s)


def fmi_host(compiler, folder: Path, *flags) -> Path:
    """tests/c_host/fmi_host.c compiled against fmpy's FMI 2.0 headers."""
    host = folder / "fmi_host"
    subprocess.run([compiler, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", *flags,
                    f"-I{FMI_HEADERS}", str(ROOT / "tests" / "c_host" / "fmi_host.c"),
                    "-o", str(host), "-ldl", "-lm"], check=True)
    return host


def run_host(host, mode, unzipped, *extra):
    md = read_model_description(unzipped)
    return subprocess.run([str(host), mode, str(unzipped), md.coSimulation.modelIdentifier,
                           md.guid, *map(str, extra)], capture_output=True, text=True,
                          env={"PATH": "/usr/bin:/bin", "ASAN_OPTIONS": "detect_leaks=1"},
                          timeout=600)


def test_a_host_that_is_not_python(unzipped, pid_reference, tmp_path, compiler):
    """A C program dlopens the FMU binary and closes the P3 loop, with no LD_PRELOAD and
    an empty environment."""
    proc = run_host(fmi_host(compiler, tmp_path), "pid", unzipped, 10.0)
    assert proc.returncode == 0, proc.stderr
    t, y = np.loadtxt(proc.stdout.splitlines()).T
    assert np.array_equal(t, pid_reference.t)
    assert np.abs(y - pid_reference.values["tip_y"]).max() < 1e-9


def test_the_fmu_compiled_from_its_own_sources_gives_the_same_numbers(unzipped, tmp_path, compiler):
    """A receiver on another platform builds the binary from sources/ with plain cc: here,
    into a fresh copy of the FMU, with the documented flags and with -O0; the C host's P3
    loop prints the same numbers to the last bit."""
    host = fmi_host(compiler, tmp_path)
    reference = run_host(host, "pid", unzipped, 2.0)
    for flags in (CFLAGS, ["-std=c99", "-O0", "-fPIC"]):
        copy = tmp_path / f"rebuilt{len(flags)}"
        shutil.copytree(unzipped, copy)
        binary = copy / "binaries" / "linux64" / "pendulum_free.so"
        binary.unlink()
        sources = sorted(str(p) for p in (copy / "sources").glob("*.c"))
        subprocess.run([compiler, *flags, "-shared", f"-I{copy / 'sources'}", *sources, "-o",
                        str(binary), "-lm"], check=True)
        rebuilt = run_host(host, "pid", copy, 2.0)
        assert rebuilt.returncode == 0, rebuilt.stderr
        assert rebuilt.stdout == reference.stdout


@pytest.mark.parametrize("runtime", ["native", "python"])
def test_fmi_call_sequences_and_misuse_in_the_c_host(runtime, request, tmp_path, compiler):
    """Several instances, a serialized state restored into a fresh instance and stepped
    without initialization (as fmusim's --initial-fmu-state-file does), rollback, the
    status queries (fmi2Terminated answers false), misuse answered by fmi2Error (doStep
    before initialization, an output or a parameter set after initialization, newton_tol
    = 0, a wrong GUID), discarded steps, reset and a start time of 5 s: each check prints
    ok, in both runtimes."""
    folder = request.getfixturevalue("unzipped" if runtime == "native" else "python_unzipped")
    proc = run_host(fmi_host(compiler, tmp_path), "sequences", folder)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.count("ok ") == 27
    assert "Warning" not in proc.stderr               # no numpy warnings at the 1e14 N m step


@pytest.mark.parametrize("runtime", ["native", "python"])
def test_fmpy_starts_at_the_start_time(runtime, request):
    """simulate_fmu(start_time=1) steps from 1 s: the free pendulum (nothing depends on
    the time itself) gives the run from 0 s, shifted."""
    folder = request.getfixturevalue("unzipped" if runtime == "native" else "python_unzipped")
    runs = [simulate_fmu(folder, start_time=t0, stop_time=t0 + 0.05, step_size=1e-3,
                         output_interval=1e-3, output=["tip_y"]) for t0 in (0.0, 1.0)]
    assert np.allclose(runs[1]["time"], runs[0]["time"] + 1.0, atol=1e-12)
    assert np.abs(runs[1]["tip_y"] - runs[0]["tip_y"]).max() < 1e-12   # steps of 1 + k h s
    assert runs[0]["tip_y"][-1] < -1e-3                   # it does fall


@pytest.mark.parametrize("runtime", ["native", "python"])
def test_outputs_and_states_before_initialization_ends(runtime, request, capsys):
    """The outputs read in initialization mode are the plant's initial ones (the tip at
    x = 2 m); a state saved before initialization brings all of it back (outputs, time,
    and the state machine: doStep is then refused until initialization is done again)."""
    folder = request.getfixturevalue("unzipped" if runtime == "native" else "python_unzipped")
    md = read_model_description(folder)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=folder,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="early")
    s.instantiate()
    early = s.getFMUstate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    assert s.getReal([vr["tip_x"], vr["tip_y"]]) == pytest.approx([2.0, 0.0], abs=1e-12)
    s.exitInitializationMode()
    steps(s, vr, 0.0, 20)
    assert s.getReal([vr["tip_y"]])[0] < -1e-4
    s.setFMUstate(early)
    assert s.getReal([vr["tip_x"], vr["tip_y"]]) == pytest.approx([2.0, 0.0], abs=1e-12)
    with pytest.raises(FMICallException):
        s.doStep(0.02, 1e-3)
    assert "fmi2DoStep is not allowed in the instantiated state" in capsys.readouterr().out
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    assert steps(s, vr, 0.0, 1)[0][0] == pytest.approx(2.0, abs=1e-5)
    s.freeFMUstate(early)
    close(s)


def test_sanitized_fmu_and_host_run_clean(unzipped, tmp_path, compiler):
    """The FMU's sources and the C host built with the address and undefined-behaviour
    sanitizers (and leak checks): the call sequences and 2 s of P3 run without a report
    and give the plain build's numbers."""
    copy = tmp_path / "sanitized"
    shutil.copytree(unzipped, copy)
    binary = copy / "binaries" / "linux64" / "pendulum_free.so"
    subprocess.run([compiler, "-std=c99", "-g", "-O1", "-fPIC", "-shared", "-Wall", "-Wextra",
                    "-Werror", "-pedantic", *SANITIZERS, f"-I{copy / 'sources'}",
                    *sorted(str(p) for p in (copy / "sources").glob("*.c")), "-o", str(binary),
                    "-lm"], check=True)
    host = fmi_host(compiler, tmp_path, "-g", *SANITIZERS)
    for mode, extra in (("sequences", ()), ("pid", (2.0,))):
        proc = run_host(host, mode, copy, *extra)
        assert proc.returncode == 0, proc.stderr
        assert "Sanitizer" not in proc.stderr and "runtime error" not in proc.stderr
    (tmp_path / "plain").mkdir()
    plain = run_host(fmi_host(compiler, tmp_path / "plain"), "pid", unzipped, 2.0)
    assert proc.stdout == plain.stdout


def test_example_script(fmu, tmp_path):
    out = tmp_path / "tip.png"
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / "pid_with_fmpy.py"), fmu,
                           "--end", "0.2", "--out", str(out)], capture_output=True, text=True,
                          check=True)
    assert "tip_y(0.2 s)" in proc.stdout and out.stat().st_size > 10_000


def test_build_errors(tmp_path, capsys, compiler):
    from fmu_build.__main__ import main
    assert main([str(SCENARIOS / "pendulum_free.toml"), "-o", str(tmp_path / "x.zip")]) == 2
    assert "must end in .fmu" in capsys.readouterr().err
    bad = scenario_variant(tmp_path, "pendulum_free.toml", ("elements = 20", "elements = 0"))
    assert main([str(bad), "-o", str(tmp_path / "x.fmu")]) == 2


def test_fmu_of_a_scene_in_joint_coordinates(tmp_path, compiler):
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


def test_build_notes_the_controller_it_leaves_out(tmp_path, capsys, compiler):
    from fmu_build.__main__ import main
    out = tmp_path / "pid.fmu"
    assert main([str(SCENARIOS / "pendulum_pid.toml"), "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "[controller] is not part of the FMU" in printed and "'motor_torque'" in printed
    with zipfile.ZipFile(out) as z:
        assert "[controller] is not part of the FMU" in z.read("documentation/index.html").decode()


def test_native_build_refuses_what_the_kernel_does_not_cover(tmp_path, capsys, compiler):
    from fmu_build.__main__ import main
    interface = 'interface = ["start", "end"]'
    scene = scenario_variant(tmp_path, "pendulum_free.toml",
                             (interface, interface + '\nframe = "start"'),
                             ("rho_inf = 0.8", 'rho_inf = 0.8\ncoordinates = "joint"'))
    assert main([str(scene), "-o", str(tmp_path / "x.fmu")]) == 2
    err = capsys.readouterr().err
    assert 'coordinates = "joint"' in err and "--runtime python" in err


def test_python_runtime_fmu_still_builds_and_matches(tmp_path, pid_reference, compiler):
    """--runtime python: flexfmu's Python code inside the FMU (pythonfmu), for scenes the
    kernel does not cover; the P3 loop as in-process."""
    path = build_fmu(SCENARIOS / "pendulum_free.toml", tmp_path / "py.fmu", runtime="python")
    assert validate_fmu(str(path)) == []
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
        page = z.read("documentation/index.html").decode()
    assert "resources/plant/pendulum.npz" in names and "resources/flexfmu/fe/beam.py" in names
    assert "numpy" in page and "pythonfmu runtime" in page
    t, y, _ = closed_loop(str(path), 1.0)
    assert np.abs(y - pid_reference.values["tip_y"][:t.size]).max() < 1e-9


def test_the_python_runtime_binary_builds_without_warnings(tmp_path, compiler):
    """fmu_build/native/fmi2_python.c with -Wall -Wextra -Werror (-pedantic would refuse
    the dladdr of a function's address that finding the Python home needs)."""
    import sysconfig
    from fmu_build.python_binary import SOURCE, python_library
    soname = python_library()[1]
    subprocess.run([compiler, "-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra",
                    "-Werror", f"-I{sysconfig.get_paths()['include']}", f"-I{FMI_HEADERS}",
                    f'-DLIBPYTHON_SONAME="{soname}"', str(SOURCE), "-o",
                    str(tmp_path / "python_runtime.so"), "-ldl"], check=True)


@pytest.fixture(scope="module")
def python_unzipped(tmp_path_factory, compiler):
    folder = tmp_path_factory.mktemp("python_runtime")
    fmu = build_fmu(SCENARIOS / "pendulum_free.toml", folder / "py.fmu", runtime="python")
    return extract(str(fmu), unzipdir=str(folder / "unzipped"))


@pytest.mark.parametrize("runtime", ["native", "python"])
def test_state_restored_straight_after_instantiation_steps_on(runtime, unzipped, python_unzipped):
    """fmusim's --initial-fmu-state-file: a serialized state set into an instance that was
    only instantiated, then fmi2DoStep without initialization, continues the saved run."""
    folder = unzipped if runtime == "native" else python_unzipped
    s, vr = instance(folder, "source")
    steps(s, vr, 800.0, 20)
    blob = s.serializeFMUstate(s.getFMUstate())
    expected = steps(s, vr, 800.0, 10, t0=0.02)
    md = read_model_description(folder)
    fresh = FMU2Slave(guid=md.guid, unzipDirectory=folder,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="fresh")
    fresh.instantiate()
    fresh.setFMUstate(fresh.deSerializeFMUstate(blob))
    assert steps(fresh, vr, 800.0, 10, t0=0.02) == expected
    assert fresh.getBooleanStatus(fmi2Terminated) == 0            # the plant never ends it
    assert fresh.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(0.03, abs=1e-12)
    close(s)
    close(fresh)


def test_a_damaged_plant_image_is_refused_at_instantiation(unzipped, tmp_path, capsys):
    """resources/plant.img truncated: fmi2Instantiate returns NULL and logs why."""
    copy = tmp_path / "damaged"
    shutil.copytree(unzipped, copy)
    image = copy / "resources" / "plant.img"
    image.write_bytes(image.read_bytes()[:1000])
    md = read_model_description(copy)
    s = FMU2Slave(guid=md.guid, unzipDirectory=str(copy),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="damaged")
    with pytest.raises(Exception, match="Failed to instantiate"):
        s.instantiate()
    assert "plant image: checksum mismatch: the file is truncated or corrupted" in \
        capsys.readouterr().out


CHROMIUM = shutil.which("chromium")


@pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium (.ci/run installs it)")
def test_documentation_page_renders_with_its_figures(unzipped, tmp_path):
    """documentation/index.html stands alone: a stylesheet and the figures (frequencies,
    mode shapes) inside it; headless Chromium renders it with the figures drawn (the
    matplotlib blue of their lines is on the screenshot); the validity range in numbers."""
    import base64
    import io
    import re
    from PIL import Image
    text = (Path(unzipped) / "documentation" / "index.html").read_text()
    assert "<style>" in text and 'src="http' not in text
    images = [Image.open(io.BytesIO(base64.b64decode(data)))
              for data in re.findall(r'src="data:image/png;base64,([^"]+)"', text)]
    assert len(images) == 2 and all(im.size[0] > 500 for im in images)
    assert "nodal deflections below 0.2 m (10% of its size 2 m)" in text
    shot = tmp_path / "page.png"
    subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                    "--no-first-run", "--disable-background-networking",
                    "--disable-component-update", "--disable-sync",
                    f"--user-data-dir={tmp_path / 'profile'}", f"--screenshot={shot}",
                    "--window-size=1100,2600", (Path(unzipped) / "documentation" /
                                                "index.html").as_uri()],
                   capture_output=True, timeout=120, check=True)
    pixels = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    assert pixels.shape[:2] == (2600, 1100)
    blue = np.abs(pixels - [31, 119, 180]).sum(axis=2) < 40      # matplotlib's C0
    assert blue.sum() > 5000                                       # the figures' lines
