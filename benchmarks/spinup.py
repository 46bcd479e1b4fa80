"""The spin-up beams R6 and R4 against a geometrically exact reference.

The reference is the same beam as N flexible segments welded end to end (no stiffening
terms): each deforms less about its own frame, so the terms a linear body leaves out
(stiffening, foreshortening: second order in its deformation) shrink, and the chain
converges to the geometrically exact motion. Its tip in the hub frame from N = 8, 16, 32
segments, extrapolated with the observed order (Richardson), is the reference; the
difference between the finest chain and the extrapolation says how good it is. Against
it: the scene's one body with stiffening, with 2, 4 and 8 fixed-interface modes (beside the
tip's six constraint modes), and without stiffening (which diverges). Also P2 spun over the
top (1100 + 300 sin 3t N m) against eight welded segments, with and without stiffening, and
what stiffening costs: P2 (5 s) in the native kernel with and without it, in one run.
Written: CSV of the deviations and run times, the pendulum's gaps, the cost, and the tip's
history.

    python -m benchmarks.spinup [--out benchmarks/results]
"""

from __future__ import annotations

import argparse
import csv
import tempfile
import time
from pathlib import Path

import numpy as np

from flexfmu.errors import FlexfmuError
from flexfmu.mbs.signals import SpinUp
from flexfmu.scene import load_scene
from flexfmu.sim.run import simulate

ROOT = Path(__file__).resolve().parents[1]
LENGTH = 10.0
CHAINS = ((8, 48, 4), (16, 48, 4), (32, 96, 2))   # segments, elements, modes per segment


def scene_text(omega: int) -> str:
    return (ROOT / "scenarios" / f"spinup_{omega}.toml").read_text()


def variant(omega: int, *, modes: int = 4, stiffening: bool = True) -> str:
    """The scene with ``modes`` fixed-interface modes, stiffening on or off."""
    text = scene_text(omega).replace("count = 4 ", f"count = {modes} ")
    return text.replace("stiffening = true ", f"stiffening = {str(stiffening).lower()} ")


def segmented(omega: int, n: int, elements: int, modes: int) -> str:
    """The scene's beam as n welded segments (each attached at its start, its two ends the
    interface), the tip's global position as sensors, no stiffening."""
    text = scene_text(omega)
    head = text[:text.index("[bodies.beam]")]
    beam = text[text.index("[bodies.beam]"):text.index("[[joints]]")]
    hub = text[text.index("[[joints]]"):text.index("[[sensors]]")]
    solver = text[text.index("[solver]"):].replace("stiffening = true", "stiffening = false")
    parts, length = [head], LENGTH / n
    for k in range(n):
        segment = beam.replace("[bodies.beam", f"[bodies.s{k}")
        segment = segment.replace("start = [0.0, 0.0, 0.0]", f"start = [{k * length}, 0.0, 0.0]")
        segment = segment.replace("end = [10.0, 0.0, 0.0]", f"end = [{(k + 1) * length}, 0.0, 0.0]")
        segment = segment.replace("elements = 20", f"elements = {elements // n}")
        parts.append(segment.replace("count = 4 ", f"count = {modes} "))
        if k:
            parts.append(f'[[joints]]\nname = "weld{k}"\ntype = "fixed"\nbody_i = "s{k - 1}"\n'
                         f'body_j = "s{k}"\nat = [{k * length}, 0.0, 0.0]\n\n')
    parts.append(hub.replace('body_j = "beam"', 'body_j = "s0"'))
    for c in "xy":
        parts.append(f'[[sensors]]\nname = "tip_{c}"\ntype = "position"\nbody = "s{n - 1}"\n'
                     f'at = [{LENGTH}, 0.0, 0.0]\ncomponent = "{c}"\n\n')
    return "".join(parts) + solver


def hub_frame(result, omega: int):
    """(v_tip, u_tip) of a run with the tip's global position: its displacement along the
    hub frame's y and x axes (SCENES.md)."""
    spin = SpinUp(float(omega), 15.0)
    theta = np.array([spin(t, {}) for t in result.t])
    x, y = result.values["tip_x"], result.values["tip_y"]
    return (-np.sin(theta) * x + np.cos(theta) * y,
            np.cos(theta) * x + np.sin(theta) * y - LENGTH)


def run_text(text: str, folder: Path, name: str):
    path = folder / f"{name}.toml"
    path.write_text(text)
    t0 = time.perf_counter()
    result = simulate(load_scene(path))
    return result, time.perf_counter() - t0


def reference(omega: int, folder: Path) -> dict:
    """The chains' tips, the extrapolation and its observed order."""
    tips = {}
    for n, elements, modes in CHAINS:
        result, wall = run_text(segmented(omega, n, elements, modes), folder, f"chain_{omega}_{n}")
        tips[n] = (np.array(hub_frame(result, omega)), wall)
    (a, _), (b, _), (c, _) = (tips[n] for n, _, _ in CHAINS)
    order = float(np.log2(np.abs(b[0] - a[0]).max() / np.abs(c[0] - b[0]).max()))
    extrapolated = c + (c - b) / (2**order - 1)
    return {"t": result.t, "tips": tips, "order": order, "exact": extrapolated}


