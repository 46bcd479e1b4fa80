"""Joints, prescribed motion, spring-dampers and sensors against hand mechanics."""

import numpy as np
import pytest

from flexfmu.errors import InputError
from flexfmu.integrate.generalized_alpha import GeneralizedAlpha
from flexfmu.integrate.static import static_equilibrium
from flexfmu.scene import load_scene
from flexfmu.sim.plant import build_plant
from flexfmu.sim.run import simulate

from conftest import SCENARIOS

BOB = """
[scene]
name = "t"
gravity = [0.0, -9.81, 0.0]

[bodies.bob]
type = "rigid"
mass = 2.0
inertia = [0.01, 0.01, 0.01]
position = [POSITION]
"""
OUT = """
[solver]
step = 1e-4
rho_inf = 1.0

[output]
end_time = END
interval = 1e-2
"""


def scene(tmp_path, text, position="1.0, 0.0, 0.0", end="0.5"):
    path = tmp_path / "s.toml"
    path.write_text(BOB.replace("POSITION", position) + text + OUT.replace("END", end))
    return load_scene(path)


def joint(name, kind, **keys):
    """A joint between ground and the bob at the origin."""
    extra = "".join(f"\n{k} = {v}" for k, v in keys.items())
    return (f'\n[[joints]]\nname = "{name}"\ntype = "{kind}"\nbody_i = "ground"\nbody_j = "bob"'
            f"\nat = [0.0, 0.0, 0.0]\nat_j = [0.0, 0.0, 0.0]{extra}\n")


def sensor(name, kind, **keys):
    body = "".join(f"\n{k} = {v!r}".replace("'", '"') for k, v in keys.items())
    return f'\n[[sensors]]\nname = "{name}"\ntype = "{kind}"{body}\n'


def test_prescribed_rotation_reaction_and_acceleration(tmp_path):
    """Bob on a 1 m arm driven at omega = 3 rad/s: the joint must supply m (a - g) with
    a = -omega^2 r, and the angle is the prescribed one."""
    omega = 3.0
    text = joint("pin", "revolute",
                 motion=f'{{ type = "table", times = [0.0, 10.0], values = [0.0, {10 * omega}] }}') + sensor("angle", "joint_angle", joint="pin") + \
        "".join(sensor(f"f{c}", "reaction", joint="pin", component=c) for c in "xy") + \
        "".join(sensor(f"a{c}", "acceleration", body="bob", at=[1.0, 0.0, 0.0], component=c)
                for c in "xy") + \
        "".join(sensor(f"p{c}", "position", body="bob", at=[1.0, 0.0, 0.0], component=c) for c in "xy")
    r = simulate(scene(tmp_path, text))
    theta = omega * r.t
    assert np.allclose(np.unwrap(r.values["angle"]), theta, atol=1e-9)
    # the exact motion from the start: p = (cos, sin)(omega t), a = -omega^2 p, and the
    # joint's force on the bob m (a - g); seen 2.3e-13 m, 2e-8 m/s^2 (the acceleration
    # sensor's J_dot w is a central difference with step 1e-7) and 4e-8 N
    exact_p = np.stack([np.cos(theta), np.sin(theta)])
    exact_a = -omega**2 * exact_p
    p = np.stack([r.values["px"], r.values["py"]])
    a = np.stack([r.values["ax"], r.values["ay"]])
    f = np.stack([r.values["fx"], r.values["fy"]])
    assert np.abs(p - exact_p).max() < 1e-11
    assert np.abs(a - exact_a).max() < 1e-7
    assert np.abs(f - 2.0 * (exact_a - np.array([[0.0], [-9.81]]))).max() < 2e-7


