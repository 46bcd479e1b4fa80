"""First-order geometric stiffening: the reduction's load cases against beam theory, and
the run-time term against the reduction's."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.integrate import quad
from scipy.optimize import brentq

from flexfmu.errors import FlexfmuError, InputError
from flexfmu.fe import BeamSection, Material, straight_beam
from flexfmu.mbs.body import BodyModel
from flexfmu.mbs.rotations import expm_so3
from flexfmu.modal.lumped import lump_point_mass, point_invariants
from flexfmu.modal.reduced_body import ReducedBody, Reduction, reduce
from flexfmu.modal.stiffening import CASES, PAIRS, case_fields
from flexfmu.scene import load_scene
from flexfmu.sim.plant import build_plant
from flexfmu.sim.run import simulate
from conftest import SCENARIOS

L = 2.0
SECTION_HEIGHT, SECTION_WIDTH = 0.1, 0.01
SECTION = BeamSection.rectangle(height_y=SECTION_HEIGHT, width_z=SECTION_WIDTH)
STEEL = Material(7700.0, 207e9, 0.3)


# the uniform steel beam of the tests, as a scene's body "beam" (its modes table to follow)
STEEL_BEAM = f"""
[materials.steel]
density = {STEEL.density}
youngs_modulus = {STEEL.youngs_modulus}
poisson_ratio = {STEEL.poisson_ratio}

[bodies.beam]
type = "flexible"
[bodies.beam.fe]
mesh = "beam"
material = "steel"
start = [0.0, 0.0, 0.0]
end = [{L}, 0.0, 0.0]
elements = 20
section = {{ shape = "rectangle", height_y = {SECTION_HEIGHT}, width_z = {SECTION_WIDTH} }}
rotary_inertia = false
"""


def cantilever(elements: int, n_modes: int = 6, *, tip: bool = False) -> ReducedBody:
    """The uniform beam along x clamped at its root, which holds the frame: its normal
    modes, and with ``tip`` the tip's constraint modes too (and its unit-force cases)."""
    fe = straight_beam([0, 0, 0], [L, 0, 0], elements, SECTION, STEEL, rotary_inertia=False)
    interface = (0, elements) if tip else (0,)
    return reduce(fe, Reduction(interface=interface, n_modes=n_modes, frame=0))


def shape_integral(n: int, weight) -> float:
    """int_0^1 weight(x) phi_n'(x)^2 dx / int_0^1 phi_n^2 dx for the exact mode n of the
    uniform cantilever of unit length."""
    root = brentq(lambda b: np.cos(b) * np.cosh(b) + 1, (n - 0.5) * np.pi - 0.6,
                  (n - 0.5) * np.pi + 0.6)
    s = (np.cosh(root) + np.cos(root)) / (np.sinh(root) + np.sin(root))
    phi = lambda x: np.cosh(root * x) - np.cos(root * x) - s * (np.sinh(root * x) - np.sin(root * x))
    slope = lambda x: root * (np.sinh(root * x) + np.sin(root * x)
                              - s * (np.cosh(root * x) - np.cos(root * x)))
    num = quad(lambda x: weight(x) * slope(x) ** 2, 0, 1, limit=200)[0]
    return num / quad(lambda x: phi(x) ** 2, 0, 1, limit=200)[0]


def southwell(n: int) -> float:
    """The Southwell coefficient of cantilever mode n: omega^2 = omega_0^2 + K Omega^2 for
    spin Omega about an axis through the root, K = int (L^2 - x^2)/2 phi'^2 / int phi^2."""
    return shape_integral(n, lambda x: 0.5 * (1 - x * x))


def flap_modes(body: ReducedBody) -> list:
    """Indices of the modes that bend out of plane (along z), lowest first."""
    return [k for k in range(body.n_modes)
            if np.abs(body.modes_t[:, 2, k]).max() > 10 * np.abs(body.modes_t[:, :2, k]).max()]


