"""The linearized plant: minimal coordinates (no spurious zero eigenvalues), its flexible
frequencies against an independent FE eigen-solve, its step response against the nonlinear
plant, and the files a control engineer loads."""

from dataclasses import replace

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.io import loadmat
from scipy.signal import StateSpace, lsim

from conftest import SCENARIOS
from flexfmu.cli import main
from flexfmu.fe.selection import fix
from flexfmu.modal.eigen import normal_modes
from flexfmu.scene import load_scene
from flexfmu.sim.linearize import linearize
from flexfmu.sim.plant import build_plant
from flexfmu.sim.run import make_integrator

P3_TORQUE = 1131.7          # N m: P3's settled torque, the tip at 0.05 m


@pytest.fixture(scope="module")
def p3():
    return load_scene(SCENARIOS / "pendulum_pid.toml")


def pinned_with_tip_mass(scene, count):
    """The pendulum's FE model pinned at the root (free about z only) with the 50 kg tip
    mass (0.05 kg m^2) on the tip node: the structure the joint and the weld make."""
    model = scene.bodies["pendulum"].model
    tip = int(np.argmin(np.linalg.norm(model.coords - [2.0, 0.0, 0.0], axis=1)))
    root = int(np.argmin(np.linalg.norm(model.coords, axis=1)))
    rows = model.dofs_of(np.array([tip]), np.arange(6))
    lumped = sp.coo_matrix(([50.0] * 3 + [0.05] * 3, (rows, rows)), shape=model.mass.shape)
    model = replace(model, mass=(model.mass + lumped).tocsr())
    return normal_modes(fix(model, [root], ("ux", "uy", "uz", "rx", "ry")), count)


def frequencies(model):
    """|lambda| / 2 pi of each eigenvalue pair, ascending [Hz] (the undamped frequency of
    a mode under its proportional damping)."""
    return np.sort(np.abs(np.linalg.eigvals(model.A)))[::2] / (2 * np.pi)


def test_minimal_coordinates_and_the_zero_eigenvalues_that_are_physical(p3):
    """At P3's operating point: 11 minimal coordinates (16 body coordinates less the
    revolute joint's 5 equations), no eigenvalue at zero, and one unstable pole (the
    pendulum held above horizontal by a constant torque: gravity's moment grows as it
    rises); without gravity, exactly one double zero: the free rotation about the joint."""
    model = linearize(p3, {"motor_torque": P3_TORQUE})
    poles = np.linalg.eigvals(model.A)
    assert model.A.shape == (22, 22) and model.B.shape == (22, 1) and model.C.shape == (4, 22)
    assert np.sum(np.abs(poles) < 1e-6) == 0 and np.sum(poles.real > 1e-9) == 1
    assert model.y0[1] == pytest.approx(0.05, abs=2e-3)      # tip_y at the operating point
    free = linearize(replace(p3, gravity=(0.0, 0.0, 0.0)), {"motor_torque": 0.0}, at="initial")
    assert np.sum(np.abs(np.linalg.eigvals(free.A)) < 1e-6) == 2


def test_flexible_frequencies_against_the_pinned_fe_model(p3):
    """Without gravity the first five flexible frequencies of the linear model are those
    of the FE model pinned at the root with the tip mass to 0.1 % (the Craig-Bampton
    truncation); at P3's operating point the in-plane ones are too, while the out-of-plane
    one moves by 0.26 %: the tip's weight couples it with the roll of the beam, which the
    FE eigen-solve (no preload) leaves out."""
    fe = pinned_with_tip_mass(p3, 6).frequencies_hz
    free = frequencies(linearize(replace(p3, gravity=(0.0, 0.0, 0.0)), {"motor_torque": 0.0},
                                 at="initial"))
    assert free[0] < 1e-9                                    # the free rotation
    assert np.abs(free[1:6] / fe[:5] - 1).max() < 1e-3
    loaded = frequencies(linearize(p3, {"motor_torque": P3_TORQUE}))[1:6]
    assert np.abs(loaded[[1, 3]] / fe[[1, 3]] - 1).max() < 1e-3      # 9.2 and 28.6 Hz
    assert 1e-3 < abs(loaded[0] / fe[0] - 1) < 1e-2                 # 0.55 Hz out of plane


def test_step_response_against_the_nonlinear_plant(p3):
    """1 N m more torque at P3's operating point for 2 s: the linear model's tip response
    within 1 % of the nonlinear plant's (both less the operating point)."""
    model = linearize(p3, {"motor_torque": P3_TORQUE})
    t = np.arange(2001) * 1e-3
    _, y_lin, _ = lsim(StateSpace(model.A, model.B, model.C, model.D), np.ones_like(t), t)
    scene = replace(p3, controller=None, inputs={"motor_torque": P3_TORQUE},
                    solver=replace(p3.solver, initial_state="static", kernel="python"))
    tips = []
    for torque in (P3_TORQUE, P3_TORQUE + 1.0):
        plant = build_plant(scene)
        integ = make_integrator(plant)
        integ.inputs["motor_torque"] = torque
        tip = []
        for time_k in t:
            integ.advance_to(time_k)
            s = integ.state
            tip.append(plant.measure(s.q, s.w, integ.inputs, time_k)["tip_y"])
        tips.append(np.array(tip))
    response = tips[1] - tips[0]
    assert response[-1] > 1e-4                                # the tip does rise
    assert np.abs(y_lin[:, 1] - response).max() < 0.01 * np.abs(response).max()


