"""Co-simulation cost: P3 (10 s, 1 ms communication step, the PID outside the plant)
through the FMU with fmpy and through a C host, against the in-process loop, for the
native kernel and the Python path, in one run. With ``--feedthrough`` (Reference-FMUs'
Feedthrough.fmu, a C FMU that does no work) the same 10,000 get/set/doStep calls in fmpy
give the floor of the FMI layer. Also: the time from fmi2Instantiate to the end of the
first step, and the compiled floor of a step, a 21 x 21 LU with solve in C
(``benchmarks/lu_floor.c``), against which the C host's time per step is given.

    python -m benchmarks.cosimulation [--out benchmarks/results] [--end 10] [--feedthrough FMU]
"""

from __future__ import annotations

import argparse
import csv
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import fmpy
import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))
from pid_with_fmpy import closed_loop  # noqa: E402

from flexfmu.scene import load_scene  # noqa: E402
from flexfmu.sim.run import simulate  # noqa: E402
from fmu_build.build import build_fmu  # noqa: E402

from .models import MODELS, scenario_with_modes  # noqa: E402

COARSE = "FFRF, 3 fixed-interface modes (root interface), tip lumped"

REPEATS = 15                  # best of, for the runs of 0.1 s or less: this machine's
                              # timings vary by tens of per cent from run to run


def best_of(fn, *args, repeats: int = REPEATS) -> float:
    """The shortest of ``repeats`` wall times [s] (the machine's noise only adds)."""
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(*args)
        walls.append(time.perf_counter() - t0)
    return min(walls)


def feedthrough_loop(unzipped: str, end: float, h: float = 1e-3) -> None:
    """The P3 loop's FMI calls on an FMU that does no work."""
    md = read_model_description(unzipped)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="f")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    for k in range(int(round(end / h))):
        y = s.getReal([vr["Float64_continuous_output"]])[0]
        s.setReal([vr["Float64_continuous_input"]], [y + 1.0])
        s.doStep(k * h, h)
    s.terminate()
    s.freeInstance()


def first_step(unzipped: str) -> float:
    """Seconds from fmi2Instantiate to the end of the first 1 ms step (extracted FMU)."""
    md = read_model_description(unzipped)
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="first")
    t0 = time.perf_counter()
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    s.doStep(0.0, 1e-3)
    wall = time.perf_counter() - t0
    s.terminate()
    s.freeInstance()
    return wall


def c_host(unzipped: str, end: float, folder: Path) -> float:
    """Wall time of tests/c_host/fmi_host.c closing the P3 loop: fmi2Instantiate to
    fmi2FreeInstance, as the host measures it (its start and its printing left out)."""
    compiler = shutil.which("cc") or shutil.which("gcc")
    host = folder / "fmi_host"
    subprocess.run([compiler, "-std=c99", "-O2", f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                    str(ROOT / "tests" / "c_host" / "fmi_host.c"), "-o", str(host), "-ldl",
                    "-lm"], check=True)
    md = read_model_description(unzipped)
    command = [str(host), "pid", unzipped, md.coSimulation.modelIdentifier, md.guid, str(end)]
    loops = []
    for _ in range(REPEATS):
        err = subprocess.run(command, check=True, capture_output=True, text=True).stderr
        loops.append(float(err.split("loop ")[1].split()[0]))
    return min(loops)


def lu_floor(folder: Path) -> tuple[float, float]:
    """Seconds per 21 x 21 LU with solve, and per solve with the factors reused, in C."""
    compiler = shutil.which("cc") or shutil.which("gcc")
    program = folder / "lu_floor"
    subprocess.run([compiler, "-std=c99", "-O2", str(ROOT / "benchmarks" / "lu_floor.c"), "-o",
                    str(program), "-lm"], check=True)
    words = subprocess.run([str(program)], check=True, capture_output=True, text=True).stdout.split()
    return float(words[1]), float(words[3])


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    p.add_argument("--end", type=float, default=10.0)
    p.add_argument("--feedthrough", help="Reference-FMUs' Feedthrough.fmu, for the floor")
    args = p.parse_args(argv)
    scene = load_scene(ROOT / "scenarios" / "pendulum_pid.toml")
    scene = replace(scene, output=replace(scene.output, end_time=args.end))
    rows = []
    for kernel in ("native", "python"):
        variant = replace(scene, solver=replace(scene.solver, kernel=kernel))
        rows.append((f"in_process_{kernel}",
                     best_of(simulate, variant, repeats=REPEATS if kernel == "native" else 3),
                     "PID in the plant"))
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for runtime in ("native", "python"):
            fmu = build_fmu(ROOT / "scenarios" / "pendulum_free.toml", tmp / f"{runtime}.fmu",
                            runtime=runtime)
            unzipped = extract(str(fmu), unzipdir=str(tmp / runtime))
            repeats = REPEATS if runtime == "native" else 1
            walls = [0.0] * repeats
            for k in range(repeats):
                t0 = time.perf_counter()
                closed_loop(unzipped, args.end)
                walls[k] = time.perf_counter() - t0
            rows.append((f"fmu_{runtime}_fmpy", min(walls), "PID in Python (fmpy)"))
            rows.append((f"fmu_{runtime}_first_step", min(first_step(unzipped) for _ in range(5)),
                         "fmi2Instantiate to the end of the first step"))
            if runtime == "native":
                rows.append(("fmu_native_c_host", c_host(unzipped, args.end, tmp),
                             "PID in C; instantiation to free, as the host times it"))
        factor_solve, solve = lu_floor(tmp)
        rows.append(("lu_solve_21_floor", factor_solve, "one 21 x 21 LU with solve in C "
                     "(benchmarks/lu_floor.c)"))
        rows.append(("solve_21_floor", solve, "one solve with the factors reused"))
        coarse = scenario_with_modes("pendulum_free.toml", MODELS[COARSE], tmp)
        fmu = build_fmu(coarse, tmp / "coarse.fmu")
        rows.append(("fmu_native_c_host_3_modes",
                     c_host(extract(str(fmu), unzipdir=str(tmp / "coarse")), args.end, tmp),
                     "the same for the plant of 3 fixed-interface modes (2.1e-5 m of the "
                     "converged model, benchmarks.exudyn_peer)"))
        if args.feedthrough:
            unzipped = extract(args.feedthrough, unzipdir=str(tmp / "feedthrough"))
            rows.append(("feedthrough_fmpy_floor", best_of(feedthrough_loop, unzipped, args.end),
                         "the same FMI calls on a C FMU doing no work"))
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "cosimulation_P3.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["quantity", "seconds", "note"])
        w.writerows(rows)
    seconds = {r[0]: r[1] for r in rows}
    lines = [f"{r[0]:26s} {r[1]:.4g} s  ({r[2]})" for r in rows]
    lines.append(f"native against Python: in-process "
                 f"{seconds['in_process_python'] / seconds['in_process_native']:.0f}x, through "
                 f"the FMU in fmpy {seconds['fmu_python_fmpy'] / seconds['fmu_native_fmpy']:.0f}x")
    steps = round(args.end / 1e-3)
    lines.append(f"C host: {seconds['fmu_native_c_host'] / steps * 1e6:.2f} us per 1 ms step, "
                 f"{seconds['fmu_native_c_host'] / steps / seconds['lu_solve_21_floor']:.2f} "
                 "times one 21 x 21 LU with solve")
    (args.out / "cosimulation_P3.txt").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
