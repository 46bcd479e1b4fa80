"""Design studies on dask.distributed: a sweep gives the numbers of a plain loop, loses no
run to a killed worker, records failures as rows, resumes, and runs on a scheduler started
on its own; tune recovers known gains."""

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")

from conftest import ROOT  # noqa: E402
from flexfmu.cli import main  # noqa: E402
from flexfmu.errors import InputError  # noqa: E402
from flexfmu.scene import load_scene  # noqa: E402
from flexfmu.sim.run import simulate  # noqa: E402
from flexfmu.study.metrics import evaluate  # noqa: E402
from flexfmu.study.spec import load_study  # noqa: E402
from flexfmu.study.sweep import open_client, sweep  # noqa: E402

STUDY = ROOT / "studies" / "payload_gains.toml"


def short_study(tmp_path, end_time=1.0, extra="") -> Path:
    """studies/payload_gains.toml (200 runs) over end_time, in tmp_path."""
    text = STUDY.read_text().replace('"../scenarios/', f'"{ROOT}/scenarios/')
    text = text.replace('"output.end_time" = 4.0', f'"output.end_time" = {end_time}')
    path = tmp_path / "payload_gains.toml"
    path.write_text(text + extra)
    return path


def same(a: dict, b: dict) -> bool:
    """Equal to the last bit, nan (a run that does not settle) equal to nan."""
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k], equal_nan=True) for k in a)


def one_by_one(study, variant) -> dict:
    scene = load_scene(study.scenario, overrides=study.values(variant))
    r = simulate(scene)
    return {m.name: evaluate(m, r.t, r.values, {}) for m in study.metrics}


def test_a_sweep_gives_the_numbers_of_a_loop(tmp_path):
    """200 tip-mass and gain variants on a LocalCluster of 2 processes: every metric equal,
    bit for bit, to the same run done in this process; the table, its figure and the runs
    file written."""
    study = load_study(short_study(tmp_path))
    assert len(study.variants) == 200
    table, rows = sweep(study, tmp_path / "out", workers=2, progress=False)
    assert [r["run"] for r in rows] == list(range(200)) and not any(r["error"] for r in rows)
    for k in (0, 57, 123, 199):
        expected = one_by_one(study, study.variants[k])
        assert same({m: rows[k][m] for m in expected}, expected)
        assert rows[k]["bodies.tip_mass.mass"] == study.variants[k]["bodies.tip_mass.mass"]
    header = table.read_text().splitlines()[0].split(",")
    assert header == ["run", "bodies.tip_mass.mass", "controller.kp", "tip_final", "tip_peak",
                      "settling", "error_rms", "error"]
    assert (tmp_path / "out" / "payload_gains_summary.png").stat().st_size > 20_000


def test_resume_runs_only_what_is_missing_and_failures_are_rows(tmp_path):
    """A sweep whose runs file lost its last rows (interrupted, the last line torn) runs
    only those again; a variant with an impossible value is a row with its error."""
    path = tmp_path / "payload_gains.toml"
    path.write_text(f"""[study]
scenario = "{ROOT}/scenarios/pendulum_pid.toml"
[parameters]
"bodies.tip_mass.mass" = [-5.0, 50.0, 60.0]
[fixed]
"output.end_time" = 0.5
[metrics]
tip_final = {{ sensor = "tip_y", kind = "final" }}
""")
    study = load_study(path)
    out = tmp_path / "out"
    _, rows = sweep(study, out, workers=1, progress=False)
    assert "tip_mass.mass" in rows[0]["error"] and "must be > 0" in rows[0]["error"]
    assert not rows[1]["error"] and np.isnan(rows[0]["tip_final"])
    runs = out / "payload_gains_runs.jsonl"
    lines = runs.read_text().splitlines()
    kept = [line for line in lines if json.loads(line)["run"] != 2]
    runs.write_text("\n".join(kept) + '\n{"run": 2, "key": "torn')
    _, again = sweep(study, out, workers=1, progress=False)
    assert [json.dumps(r) for r in again] == [json.dumps(r) for r in rows]
    after = runs.read_text().splitlines()
    assert len(after) == 3 and after[:2] == kept        # runs 0 and 1 not run again
    assert json.loads(after[2])["run"] == 2


