"""Multibody dynamics: conservation, rigid limit, convergence order, constraints."""

from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flexfmu.fe import BeamSection, Material, straight_beam
from flexfmu.integrate.generalized_alpha import GeneralizedAlpha
from flexfmu.mbs.body import BodyModel
from flexfmu.mbs.joints import Joint, JointKind
from flexfmu.mbs.markers import Marker
from flexfmu.mbs.rotations import expm_so3
from flexfmu.mbs.system import System
from flexfmu.modal.reduced_body import Reduction, reduce
from flexfmu.scene import load_scene
from flexfmu.sim.pid import DiscretePID
from flexfmu.sim.plant import build_plant
from flexfmu.sim.run import simulate
from conftest import SCENARIOS, scenario_variant

G = np.array([0.0, -9.81, 0.0])
I3 = np.eye(3)
L = 2.0
SECTION = BeamSection.rectangle(height_y=0.1, width_z=0.01)


def flexible_pendulum(E_scale=1.0, n_modes=4, elements=10):
    """Scene P built directly: beam on a revolute joint at the root, 50 kg tip mass welded
    to the tip node, no damping."""
    mat = Material(7700.0, 207e9 * E_scale, 0.3)
    fe = straight_beam([0, 0, 0], [L, 0, 0], elements, SECTION, mat)
    beam = BodyModel.flexible(reduce(fe, Reduction(interface=(0, elements), n_modes=n_modes)))
    tip = BodyModel.rigid("tip", 50.0, np.diag([0.05] * 3))
    markers = [Marker(-1, np.zeros(3), I3), Marker(0, np.zeros(3), I3, node=0),
               Marker(0, np.array([L, 0, 0]), I3, node=elements), Marker(1, np.zeros(3), I3)]
    joints = [Joint("motor", JointKind.REVOLUTE, 0, 1), Joint("weld", JointKind.FIXED, 2, 3)]
    system = System([beam, tip], markers, joints, gravity=G)
    return system, system.initial_configuration([[0, 0, 0], [L, 0, 0]])


def compound_pendulum_angle(times, rotary=True):
    """Rigid beam + tip mass about the pin: J theta'' = -m g l_c cos(theta)."""
    rho, A = 7700.0, SECTION.area
    mb = rho * A * L
    J = mb * L**2 / 3 + (rho * L * SECTION.iz if rotary else 0.0) + 50 * L**2 + 0.05
    mgl = (mb * L / 2 + 50 * L) * 9.81
    sol = solve_ivp(lambda t, y: [y[1], -mgl * np.cos(y[0]) / J], [0, times[-1]], [0, 0],
                    t_eval=times, rtol=1e-12, atol=1e-12)
    return sol.y[0]


def run(system, q0, h, t_end, rho_inf=1.0, times=None):
    integ = GeneralizedAlpha(system, q0, np.zeros(system.n), step=h, rho_inf=rho_inf)
    out = []
    for t in (times if times is not None else [t_end]):
        integ.advance_to(t)
        out.append(integ.get_state())
    return integ, out


def test_energy_is_conserved_and_its_error_converges():
    """Undamped, unforced P with rho_inf = 1: the total energy is a constant of the motion.
    Its largest drift over 0.5 s (sampled every 10 ms) relative to the gravity scale falls
    at the method's order 2 (seen 2.1e-6, 5.2e-7, 1.3e-7: observed orders 2.00, 2.00); a
    missing velocity-product (Coriolis) term would leave an O(1) drift that no step
    removes."""
    system, q0 = flexible_pendulum()
    times = np.arange(1, 51) * 0.01
    e0 = system.energy(q0, np.zeros(system.n))["total"]
    drifts = []
    for h in (1e-3, 5e-4, 2.5e-4):
        _, states = run(system, q0, h, 0.5, times=times)
        energies = [system.energy(s.q, s.w) for s in states]
        scale = max(abs(e["gravity"]) for e in energies)
        drifts.append(max(abs(e["total"] - e0) for e in energies) / scale)
        assert max(e["elastic"] for e in energies) > 0 and \
            max(e["kinetic"] for e in energies) > 0.1 * scale     # the beam swings and bends
        assert max(np.abs(system.constraints(s.q)[0]).max() for s in states) < 1e-9
    assert drifts[0] < 3e-6
    orders = np.log2(np.array(drifts[:-1]) / np.array(drifts[1:]))
    assert np.all(np.abs(orders - 2.0) < 0.3), orders


