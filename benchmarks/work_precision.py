"""Work-precision of the reference scenes: wall time (median of 3 runs) against the max
error of the scene's sensors, for a ladder of generalized-alpha steps.

References: the exact modal series for scene B; for P a converged run (a step 4x smaller
than the finest of the ladder), whose own convergence is reported as the difference to a
run at twice its step.

    python -m benchmarks.work_precision [--out benchmarks/results] [--cases B1 B2 P1]
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from dataclasses import replace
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
CASES = {
    "B1": ("beam_static.toml", ["uy_center"], [1e-3, 5e-4, 2.5e-4, 1e-4]),
    "B2": ("beam_harmonic.toml", ["uy_center"], [1e-3, 5e-4, 2.5e-4, 1e-4]),
    "P1": ("pendulum_free.toml", ["tip_x", "tip_y"], [4e-3, 2e-3, 1e-3, 5e-4]),
}
EXACT = {"B1": beam_centre_step, "B2": beam_centre_harmonic}


def timed(scene, plant, step):
    """(median wall time of 3 runs [s], result) at generalized-alpha step ``step``; a step
    longer than the output interval samples at its own multiples (the output grid would
    otherwise cap the step)."""
    interval = max(scene.output.interval, step)
    s = replace(scene, solver=replace(scene.solver, step=step),
                output=replace(scene.output, interval=interval))
    times, result = [], None
    for _ in range(3):
        t0 = time.perf_counter()
        result = simulate(s, plant=plant)
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), result


def max_error(result, reference, sensors, interval):
    """Largest deviation at the result's samples (the reference is on the scene's grid)."""
    every = int(round((result.t[1] - result.t[0]) / interval))
    return max(float(np.abs(result.values[k] - reference[k][::every][:result.t.size]).max())
               for k in sensors)


def run_case(name: str, out: Path) -> Path:
    file, sensors, ladder = CASES[name]
    scene = load_scene(SCENES / file)
    plant = build_plant(scene)
    notes = []
    if name in EXACT:
        t = np.arange(int(round(scene.output.end_time / scene.output.interval)) + 1) * scene.output.interval
        reference = {sensors[0]: EXACT[name](t)}
        notes.append("reference: exact modal series (301 terms)")
    else:
        fine = ladder[-1] / 4
        _, ref = timed(scene, plant, fine)
        _, ref2 = timed(scene, plant, 2 * fine)
        reference = ref.values
        notes.append(f"reference: generalized-alpha at h = {fine:g} s; its own convergence: "
                     f"max difference to h = {2 * fine:g} s is "
                     f"{max_error(ref2, reference, sensors, scene.output.interval):.3g} m")
    rows = []
    for h in ladder:
        wall, result = timed(scene, plant, h)
        rows.append(("generalized_alpha", h, wall,
                     max_error(result, reference, sensors, scene.output.interval)))
        print(f"{name}: h = {h:g} s  wall {wall:.3f} s  max error {rows[-1][3]:.3g}")
    if not eligible(plant.system):                 # the exact shortcut, where it applies
        wall, result = timed(replace(scene, solver=replace(scene.solver, method="modal_exact")),
                             plant, scene.output.interval)
        rows.append(("modal_exact", "", wall,
                     max_error(result, reference, sensors, scene.output.interval)))
        print(f"{name}: modal_exact  wall {wall:.3f} s  max error {rows[-1][3]:.3g}")
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"work_precision_{name}.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["method", "step_s", "wall_s", "max_error"])
        w.writerows(rows)
    fig, ax = plt.subplots(figsize=(5.5, 4))
    ga = [r for r in rows if r[0] == "generalized_alpha"]
    ax.loglog([r[3] for r in ga], [r[2] for r in ga], "o-", label="generalized-alpha")
    for r in ga:
        ax.annotate(f"h={r[1]:g}", (r[3], r[2]), fontsize=7)
    for r in rows:
        if r[0] == "modal_exact":
            ax.loglog([r[3]], [r[2]], "s", label="modal_exact (shortcut)")
    ax.set_xlabel(f"max error of {', '.join(sensors)}")
    ax.set_ylabel("wall time [s] (median of 3)")
    ax.set_title(f"{name}: {file}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.text(0.01, 0.01, notes[0], fontsize=6)
    fig.tight_layout()
    fig.savefig(out / f"work_precision_{name}.png", dpi=120)
    plt.close(fig)
    (out / f"work_precision_{name}.txt").write_text("\n".join(notes) + "\n")
    return path


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    p.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    args = p.parse_args(argv)
    for name in args.cases:
        print(f"wrote {run_case(name, args.out)}")


if __name__ == "__main__":
    main()