def pendulum_gaps(folder: Path) -> dict:
    """The spun-over P2's one-body tip against eight welded segments [m], at 1, 3 and 5 s,
    without and with stiffening."""
    from benchmarks.frames import segmented

    def spin(text, on):
        text = text.replace("offset = 1000.0", "offset = 1100.0")
        return text.replace("rho_inf = 0.8", f"rho_inf = 0.8\nstiffening = {str(on).lower()}")
    base = (ROOT / "scenarios" / "pendulum_torque.toml").read_text()
    chain, _ = run_text(spin(segmented(8, attached=False), False), folder, "p2_chain")
    gaps = {}
    for on in (False, True):
        one, _ = run_text(spin(base, on), folder, f"p2_{on}")
        d = np.hypot(one.values["tip_x"] - chain.values["tip_x"],
                     one.values["tip_y"] - chain.values["tip_y"])
        gaps["stiffening" if on else "linear"] = [float(d[one.t <= t].max()) for t in (1, 3, 5)]
    return gaps


def stiffening_cost(repeats: int = 7) -> tuple[float, float]:
    """The best of ``repeats`` wall times [s] of P2 (5 s, native kernel, plant built once)
    without and with stiffening."""
    from dataclasses import replace
    from flexfmu.sim.plant import build_plant
    scene = load_scene(ROOT / "scenarios" / "pendulum_torque.toml")
    walls = []
    for on in (False, True):
        variant_scene = replace(scene, solver=replace(scene.solver, stiffening=on))
        plant = build_plant(variant_scene)
        best = np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            simulate(variant_scene, plant=plant)
            best = min(best, time.perf_counter() - t0)
        walls.append(best)
    return walls[0], walls[1]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rows, histories = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        for omega in (6, 4):
            ref = reference(omega, Path(tmp))
            exact = ref["exact"]
            histories[omega] = {"t": ref["t"], "reference": exact}
            for n, (tip, wall) in ref["tips"].items():
                rows.append((f"R{omega}", f"chain of {n} segments", *np.abs(tip - exact).max(axis=1),
                             wall))
            for modes in (2, 4, 8):
                result, wall = run_text(variant(omega, modes=modes), Path(tmp), f"one_{modes}")
                tip = np.array([result.values["v_tip"], result.values["u_tip"]])
                rows.append((f"R{omega}", f"one body, stiffening, {modes} modes",
                             *np.abs(tip - exact).max(axis=1), wall))
                if modes == 4:
                    histories[omega]["stiffening"] = tip
            try:
                result, wall = run_text(variant(omega, stiffening=False), Path(tmp), "linear")
                tip = np.array([result.values["v_tip"], result.values["u_tip"]])
                rows.append((f"R{omega}", "one body, linear", *np.abs(tip - exact).max(axis=1), wall))
            except FlexfmuError as exc:
                rows.append((f"R{omega}", "one body, linear", np.inf, np.inf, np.nan))
                print(f"R{omega} linear: {str(exc).splitlines()[0][-100:]}")
            print(f"R{omega}: reference order {ref['order']:.2f}, finest chain off by "
                  f"{np.abs(ref['tips'][CHAINS[-1][0]][0] - exact).max(axis=1)} m (v, u)")
    with (args.out / "spinup.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["scene", "model", "max_dev_v_tip_m", "max_dev_u_tip_m", "wall_s"])
        w.writerows([s, m, f"{dv:.3e}", f"{du:.3e}", f"{wall:.3f}"] for s, m, dv, du, wall in rows)
    for row in rows:
        print(f"{row[0]} {row[1]:34s} v {row[2]:.2e} m  u {row[3]:.2e} m  {row[4]:.2f} s")
    plain, stiffened = stiffening_cost()
    with (args.out / "spinup_cost.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["run", "wall_s", "per_step_us"])
        w.writerows([name, f"{wall:.4f}", f"{wall / 5000 * 1e6:.2f}"]
                    for name, wall in (("P2 native", plain), ("P2 native, stiffening", stiffened)))
    print(f"P2 native: {plain / 5000 * 1e6:.2f} us per step, with stiffening "
          f"{stiffened / 5000 * 1e6:.2f} us ({stiffened / plain:.2f}x)")
    with tempfile.TemporaryDirectory() as tmp:
        gaps = pendulum_gaps(Path(tmp))
    with (args.out / "spinup_pendulum.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["model", "gap_1s_m", "gap_3s_m", "gap_5s_m"])
        w.writerows([name, *(f"{g:.3e}" for g in values)] for name, values in gaps.items())
    for name, values in gaps.items():
        print(f"P2 spun over, one body {name}: " + ", ".join(f"{g:.2e}" for g in values)
              + " m at 1, 3, 5 s")
    _figure(histories, args.out / "spinup.png")
    return 0


def _figure(histories: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    for col, (omega, h) in enumerate(histories.items()):
        for row, label in enumerate(("v_tip [m]", "u_tip [m]")):
            ax = axes[row, col]
            ax.plot(h["t"], h["reference"][row], "k-", lw=2, label="geometrically exact (chain)")
            ax.plot(h["t"], h["stiffening"][row], "C1--", label="one body with stiffening")
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        axes[0, col].set_title(f"R{omega}: spin-up to {omega} rad/s in 15 s")
        axes[1, col].set_xlabel("t [s]")
    axes[0, 0].legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
