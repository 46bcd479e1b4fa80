"""Where a flexible body's frame sits, against a substructured reference.

P2 (5 s, the most bent of the pendulum scenes) with its beam split into N = 1, 2, 4, 5
flexible segments welded end to end, each with Craig-Bampton modes (its two ends as the
interface, 4 fixed-interface modes) and its frame either following its mean motion (the
default) or attached at its first node (``frame = "start"``). Linear FFRF leaves out
terms of second order in each body's deformation; shorter segments deform less about their
own frames, so the chain converges to the geometrically nonlinear swing, and the finest
mean-axis chain is the reference. Written: the tip's max deviation from it, and run times.

    python -m benchmarks.frames [--out benchmarks/results]
"""

from __future__ import annotations

import argparse
import csv
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.chains import beam, joint
from flexfmu.scene import load_scene
from flexfmu.sim.run import simulate

ROOT = Path(__file__).resolve().parents[1]
SEGMENTS = (1, 2, 4, 5)


def segmented(n: int, attached: bool) -> str:
    """Scenario text of P2 with the 2 m beam as n welded segments of 20 / n elements."""
    base = (ROOT / "scenarios" / "pendulum_torque.toml").read_text()
    head, tail = base[:base.index("[bodies.pendulum]")], base[base.index("[bodies.tip_mass]"):]
    length = 2.0 / n
    parts = [head]
    for k in range(n):
        modes = ('frame = "start"\n' if attached else "") + "count = 4\ndamping = { beta = 1e-3 }"
        parts.append(beam(f"seg{k}", k * length, (k + 1) * length, 20 // n, 0.1, modes))
        if k:
            parts.append(joint(f"weld{k}", "fixed", f"seg{k - 1}", f"seg{k}", k * length))
    tail = tail.replace('body_j = "pendulum"', 'body_j = "seg0"')
    parts.append(tail.replace('body_i = "pendulum"', f'body_i = "seg{n - 1}"'))
    return "".join(parts)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    tips, walls = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in SEGMENTS:
            for attached in (False, True):
                path = Path(tmp) / f"p2_{n}_{int(attached)}.toml"
                path.write_text(segmented(n, attached))
                t0 = time.perf_counter()
                r = simulate(load_scene(path))
                walls[n, attached] = time.perf_counter() - t0
                tips[n, attached] = np.column_stack([r.values["tip_x"], r.values["tip_y"]])
    reference = tips[SEGMENTS[-1], False]
    rows = [(n, "attached" if attached else "mean axes",
             float(np.abs(tip - reference).max()), walls[n, attached])
            for (n, attached), tip in tips.items()]
    with (args.out / "frames_P2.csv").open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["segments", "frame", "max_tip_deviation_m", "wall_s"])
        writer.writerows([n, frame, f"{dev:.3e}", f"{wall:.2f}"] for n, frame, dev, wall in rows)
    lines = [f"P2 tip against {SEGMENTS[-1]} mean-axis segments:"] + \
        [f"  {n} segment(s), {frame}: {dev:.2e} m ({wall:.1f} s)" for n, frame, dev, wall in rows]
    (args.out / "frames_P2.txt").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