@pytest.mark.parametrize("kernel", ["native", "python"])
def test_a_prescribed_spin_up_turns_the_arm_many_times(tmp_path, kernel):
    """The spin-up profile to 20 rad/s in 0.5 s, then 1.5 s more: five turns, the angle
    held modulo 2 pi, the bob at (cos, sin)(theta(t)) with theta the closed form, and the
    tangential acceleration r theta'' of the ramp."""
    from flexfmu.mbs.signals import SpinUp
    text = joint("pin", "revolute", motion='{ type = "spinup", omega = 20.0, ramp_time = 0.5 }') \
        + "".join(sensor(f"p{c}", "position", body="bob", at=[1.0, 0.0, 0.0], component=c)
                  for c in "xy") \
        + "".join(sensor(f"a{c}", "acceleration", body="bob", at=[1.0, 0.0, 0.0], component=c)
                  for c in "xy")
    scene(tmp_path, text, end="2.0")
    path = tmp_path / "s.toml"
    path.write_text(path.read_text().replace("rho_inf = 1.0", f'rho_inf = 1.0\nkernel = "{kernel}"'))
    r = simulate(load_scene(path))
    spin = SpinUp(20.0, 0.5)
    theta = np.array([spin(t, {}) for t in r.t])
    assert theta[-1] > 5 * 2 * np.pi
    assert np.abs(r.values["px"] - np.cos(theta)).max() < 1e-9
    assert np.abs(r.values["py"] - np.sin(theta)).max() < 1e-9
    tangential = -np.sin(theta) * r.values["ax"] + np.cos(theta) * r.values["ay"]
    assert np.allclose(tangential, [spin.curvature(t) for t in r.t], atol=1e-6)


def test_prismatic_slide_on_an_incline(tmp_path):
    text = joint("slide", "prismatic", axis="[1.0, -1.0, 0.0]") + sensor("x", "position", body="bob", at=[0.0, 0.0, 0.0], component="x") + \
        sensor("y", "position", body="bob", at=[0.0, 0.0, 0.0], component="y")
    r = simulate(scene(tmp_path, text, position="0.0, 0.0, 0.0"))
    s = 0.5 * 9.81 / np.sqrt(2) * r.t**2          # along the incline
    assert np.allclose(r.values["x"], s / np.sqrt(2), atol=1e-9)
    assert np.allclose(r.values["y"], -s / np.sqrt(2), atol=1e-9)


def test_spherical_pendulum_keeps_length_and_energy(tmp_path):
    text = joint("ball", "spherical") + """
[[loads]]                                 # a sideways kick for 0.1 s: a 3D swing
name = "kick"
type = "force"
body = "bob"
at = [1.0, 0.0, 0.0]
direction = [0.0, 0.0, 1.0]
signal = { type = "table", times = [0.0, 0.1, 0.1001, 1.0], values = [20.0, 20.0, 0.0, 0.0] }
""" + "".join(sensor(c, "position", body="bob", at=[1.0, 0.0, 0.0], component=c) for c in "xyz") \
        + sensor("e", "energy")
    r = simulate(scene(tmp_path, text, end="1.0"))
    radius = np.sqrt(r.values["x"] ** 2 + r.values["y"] ** 2 + r.values["z"] ** 2)
    assert np.abs(radius - 1.0).max() < 1e-9
    after = r.t >= 0.2
    assert np.ptp(r.values["e"][after]) < 1e-4 * np.abs(r.values["e"][after]).max()
    assert np.abs(r.values["z"]).max() > 0.05


@pytest.mark.parametrize("c", [0.0, 8.0])
def test_spring_mass_period_and_damping(tmp_path, c):
    """2 kg on an 800 N/m spring along a frictionless slide: x(t) of the damped oscillator
    with omega_n = sqrt(k/m), zeta = c / (2 sqrt(k m))."""
    text = joint("slide", "prismatic", axis="[1.0, 0.0, 0.0]") + """
[[loads]]
name = "spring"
type = "spring_damper"
body_i = "ground"
at_i = [-1.0, 0.0, 0.0]
body_j = "bob"
at_j = [0.0, 0.0, 0.0]
stiffness = 800.0
length = 0.9
damping = C
""".replace("C", repr(c)) + sensor("x", "position", body="bob", at=[0.0, 0.0, 0.0], component="x")
    r = simulate(scene(tmp_path, text, position="0.0, 0.0, 0.0", end="1.0"))
    wn, zeta = np.sqrt(800.0 / 2.0), c / (2 * np.sqrt(800.0 * 2.0))
    wd = wn * np.sqrt(1 - zeta**2)
    x0 = -0.1                                  # stretched by 0.1 m: x -> -0.1 at rest
    exact = x0 - x0 * np.exp(-zeta * wn * r.t) * (np.cos(wd * r.t) + zeta * wn / wd * np.sin(wd * r.t))
    assert np.abs(r.values["x"] - exact).max() < 2e-5


