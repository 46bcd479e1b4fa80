"""Sweep throughput: the 200 runs of studies/payload_gains.toml (over 1 s and over 4 s of
P3) on a LocalCluster of 1 and 2 worker processes, against the same runs in a plain loop in
one process (plant built per run, as a script would). The cluster is started before the
sweep and timed apart; the sweep's wall time includes reducing the bodies in the client and
shipping them; the overhead per task is (sweep wall time x workers - loop time) / runs.

    python -m benchmarks.sweep [--out benchmarks/results]
"""

from __future__ import annotations

import argparse
import csv
import tempfile
import time
from pathlib import Path

from flexfmu.scene import load_scene
from flexfmu.sim.run import simulate
from flexfmu.study.spec import load_study
from flexfmu.study.sweep import open_client, sweep

ROOT = Path(__file__).resolve().parents[1]


def study_over(folder: Path, end_time: float):
    text = (ROOT / "studies" / "payload_gains.toml").read_text()
    text = text.replace('"../scenarios/', f'"{ROOT}/scenarios/')
    text = text.replace('"output.end_time" = 4.0', f'"output.end_time" = {end_time}')
    path = folder / f"payload_gains_{end_time:g}s.toml"
    path.write_text(text)
    return load_study(path)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = p.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for end_time in (1.0, 4.0):
            study = study_over(tmp, end_time)
            start = time.perf_counter()
            for variant in study.variants:
                simulate(load_scene(study.scenario, overrides=study.values(variant)))
            loop = time.perf_counter() - start
            rows.append((end_time, "loop", 1, loop, len(study.variants) / loop, 0.0, 0.0))
            for workers in (1, 2):
                start = time.perf_counter()
                client = open_client(None, workers)
                started = time.perf_counter() - start
                try:
                    start = time.perf_counter()
                    sweep(study, tmp / f"out_{end_time:g}_{workers}",
                          scheduler=client.scheduler.address, progress=False)
                    wall = time.perf_counter() - start
                finally:
                    client.close()
                    client.cluster.close()
                overhead = (wall * workers - loop) / len(study.variants)
                rows.append((end_time, "sweep", workers, wall, len(study.variants) / wall,
                             overhead, started))
    args.out.mkdir(parents=True, exist_ok=True)
    with (args.out / "sweep.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["run_seconds", "how", "workers", "wall_s", "runs_per_s",
                    "overhead_per_task_s", "cluster_start_s"])
        w.writerows(rows)
    lines = [f"{e:g} s runs, {how:5s} {n} worker(s): {wall:6.2f} s, {rate:6.1f} runs/s, "
             f"overhead per task {over * 1e3:6.1f} ms"
             + (f" (cluster started in {start:.2f} s, not counted)" if how == "sweep" else "")
             for e, how, n, wall, rate, over, start in rows]
    (args.out / "sweep.txt").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
