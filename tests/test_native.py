"""The native kernel against the Python path (the readable reference) on every scene, its
plant image against corruption, its state round trip, and its C build under the sanitizers.

Parity bound: Newton stops each step within newton_tol (1 + |h dq|) of the discrete
solution (in q units) on both paths, so the two may differ by 2 newton_tol per step in the
worst case; taking the same iterations, they differ by round-off only. The tests ask
1e-9 of each signal's peak at the default newton_tol = 1e-10, and the same Newton
iteration counts.
"""

import subprocess
import threading
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from flexfmu.errors import InputError, SolverError
from flexfmu.native.binding import SOURCES, NativePlant, library_path
from flexfmu.scene import load_scene
from flexfmu.sim.image import decode, encode, plant_image
from flexfmu.sim.plant import build_plant
from flexfmu.sim.run import events, make_integrator, simulate

from conftest import SCENARIOS, scenario_variant

if library_path() is None:
    pytest.skip("the native kernel is not built (pip install found no C compiler)",
                allow_module_level=True)

SCENES = Path(__file__).parent / "scenes"
HOST = Path(__file__).parent / "c_host" / "kernel_host.c"
PARITY = 1e-9


def with_solver(scene, **changes):
    return replace(scene, solver=replace(scene.solver, **changes))


def until(scene, end_time):
    return replace(scene, output=replace(scene.output, end_time=end_time))


def assert_parity(scene, bound=PARITY, residual=1e-13):
    """simulate() in the kernel and in Python: every sensor within bound of its peak, and
    their largest constraint residuals alike (to ``residual`` [m or rad])."""
    native_plant = build_plant(with_solver(scene, kernel="native"))
    assert native_plant.engine == "steps in the native kernel" or \
        native_plant.engine.startswith("steps in the native kernel (")
    native = simulate(scene, plant=native_plant)
    python = simulate(with_solver(scene, kernel="python"))
    assert native.values.keys() == python.values.keys()
    assert np.array_equal(native.t, python.t)
    for name, reference in python.values.items():
        peak = max(np.abs(reference).max(), 1e-300)
        assert np.abs(native.values[name] - reference).max() <= bound * peak, name
    assert native.max_constraint_residual == pytest.approx(python.max_constraint_residual,
                                                           rel=1e-3, abs=residual)
    return native, python


@pytest.mark.parametrize("name", ["pendulum_free.toml", "pendulum_torque.toml",
                                  "pendulum_pid.toml"])
def test_pendulum_scenes_match_the_python_path(name):
    """P1 (3 s), P2 (5 s) and P3 (10 s, the PID closed inside the kernel) whole."""
    assert_parity(load_scene(SCENARIOS / name))


@pytest.mark.parametrize("name", ["beam_static.toml", "beam_harmonic.toml",
                                  "plate_gravity.toml", "plate_gravity_harmonic.toml"])
def test_structures_fixed_to_ground_by_generalized_alpha_match(name):
    """B and S run exactly in Python (modal_exact); through generalized-alpha both paths
    integrate the grounded modal body and its point loads alike."""
    scene = until(load_scene(SCENARIOS / name), 0.05)
    assert_parity(with_solver(scene, method="generalized_alpha"))


@pytest.mark.parametrize("name", ["spinup_6.toml", "spinup_4.toml"])
def test_spin_up_beams_with_stiffening_and_foreshortening_match(name):
    """R6 and R4 through the ramp (8 s): the stiffening in the residual and the index-1
    accelerations, the tip's foreshortening in its sensors. The hub's angle, tens of
    radians, is held modulo 2 pi: its constraint residual is that subtraction's round-off,
    which the two paths round differently (seen 2e-13 and 9e-16 rad)."""
    assert_parity(until(load_scene(SCENARIOS / name), 8.0), residual=1e-12)


def test_stiffening_with_a_lumped_tip_and_gravity_matches():
    """P2 with stiffening (1 s): gravity's and the 50 kg tip's load cases."""
    scene = until(load_scene(SCENARIOS / "pendulum_torque.toml"), 1.0)
    assert_parity(with_solver(scene, stiffening=True))


