"""Scenario files and the ``flexfmu modes`` command."""

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from flexfmu.cli import main
from flexfmu.errors import InputError
from flexfmu.scene import load_scene

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def test_reference_scenes_load():
    beam = load_scene(SCENARIOS / "beam_static.toml")
    (b,) = beam.flexible_bodies
    assert b.model.fixed.sum() == 7 and b.model.n_nodes == 21
    pend = load_scene(SCENARIOS / "pendulum_free.toml")
    (p,) = pend.flexible_bodies
    assert p.reduction.interface == (0, 20) and p.reduction.damping.beta == 1e-3
    (tip,) = pend.rigid_bodies
    assert tip.mass == 50.0 and np.allclose(tip.position, [2, 0, 0])


def test_modes_csv_of_the_beam_scene(tmp_path):
    out = tmp_path / "modes.csv"
    assert main(["modes", str(SCENARIOS / "beam_static.toml"), "--count", "4", "--csv", str(out)]) == 0
    rows = list(csv.DictReader(out.open()))
    assert list(rows[0]) == ["body", "mode", "frequency_hz"]
    f = np.array([float(r["frequency_hz"]) for r in rows])
    assert np.all(np.diff(f) > 0) and len(f) == 4
    exact = (np.pi / 2.0) ** 2 * np.sqrt(1725.0 / 7.7) / (2 * np.pi)  # omega_1 of scene B
    assert f[0] == pytest.approx(exact, rel=1e-3)


def test_modes_of_a_full_file(capsys):
    """The .full fixture shipped with ansys-mapdl-reader: the frequencies it publishes."""
    pytest.importorskip("ansys.mapdl.reader")
    from ansys.mapdl.reader import examples
    assert main(["modes", examples.fullfile, "--count", "3"]) == 0
    text = capsys.readouterr().out
    assert "1283.200369" in text and "5781.974862" in text


def test_command_line_entry_point(tmp_path):
    out = subprocess.run([sys.executable, "-m", "flexfmu", "modes",
                          str(SCENARIOS / "pendulum_free.toml"), "--count", "2"],
                         capture_output=True, text=True, check=True).stdout
    assert "6 rigid-body mode(s) left out" in out
    help_text = subprocess.run([sys.executable, "-m", "flexfmu", "modes", "--help"],
                               capture_output=True, text=True, check=True).stdout
    assert "rigid-body" in help_text and "--csv" in help_text


@pytest.mark.parametrize("edit, message", [
    (("elements = 20", "elements = 0"), r"bodies\.beam\.fe\.elements = 0: must be a whole number >= 1"),
    (("elements = 20", "elemnts = 20"), r"bodies\.beam\.fe\.elements = None: required key is missing \(is 'elemnts' a misspelling"),
    (("height_y = 0.01", "height_y = -0.01"), r"bodies\.beam\.fe\.section\.height_y = -0.01: must be > 0"),
    (('material = "steel"', 'material = "stel"'), r"bodies\.beam\.fe\.material = 'stel': no such material"),
    (('at = [2.0, 0.0, 0.0]', 'at = [2.5, 0.0, 0.0]'), r"supports\[1\]\.at = \[2\.5, 0\.0, 0\.0\]: no node there"),
    (('dofs = ["uy", "uz", "rx"]', 'dofs = ["uy", "uw"]'), r"supports\[1\]\.dofs.* = 'uw': unknown DOF"),
    (("youngs_modulus = 207e9", "youngs_modulus = nan"), r"materials\.steel\.youngs_modulus = nan: must be a finite number"),
    (("[bodies.beam.modes]", "[bodies.beam.modes]\ninterface = [[9.0, 0.0, 0.0]]"), r"modes\.interface\[0\] = \[9\.0, 0\.0, 0\.0\]: no node there"),
    (("count = 10", "count = 10\ndamping = { beta = 1e-3, ratio = 0.02 }"), r"modes\.damping\.beta, ratio = .*not both"),
])
def test_scenario_errors_name_file_key_and_value(tmp_path, edit, message):
    text = (SCENARIOS / "beam_static.toml").read_text()
    assert edit[0] in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(InputError, match=message) as info:
        load_scene(bad)
    assert str(bad) in str(info.value)


def test_cli_reports_errors_without_a_traceback(tmp_path, capsys):
    bad = tmp_path / "broken.toml"
    bad.write_text("[scene\nname = 1")
    assert main(["modes", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "broken.toml" in err and "not valid TOML" in err and "Traceback" not in err
    assert main(["modes", str(tmp_path / "x.step")]) == 2