def test_centrifugal_stiffening_gives_the_southwell_coefficients():
    """Spin about z: G of omega_z^2 on the flap modes (unit modal mass) is the Southwell
    coefficient (1.1933, 6.4782, 17.860; exact mode shapes), to 1e-3 at 40 elements, the
    error falling at O(h^2)."""
    errors = {}
    for elements in (20, 40):
        body = cantilever(elements, n_modes=8)
        G = body.stiffening.inertial[CASES.index("omega_zz")]
        flaps = flap_modes(body)[:3]
        errors[elements] = np.array([G[k, k] / southwell(i + 1) - 1 for i, k in enumerate(flaps)])
    assert np.abs(errors[40]).max() < 1e-3
    assert np.all(errors[20] / errors[40] > 3.5)


def test_a_tip_compression_buckles_the_cantilever_at_eulers_load():
    """K - P G_tip = 0: the compressive tip load that buckles the cantilever, P = pi^2 E I
    / (4 L^2) about the weak axis, within 0.1 % (a Ritz bound from above)."""
    body = cantilever(20, tip=True)
    tip = int(np.flatnonzero(body.stiffening.nodes == 20)[0])
    G = body.stiffening.nodal[tip, 0]                   # unit tension along x at the tip
    mu = sla.eigh(G, np.diag(body.stiffness), eigvals_only=True)   # G v = (1/P) K v
    euler = np.pi**2 * STEEL.youngs_modulus * SECTION.iy / (4 * L**2)
    assert 1 / mu.max() == pytest.approx(euler, rel=1e-3) and 1 / mu.max() >= euler


def test_an_acceleration_along_the_beam_compresses_it_by_the_mass_beyond_each_section():
    """The a_x case (the frame accelerating along the beam, or gravity along -x): its
    d'Alembert load, -rho A per length along x, leaves the beam held at the root with
    N(x) = -rho A (L - x); on the flap modes (unit modal mass) G = -int (L - x) phi'^2 /
    int phi^2 = -(1/L) int_0^1 (1 - x) phi'^2 / int_0^1 phi^2 with the exact modes, to 1e-3
    at 40 elements."""
    body = cantilever(40)
    G = body.stiffening.inertial[CASES.index("a_x")]
    for i, k in enumerate(flap_modes(body)[:3]):
        assert G[k, k] == pytest.approx(-shape_integral(i + 1, lambda x: 1 - x) / L, rel=1e-3)


def test_spinning_beam_under_a_flap_load_settles_at_the_stiffened_deflection(tmp_path):
    """A cantilever on a hub spun up to 10 rad/s about z in 1 s, a 10 N tip force along z:
    the damped run settles where (K + Omega^2 G_zz) q = Phi^T F (the run-time term is the
    reduction's), 40 % less deflected than without the spin's tension, and without
    stiffening at the unstiffened deflection."""
    text = f"""
[scene]
name = "spinning_beam"
{STEEL_BEAM}[bodies.beam.modes]
interface = ["start", "end"]
frame = "start"
count = 4
damping = {{ ratio = 0.5 }}

[[joints]]
name = "hub"
type = "revolute"
body_i = "ground"
body_j = "beam"
at = [0.0, 0.0, 0.0]
axis = [0.0, 0.0, 1.0]
motion = {{ type = "spinup", omega = 10.0, ramp_time = 1.0 }}

[[loads]]
name = "flap"
type = "force"
body = "beam"
at = [{L}, 0.0, 0.0]
direction = [0.0, 0.0, 1.0]
signal = {{ type = "constant", value = 10.0 }}

[[sensors]]
name = "tip_z"
type = "position"
body = "beam"
at = [{L}, 0.0, 0.0]
component = "z"

[solver]
step = 1e-3
stiffening = STIFFENING

[output]
end_time = 3.0
interval = 1e-2
"""
    settled = {}
    for on in (True, False):
        path = tmp_path / f"spin_{on}.toml"
        path.write_text(text.replace("STIFFENING", "true" if on else "false"))
        scene = load_scene(path)
        r = simulate(scene)
        settled[on] = r.values["tip_z"][-1]
        assert np.ptp(r.values["tip_z"][r.t >= 2.5]) < 1e-3 * abs(settled[on])
    body = build_plant(load_scene(tmp_path / "spin_True.toml")).system.bodies[0]
    G = body.reduced.stiffening.inertial[CASES.index("omega_zz")]
    tip = body.reduced.modes_t[20]                                # (3, m)
    K = np.diag(body.stiffness)
    stiffened = tip[2] @ np.linalg.solve(K + 100.0 * G, 10.0 * tip[2])
    plain = tip[2] @ np.linalg.solve(K, 10.0 * tip[2])
    assert settled[True] == pytest.approx(stiffened, rel=2e-3)
    assert settled[False] == pytest.approx(plain, rel=2e-3)
    assert 0.55 < stiffened / plain < 0.65        # mode 1 alone: 173 / (173 + 1.19 * 100)