@pytest.mark.parametrize("through", ["load", "weld"])
def test_stiffening_by_forces_at_interface_nodes_matches(tmp_path, through):
    """The clamped beam pulled at its tip by a force, or through a welded body (the
    joint's reaction), released from its undeformed shape (0.2 s)."""
    from test_stiffening import BEAM_COLUMN, TIP_LOADS, WELDED_PULLER
    puller = WELDED_PULLER + TIP_LOADS.replace("BODY", "puller") if through == "weld" \
        else TIP_LOADS.replace("BODY", "beam")
    path = tmp_path / "pulled.toml"
    path.write_text(BEAM_COLUMN.replace("PULLER", puller).replace("STIFFENING", "true")
                    .replace('initial_state = "static"', 'initial_state = "assembled"')
                    .replace("end_time = 1e-3", "end_time = 0.2"))
    scene = load_scene(path)
    assert build_plant(scene).system.stress_points
    assert_parity(scene)


def test_a_shell_spun_about_its_welded_edge_matches(tmp_path):
    """The strip of 20 x 2 shell elements spun about its edge (test_stiffening), 2 s: the
    membrane cases of a shell and the reactions of three welds on its edge. The
    constraint residuals are round-off in both, of different size (seen 7e-13 and 4e-16)."""
    from test_stiffening import spun_plate
    path = tmp_path / "spun_plate.toml"
    path.write_text(spun_plate(20, 2, 4))
    assert_parity(until(load_scene(path), 2.0), residual=1e-12)


def test_four_bar_with_a_redundant_loop_and_its_energy_matches():
    assert_parity(until(load_scene(SCENES / "fourbar.toml"), 1.0))


def test_spatial_chain_in_absolute_coordinates_matches():
    """Ball joint, tilted hinge and slider; energy sensor."""
    scene = until(load_scene(SCENES / "spatial_chain.toml"), 0.5)
    assert_parity(with_solver(scene, coordinates="absolute"))


def test_joint_coordinate_pendulum_matches_its_absolute_run_in_the_kernel(tmp_path):
    """Python integrates the hinge in joint coordinates, the kernel as a constraint: the two
    formulations take the same steps (to 1e-12 m, test_joint_coordinates), so they agree
    within the parity bound too."""
    path = scenario_variant(tmp_path, "pendulum_free.toml",
                            ('interface = ["start", "end"]',
                             'interface = ["start", "end"]\nframe = "start"'),
                            ("end_time = 3.0", "end_time = 1.0"))
    scene = load_scene(path)
    assert "joint coordinates" in build_plant(with_solver(scene, kernel="python")).shortcuts[-1]
    native, _ = assert_parity(scene)
    assert "absolute coordinates" in build_plant(scene).engine


def test_error_controlled_steps_match(tmp_path):
    """Variable steps: the same accepted and rejected steps on both paths."""
    scene = with_solver(until(load_scene(SCENARIOS / "pendulum_torque.toml"), 1.0),
                        tolerance=1e-6, step=1e-2)
    assert_parity(scene)


