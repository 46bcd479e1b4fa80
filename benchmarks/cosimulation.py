"""Co-simulation cost: the P3 closed loop through the FMU with fmpy (1 ms communication
step, 10 s), split into time in the plant (as the FMU reports it) and in the FMI layer
(fmpy, ctypes, the binary, the slave's variable access), against the in-process loop.

    python -m benchmarks.cosimulation [--out benchmarks/results] [--end 10]
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import io
import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))
from pid_with_fmpy import closed_loop  # noqa: E402

from dataclasses import replace  # noqa: E402

from flexfmu.scene import load_scene  # noqa: E402
from flexfmu.sim.run import simulate  # noqa: E402
from fmu_build.build import build_fmu  # noqa: E402


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    p.add_argument("--end", type=float, default=10.0)
    args = p.parse_args(argv)
    scene = load_scene(ROOT / "scenarios" / "pendulum_pid.toml")
    scene = replace(scene, output=replace(scene.output, end_time=args.end))
    t0 = time.perf_counter()
    simulate(scene)
    in_process = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        fmu = build_fmu(ROOT / "scenarios" / "pendulum_free.toml", Path(tmp) / "p.fmu")
        log = io.StringIO()
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(log):
            closed_loop(str(fmu), args.end, logging=True)
        total = time.perf_counter() - t0
    found = re.search(r"solver time ([0-9.]+) s in (\d+) steps", log.getvalue())
    solver = float(found.group(1)) if found else float("nan")
    rows = [("in_process_closed_loop", in_process, "", ""),
            ("fmu_closed_loop_total", total, "", ""),
            ("fmu_time_in_plant", solver, f"{solver / total:.3f}", ""),
            ("fmu_time_in_fmi_layer", total - solver, f"{(total - solver) / total:.3f}", ""),
            ("fmu_total_over_in_process", total / in_process, "", "ratio")]
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "cosimulation_P3.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["quantity", "seconds_or_ratio", "share_of_fmu_total", "note"])
        w.writerows(rows)
    for r in rows:
        print(f"{r[0]:28s} {r[1]:.3f} {r[2]}")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