def test_energy_balance_of_a_driven_damped_swing():
    """P2 (motor torque 1000 + 300 sin 3t, damping beta K) for 1 s: E(t) - E(0) equals the
    work of the applied loads minus the structural dissipation, integral of
    (Q_loads . w - w^T D w) dt (trapezoidal rule on the steps). The balance's error falls at
    order 2 (seen 2.7e-3, 6.6e-4, 1.7e-4 of the 163 J of work): a load, a damping force or
    an inertia term wrong in the equations of motion would leave it at O(1)."""
    plant = build_plant(load_scene(SCENARIOS / "pendulum_torque.toml"))
    system = plant.system
    _, D = system.modal_matrices()

    def power(q, w, t):
        return system.load_forces(q, w, t, plant.inputs) @ w - w @ D @ w

    errors = []
    for h in (1e-3, 5e-4, 2.5e-4):
        integ = GeneralizedAlpha(system, plant.q0, plant.w0, step=h, rho_inf=1.0,
                                 inputs=plant.inputs)
        energy = [system.energy(plant.q0, plant.w0)["total"]]
        p = [power(plant.q0, plant.w0, 0.0)]
        for k in range(1, int(round(1.0 / h)) + 1):
            integ.advance_to(k * h)
            energy.append(system.energy(integ.state.q, integ.state.w)["total"])
            p.append(power(integ.state.q, integ.state.w, k * h))
        p = np.array(p)
        work = np.concatenate([[0.0], np.cumsum(0.5 * h * (p[1:] + p[:-1]))])
        errors.append(np.abs(np.array(energy) - energy[0] - work).max() / np.abs(work).max())
    assert errors[-1] < 3e-4
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 2.0) < 0.3), orders


def test_rigid_limit_matches_compound_pendulum():
    system, q0 = flexible_pendulum(E_scale=1e6)
    times = np.linspace(0.0, 1.0, 6)
    _, states = run(system, q0, 1e-3, 1.0, rho_inf=0.8, times=times)
    tips = np.array([s.q.r[1] for s in states])
    theta = compound_pendulum_angle(times)
    ref = np.stack([L * np.cos(theta), L * np.sin(theta), 0 * theta], axis=1)
    assert np.abs(tips - ref).max() < 2e-5
    # leaving out the rotary inertia of the section would be seen
    wrong = compound_pendulum_angle(times, rotary=False)
    assert np.abs(L * np.sin(wrong) - tips[:, 1]).max() > 5 * np.abs(tips - ref).max()


@pytest.mark.parametrize("rho_inf, steps", [
    pytest.param(0.0, (2.5e-4, 1.25e-4), marks=pytest.mark.slow), (0.5, (5e-4, 2.5e-4)),
    (0.8, (1e-3, 5e-4)), (1.0, (1e-3, 5e-4))])
def test_second_order_convergence(rho_inf, steps):
    """The tip's error at 0.3 s against a run at an eighth of the smaller step falls as h^2
    for every spectral radius, from the most dissipative (0) to none (1) (Chung & Hulbert
    1993). The more numerical dissipation, the smaller the steps where that order shows
    (seen: at rho_inf = 0 the error is not yet monotone from 1 to 0.5 ms, then falls at
    order 2.26 from 0.25 ms; at 0.5, order 2.27 from 0.5 ms; at 0.8 and 1, 2.0 from 1 ms)."""
    system, q0 = flexible_pendulum(n_modes=2, elements=6)

    def tip(h):
        integ = GeneralizedAlpha(system, q0, np.zeros(system.n), step=h, rho_inf=rho_inf,
                                 newton_tol=1e-13)
        integ.advance_to(0.3)
        return integ.state.q.r[1]

    reference = tip(steps[-1] / 8)
    e1, e2 = (np.linalg.norm(tip(h) - reference) for h in steps)
    assert abs(np.log2(e1 / e2) - 2.0) < 0.35


