"""Work-precision of the reference scenes: wall time (median of 3 runs) against the max
error of the scene's sensors, for every integrator path and its settings ladder.

Paths: generalized-alpha over a step ladder, on the compiled scene in the native kernel and
in the Python path, and (where the compile step changed it) on the general DAE in Python;
the coordinate-partitioned ODE (DOP853) over a
tolerance ladder; exact modal integration where it applies. References: the exact modal
series for B; for S the exact-in-time modal solution of the same model (the truncation
error of its 40 modes is reported beside it, against 80); for P a converged
generalized-alpha run, whose own convergence is reported.

    python -m benchmarks.work_precision [--out benchmarks/results] [--cases B1 S1 P1 ...]
"""

from __future__ import annotations

import argparse
import csv
import sys
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from reference import beam_centre_harmonic, beam_centre_step  # noqa: E402

from flexfmu.integrate.modal_exact import eligible  # noqa: E402
from flexfmu.scene import load_scene  # noqa: E402
from flexfmu.sim.plant import build_plant  # noqa: E402
from flexfmu.sim.run import simulate  # noqa: E402

SCENES = ROOT / "scenarios"
NATIVE = "generalized_alpha (native kernel)"
PYTHON = "generalized_alpha (Python)"
GENERAL = "generalized_alpha, general DAE (Python)"


@dataclass(frozen=True)
class Case:
    file: str
    sensors: tuple
    steps: tuple                  # generalized-alpha ladder [s]
    rtols: tuple = ()             # partitioned ODE (DOP853) ladder; atol = rtol / 100
    end_time: float | None = None  # shorter than the scene's, to keep the ODE path affordable


CASES = {
    "B1": Case("beam_static.toml", ("uy_center",), (1e-3, 5e-4, 2.5e-4, 1e-4), (1e-4, 1e-6, 1e-8)),
    "B2": Case("beam_harmonic.toml", ("uy_center",), (1e-3, 5e-4, 2.5e-4, 1e-4), (1e-4, 1e-6, 1e-8)),
    "S1": Case("plate_gravity.toml", ("uz_center",), (4e-4, 2e-4, 1e-4, 5e-5), (1e-4, 1e-6, 1e-8)),
    "S2": Case("plate_gravity_harmonic.toml", ("uz_center",), (4e-4, 2e-4, 1e-4, 5e-5),
               (1e-4, 1e-6, 1e-8)),
    "P1": Case("pendulum_free.toml", ("tip_x", "tip_y"), (4e-3, 2e-3, 1e-3, 5e-4), (1e-5, 1e-7, 1e-9)),
    "P2": Case("pendulum_torque.toml", ("tip_x", "tip_y"), (4e-3, 2e-3, 1e-3, 5e-4)),
    # the controller samples every 1 ms, so no step is longer
    "P3": Case("pendulum_pid.toml", ("tip_y",), (1e-3, 5e-4)),
}
EXACT = {"B1": beam_centre_step, "B2": beam_centre_harmonic}


def with_solver(scene, **solver):
    """``scene`` with solver settings; a generalized-alpha step longer than the output
    interval samples at its own multiples (the output grid would otherwise cap it)."""
    interval = max(scene.output.interval, solver.get("step", 0.0))
    return replace(scene, solver=replace(scene.solver, **solver),
                   output=replace(scene.output, interval=interval))


def timed(scene, plant=None):
    """(median wall time of 3 runs [s], result)."""
    times, result = [], None
    for _ in range(3):
        t0 = time.perf_counter()
        result = simulate(scene, plant=plant)
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), result


def max_error(result, reference, sensors, interval):
    """Largest deviation at the result's samples (the reference is on the scene's grid)."""
    every = int(round((result.t[1] - result.t[0]) / interval))
    return max(float(np.abs(result.values[k] - reference[k][::every][:result.t.size]).max())
               for k in sensors)


def reference_of(name, case, scene, plant, notes):
    sensors, interval = case.sensors, scene.output.interval
    if name in EXACT:
        t = np.arange(int(round(scene.output.end_time / interval)) + 1) * interval
        notes.append("reference: exact modal series (301 terms)")
        return {sensors[0]: EXACT[name](t)}
    if not eligible(plant.system):
        exact = simulate(with_solver(scene, method="modal_exact"), plant=plant)
        with tempfile.TemporaryDirectory() as tmp:
            more = Path(tmp) / case.file
            more.write_text((SCENES / case.file).read_text().replace("count = 40", "count = 80"))
            finer = simulate(with_solver(replace(load_scene(more), output=scene.output),
                                         method="modal_exact"))
        notes.append(f"reference: exact modal integration of the scene's model; its modal "
                     f"truncation, 40 against 80 modes: "
                     f"{max_error(finer, exact.values, sensors, interval):.3g} m")
        return exact.values
    fine = case.steps[-1] / 4
    ref = simulate(with_solver(scene, method="generalized_alpha", step=fine), plant=plant)
    ref2 = simulate(with_solver(scene, method="generalized_alpha", step=2 * fine), plant=plant)
    notes.append(f"reference: generalized-alpha at h = {fine:g} s; its own convergence: max "
                 f"difference to h = {2 * fine:g} s is "
                 f"{max_error(ref2, ref.values, sensors, interval):.3g} m")
    return ref.values


