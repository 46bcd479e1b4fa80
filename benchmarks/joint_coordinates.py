"""Joint coordinates against absolute coordinates with constraints, on the same scenes.

- Chains of 1 to 32 rigid links joined by revolute joints (each link's centre of mass
  off its joints, so the velocity map depends on the configuration);
- the spatial chain of the tests (ball joint, tilted revolute, slider);
- P1 with the pendulum's frame attached at its hinge (a constant velocity map, the case
  ``coordinates = "auto"`` takes).

Each scene runs with ``coordinates = "joint"`` and ``"absolute"`` in the same process,
alternating, median of 3, both in the Python path (joint coordinates are not in the native
kernel, so this compares the formulations, not the engines); the figure is wall time per generalized-alpha step and the
ratio absolute / joint (above 1: joint coordinates are faster).

    python -m benchmarks.joint_coordinates [--out benchmarks/results] [--quick]
"""

from __future__ import annotations

import argparse
import csv
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from benchmarks.chains import joint  # noqa: E402
from flexfmu.scene import load_scene  # noqa: E402
from flexfmu.sim.plant import build_plant  # noqa: E402
from flexfmu.sim.run import simulate  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
LINKS = (1, 2, 4, 8, 16, 32)
STEP = 1e-3


def rigid_chain(links: int) -> str:
    """``links`` rigid 1 m, 1 kg bars along +X on revolute joints about Z, the first to
    ground; it falls from horizontal under gravity."""
    parts = ['[scene]\nname = "rigid_chain"\ngravity = [0.0, -9.81, 0.0]\n']
    for k in range(links):
        parts.append(f"""
[bodies.link{k}]
type = "rigid"
mass = 1.0
inertia = [0.001, 0.0833, 0.0833]
position = [{k}.5, 0.0, 0.0]
""")
        parts.append(joint(f"j{k}", "revolute", "ground" if k == 0 else f"link{k - 1}",
                           f"link{k}", float(k)))
    parts.append(f"[solver]\nstep = {STEP}\n[output]\nend_time = 0.2\ninterval = 0.01\n")
    return "".join(parts)


def joint_against_absolute(scene, end_time: float) -> dict:
    """Median wall time per step [ms] and the unknowns of each choice of coordinates."""
    out = {}
    scene = replace(scene, output=replace(scene.output, end_time=end_time))
    plants = {c: build_plant(replace(scene, solver=replace(scene.solver, coordinates=c,
                                                           step=STEP, kernel="python")))
              for c in ("joint", "absolute")}
    times = {c: [] for c in plants}
    for _ in range(3):
        for c, plant in plants.items():
            t0 = time.perf_counter()
            simulate(plant.scene, plant=plant)
            times[c].append(time.perf_counter() - t0)
    for c, plant in plants.items():
        integrated = plant.integrated
        _, J = integrated.constraints(plant.q0)
        out[c] = (1e3 * float(np.median(times[c])) / round(end_time / STEP),
                  integrated.n + J.shape[0])
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    parser.add_argument("--quick", action="store_true", help="fewer links, shorter runs")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    links = LINKS[:3] if args.quick else LINKS
    end = 0.05 if args.quick else 0.2
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in links:
            path = Path(tmp) / f"chain_{n}.toml"
            path.write_text(rigid_chain(n))
            rows.append((f"rigid chain, {n} links", n,
                         joint_against_absolute(load_scene(path), end)))
            print(rows[-1][0], rows[-1][2])
        pendulum = (ROOT / "scenarios" / "pendulum_free.toml").read_text().replace(
            'interface = ["start", "end"]', 'interface = ["start", "end"]\nframe = "start"', 1)
        path = Path(tmp) / "pendulum_free.toml"
        path.write_text(pendulum)
        for name, scene in (("spatial chain (tests)", load_scene(ROOT / "tests" / "scenes" /
                                                                  "spatial_chain.toml")),
                            ("P1, frame at the hinge", load_scene(path))):
            rows.append((name, 0, joint_against_absolute(scene, end)))
            print(name, rows[-1][2])
    with (args.out / "joint_coordinates.csv").open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["scene", "links", "joint_ms_per_step", "joint_unknowns",
                         "absolute_ms_per_step", "absolute_unknowns", "speedup"])
        for name, n, r in rows:
            writer.writerow([name, n, f"{r['joint'][0]:.4f}", r["joint"][1],
                             f"{r['absolute'][0]:.4f}", r["absolute"][1],
                             f"{r['absolute'][0] / r['joint'][0]:.3f}"])
    chains = [(n, r) for _, n, r in rows if n]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4))
    x = [n for n, _ in chains]
    ax.loglog(x, [r["joint"][0] for _, r in chains], "o-", label="joint coordinates")
    ax.loglog(x, [r["absolute"][0] for _, r in chains], "s-",
              label="absolute coordinates + constraints")
    ax.set_xlabel("links")
    ax.set_ylabel("wall time per step [ms]")
    ax.legend()
    ax.set_title("Rigid chains, generalized-alpha, h = 1 ms")
    bx.semilogx(x, [r["absolute"][0] / r["joint"][0] for _, r in chains], "o-")
    bx.axhline(1.0, color="k", lw=0.5)
    bx.set_xlabel("links")
    bx.set_ylabel("speed-up of joint coordinates")
    fig.tight_layout()
    fig.savefig(args.out / "joint_coordinates.png", dpi=120)
    lines = [f"{name}: joint {r['joint'][0]:.3f} ms/step ({r['joint'][1]} unknowns), absolute "
             f"{r['absolute'][0]:.3f} ms/step ({r['absolute'][1]} unknowns): "
             f"{r['absolute'][0] / r['joint'][0]:.2f}x" for name, _, r in rows]
    (args.out / "joint_coordinates.txt").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