def test_stiffening_needs_the_terms(tmp_path):
    """A body from exported matrices (no elements, so no geometric stiffness) is refused
    with stiffening on, naming the body."""
    from test_readers import write_exports
    fe = straight_beam([0, 0, 0], [L, 0, 0], 10, SECTION, STEEL)
    stiff, mass, mapping, nodes = write_exports(fe, tmp_path, "mm")
    text = (SCENARIOS / "pendulum_torque.toml").read_text()
    start, end = text.index("[bodies.pendulum.fe]"), text.index("[bodies.pendulum.modes]")
    imported = (f'[bodies.pendulum.fe]\nmesh = "matrix_market"\nstiffness = "{stiff.name}"\n'
                f'mass = "{mass.name}"\nmapping = "{mapping.name}"\nnodes = "{nodes.name}"\n\n')
    path = tmp_path / "imported.toml"
    path.write_text((text[:start] + imported + text[end:]).replace(
        "rho_inf = 0.8", "rho_inf = 0.8\nstiffening = true").replace(
        'interface = ["start", "end"]', "interface = [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]]"))
    with pytest.raises(InputError, match=r"bodies\.pendulum = None: this body has no geometric"):
        build_plant(load_scene(path))


def test_a_spinning_plate_strip_stiffens_as_the_beam_it_resembles():
    """Shells: a 2 m x 0.1 m x 0.01 m steel strip clamped along its short edge, spun about
    its normal through that edge; the membrane tension of the spin on the first flap mode
    is the beam's Southwell coefficient 1.1933 (the strip's Poisson contraction aside),
    to 1 % at 40 x 2 elements, closer at 80 x 2 (seen +0.21 % and +0.20 %)."""
    from flexfmu.fe import fix
    from flexfmu.fe.mesh import rectangular_plate
    from flexfmu.modal.craig_bampton import craig_bampton
    from flexfmu.modal.stiffening import stiffening_terms
    errors = []
    for nx in (40, 80):
        plate = rectangular_plate([0, 0, 0], [L, 0.1], [nx, 2], 0.01, STEEL)
        clamped = fix(plate, plate.node_set("x0"))
        modes = craig_bampton(clamped, np.zeros(0, np.int64), 2).shapes
        st = stiffening_terms(clamped, modes, None, np.zeros(0, np.int64))
        G = st.inertial[CASES.index("omega_zz")]
        errors.append(G[0, 0] / southwell(1) - 1)
    assert abs(errors[1]) < abs(errors[0]) < 1e-2


def spun_strip(body: str, mesh: str, modes: int, stiffening: bool) -> str:
    """A 2 m x 0.1 m x 0.01 m steel strip (Poisson ratio 0: the beam it resembles) clamped
    along its short edge at x = 0 and spun about that edge (Y) to 20 rad/s in 5 s, 7 s in
    all: a shell spun about an edge, or the beam along its centre line; ``mesh`` is the FE
    table's body and ``body`` joins it (the hub) and the sensors at the tip's centre."""
    return f"""
[scene]
name = "spun_strip"
gravity = [0.0, 0.0, 0.0]
[materials.steel]
density = 7700.0
youngs_modulus = 207e9
poisson_ratio = 0.0
{mesh}
[bodies.strip.modes]
interface = [[0.0, 0.05, 0.0], [2.0, 0.05, 0.0]{', "x0"' if "plate" in mesh else ""}]
frame = [0.0, 0.05, 0.0]
count = {modes}
{body}""" + "".join(f"""
[[sensors]]
name = "{name}"
type = "displacement"
body = "strip"
at = [2.0, 0.05, 0.0]
frame = "body"
component = "{axis}"
""" for name, axis in (("w_tip", "z"), ("u_tip", "x"))) + f"""
[solver]
step = 1e-3
rho_inf = 0.8
stiffening = {str(stiffening).lower()}
[output]
end_time = 7.0
interval = 1e-2
"""


