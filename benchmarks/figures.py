"""What the results cost beside a run: P3 (10 s) in the kernel, then its figures (--plot),
its animation (--animate) and its ParaView series (--vtk), each timed in one run, and the
same for the mode-shape figures of the pendulum and the plate.

    python -m benchmarks.figures [--out benchmarks/results]
"""

from __future__ import annotations

import argparse
import csv
import tempfile
import time
from pathlib import Path

from flexfmu.modal.eigen import normal_modes
from flexfmu.post.animate import animate
from flexfmu.post.modes import save_mode_figures
from flexfmu.post.plots import plot_result
from flexfmu.post.vtk import write_vtk
from flexfmu.scene import load_scene
from flexfmu.sim.plant import build_plant
from flexfmu.sim.run import simulate

ROOT = Path(__file__).resolve().parents[1]


def timed(fn, *args, **kwargs):
    start = time.perf_counter()
    out = fn(*args, **kwargs)
    return time.perf_counter() - start, out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = p.parse_args(argv)
    scene = load_scene(ROOT / "scenarios" / "pendulum_pid.toml")
    plant = build_plant(scene)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        seconds, result = timed(simulate, scene, plant=plant)
        rows.append(("P3 run (10 s, kernel)", seconds))
        seconds, motion = timed(simulate, scene, plant=plant, motion=True)
        rows.append(("P3 run recording the motion", seconds))
        rows.append(("--plot (sensor and path figures)",
                     timed(plot_result, result, scene, tmp)[0]))
        seconds, files = timed(animate, motion, plant, tmp / "p3.gif", 20.0)
        rows.append((f"--animate ({', '.join(f.suffix for f in files)})", seconds))
        seconds, (_, frames) = timed(write_vtk, motion, plant, tmp, "p3")
        rows.append((f"--vtk ({frames} instants)", seconds))
        for name in ("pendulum_free", "plate_gravity"):
            bodies = [(b.name, b.model, normal_modes(b.model, 10))
                      for b in load_scene(ROOT / "scenarios" / f"{name}.toml").flexible_bodies]
            rows.append((f"modes --plot, {name} (10 modes)",
                         timed(save_mode_figures, bodies, tmp)[0]))
    args.out.mkdir(parents=True, exist_ok=True)
    with (args.out / "figures.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["task", "seconds"])
        w.writerows(rows)
    text = "\n".join(f"{task:42s} {seconds:7.2f} s" for task, seconds in rows)
    (args.out / "figures.txt").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