def test_the_model_files_load_where_control_engineers_work(p3, tmp_path, capsys):
    """flexfmu linearize writes .mat (scipy.io reads back A, B, C, D and the names, as
    MATLAB's ss takes them) and .npz; python-control builds the StateSpace."""
    scenario = str(SCENARIOS / "pendulum_pid.toml")
    assert main(["linearize", scenario, "--at", "static", "--inputs",
                 f"motor_torque={P3_TORQUE}", "--out", str(tmp_path / "p3.mat")]) == 0
    assert "22 states, 1 inputs, 4 outputs" in capsys.readouterr().out
    data = loadmat(tmp_path / "p3.mat")
    assert data["A"].shape == (22, 22) and data["B"].shape == (22, 1)
    assert [str(x[0]) for x in data["inputs"][0]] == ["motor_torque"]
    assert [str(x[0]) for x in data["outputs"][0]] == ["tip_x", "tip_y", "tip_z", "motor_torque"]
    assert main(["linearize", scenario, "--inputs", f"motor_torque={P3_TORQUE}", "--out",
                 str(tmp_path / "p3.npz")]) == 0
    saved = np.load(tmp_path / "p3.npz")
    assert np.array_equal(saved["A"], data["A"]) and list(saved["state_units"][:3]) == ["rad"] * 3
    control = pytest.importorskip("control")
    ss = linearize(p3, {"motor_torque": P3_TORQUE}).state_space()
    assert isinstance(ss, control.StateSpace) and ss.ninputs == 1 and ss.noutputs == 4
    assert main(["linearize", scenario, "--inputs", "torque=1", "--out",
                 str(tmp_path / "x.npz")]) == 2
    assert "not an input of the scene" in capsys.readouterr().err


def test_the_pid_loop_closed_on_the_linear_model(p3):
    """P3's PID (1 ms, zero-order hold) closed on the linear model (sampled by
    python-control) and on the nonlinear plant, both from the operating point with the
    reference raised by 1 mm and the integrator holding the operating torque: the tip
    responses agree to 2 % of their 1 mm step over 3 s."""
    control = pytest.importorskip("control")
    from flexfmu.sim.pid import DiscretePID
    model = linearize(p3, {"motor_torque": P3_TORQUE})
    ctrl, h = p3.controller, p3.controller.period
    y_star = model.y0[1]
    pid = lambda: DiscretePID(ctrl.kp, ctrl.ki, ctrl.kd, h, y_star + 1e-3,
                              integral=P3_TORQUE / ctrl.ki)
    sampled = control.sample_system(model.state_space(), h, method="zoh")
    Ad, Bd, Cd = (np.asarray(m) for m in (sampled.A, sampled.B, sampled.C))
    n = int(round(3.0 / h))
    x, loop, linear = np.zeros(Ad.shape[0]), pid(), []
    for _ in range(n + 1):
        y = y_star + Cd[1] @ x
        linear.append(y)
        x = Ad @ x + Bd[:, 0] * (loop.update(y) - P3_TORQUE)
    scene = replace(p3, controller=None, inputs={"motor_torque": P3_TORQUE},
                    solver=replace(p3.solver, initial_state="static", kernel="python"))
    plant = build_plant(scene)
    integ, loop, nonlinear = make_integrator(plant), pid(), []
    for k in range(n + 1):
        integ.advance_to(k * h)
        s = integ.state
        y = plant.measure(s.q, s.w, integ.inputs, k * h)["tip_y"]
        nonlinear.append(y)
        integ.inputs["motor_torque"] = loop.update(y)
    linear, nonlinear = np.array(linear), np.array(nonlinear)
    assert abs(nonlinear[-1] - (y_star + 1e-3)) < 1e-4          # the loop holds the new height
    assert np.abs(linear - nonlinear).max() < 0.02 * 1e-3


def test_about_the_state_a_run_reaches(p3, tmp_path, capsys):
    """--at t=10: P3's run has settled by then (the PID's torque 1131.716 N m, the tip at
    0.05 m), so the model about that state is the static one at that torque: the same
    flexible frequencies to 1e-6 and the same unstable pole to 2 %. A time that is not a
    number is refused."""
    at_run = linearize(p3, at="t=10")
    assert at_run.u0[0] == pytest.approx(1131.716, abs=1e-3)
    assert at_run.y0[1] == pytest.approx(0.05, abs=1e-9)
    static = linearize(p3, {"motor_torque": float(at_run.u0[0])})
    flexible = slice(1, 6)
    assert np.abs(frequencies(at_run)[flexible] / frequencies(static)[flexible] - 1).max() < 1e-6
    unstable = [max(np.linalg.eigvals(m.A).real) for m in (at_run, static)]
    assert unstable[0] == pytest.approx(unstable[1], rel=2e-2)
    assert main(["linearize", str(SCENARIOS / "pendulum_pid.toml"), "--at", "t=soon", "--out",
                 str(tmp_path / "x.npz")]) == 2
    assert 'must be "static", "initial" or "t=T"' in capsys.readouterr().err