def test_a_worker_killed_mid_sweep_loses_no_run(tmp_path):
    """SIGKILL to one of two worker processes while the sweep runs: Dask runs its tasks
    again (its nanny starts a new worker), and the table is complete and right."""
    study = load_study(short_study(tmp_path, end_time=2.0))
    client = open_client(None, 2)
    address = client.scheduler.address
    runs = tmp_path / "out" / "payload_gains_runs.jsonl"
    killed = []

    def kill_one():
        while not runs.is_file() or len(runs.read_text().splitlines()) < 20:
            time.sleep(0.02)
        pid = next(iter(client.run(os.getpid).values()))
        os.kill(pid, signal.SIGKILL)
        killed.append(pid)

    killer = threading.Thread(target=kill_one)
    killer.start()
    try:
        _, rows = sweep(study, tmp_path / "out", scheduler=address, progress=False)
    finally:
        killer.join()
        client.close()
        client.cluster.close()
    assert killed and len(rows) == 200 and not any(r["error"] for r in rows)
    assert len(runs.read_text().splitlines()) == 200
    expected = one_by_one(study, study.variants[150])
    assert same({m: rows[150][m] for m in expected}, expected)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_the_same_study_on_a_scheduler_started_on_its_own(tmp_path):
    """A scheduler and a worker started as separate processes on localhost: the study runs
    unchanged through --scheduler, with the local cluster's numbers."""
    path = short_study(tmp_path)
    dask = Path(sys.executable).with_name("dask")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    scheduler = subprocess.Popen([str(dask), "scheduler", "--host", "127.0.0.1", "--port",
                                  str(port), "--no-dashboard"], env=env, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([str(dask), "worker", address, "--nworkers", "1", "--nthreads", "1",
                               "--no-dashboard"], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    try:
        assert main(["sweep", str(path), "--out", str(tmp_path / "remote"), "--scheduler",
                     address]) == 0
    finally:
        worker.terminate()
        scheduler.terminate()
        worker.wait(30)
        scheduler.wait(30)
    remote = (tmp_path / "remote" / "payload_gains.csv").read_text()
    assert main(["sweep", str(path), "--out", str(tmp_path / "local"), "--workers", "2"]) == 0
    assert remote == (tmp_path / "local" / "payload_gains.csv").read_text()


def test_study_mistakes_are_named(tmp_path):
    """A key the scenario does not have (or a table), a metric on a sensor it does not have, and a range
    where the grid wants values: each an error naming the study file and key, before any run."""
    cases = [('"controller.kp" = [', '"controller.kq" = [', "controller.kq"),
             ('"controller.kp" = [', '"controlers.kp" = [',
              "controlers = 'controlers': no such table in the scenario"),
             ('sensor = "tip_y", kind = "final"', 'sensor = "tip_w", kind = "final"',
              "metrics.tip_final.sensor = 'tip_w'"),
             ('"bodies.tip_mass.mass" = [30.0, 35.0, 40.0, 45.0, 50.0, 55.0, 60.0, 65.0, 70.0, 75.0]',
              '"bodies.tip_mass.mass" = { min = 30.0, max = 75.0 }', "the grid design takes a list")]
    for old, new, message in cases:
        path = short_study(tmp_path)
        path.write_text(path.read_text().replace(old, new))
        with pytest.raises(InputError, match=message.replace(".", r"\.").replace("(", r"\(")):
            load_study(path)


def test_tune_recovers_known_gains(tmp_path, capsys):
    """The objective: the RMS difference of the tip from a run with kp = 6000, kd = 1500
    (a known optimum, where the difference vanishes); tune, from ranges [3000, 9000] and
    [500, 3000], finds them to 0.1 %, and writes a scenario with them that reads back."""
    ref = tmp_path / "ref.toml"
    ref.write_text((ROOT / "scenarios" / "pendulum_pid.toml").read_text()
                   .replace("end_time = 10.0", "end_time = 1.0")
                   .replace("kp = 5000.0", "kp = 6000.0").replace("kd = 1300.0", "kd = 1500.0"))
    assert main(["run", str(ref), "--out", str(tmp_path / "refout")]) == 0
    study = tmp_path / "study.toml"
    study.write_text(f"""[study]
scenario = "{ROOT}/scenarios/pendulum_pid.toml"
[fixed]
"output.end_time" = 1.0
[metrics]
match = {{ sensor = "tip_y", kind = "rms_difference", against = "refout/ref.csv" }}
[tune]
gains = {{ "controller.kp" = [3000.0, 9000.0], "controller.kd" = [500.0, 3000.0] }}
objective = "match"
maxiter = 20
popsize = 8
""")
    assert main(["tune", str(study), "--out", str(tmp_path / "tuned"), "--workers", "2"]) == 0
    assert "controller.kp = " in capsys.readouterr().out
    tuned = load_scene(tmp_path / "tuned" / "pendulum_pid_tuned.toml").controller
    assert tuned.kp == pytest.approx(6000.0, rel=1e-3)
    assert tuned.kd == pytest.approx(1500.0, rel=1e-3)
    assert tuned.ki == 7000.0


def test_through_the_fmu_as_a_team_with_only_the_fmu(tmp_path):
    """--via fmu: 16 Sobol points of (kp, kd), the PID closed outside the FMU with fmpy:
    the metrics of the in-process sweep to 1e-12; a plant value cannot vary through it."""
    path = tmp_path / "gains.toml"
    path.write_text(f"""[study]
scenario = "{ROOT}/scenarios/pendulum_pid.toml"
design = "sobol"
samples = 16
[parameters]
"controller.kp" = {{ min = 3000.0, max = 9000.0 }}
"controller.kd" = {{ min = 800.0, max = 2000.0 }}
[fixed]
"output.end_time" = 1.0
[metrics]
tip_final = {{ sensor = "tip_y", kind = "final" }}
error_rms = {{ sensor = "tip_y", kind = "rms_error", reference = 0.05 }}
torque_peak = {{ sensor = "motor_torque", kind = "peak" }}
""")
    study = load_study(path)
    _, through = sweep(study, tmp_path / "fmu", workers=2, via="fmu", progress=False)
    _, inside = sweep(study, tmp_path / "process", workers=2, progress=False)
    assert (tmp_path / "fmu" / "gains.fmu").is_file()
    for a, b in zip(through, inside):
        assert not a["error"] and not b["error"]
        for m in ("tip_final", "error_rms", "torque_peak"):
            assert abs(a[m] - b[m]) <= 1e-12 * max(1.0, abs(b[m]))
    path.write_text(path.read_text().replace('"controller.kd"', '"bodies.tip_mass.mass"')
                    .replace("min = 800.0, max = 2000.0", "min = 40.0, max = 60.0"))
    with pytest.raises(InputError, match="only the controller and the output can vary"):
        sweep(load_study(path), tmp_path / "fmu2", workers=1, via="fmu", progress=False)


def test_a_worker_reuses_a_plant_for_other_gains_and_keeps_histories(tmp_path):
    """Two variants that differ only in the controller's gains share one built plant (the
    kernel's controller replaced), with the numbers of plants built afresh; histories=true
    keeps each run's sensors."""
    from flexfmu.study import sweep as engine
    from flexfmu.sim.plant import build_plant
    scenario = ROOT / "scenarios" / "pendulum_pid.toml"
    base = load_scene(scenario)
    reduced = {name: body for name, body in build_plant(base).scene_bodies.items()}
    engine._plants.clear()
    first = {"output.end_time": 0.5, "controller.kp": 4000.0}
    second = {"output.end_time": 0.5, "controller.kp": 8000.0}
    scene_a, plant_a = engine.plant_for(scenario, first, reduced)
    scene_b, plant_b = engine.plant_for(scenario, second, reduced)
    assert len(engine._plants) == 1 and plant_b.system is plant_a.system
    for values, scene, plant in ((first, scene_a, plant_a), (second, scene_b, plant_b)):
        fresh = simulate(load_scene(scenario, overrides=values))
        assert np.array_equal(simulate(scene, plant=plant).values["tip_y"],
                              fresh.values["tip_y"])
    path = tmp_path / "h.toml"
    path.write_text(f"""[study]
scenario = "{scenario}"
[parameters]
"controller.kp" = [4000.0, 8000.0]
[fixed]
"output.end_time" = 0.5
[metrics]
tip_final = {{ sensor = "tip_y", kind = "final" }}
[output]
histories = true
""")
    _, rows = sweep(load_study(path), tmp_path / "out", workers=1, progress=False)
    saved = np.load(tmp_path / "out" / "h_histories" / "run_00001.npz")
    assert saved["sensor_tip_y"][-1] == rows[1]["tip_final"] and saved["t"][-1] == 0.5


def test_cluster_mistakes_are_one_line_errors(tmp_path, capsys, monkeypatch):
    """--workers 0, and a --scheduler where none answers: one line each, exit 2."""
    from flexfmu.study import sweep as engine
    monkeypatch.setattr(engine, "CONNECT_TIMEOUT", 1)
    path = short_study(tmp_path)
    for extra, message in ((["--workers", "0"], "--workers = 0: must be at least 1"),
                           (["--scheduler", f"tcp://127.0.0.1:{_free_port()}"],
                            "no Dask scheduler answers there")):
        assert main(["sweep", str(path), "--out", str(tmp_path / "out"), *extra]) == 2
        err = capsys.readouterr().err
        assert message in err and len(err.strip().splitlines()) == 1, err
