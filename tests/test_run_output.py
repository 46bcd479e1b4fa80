"""`flexfmu run`'s output set: the folder checked before the run, the files written as one
set, a failure or an interrupt leaving a new set that says it is partial."""

import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from flexfmu.cli import main

from conftest import EXTREME_TORQUE, scenario_variant


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "flexfmu", "run", *map(str, args)],
                          capture_output=True, text=True, timeout=300)


def test_out_naming_a_file_is_refused_before_the_run(tmp_path, capsys):
    scene = scenario_variant(tmp_path, "pendulum_torque.toml", ("end_time = 5.0", "end_time = 0.01"))
    blocker = tmp_path / "results"
    blocker.write_text("not a folder")
    assert main(["run", str(scene), "--out", str(blocker)]) == 2
    assert "--out" in capsys.readouterr().err and blocker.read_text() == "not a folder"
    assert main(["run", str(scene), "--out", str(blocker / "inside")]) == 2
    assert "cannot write there" in capsys.readouterr().err


def test_an_output_file_that_is_a_folder_is_refused_before_the_run(tmp_path, capsys):
    scene = scenario_variant(tmp_path, "pendulum_torque.toml", ("end_time = 5.0", "end_time = 0.01"))
    (tmp_path / "out" / "pendulum_torque.csv").mkdir(parents=True)
    assert main(["run", str(scene), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "pendulum_torque.csv" in err and "in the way" in err
    assert not (tmp_path / "out" / "pendulum_torque.npz").exists()


def test_a_failed_run_replaces_the_earlier_set_with_a_partial_one(tmp_path, capsys):
    """An earlier complete set in the folder, then a run of the same scene name that fails:
    the CSV and the NPZ are both the new run's, and both say it is partial."""
    out = tmp_path / "out"
    scene = scenario_variant(tmp_path, "pendulum_torque.toml", ("end_time = 5.0", "end_time = 1.0"))
    assert main(["run", str(scene), "--out", str(out)]) == 0
    scene.write_text(scene.read_text().replace(*EXTREME_TORQUE))
    with pytest.warns(UserWarning):
        assert main(["run", str(scene), "--out", str(out)]) == 1
    assert "marked as partial" in capsys.readouterr().err
    lines = (out / "pendulum_torque.csv").read_text().splitlines()
    assert lines[0].startswith("t,") and lines[-1].startswith("# partial: ")
    t_csv = np.loadtxt(out / "pendulum_torque.csv", delimiter=",", skiprows=1)[:, 0]
    with np.load(out / "pendulum_torque.npz") as npz:
        assert np.array_equal(npz["t"], t_csv) and "did not converge" in str(npz["partial"])
    assert sorted(p.name for p in out.iterdir()) == ["pendulum_torque.csv", "pendulum_torque.npz"]


@pytest.mark.parametrize("kernel", ["native", "python"])
def test_ctrl_c_writes_the_samples_so_far_marked_partial(tmp_path, kernel):
    """SIGINT during a long run: exit 130, the samples so far in both files, marked as
    interrupted, and the earlier set replaced; no traceback."""
    out = tmp_path / "out"
    scene = scenario_variant(tmp_path, "pendulum_pid.toml", ("end_time = 10.0", "end_time = 0.01"),
                             ("rho_inf = 0.8", f'rho_inf = 0.8\nkernel = "{kernel}"'))
    assert run_cli(scene, "--out", out).returncode == 0
    scene.write_text(scene.read_text().replace("end_time = 0.01", "end_time = 5000.0"))
    # a shell's background job inherits SIGINT ignored, and Python keeps it so: the run
    # gets the default disposition back, as in a terminal
    proc = subprocess.Popen([sys.executable, "-m", "flexfmu", "run", str(scene), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(6.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "marked as partial" in err
    lines = (out / "pendulum_pid.csv").read_text().splitlines()
    assert lines[-1] == "# partial: interrupted" and len(lines) > 10
    with np.load(out / "pendulum_pid.npz") as npz:
        assert str(npz["partial"]) == "interrupted" and npz["t"].size == len(lines) - 2