def test_state_round_trip_is_bit_identical():
    system, q0 = flexible_pendulum(n_modes=2, elements=6)
    integ = GeneralizedAlpha(system, q0, np.zeros(system.n), step=1e-3)
    integ.advance_to(0.05)
    saved = integ.get_state()
    integ.advance_to(0.1)
    first = integ.get_state()
    integ.set_state(saved)
    integ.advance_to(0.1)
    second = integ.get_state()
    assert np.array_equal(first.q.r, second.q.r) and np.array_equal(first.w, second.w)
    assert np.array_equal(first.lam, second.lam)


def test_error_controlled_step():
    """The error falls with the tolerance; the controller rejects and retries steps."""
    system, q0 = flexible_pendulum(n_modes=2, elements=6)
    ref = run(system, q0, 1e-4, 0.5)[1][0].q.r[1]
    errors, steps = [], []
    for tol in (1e-5, 1e-7):
        integ = GeneralizedAlpha(system, q0, np.zeros(system.n), step=1e-2, tolerance=tol)
        integ.advance_to(0.5)
        errors.append(np.linalg.norm(integ.state.q.r[1] - ref))
        steps.append(integ.n_steps)
        assert integ.state.t == pytest.approx(0.5, abs=1e-12)
    assert errors[1] < errors[0] / 10 and steps[1] > steps[0]


def test_jacobian_reuse_gives_the_same_answer():
    system, q0 = flexible_pendulum(n_modes=2, elements=6)
    """Both converge to the Newton tolerance; with 1e-13 they agree to ~1e-11 m."""
    a = GeneralizedAlpha(system, q0, np.zeros(system.n), step=1e-3, newton_tol=1e-13)
    b = GeneralizedAlpha(system, q0, np.zeros(system.n), step=1e-3, newton_tol=1e-13,
                         reuse_across_steps=True)
    a.advance_to(0.3)
    b.advance_to(0.3)
    assert b.n_factorizations < a.n_factorizations / 5
    assert np.abs(a.state.q.r[1] - b.state.q.r[1]).max() < 1e-10


def test_input_jump_is_the_change_of_the_index1_accelerations():
    plant = build_plant(load_scene(SCENARIOS / "pendulum_pid.toml"))
    integ = GeneralizedAlpha(plant.system, plant.q0, plant.w0, inputs=plant.inputs)
    integ.advance_to(0.05)
    s = integ.state
    before, after = {"motor_torque": 0.0}, {"motor_torque": 800.0}
    d_w_dot, d_lam = plant.system.input_jump(s.q, s.w, s.t, before, after)
    w0, l0 = plant.system.accelerations(s.q, s.w, s.t, before)
    w1, l1 = plant.system.accelerations(s.q, s.w, s.t, after)
    assert np.abs(d_w_dot - (w1 - w0)).max() < 1e-9 * np.abs(w1 - w0).max()
    assert np.abs(d_lam - (l1 - l0)).max() < 1e-9 * np.abs(l1 - l0).max()


def test_input_jump_at_the_last_newton_iterate_costs_no_accuracy():
    """The integrator evaluates the jump where its last Newton iteration formed the marker
    states, M and Phi_q: one Newton increment (a predictor correction) away from q. The
    jump differs from the one formed at q by under 1e-6 of it, and a P3 loop with it
    follows the loop with jumps formed at q to 1e-11 m (seen: 2.3e-12 m)."""
    plant = build_plant(load_scene(SCENARIOS / "pendulum_pid.toml"))
    integ = GeneralizedAlpha(plant.system, plant.q0, plant.w0, inputs={"motor_torque": 0.0})
    integ.advance_to(0.05)
    s = integ.state.copy()
    exact = plant.system.input_jump(s.q, s.w, s.t, {"motor_torque": 0.0},
                                    {"motor_torque": 800.0})[0]
    integ.inputs["motor_torque"] = 800.0
    integ.advance_to(0.05)                        # applies the jump, takes no step
    applied = integ.state.w_dot - s.w_dot
    assert 0 < np.abs(applied - exact).max() < 1e-6 * np.abs(exact).max()

    def loop(at_q):
        integ = GeneralizedAlpha(plant.system, plant.q0, plant.w0, inputs=plant.inputs)
        pid = DiscretePID(5000.0, 7000.0, 1300.0, 1e-3, 0.05)
        tip = []
        for k in range(500):
            y = plant.measure(integ.state.q, integ.state.w, integ.inputs)["tip_y"]
            tip.append(y)
            integ.inputs["motor_torque"] = pid.update(y)
            if at_q:
                integ.state.q_eval = None             # the jump formed at q itself
            integ.advance_to((k + 1) * 1e-3)
        return np.array(tip)
    assert np.abs(loop(True) - loop(False)).max() < 1e-11