def spin_joint(body_j: str) -> str:
    return (f'[[joints]]\nname = "spin"\ntype = "revolute"\nbody_i = "ground"\n'
            f'body_j = "{body_j}"\nat = [0.0, 0.05, 0.0]\naxis = [0.0, 1.0, 0.0]\n'
            f'motion = {{ type = "spinup", omega = 20.0, ramp_time = 5.0 }}\n')


def spun_plate(nx: int, ny: int, modes: int, stiffening: bool = True) -> str:
    """The strip as a plate of nx x ny shell elements, its edge nodes welded to a hub."""
    mesh = (f'[bodies.strip]\ntype = "flexible"\n[bodies.strip.fe]\nmesh = "plate"\n'
            f'material = "steel"\norigin = [0.0, 0.0, 0.0]\nsize = [2.0, 0.1]\n'
            f'elements = [{nx}, {ny}]\nthickness = 0.01\n')
    hub = ('[bodies.hub]\ntype = "rigid"\nmass = 1.0\ninertia = [1e-3, 1e-3, 1e-3]\n'
           'position = [0.0, 0.05, 0.0]\n' + spin_joint("hub"))
    welds = "".join(f'[[joints]]\nname = "clamp{k}"\ntype = "fixed"\nbody_i = "hub"\n'
                    f'body_j = "strip"\nat = [0.0, {0.1 * k / ny}, 0.0]\n' for k in range(ny + 1))
    return spun_strip(hub + welds, mesh, modes, stiffening)


def diverged_peak(tmp_path, text: str, sensor: str) -> float:
    """The peak |sensor| of the scene ``text`` run without stiffening, which warns that it
    deforms beyond what the model holds: infinite where the run fails."""
    path = tmp_path / "linear.toml"
    path.write_text(text)
    with pytest.warns(UserWarning, match="exceeds 10% of its size"):
        try:
            return np.abs(simulate(load_scene(path)).values[sensor]).max()
        except FlexfmuError:
            return np.inf


def test_a_plate_spun_about_its_clamped_edge_against_a_finer_plate_and_the_beam(tmp_path):
    """Shells in motion: the strip spun up above its first flap frequency (13.2 rad/s)
    bends out of its plane under the hub's acceleration (tip peak 0.096 m) and is held by
    the membrane tension of the spin. Its tip at 20 x 2 shell elements (4 modes) and at
    40 x 4 (8 modes) against the beam of 40 elements (8 modes), whose stiffening the spin-up
    beams check against a geometrically exact cable: w within 4e-5 m and 2e-5 m, the
    foreshortened u within 2e-6 and 1e-6 m (seen 2.5e-5 and 9.5e-6, 1.4e-6 and 3.8e-7 m);
    the two plates within 4e-5 m of each other. Without stiffening the plate diverges."""
    beam_mesh = ('[bodies.strip]\ntype = "flexible"\n[bodies.strip.fe]\nmesh = "beam"\n'
                 'material = "steel"\nstart = [0.0, 0.05, 0.0]\nend = [2.0, 0.05, 0.0]\n'
                 'elements = 40\nsection = { shape = "rectangle", height_y = 0.1, '
                 'width_z = 0.01 }\nrotary_inertia = false\n')
    runs = {}
    for name, text in (("beam", spun_strip(spin_joint("strip"), beam_mesh, 8, True)),
                       ("coarse", spun_plate(20, 2, 4)), ("fine", spun_plate(40, 4, 8))):
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        r = simulate(load_scene(path))
        runs[name] = np.array([r.values["w_tip"], r.values["u_tip"]])
    assert 0.09 < runs["beam"][0].max() < 0.1 and runs["beam"][1].min() < -2e-3
    off = {k: np.abs(runs[k] - runs["beam"]).max(axis=1) for k in ("coarse", "fine")}
    assert off["coarse"][0] < 4e-5 and off["coarse"][1] < 2e-6
    assert off["fine"][0] < 2e-5 and off["fine"][1] < 1e-6
    assert np.abs(runs["coarse"] - runs["fine"]).max() < 4e-5
    assert diverged_peak(tmp_path, spun_plate(20, 2, 4, stiffening=False), "w_tip") > 1.0