SENSOR_SCENE = """
[scene]
name = "sensors"
gravity = [0.0, -9.81, 0.0]

[materials.steel]
density = 7700.0
youngs_modulus = 207e9
poisson_ratio = 0.3

[bodies.arm]
type = "flexible"

[bodies.arm.fe]
mesh = "beam"
material = "steel"
start = [0.0, 0.0, 0.0]
end = [1.0, 0.0, 0.0]
elements = 10
orientation = [0.0, 1.0, 0.0]
section = { shape = "rectangle", height_y = 0.05, width_z = 0.02 }

[bodies.arm.modes]
interface = ["start", "end"]
count = 3
damping = { beta = 1e-4 }

[bodies.slider]
type = "rigid"
mass = 2.0
inertia = [0.01, 0.02, 0.03]
position = [1.3, 0.0, 0.0]

[[joints]]
name = "drive"
type = "revolute"
body_i = "ground"
body_j = "arm"
at = [0.0, 0.0, 0.0]
axis = [0.0, 0.0, 1.0]
motion = { type = "sine", amplitude = 0.4, omega = 6.0, offset = 0.1 }

[[joints]]
name = "rail"
type = "prismatic"
body_i = "arm"
body_j = "slider"
at = [1.0, 0.0, 0.0]
axis = [1.0, 0.0, 0.0]

[[loads]]
name = "spring"
type = "spring_damper"
body_i = "arm"
at_i = [1.0, 0.0, 0.0]
body_j = "slider"
at_j = [1.3, 0.0, 0.0]
stiffness = 2000.0
damping = 5.0
length = 0.25

[[loads]]
name = "push"
type = "force"
body = "slider"
at = [1.3, 0.0, 0.0]
direction = [0.0, 0.0, 1.0]
signal = { type = "table", times = [0.0, 0.05, 0.1], values = [0.0, 30.0, 0.0] }

[[loads]]
name = "twist"
type = "torque"
body = "slider"
at = [1.3, 0.0, 0.0]
direction = [1.0, 0.0, 0.0]
signal = { type = "step", value = 0.5, t0 = 0.02 }

[[sensors]]
name = "slider_vx"
type = "velocity"
body = "slider"
at = [1.3, 0.0, 0.0]
component = "x"

[[sensors]]
name = "slider_az"
type = "acceleration"
body = "slider"
at = [1.3, 0.0, 0.0]
component = "z"

[[sensors]]
name = "tip_uy"
type = "displacement"
body = "arm"
at = [1.0, 0.0, 0.0]
component = "y"

[[sensors]]
name = "tip_local_uy"
type = "displacement"
body = "arm"
at = [1.0, 0.0, 0.0]
component = "y"
frame = "body"

[[sensors]]
name = "drive_angle"
type = "joint_angle"
joint = "drive"

[[sensors]]
name = "drive_rate"
type = "joint_rate"
joint = "drive"

[[sensors]]
name = "drive_fy"
type = "reaction"
joint = "drive"
component = "y"

[[sensors]]
name = "mode_2"
type = "modal"
body = "arm"
mode = 2

[[sensors]]
name = "root_stress"
type = "stress"
body = "arm"
at = [0.05, 0.0, 0.0]

[[sensors]]
name = "kinetic"
type = "energy"
component = "kinetic"

[[sensors]]
name = "total"
type = "energy"
component = "total"

[solver]
step = 5e-4
rho_inf = 0.8

[output]
end_time = 0.3
interval = 5e-3
"""


def test_every_sensor_type_with_prescribed_motion_and_every_load_matches(tmp_path):
    """A flexible arm driven by a prescribed sine angle, a slider on it on a spring-damper,
    pushed by a table force and twisted by a step torque: velocity, acceleration, global
    and body-axes displacement, joint angle and rate, reaction, modal, beam stress and
    energy sensors."""
    path = tmp_path / "sensors.toml"
    path.write_text(SENSOR_SCENE)
    native, python = assert_parity(load_scene(path))
    assert np.abs(native.values["slider_az"]).max() > 1.0        # the loads act
    assert np.abs(native.values["root_stress"]).max() > 1e5


def test_shell_stress_sensor_matches(tmp_path):
    path = scenario_variant(tmp_path, "plate_gravity.toml", ("end_time = 0.1", "end_time = 0.01"))
    path.write_text(path.read_text() + '\n[[sensors]]\nname = "top"\ntype = "stress"\n'
                    'body = "plate"\nat = [0.5, 0.5, 0.0]\nsurface = "top"\n')
    assert_parity(with_solver(load_scene(path), method="generalized_alpha"))


def test_p3_takes_the_same_newton_iterations_on_both_paths():
    """The PID loop of P3 for 2 s, stepped by each path's integrator: the same steps and
    iterations, and the tip within the parity bound at every sample."""
    scene = until(load_scene(SCENARIOS / "pendulum_pid.toml"), 2.0)
    plant = build_plant(scene)
    times, control, record = events(scene)
    instance = plant.kernel.instance()
    values, _, _, failure = instance.run_events(times, control * 1 + record * 2)
    assert failure is None
    python = simulate(with_solver(scene, kernel="python"))
    tip = plant.kernel.sensors.index("tip_y")
    assert np.abs(values[:, tip] - python.values["tip_y"]).max() < PARITY * 0.125
    integ = make_integrator(plant)
    from flexfmu.sim.pid import DiscretePID
    ctrl = scene.controller
    pid = DiscretePID(ctrl.kp, ctrl.ki, ctrl.kd, ctrl.period, ctrl.reference)
    for t in times:
        integ.advance_to(t)
        s = integ.state
        integ.inputs["motor_torque"] = pid.update(plant.sensors["tip_y"](plant.sample(s.q, s.w, integ.inputs, t)))
    counts = instance.counters
    assert counts["steps"] == integ.n_steps == 2000
    assert counts["iterations"] == integ.n_iterations
    assert counts["factorizations"] == integ.n_factorizations