def test_zero_order_hold_loop_stays_second_order():
    """P3's PID changes the torque every 1 ms; the restart at each jump keeps the order
    (without it the error fell only as h: 2.9e-4 m at h = 1 ms over 10 s)."""
    scene = load_scene(SCENARIOS / "pendulum_pid.toml")
    scene = replace(scene, output=replace(scene.output, end_time=0.5))
    plant = build_plant(scene)
    runs = {h: simulate(replace(scene, solver=replace(scene.solver, step=h)), plant=plant)
            for h in (1e-3, 5e-4, 1.25e-4)}
    err = [np.abs(runs[h].values["tip_y"] - runs[1.25e-4].values["tip_y"]).max()
           for h in (1e-3, 5e-4)]
    assert err[0] < 5e-6                           # seen: 8.9e-7 m (2 s)
    assert err[0] / err[1] == pytest.approx(4.0, abs=1.0)


def test_sparse_iteration_matrix_gives_the_dense_answer():
    system, q0 = flexible_pendulum(n_modes=2, elements=6)
    dense = GeneralizedAlpha(system, q0, np.zeros(system.n), step=1e-3)
    sparse = GeneralizedAlpha(system, q0, np.zeros(system.n), step=1e-3)
    sparse.SPARSE_FROM = 1                       # this small system through SuperLU too
    dense.advance_to(0.2)
    sparse.advance_to(0.2)
    assert np.abs(dense.state.q.r - sparse.state.q.r).max() < 1e-12


def test_the_iteration_matrix_turns_sparse_at_its_size_threshold(tmp_path):
    """A chain of 16 flexible links (256 coordinates and 80 constraint rows: 336 unknowns,
    above SPARSE_FROM = 300) is factored by SuperLU, a single link (21) densely by LAPACK,
    and forcing the large one dense gives the same step to round-off."""
    import scipy.sparse.linalg as spla
    from benchmarks.scaling import chain_scene
    path = tmp_path / "chain.toml"
    results = {}
    for links in (1, 16):
        path.write_text(chain_scene(links))
        plant = build_plant(replace(load_scene(path),
                                    solver=replace(load_scene(path).solver, kernel="python")))
        for sparse_from in (GeneralizedAlpha.SPARSE_FROM, 10**9):
            integ = GeneralizedAlpha(plant.system, plant.q0, plant.w0, step=1e-3)
            integ.SPARSE_FROM = sparse_from
            integ.step()
            results[links, sparse_from] = (integ.state.q.r.copy(),
                                           isinstance(getattr(integ._lu[0], "__self__", None),
                                                      spla.SuperLU))
    assert results[16, GeneralizedAlpha.SPARSE_FROM][1] and not results[16, 10**9][1]
    assert not results[1, GeneralizedAlpha.SPARSE_FROM][1]
    assert np.abs(results[16, GeneralizedAlpha.SPARSE_FROM][0] - results[16, 10**9][0]).max() < 1e-13


def test_the_two_frames_differ_at_second_order_in_the_deformation(tmp_path):
    """Mean-axis modes and modes attached at the hinge span the same motions, so the two
    pendulums agree to first order in the deformation; 10x stiffer (a tenth of the
    deflection), their difference on 1 s of P2 shrinks by far more than 10 (second order)."""
    def tip(E, frame):
        interface = 'interface = ["start", "end"]'
        path = scenario_variant(tmp_path, "pendulum_torque.toml",
                                ("youngs_modulus = 207e9", f"youngs_modulus = {E}"),
                                (interface, interface + ("\nframe = \"start\"" if frame else "")),
                                ("end_time = 5.0", "end_time = 1.0"))
        r = simulate(load_scene(path))
        return np.column_stack([r.values["tip_x"], r.values["tip_y"]])
    soft, stiff = (np.abs(tip(E, True) - tip(E, False)).max() for E in ("207e9", "2070e9"))
    assert 1e-6 < soft < 1e-3
    assert soft / stiff > 50