ANCF_REFERENCE = Path(__file__).parent / "data" / "spinup_ancf.csv"


@pytest.mark.parametrize("omega, bound_v, bound_u", [(6, 6.5e-4, 1.9e-5), (4, 2.4e-4, 5.5e-6)])
def test_spin_up_beam_against_the_geometrically_exact_cable(tmp_path, omega, bound_v, bound_u):
    """R6 and R4 (SCENES.md): the scene's one body with stiffening against Exudyn's
    geometrically exact ANCF cable of 64 elements at 0.25 ms, every 20 ms
    (tests/data/spinup_ancf.csv, written by ``python -m benchmarks.spinup --reference``;
    its own error, from its convergence in elements and step, below 1e-6 m): v_tip within
    1e-3 m and u_tip, foreshortening included, within 1e-4 m over the 20 s, and within
    the bounds given here, 1.2 times what was seen (R6 5.4e-4 and 1.6e-5 m, R4 2.0e-4 and
    4.3e-6 m). Without stiffening the same body diverges, as its first bending frequency,
    3.80 rad/s, lies below the spin."""
    from benchmarks.spinup import variant
    reference = np.loadtxt(ANCF_REFERENCE, delimiter=",")
    columns = {6: (1, 2), 4: (3, 4)}[omega]
    r = simulate(load_scene(SCENARIOS / f"spinup_{omega}.toml"))
    every = np.searchsorted(r.t, reference[:, 0] - 1e-9)
    assert np.allclose(r.t[every], reference[:, 0], atol=1e-9)
    for sensor, column, bound in zip(("v_tip", "u_tip"), columns, (bound_v, bound_u)):
        assert np.abs(r.values[sensor][every] - reference[:, column]).max() < bound, sensor
    assert diverged_peak(tmp_path, variant(omega, stiffening=False), "v_tip") > 10.0


AUTO = ("stiffening = true ", "stiffening = \"auto\" ")