def test_beam_stress_sensor_against_bending_moment(tmp_path):
    """B1 held statically: at x = 0.5 m M = F/2 x = 25 N m, sigma = M c / I = 1.5e7 Pa."""
    text = (SCENARIOS / "beam_static.toml").read_text().replace("count = 10", "count = 30") + \
        sensor("sigma", "stress", body="beam", at=[0.5, 0.0, 0.0])
    path = tmp_path / "b.toml"
    path.write_text(text)
    plant = build_plant(load_scene(path))
    q, _ = static_equilibrium(plant.system, plant.q0)
    sigma = plant.measure(q, np.zeros(plant.system.n), {})["sigma"]
    # the element ending nearest 0.5 m spans 0.4..0.5: its larger end moment is at 0.5 m
    assert sigma == pytest.approx(25.0 * 0.005 / 8.3333e-9, rel=0.01)


def test_sensor_errors(tmp_path):
    text = joint("ball", "spherical", motion='{ type = "constant", value = 0.0 }')
    with pytest.raises(InputError, match="only revolute and prismatic"):
        scene(tmp_path, text)
    with pytest.raises(InputError, match="sensors.s.body = 'bob': a stress sensor needs a flexible body"):
        scene(tmp_path, sensor("s", "stress", body="bob", at=[1.0, 0.0, 0.0]))


def test_modal_damping_ratio_decay(tmp_path):
    """B1 with a 5 % modal damping ratio: the first modal coordinate is the damped
    single-mode step response q_st (1 - exp(-zeta w t) (cos w_d t + zeta w / w_d sin w_d t))."""
    text = (SCENARIOS / "beam_static.toml").read_text().replace(
        "count = 10", "count = 10\ndamping = { ratio = 0.05 }") + sensor("q1", "modal", body="beam", mode=1)
    path = tmp_path / "b.toml"
    path.write_text(text)
    scene = load_scene(path)
    plant = build_plant(scene)
    q_static = static_equilibrium(plant.system, plant.q0)[0].a[0][0]
    w = np.sqrt(plant.system.bodies[0].stiffness[0])
    r = simulate(scene, plant=plant)
    zeta, t = 0.05, r.t
    wd = w * np.sqrt(1 - zeta**2)
    exact = q_static * (1 - np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta * w / wd * np.sin(wd * t)))
    assert np.abs(r.values["q1"] - exact).max() < 1e-3 * abs(q_static)


@pytest.mark.parametrize("name", ["pendulum_free.toml", "beam_static.toml"])
def test_marker_position_alone_is_the_position_of_the_full_state(name):
    """Sensors read positions without Jacobians: the same numbers as the full marker state,
    on a deformed floating body (the swinging pendulum) and on a grounded one."""
    plant = build_plant(load_scene(SCENARIOS / name))
    system = plant.system
    integ = GeneralizedAlpha(system, plant.q0, plant.w0, step=1e-3, inputs=plant.inputs)
    integ.advance_to(0.05)
    q = integ.state.q
    assert max(np.abs(a).max() for a in q.a if a.size) > 1e-7       # deformed
    states = system.marker_states(q, range(len(system.markers)))
    for i in range(len(system.markers)):
        assert np.array_equal(system.marker_position(q, i), states[i].p), i