def test_a_loose_newton_tolerance_stays_within_the_bound_it_sets():
    """newton_tol = 1e-6: the paths may part by up to 2 newton_tol (1 + |h dq|) per step
    (here 2e-6 m x 1000 steps at most); they stay far inside that."""
    scene = with_solver(until(load_scene(SCENARIOS / "pendulum_free.toml"), 1.0), newton_tol=1e-6)
    native = simulate(scene)
    python = simulate(with_solver(scene, kernel="python"))
    worst = np.abs(native.values["tip_y"] - python.values["tip_y"]).max()
    assert worst <= 2e-6 * 1000


# --- the instance: state, settings, inputs, threads ----------------------------------------

@pytest.fixture(scope="module")
def p3():
    plant = build_plant(until(load_scene(SCENARIOS / "pendulum_pid.toml"), 1.0))
    return plant


def test_one_sensor_alone_is_the_same_value_and_a_missing_one_is_refused(p3):
    instance = p3.kernel.instance()
    instance.set_input("motor_torque", 40.0)
    instance.advance_to(0.05)
    values = instance.sensors()
    assert [instance.sensor(k) for k in range(values.size)] == list(values)
    with pytest.raises(InputError, match=f"no sensor {values.size}: the plant has {values.size}"):
        instance.sensor(values.size)


def test_state_round_trip_is_bit_exact_and_moves_between_instances(p3):
    a = p3.kernel.instance()
    a.set_input("motor_torque", 1100.0)
    a.advance_to(0.1)
    saved = a.get_state()
    a.set_input("motor_torque", 1200.0)
    a.advance_to(0.2)
    first = a.sensors()
    b = p3.kernel.instance()                   # a fresh instance takes the saved state
    b.set_state(saved)
    b.set_input("motor_torque", 1200.0)
    b.advance_to(0.2)
    assert np.array_equal(first, b.sensors())
    a.set_state(saved)                          # and the first rolls back to it (the saved
    a.set_input("motor_torque", 1200.0)         # state holds the input as it was then)
    a.advance_to(0.2)
    assert np.array_equal(first, a.sensors())
    assert np.array_equal(a.get_state(), b.get_state())


def test_a_state_round_trip_is_bit_exact_where_the_factors_go_whole(tmp_path):
    """The chain of eight light welded segments (tests/test_stability.py), driven by an
    input: in its first steps pivots that are not positive send its saddle-point matrices
    to the dense LU. State saved there, a new torque (an input jump, whose factors a
    restored instance forms afresh), and a fresh instance restored from it: the same bits."""
    from benchmarks.frames import segmented
    text = segmented(8, attached=False).replace("density = 7700.0", "density = 770.0")
    text = text.replace('signal = { type = "sine", offset = 1000.0, amplitude = 300.0, '
                        'omega = 3.0 }', 'signal = { type = "input", name = "torque" }')
    path = tmp_path / "light_chain.toml"
    path.write_text(text.replace("[solver]", "[inputs]\ntorque = 1000.0\n\n[solver]"))
    kernel = build_plant(until(load_scene(path), 0.01)).kernel
    a, b = kernel.instance(), kernel.instance()
    for saved_at in (0.001, 0.002, 0.003):
        a.reset()
        a.advance_to(saved_at)
        saved = a.get_state()
        a.set_input("torque", 1100.0)
        a.advance_to(0.01)
        b.set_state(saved)
        b.set_input("torque", 1100.0)
        b.advance_to(0.01)
        assert np.array_equal(a.get_state(), b.get_state())