def test_auto_turns_stiffening_on_where_the_scene_needs_it_and_says_so(tmp_path):
    """``stiffening = "auto"`` (the default): R4's hub spins at up to 4 rad/s, which adds
    the Southwell share 1.1933 Omega^2 / omega_1^2 (132 %) to its first mode's stiffness:
    on, said with those figures, and the run is R4's with stiffening bit for bit. A tip
    tension of 20 kN on the clamped steel beam, and gravity of 10 g along it: on, with
    their shares of the first mode's stiffness from beam theory (seen 1744 % against
    1743.6 %, 45 % against 44.5 %). The same spin-up beam spun to 0.5 rad/s (2 %), the
    pendulum scenes (torque-driven, no prescribed spin) and the grounded structures: off,
    and said so."""
    import re
    from conftest import scenario_variant
    auto = build_plant(load_scene(scenario_variant(tmp_path, "spinup_4.toml", AUTO)))
    assert auto.scene.solver.stiffening is True and auto.system.stiffening
    share = float(re.search(r"of mode 1 \(0\.604 Hz\) of body 'beam' by (\d+)%",
                            auto.stiffening)[1])
    omega_1 = 2 * np.pi * auto.system.bodies[0].reduced.frequencies_hz[0]
    assert "'hub' spins up to 4 rad/s" in auto.stiffening
    assert share == pytest.approx(100 * southwell(1) * 16 / omega_1**2, abs=1.0)
    explicit = simulate(load_scene(SCENARIOS / "spinup_4.toml"))
    assert all(np.array_equal(simulate(auto.scene, plant=auto).values[k], v)
               for k, v in explicit.values.items())
    slow = build_plant(load_scene(scenario_variant(tmp_path, "spinup_4.toml", AUTO,
                                                   ("omega = 4.0", "omega = 0.5"))))
    assert slow.scene.solver.stiffening is False and "left out" in slow.stiffening
    for name in ("pendulum_torque.toml", "beam_static.toml"):
        plant = build_plant(load_scene(SCENARIOS / name))
        assert plant.scene.solver.stiffening is False
        assert plant.stiffening.startswith("stiffening left out: no prescribed spin, gravity")
    # a load at an interface node, and gravity along the clamped beam: T L^2 / EI and
    # rho A g L^3 / EI times int phi'^2 and int (1 - x) phi'^2 over int phi''^2 (mode 1)
    EI = STEEL.youngs_modulus * SECTION_HEIGHT * SECTION_WIDTH**3 / 12      # its soft plane
    beta4 = 1.8751040687119611**4
    for what, text, expected in (
            ("load 'tension' of up to 2e+04 N", TIP_LOADS.replace("BODY", "beam"),
             20e3 * L**2 / EI * shape_integral(1, lambda x: 1.0) / beta4),
            ("gravity 98.1 m/s^2", "",
             7.7 * 98.1 * L**3 / EI * shape_integral(1, lambda x: 1.0 - x) / beta4)):
        path = tmp_path / "column.toml"
        path.write_text(BEAM_COLUMN.replace("PULLER", text).replace("STIFFENING", '"auto"')
                        .replace('name = "beam_column"', 'name = "beam_column"\n'
                                 f'gravity = [{98.1 if not text else 0.0}, 0.0, 0.0]'))
        plant = build_plant(load_scene(path))
        share = re.search(rf"stiffening on: {re.escape(what)}, which changes the stiffness of mode 1 "
                          r"\(.* Hz\) of body 'beam' by (\d+)%", plant.stiffening)
        assert share and float(share[1]) == pytest.approx(100 * expected, rel=1e-2, abs=1.0), what
    with pytest.raises(InputError, match=r"solver\.stiffening = 'yes': must be true, false or"):
        load_scene(scenario_variant(tmp_path, "spinup_4.toml", ("stiffening = true ",
                                                                 "stiffening = \"yes\" ")))


@pytest.mark.parametrize("kernel", ["native", "python"])
def test_a_run_without_stiffening_says_when_its_spin_needs_it(kernel):
    """P2 spun over the top without stiffening: once its spin adds 5 % to a mode's
    stiffness (the out-of-plane bending, 3.3 Hz, at 5.5 rad/s; 47 % at the 17 rad/s it
    reaches), the run warns, naming the body, the mode and the setting, at the same
    instant in both paths. With stiffening, and in P2 as it is (a swing), no warning."""
    import warnings
    from dataclasses import replace
    from flexfmu.sim.watch import StiffeningWarning
    base = load_scene(SCENARIOS / "pendulum_torque.toml")
    spun = replace(base, loads=tuple(replace(load, signal=replace(load.signal, offset=1100.0))
                                     for load in base.loads))
    solver = replace(spun.solver, kernel=kernel)
    with pytest.warns(StiffeningWarning, match=r"body 'pendulum' at t = 2\.564 s: its spin of "
                      r"5\.5\d rad/s adds 5% to the stiffness of its mode 1 \(3\.29 Hz\)"
                      r".*set \[solver\] stiffening = true"):
        simulate(replace(spun, solver=solver))
    for scene in (replace(spun, solver=replace(solver, stiffening=True)),
                  replace(base, solver=solver)):
        with warnings.catch_warnings():
            warnings.simplefilter("error", StiffeningWarning)
            simulate(scene)


def lumped_tip(stiffening: bool):
    """The cantilever with a 50 kg point mass lumped at its tip, and the tip's index."""
    body = cantilever(20, tip=True)
    return lump_point_mass(body, 20, 50.0, np.zeros((3, 3)), stiffening=stiffening), 20