def test_rigid_body_at_its_centre_of_mass_skips_only_zero_terms():
    """A rigid body with its frame at the centre of mass takes the short path (constant M,
    Euler's equations); the same body with its frame 0.3 m off the centre takes the general
    one. Tumbling under gravity, both give the same centre-of-mass acceleration and
    angular acceleration: r_C'' = r_O'' + A (omega' x c + omega x (omega x c))."""
    m, J_c, c = 3.0, np.diag([0.2, 0.5, 0.7]), np.array([0.3, -0.1, 0.2])
    centred = BodyModel.rigid("centred", m, J_c)
    S = m * c
    skew_S = np.array([[0, -S[2], S[1]], [S[2], 0, -S[0]], [-S[1], S[0], 0]])
    offset_inv = replace(centred.inv, first_moment=S, translation_rotation=-skew_S,
                         inertia=J_c + m * (c @ c * I3 - np.outer(c, c)))
    offset = BodyModel("offset", offset_inv, np.zeros(0), np.zeros((0, 0)))
    assert centred._constant_mass is not None and offset._constant_mass is None
    A = expm_so3(np.array([0.3, -0.7, 0.4]))
    omega = np.array([2.0, -1.0, 3.0])
    rc_dot = np.array([0.5, 0.2, -0.1])
    accelerations = []
    for body, r, r_dot in ((centred, np.zeros(3), rc_dot),
                           (offset, -A @ c, rc_dot - A @ np.cross(omega, c))):
        system = System([body], gravity=G)
        q = system.initial_configuration([r])
        q.A[0] = A
        w_dot, _ = system.accelerations(q, np.concatenate([r_dot, omega]), 0.0, {})
        accelerations.append(w_dot)
    (a_c, al_c), (a_o, al_o) = ((w[:3], w[3:]) for w in accelerations)
    assert np.allclose(al_c, al_o, atol=1e-12)
    assert np.allclose(a_c, a_o + A @ (np.cross(al_o, c) + np.cross(omega, np.cross(omega, c))),
                       atol=1e-12)
    assert not np.allclose(al_c, 0.0)


def test_a_deformed_body_in_free_fall_moves_as_without_gravity():
    """Equivalence principle: a free flexible beam, spinning and vibrating, falls under
    gravity exactly as it moves without it, shifted by g t^2 / 2. This holds because the
    translation-rotation block is -skew(S(q)), the S(q) gravity acts on; the nodal
    rotation field T^T M R1_k in its place leaves a spurious torque of order q g."""
    from flexfmu.modal.invariants import rotation_field, translation_vectors
    fe = straight_beam([0, 0, 0], [L, 0, 0], 10, SECTION, Material(7700.0, 207e9, 0.3))
    reduced = reduce(fe, Reduction(n_modes=3))
    MR1 = fe.mass @ rotation_field(fe, reduced.modes_t).reshape(fe.n_dof, 9)
    nodal = replace(reduced.invariants, first_moment_q=np.einsum(
        "ni,njk->kij", translation_vectors(fe), MR1.reshape(fe.n_dof, 3, 3)))
    w0 = np.concatenate([[0.1, 0.0, 0.0], [0.3, -0.5, 2.0], [0.5, -0.3, 0.2]])

    def fall(inv, g):
        body = BodyModel(reduced.name, inv, reduced.stiffness, reduced.damping, reduced)
        system = System([body], gravity=np.asarray(g, float))
        integ = GeneralizedAlpha(system, system.initial_configuration(), w0, step=1e-3)
        integ.advance_to(0.5)
        q = integ.get_state().q
        return np.concatenate([q.r[0] - 0.5 * np.asarray(g) * 0.25, q.A[0].ravel(), q.a[0]])

    for inv, bound in ((reduced.invariants, 1e-12), (nodal, None)):
        deviation = np.abs(fall(inv, G) - fall(inv, [0, 0, 0])).max()
        if bound is not None:
            assert deviation < bound
        else:
            assert deviation > 1e-6