def run_case(name: str, out: Path) -> Path:
    case = CASES[name]
    scene = load_scene(SCENES / case.file)
    if case.end_time:
        scene = replace(scene, output=replace(scene.output, end_time=case.end_time))
    plant = build_plant(scene)
    # the kernel is chosen when the plant is built: build the generalized-alpha ones so
    native = build_plant(replace(scene, solver=replace(scene.solver, method="generalized_alpha",
                                                       kernel="native")))
    python = replace(scene, solver=replace(scene.solver, kernel="python"))
    python_plant = build_plant(python)
    general = build_plant(replace(python, solver=replace(python.solver, shortcuts=False))) \
        if plant.shortcuts else None
    notes = []
    reference = reference_of(name, case, scene, plant, notes)
    rows = []

    def measure(path, setting, s, p):
        wall, result = timed(s, p)
        rows.append((path, setting, wall, max_error(result, reference, case.sensors,
                                                   scene.output.interval)))
        print(f"{name}: {path} {setting}  wall {wall:.3f} s  max error {rows[-1][3]:.3g}")

    for h in case.steps:
        measure(NATIVE, h, with_solver(scene, method="generalized_alpha", step=h), native)
        measure(PYTHON, h, with_solver(python, method="generalized_alpha", step=h), python_plant)
        if general is not None:
            measure(GENERAL, h, with_solver(python, method="generalized_alpha", step=h,
                                            shortcuts=False), general)
    for rtol in case.rtols:
        measure("DOP853 (partitioned ODE)", rtol,
                with_solver(scene, method="DOP853", rtol=rtol, atol=rtol / 100), plant)
    if not eligible(plant.system):
        measure("modal_exact", "", with_solver(scene, method="modal_exact"), plant)
    notes += speedups(rows, plant)
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"work_precision_{name}.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["path", "setting", "wall_s", "max_error"])
        w.writerows(rows)
    plot(name, case, rows, notes, out / f"work_precision_{name}.png")
    (out / f"work_precision_{name}.txt").write_text("\n".join(notes) + "\n")
    return path


def speedups(rows, plant) -> list[str]:
    """What each shortcut buys, as a ratio of wall times measured in this run."""
    ga = {r[1]: r for r in rows if r[0] == NATIVE}
    py = {r[1]: r for r in rows if r[0] == PYTHON}
    out = []
    for r in rows:
        if r[0] == PYTHON:
            out.append(f"native kernel: {r[2] / ga[r[1]][2]:.0f}x faster than Python at "
                       f"h = {r[1]:g} s (errors {ga[r[1]][3]:.3g} and {r[3]:.3g})")
        if r[0] == GENERAL:
            out.append(f"lumping ({'; '.join(plant.shortcuts)}), in Python: "
                       f"{r[2] / py[r[1]][2]:.2f}x at h = {r[1]:g} s (errors {py[r[1]][3]:.3g} "
                       f"and {r[3]:.3g})")
        if r[0] == "modal_exact":
            better = [g for g in ga.values() if g[3] <= max(r[3], 1e-300) * 10]
            base = min(better, key=lambda g: g[2]) if better else min(ga.values(), key=lambda g: g[3])
            out.append(f"wall time of the native kernel at h = {base[1]:g} s over modal_exact: "
                       f"{base[2] / r[2]:.2g} (errors {base[3]:.3g} and {r[3]:.3g}; above 1, "
                       f"modal_exact is the faster)")
    return out


def plot(name, case, rows, notes, path):
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for label, marker in ((NATIVE, "o-"), (PYTHON, "o--"), (GENERAL, "o:"),
                          ("DOP853 (partitioned ODE)", "^-"), ("modal_exact", "s")):
        pts = [r for r in rows if r[0] == label]
        if not pts:
            continue
        ax.loglog([max(r[3], 1e-16) for r in pts], [r[2] for r in pts], marker, label=label)
        for r in pts:
            if r[1] != "":
                ax.annotate(f"{r[1]:g}", (max(r[3], 1e-16), r[2]), fontsize=6)
    ax.set_xlabel(f"max error of {', '.join(case.sensors)} [m]")
    ax.set_ylabel("wall time [s] (median of 3)")
    ax.set_title(f"{name}: {case.file} (labels: step [s] or rtol)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.text(0.01, 0.005, notes[0], fontsize=5)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    p.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    args = p.parse_args(argv)
    for name in args.cases:
        print(f"wrote {run_case(name, args.out)}")


if __name__ == "__main__":
    main()