def test_a_node_mass_less_its_linear_part_is_the_point_the_invariants_hold():
    """The node mass's linear kinematics, G0 = [A^T, -skew(x + Phi q), Phi], give the mass
    matrix (off its modal block, where the invariants' modal mass is the identity) and the
    velocity products of the same point in the invariants (to round-off): so adding its
    second-order kinematics less G0's changes exactly the point's second order."""
    body, tip = lumped_tip(True)
    (nm,) = body.node_masses
    point = BodyModel("point", point_invariants(nm.point, np.vstack([nm.phi, 0 * nm.phi]),
                                                nm.mass, np.zeros((3, 3))),
                      np.zeros(body.n_modes), np.zeros((body.n_modes, body.n_modes)))
    rng = np.random.default_rng(3)
    A = expm_so3(rng.standard_normal(3))
    q, w = 0.01 * rng.standard_normal(body.n_modes), rng.standard_normal(6 + body.n_modes)
    (_, _), (G0, c0) = point._node_mass_maps(nm, A, q, w)
    M = point.mass_matrix(A, q)
    assert np.abs((M - nm.mass * G0.T @ G0)[:6]).max() < 1e-12 * np.abs(M).max()
    h = point.inertia_forces(A, q, w)
    assert np.abs(h - nm.mass * G0.T @ c0).max() < 1e-12 * np.abs(h).max()


def test_a_node_mass_keeps_the_mass_matrix_positive_at_any_deflection():
    """M = the beam's own + m G^T G at the tip: positive definite however far the tip
    deflects (here 0.3 m on the 2 m beam held at its root), as a kinetic energy must be
    (seen: its smallest eigenvalue 1.3e-7 of its largest, far above round-off)."""
    body, tip = lumped_tip(True)
    model = BodyModel.flexible(body)
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = rng.standard_normal(body.n_modes)
        q *= 0.3 / np.linalg.norm(body.modes_t[tip] @ q)
        M = model.mass_matrix(expm_so3(rng.standard_normal(3)), q)
        eig = np.linalg.eigvalsh(M)
        assert eig.min() > 1e-9 * eig.max()


def test_a_node_mass_carries_the_load_cases_it_replaces():
    """Lumped with stiffening, the tip moves with its foreshortening: to first order in q the
    modal force of its inertia and weight on dp/dq = Phi - H q is the stiffening of its
    d'Alembert load cases, -sum_c s_c G_c q with G_c = -m v_c(x) . H, for a frame that
    accelerates, turns faster and spins (all twelve cases at once, gravity in the first
    three); to 1e-6 of it at |q| ~ 1e-6."""
    body, tip = lumped_tip(True)
    (nm,) = body.node_masses
    with_it = BodyModel.flexible(body)
    without = BodyModel.flexible(dataclasses.replace(body, node_masses=()))
    rng = np.random.default_rng(11)
    A, g = expm_so3(rng.standard_normal(3)), np.array([0.0, -9.81, 0.0])
    q = 1e-6 * rng.standard_normal(body.n_modes)
    w = np.concatenate([rng.standard_normal(6), np.zeros(body.n_modes)])
    w_dot = np.concatenate([rng.standard_normal(6), np.zeros(body.n_modes)])

    def modal_force(model):
        f = model.gravity_forces(np.zeros(3), A, q, g) - model.inertia_forces(A, q, w) \
            - model.mass_matrix(A, q) @ w_dot
        return f[6:]
    om = w[3:6]
    s = np.concatenate([A.T @ (w_dot[:3] - g), w_dot[3:6], [om[i] * om[j] for i, j in PAIRS]])
    G = -nm.mass * np.einsum("ci,ikl->ckl", case_fields(nm.point[None, :])[:, 0, :], nm.H)
    expected = -np.einsum("c,ckl,l->k", s, G, q)
    got = modal_force(with_it) - modal_force(without)
    assert np.abs(got - expected).max() < 1e-6 * np.abs(expected).max()


