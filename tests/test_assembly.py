"""Assembly analysis: redundant constraints, closing a loop, impossible assemblies."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flexfmu.cli import main
from flexfmu.errors import SolverError
from flexfmu.scene import load_scene
from flexfmu.sim.plant import build_plant
from flexfmu.sim.run import simulate

FOURBAR = Path(__file__).parent / "scenes" / "fourbar.toml"


def variant(tmp_path, old, new):
    text = FOURBAR.read_text()
    assert old in text
    path = tmp_path / "fourbar.toml"
    path.write_text(text.replace(old, new))
    return path


def parallelogram_angle(times):
    """The four-bar's one degree of freedom by Lagrange (an independent model): crank and
    rocker turn alike about their ground pivots, the coupler translates with the crank's
    tip, so J theta'' = tau + m g l sin(theta) with J = 2 (0.02 + 1.0 0.25^2) + 2.0 0.5^2
    kg m^2, m g l = 9.81 (0.25 + 0.25 + 2.0 0.5) N m and the drive tau = -2 N m."""
    J = 2 * (0.02 + 1.0 * 0.25**2) + 2.0 * 0.5**2
    mgl = 9.81 * (1.0 * 0.25 + 1.0 * 0.25 + 2.0 * 0.5)
    sol = solve_ivp(lambda t, y: [y[1], (-2.0 + mgl * np.sin(y[0])) / J], [0, times[-1]],
                    [0.0, 0.0], t_eval=times, rtol=1e-12, atol=1e-12)
    return sol.y[0]


def test_redundant_four_bar_assembles_runs_and_reports(capsys, tmp_path):
    """The redundant DAE (3 of 20 equations removed) against the one-degree-of-freedom
    model: second order in h (seen 7.2e-5 and 1.8e-5 rad at h = 1 and 0.5 ms over the
    4.5 rad turn)."""
    scene = load_scene(FOURBAR)
    plant = build_plant(scene)
    assert len(plant.removed_constraints) == 3 and plant.system.active_rows.size == 17
    r = simulate(scene, plant=plant)
    theta = r.values["crank_angle"]
    exact = parallelogram_angle(r.t)
    errors = [np.abs(np.unwrap(theta) - exact).max()]
    half = simulate(replace(scene, solver=replace(scene.solver, step=5e-4)))
    errors.append(np.abs(np.unwrap(half.values["crank_angle"]) - exact).max())
    assert errors[0] < 1e-4 and abs(np.log2(errors[0] / errors[1]) - 2.0) < 0.3
    assert np.allclose(r.values["rocker_angle"], -theta, atol=1e-9)   # a parallelogram
    assert np.allclose(r.values["coupler_y"], 0.5 * np.cos(theta), atol=1e-9)
    assert main(["run", str(FOURBAR), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert out.count("redundant constraint removed") == 3
    assert "stiffening left out: no prescribed spin, gravity or applied force" in out


def test_assembly_closes_a_slightly_open_loop(tmp_path):
    path = variant(tmp_path, 'body_j = "ground"\nat = [1.0, 0.0, 0.0]',
                   'body_j = "ground"\nat = [1.0, 0.0, 0.0]\nat_j = [1.05, 0.0, 0.0]')
    plant = build_plant(load_scene(path))
    phi, _ = plant.system.constraints(plant.q0)
    assert np.abs(phi).max() < 1e-10
    moved = [np.linalg.norm(r - r0) for r, r0 in zip(plant.q0.r, build_plant(load_scene(FOURBAR)).q0.r)]
    assert 0.01 < max(moved) < 0.1              # the 5 cm gap closed by small corrections


def test_impossible_assembly_fails_clearly(tmp_path):
    path = variant(tmp_path, 'body_j = "ground"\nat = [1.0, 0.0, 0.0]',
                   'body_j = "ground"\nat = [1.0, 0.0, 0.0]\nat_j = [2.5, 0.0, 0.0]')
    with pytest.raises(SolverError, match=r"cannot be assembled.*stay open") as info:
        build_plant(load_scene(path))
    assert all(f"{j} (" in str(info.value) for j in "ABCD")   # the open loop, joint by joint
