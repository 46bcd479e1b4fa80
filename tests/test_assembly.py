"""Assembly analysis: redundant constraints, closing a loop, impossible assemblies."""

from pathlib import Path

import numpy as np
import pytest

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


def test_redundant_four_bar_assembles_runs_and_reports(capsys, tmp_path):
    scene = load_scene(FOURBAR)
    plant = build_plant(scene)
    assert len(plant.removed_constraints) == 3 and plant.system.active_rows.size == 17
    r = simulate(scene, plant=plant)
    theta = r.values["crank_angle"]
    assert theta[-1] > 1.0                                  # the drive turns it
    assert np.allclose(r.values["rocker_angle"], -theta, atol=1e-9)   # a parallelogram
    assert np.allclose(r.values["coupler_y"], 0.5 * np.cos(theta), atol=1e-9)
    assert main(["run", str(FOURBAR), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert out.count("redundant constraint removed") == 3


def test_assembly_closes_a_slightly_open_loop(tmp_path):
    path = variant(tmp_path, 'body_j = "ground"\nat = [1.0, 0.0, 0.0]',
                   'body_j = "ground"\nat = [1.0, 0.0, 0.0]\nat_j = [1.05, 0.0, 0.0]')
    plant = build_plant(load_scene(path))
    phi, _ = plant.system.constraints(plant.q0)
    assert np.abs(phi).max() < 1e-10
    assert plant.q0.r[2][0] != pytest.approx(1.0, abs=1e-3)   # the rocker moved to close it


def test_impossible_assembly_fails_clearly(tmp_path):
    path = variant(tmp_path, 'body_j = "ground"\nat = [1.0, 0.0, 0.0]',
                   'body_j = "ground"\nat = [1.0, 0.0, 0.0]\nat_j = [2.5, 0.0, 0.0]')
    with pytest.raises(SolverError, match=r"cannot be assembled.*stay open") as info:
        build_plant(load_scene(path))
    assert all(f"{j} (" in str(info.value) for j in "ABCD")   # the open loop, joint by joint