def test_the_pendulum_spun_over_the_top_against_the_chain(tmp_path):
    """P2 driven to 18 rad/s in 5 s (1100 + 300 sin 3t N m) against eight welded segments:
    the one body is off by 6.0e-4 m at 3 s and 1.5e-3 m at 5 s; with stiffening, the 50 kg
    tip moving with its foreshortening brings it to 6.4e-5 and 1.5e-4 m (seen; bounds 1.3
    times that)."""
    from benchmarks.frames import segmented
    def spin(text, stiff):
        text = text.replace("offset = 1000.0", "offset = 1100.0")
        return text.replace("rho_inf = 0.8", f"rho_inf = 0.8\nstiffening = {stiff}")
    runs = {}
    base = (SCENARIOS / "pendulum_torque.toml").read_text()
    for name, text in (("chain", spin(segmented(8, attached=False), "false")),
                       ("linear", spin(base, "false")), ("stiffening", spin(base, "true"))):
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        runs[name] = simulate(load_scene(path))
    t = runs["chain"].t
    gap = {k: [np.hypot(runs[k].values["tip_x"] - runs["chain"].values["tip_x"],
                        runs[k].values["tip_y"] - runs["chain"].values["tip_y"])[t <= s].max()
               for s in (3.0, 5.0)] for k in ("linear", "stiffening")}
    assert 5e-4 < gap["linear"][0] < 7e-4 and 1.3e-3 < gap["linear"][1] < 1.7e-3
    assert gap["stiffening"][0] < 8.5e-5 and gap["stiffening"][1] < 2e-4


BEAM_COLUMN = f"""
[scene]
name = "beam_column"
{STEEL_BEAM}[[bodies.beam.supports]]
nodes = "start"
[bodies.beam.modes]
interface = ["end"]
count = 6

PULLER

[[sensors]]
name = "tip_y"
type = "displacement"
body = "beam"
at = [{L}, 0.0, 0.0]
component = "y"

[solver]
initial_state = "static"
stiffening = STIFFENING

[output]
end_time = 1e-3
interval = 1e-3
"""
TIP_LOADS = """
[[loads]]
name = "tension"
type = "force"
body = "BODY"
at = [2.0, 0.0, 0.0]
direction = [1.0, 0.0, 0.0]
signal = { type = "constant", value = 20000.0 }

[[loads]]
name = "side"
type = "force"
body = "BODY"
at = [2.0, 0.0, 0.0]
direction = [0.0, 1.0, 0.0]
signal = { type = "constant", value = 100.0 }
"""
WELDED_PULLER = """
[bodies.puller]
type = "rigid"
mass = 1.0
inertia = [1e-3, 1e-3, 1e-3]
position = [2.0, 0.0, 0.0]

[[joints]]
name = "weld"
type = "fixed"
body_i = "beam"
body_j = "puller"
at = [2.0, 0.0, 0.0]
"""


@pytest.mark.parametrize("through", ["load", "weld"])
def test_a_tension_at_the_tip_stiffens_the_cantilever_as_a_beam_column(tmp_path, through):
    """A 20 kN tension at the tip of the clamped beam, applied there or through a welded
    body (the joint's reaction), and 100 N sideways: the static tip deflection is the
    beam-column's F/T (L - tanh(kL)/k), k^2 = T/EI (Timoshenko & Gere, Theory of Elastic
    Stability, sec. 1.11), 16 % below F L^3 / (3 EI), to 1e-3; without stiffening it is
    the latter."""
    EI = STEEL.youngs_modulus * SECTION.iz
    T, F = 20000.0, 100.0
    k = np.sqrt(T / EI)
    column = F / T * (L - np.tanh(k * L) / k)
    plain = F * L**3 / (3 * EI)
    puller = WELDED_PULLER + TIP_LOADS.replace("BODY", "puller") if through == "weld" \
        else TIP_LOADS.replace("BODY", "beam")
    deflection = {}
    for on in (True, False):
        path = tmp_path / f"{through}_{on}.toml"
        path.write_text(BEAM_COLUMN.replace("PULLER", puller)
                        .replace("STIFFENING", "true" if on else "false"))
        deflection[on] = simulate(load_scene(path)).values["tip_y"][0]
    assert deflection[True] == pytest.approx(column, rel=1e-3)
    assert deflection[False] == pytest.approx(plain, rel=1e-3)
    assert 0.8 < column / plain < 0.9