def test_bad_state_settings_and_inputs_are_errors(p3):
    instance = p3.kernel.instance()
    state = instance.get_state()
    with pytest.raises(InputError, match="state of 3 values"):
        instance.set_state(state[:3])
    broken = state.copy()
    broken[5] = np.inf
    with pytest.raises(InputError, match="not finite"):
        instance.set_state(broken)
    with pytest.raises(InputError, match="must be finite"):
        instance.set_input("motor_torque", np.nan)
    with pytest.raises(InputError, match="rho_inf"):
        instance.set_solver(1e-3, 1.5, 1e-10)
    with pytest.raises(InputError, match="step"):
        instance.set_solver(0.0, 0.8, 1e-10)
    with pytest.raises(InputError, match="end time"):
        instance.advance_to(np.nan)


def test_a_failed_step_is_an_error_and_leaves_the_last_good_state(p3):
    instance = p3.kernel.instance()
    instance.advance_to(0.01)
    before = instance.get_state()
    instance.set_input("motor_torque", 1e14)
    with pytest.raises(SolverError, match="t = "):
        instance.advance_to(0.05)
    kept = slice(2, 2 + p3.kernel.n_positions + p3.system.n)          # q and w
    after = instance.get_state()
    assert after[0] == before[0] == 0.01 and np.array_equal(after[kept], before[kept])


def test_instances_run_in_threads_alike(p3):
    """No global state: two instances stepping at once in two threads give what one gives
    alone (ctypes releases the interpreter lock during the calls)."""
    alone = p3.kernel.instance()
    alone.advance_to(0.5)
    results = {}

    def run(k):
        instance = p3.kernel.instance()
        instance.advance_to(0.5)
        results[k] = instance.sensors()

    threads = [threading.Thread(target=run, args=(k,)) for k in range(2)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert all(np.array_equal(results[k], alone.sensors()) for k in range(2))


# --- the plant image ------------------------------------------------------------------------

def corrupt(image: bytes, record: str, change) -> bytes:
    """The image with one record changed and the checksum made right again, so that the
    kernel's own checks must catch it."""
    records = decode(image)
    records = {k: (v if isinstance(v, bytes) else v.copy()) for k, v in records.items()}
    records[record] = change(records[record])
    return encode(records)


def test_image_round_trips_through_decode(p3):
    image = plant_image(p3)
    assert encode(decode(image)) == image
    assert NativePlant(image).sensors == list(p3.sensors)


@pytest.mark.parametrize("damage, message", [
    (lambda im: im[:len(im) // 2], "checksum mismatch"),
    (lambda im: im[:10], "too short"),
    (lambda im: im[:100] + bytes([im[100] ^ 1]) + im[101:], "checksum mismatch"),
    (lambda im: b"NOTPLANT" + im[8:], "bad magic"),
], ids=["truncated", "stub", "flipped bit", "magic"])
def test_damaged_images_are_refused(p3, damage, message):
    with pytest.raises(InputError, match=message):
        NativePlant(damage(plant_image(p3)))


def _set(index, value):
    def change(array):
        array[index] = value
        return array
    return change


@pytest.mark.parametrize("record, change, message", [
    ("marker_i", _set(0, 7), "marker body = 7 is outside"),
    ("joint_i", _set(1, 99), "joint marker i = 99 is outside"),
    ("body_f", _set(3, np.nan), "record body_f holds a non-finite value at item 3"),
    ("body_f", lambda a: a[:-1], "record body_f holds"),
    ("dims", _set(9, 0), "max_iterations = 0 is outside"),
    ("solver", _set(1, 2.0), "solver settings out of range"),
    ("active_rows", _set(0, 40), "active row = 40 is outside"),
    ("sensor_i", _set(0, 42), "sensor kind = 42 is outside"),
    ("controller_i", _set(0, 17), "controller sensor = 17 is outside"),
    ("names", lambda b: b[:3], "fewer than"),
], ids=["marker body", "joint marker", "NaN", "short record", "iterations", "rho_inf",
        "active row", "sensor kind", "controller", "names"])
def test_inconsistent_images_are_refused_with_the_field(p3, record, change, message):
    with pytest.raises(InputError, match=message):
        NativePlant(corrupt(plant_image(p3), record, change))


@pytest.mark.parametrize("record, change, message", [
    ("stiffening", lambda a: a[:-1], "record stiffening holds"),
    ("stiffening", _set(5, np.inf), "record stiffening holds a non-finite value at item 5"),
    ("dims", _set(11, 2), "stiffening = 2 is outside"),
    ("sensor_i", _set(3, 0), "sensor 0 carries the wrong number of values"),
    ("sensor_i", _set(2 * 5 + 3, 1), "a foreshortening needs a position or displacement"),
], ids=["short", "inf", "flag", "foreshortening dropped", "foreshortening on a non-node"])
def test_inconsistent_stiffening_images_are_refused(tmp_path, record, change, message):
    """R4's image with its stiffening record or a sensor's foreshortening damaged."""
    text = (SCENARIOS / "spinup_4.toml").read_text() + \
        '\n[[sensors]]\nname = "angle"\ntype = "joint_angle"\njoint = "hub"\n'
    path = tmp_path / "r4.toml"
    path.write_text(text)
    image = plant_image(build_plant(load_scene(path)))
    with pytest.raises(InputError, match=message):
        NativePlant(corrupt(image, record, change))


@pytest.mark.parametrize("record, change, message", [
    ("node_mass_f", _set(0, 0.0), "body 0: node mass 0 is not positive"),
    ("node_mass_f", lambda a: a[:-1], "record node_mass_f holds"),
    ("body_i", _set(2, 2), "record node_mass_f holds"),
    ("body_i", _set(2, -1), "body node mass count = -1 is outside"),
], ids=["mass", "short", "count", "negative count"])
def test_damaged_node_masses_are_refused(record, change, message):
    """P2 with stiffening, whose 50 kg tip moves with its foreshortening (a node mass)."""
    scene = load_scene(SCENARIOS / "pendulum_torque.toml")
    image = plant_image(build_plant(with_solver(scene, stiffening=True)))
    assert decode(image)["body_i"][2] == 1
    with pytest.raises(InputError, match=message):
        NativePlant(corrupt(image, record, change))


@pytest.mark.parametrize("change, message", [
    (lambda a: a[:-1], "not 6 per point"),
    (_set(5, 0), "stress point 0 is not a joint's reaction or a force"),
    (_set(2, 99), "stress point 0 is not a joint's reaction or a force"),
], ids=["count", "sign", "load"])
def test_damaged_stress_points_are_refused(tmp_path, change, message):
    from test_stiffening import BEAM_COLUMN, TIP_LOADS
    path = tmp_path / "pulled.toml"
    path.write_text(BEAM_COLUMN.replace("PULLER", TIP_LOADS.replace("BODY", "beam"))
                    .replace("STIFFENING", "true"))
    image = plant_image(build_plant(load_scene(path)))
    with pytest.raises(InputError, match=message):
        NativePlant(corrupt(image, "stress_i", change))


def test_missing_record_and_other_version_are_refused(p3):
    records = decode(plant_image(p3))
    del records["gravity"]
    with pytest.raises(InputError, match="record gravity is missing"):
        NativePlant(encode(records))
    image = bytearray(plant_image(p3))
    image[8] = 9
    import struct
    import zlib
    image[-8:] = struct.pack("<Q", zlib.crc32(bytes(image[:-8])))
    with pytest.raises(InputError, match="unsupported format version 9"):
        NativePlant(bytes(image))


# --- the C build: warnings as errors, address and undefined-behaviour sanitizers -----------

@pytest.fixture(scope="module")
def sanitized_host(tmp_path_factory):
    out = tmp_path_factory.mktemp("host") / "kernel_host"
    command = ["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-g", "-O1",
               "-fsanitize=address,undefined", "-fno-sanitize-recover=all", f"-I{SOURCES}",
               *sorted(str(p) for p in SOURCES.glob("*.c")), str(HOST), "-lm", "-o", str(out)]
    try:
        subprocess.run(command, check=True, capture_output=True, text=True)
    except FileNotFoundError:
        pytest.skip("no C compiler (gcc) on this machine")
    return out


def run_host(host, *args):
    return subprocess.run([str(host), *map(str, args)], capture_output=True, text=True,
                          env={"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0",
                               "UBSAN_OPTIONS": "print_stacktrace=1"}, timeout=600)


def sanitized_run(host, scene, interval, folder):
    """The scene's run in the sanitized host (two instances side by side and a state round
    trip halfway, which the host checks bit for bit), clean of sanitizer reports: its CSV
    table, and the Python path's run of the same scene."""
    image = folder / "plant.img"
    image.write_bytes(plant_image(build_plant(scene)))
    out = folder / "run.csv"
    run = run_host(host, "run", image, scene.output.end_time, interval, out)
    assert run.returncode == 0, run.stderr
    assert "Sanitizer" not in run.stderr and "runtime error" not in run.stderr
    return np.loadtxt(out, delimiter=",", skiprows=1), simulate(with_solver(scene, kernel="python"))


def assert_host_matches(table, python, names):
    """The host table's columns of sensors ``names`` against the Python run's, each to
    PARITY of its peak."""
    for name in names:
        column = 1 + list(python.values).index(name)
        peak = np.abs(python.values[name]).max()
        assert np.abs(table[:, column] - python.values[name]).max() < PARITY * peak, name


def test_p3_in_the_sanitized_c_host_is_clean_and_matches(sanitized_host, tmp_path):
    """The whole of P3 in C, and the same tip as Python."""
    table, python = sanitized_run(sanitized_host, load_scene(SCENARIOS / "pendulum_pid.toml"),
                                  1e-3, tmp_path)
    assert np.abs(table[:, 2] - python.values["tip_y"]).max() < PARITY * 0.125


def test_spin_up_with_stiffening_in_the_sanitized_c_host_is_clean_and_matches(sanitized_host,
                                                                              tmp_path):
    """R4's ramp (5 s) in C: the stiffening and foreshortening paths, and the same tip as
    Python."""
    scene = until(load_scene(SCENARIOS / "spinup_4.toml"), 5.0)
    table, python = sanitized_run(sanitized_host, scene, 1e-2, tmp_path)
    assert_host_matches(table, python, ("v_tip", "u_tip"))


def test_a_lumped_tip_with_its_foreshortening_in_the_sanitized_c_host_is_clean_and_matches(
        sanitized_host, tmp_path):
    """P2 with stiffening for 1 s in C, its tip a node mass (second-order kinematics), and
    the same tip as Python."""
    scene = until(with_solver(load_scene(SCENARIOS / "pendulum_torque.toml"), stiffening=True),
                  1.0)
    table, python = sanitized_run(sanitized_host, scene, 1e-3, tmp_path)
    assert_host_matches(table, python, ("tip_x", "tip_y"))


def test_a_light_chain_factored_whole_in_the_sanitized_c_host_is_clean_and_matches(
        sanitized_host, tmp_path):
    """Eight light welded segments at 1 ms (test_stability): the block LDL^T meets pivots
    that are not positive, the kernel factors those matrices whole by LU, and halves the
    one step Newton fails on; clean, and the same tip as Python."""
    from benchmarks.frames import segmented
    path = tmp_path / "light_chain.toml"
    path.write_text(segmented(8, attached=False).replace("density = 7700.0", "density = 770.0")
                    .replace("end_time = 5.0", "end_time = 0.05"))
    with pytest.warns(UserWarning, match="1 fixed step"):
        table, python = sanitized_run(sanitized_host, load_scene(path), 1e-3, tmp_path)
    assert_host_matches(table, python, ("tip_y",))


def test_damaged_images_in_the_sanitized_c_host_are_errors(sanitized_host, tmp_path, p3):
    image = plant_image(p3)
    cases = {"truncated": image[:len(image) // 3], "empty": b"",
             "bad index": corrupt(image, "joint_i", _set(2, -5)),
             "huge count": corrupt(image, "dims", _set(0, 1 << 40))}
    for name, data in cases.items():
        path = tmp_path / f"{name.replace(' ', '_')}.img"
        path.write_bytes(data)
        run = run_host(sanitized_host, "check", path)
        assert run.returncode == 1 and "plant image" in run.stderr, (name, run.stderr)
        assert "Sanitizer" not in run.stderr and "runtime error" not in run.stderr, name
