"""Scaling: modal reduction time and peak memory against FE model size, and time per step
against the number of retained modes and of bodies.

- Reduction: the clamped plate of scene S (40 modes) and the simply supported beam of
  scene B (10 modes), meshed ever finer up to about 200,000 DOF; each size in a fresh
  process, whose peak resident memory is read from the kernel (ru_maxrss).
- Time per step: P1 with 2 to 64 fixed-interface modes, and a chain of 1 to 16 flexible
  links joined by revolute joints (4 modes each), generalized-alpha at h = 1 ms.

The observed exponent is the least-squares slope in log-log.

    python -m benchmarks.scaling [--out benchmarks/results] [--quick]
"""

from __future__ import annotations

import argparse
import csv
import json
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from benchmarks.chains import beam, joint  # noqa: E402
from flexfmu.modal.reduced_body import reduce  # noqa: E402
from flexfmu.scene import load_scene  # noqa: E402
from flexfmu.sim.plant import build_plant  # noqa: E402
from flexfmu.sim.run import simulate  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "scenarios"
PLATE_DIVISIONS = (20, 40, 80, 120, 160, 183)          # 6 (n + 1)^2 DOF: 2.6k .. 202k
# 6 (n + 1) DOF. Past about 2000 elements the lowest frequency is lost to round-off: the
# stiffness's condition number grows as n^4 (4000: 8e-4 error; 8000: no longer resolved)
BEAM_ELEMENTS = (250, 500, 1000, 2000, 4000)
MODE_COUNTS = (2, 4, 8, 16, 32, 64)
CHAIN_LINKS = (1, 2, 4, 8, 16)
_PLATE_D = 207e9 * 0.01 ** 3 / (12 * (1 - 0.3 ** 2))
EXACT_FIRST_HZ = {      # clamped square plate (Leissa, lambda = 35.985); pinned beam (Euler-Bernoulli)
    "plate": 35.985 * np.sqrt(_PLATE_D / (7700.0 * 0.01)) / (2 * np.pi),
    "beam": (np.pi / 2.0) ** 2 * np.sqrt(207e9 * 0.1 * 0.01 ** 3 / 12 / (7700.0 * 1e-3)) / (2 * np.pi)}


def slope(x, y) -> float:
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


# --- reduction ------------------------------------------------------------------------

def mesh_variant(kind: str, n: int) -> str:
    """Scenario text of the plate with n x n elements, or a clamped beam with n elements."""
    if kind == "plate":
        return (SCENES / "plate_gravity.toml").read_text().replace(
            "elements = [30, 30]", f"elements = [{n}, {n}]")
    return (SCENES / "beam_static.toml").read_text().replace("elements = 20", f"elements = {n}")


def reduce_once(kind: str, n: int) -> dict:
    """Build and reduce one mesh in this process; time and peak memory."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{kind}.toml"
        path.write_text(mesh_variant(kind, n))
        t0 = time.perf_counter()
        scene = load_scene(path)
        spec = scene.flexible_bodies[0]
        t1 = time.perf_counter()
        body = reduce(spec.model, spec.reduction)
        t2 = time.perf_counter()
    return {"kind": kind, "n": n, "dof": int(spec.model.n_dof), "modes": body.n_modes,
            "mesh_s": t1 - t0, "reduce_s": t2 - t1,
            "first_frequency_error": body.frequencies_hz[0] / EXACT_FIRST_HZ[kind] - 1.0,
            "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def reduction_rows(kinds_sizes) -> list[dict]:
    rows = []
    for kind, n in kinds_sizes:
        out = subprocess.run([sys.executable, "-m", "benchmarks.scaling", "--reduce-one", kind,
                              str(n)], capture_output=True, text=True, cwd=ROOT, check=True)
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
        r = rows[-1]
        print(f"{kind} {r['dof']} DOF: reduce {r['reduce_s']:.2f} s, peak {r['peak_rss_mib']:.0f} "
              f"MiB, first frequency error {r['first_frequency_error']:.2g}")
    return rows


# --- time per step --------------------------------------------------------------------

def per_step_ms(scene, plant, end_time: float) -> float:
    """The shortest of 5 runs of wall time per generalized-alpha step [ms], in the kernel
    the plant's scene names (this machine's noise only adds: a median of short runs here
    moved by a factor of 2 from run to run)."""
    scene = replace(scene, output=replace(scene.output, end_time=end_time, interval=1e-3),
                    solver=replace(scene.solver, method="generalized_alpha", step=1e-3,
                                   kernel=plant.scene.solver.kernel))
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        simulate(scene, plant=plant)
        times.append(time.perf_counter() - t0)
    return 1e3 * min(times) / round(end_time / 1e-3)


def chain_scene(links: int) -> str:
    """A chain of ``links`` 1 m steel beams along +X, revolute joints about Z at the ends,
    the first to ground; it falls from horizontal under gravity."""
    parts = ['[scene]\nname = "chain"\ngravity = [0.0, -9.81, 0.0]\n',
             "[materials.steel]\ndensity = 7700.0\nyoungs_modulus = 207e9\npoisson_ratio = 0.3\n"]
    for k in range(links):
        parts.append(beam(f"link{k}", float(k), float(k + 1), 10, 0.05, "count = 4"))
        parts.append(joint(f"j{k}", "revolute", "ground" if k == 0 else f"link{k - 1}",
                           f"link{k}", float(k)))
    parts.append(f"""
[[sensors]]
name = "end_y"
type = "position"
body = "link{links - 1}"
at = [{links}.0, 0.0, 0.0]
component = "y"

[solver]
step = 1e-3

[output]
end_time = 0.1
""")
    return "".join(parts)


def both_kernels(scene, end_time: float) -> tuple[float, float]:
    """ms per step in the Python path and in the native kernel, measured one after the
    other on the same scene."""
    out = []
    for kernel in ("python", "native"):
        plant = build_plant(replace(scene, solver=replace(scene.solver, kernel=kernel)))
        out.append(per_step_ms(plant.scene, plant, end_time))
    return out[0], out[1]


def step_rows() -> tuple[list, list]:
    """(modes, python ms, native ms) for P1 and (links, coordinates, python ms, native ms)
    for the chain."""
    modes, chain = [], []
    base = (SCENES / "pendulum_free.toml").read_text()
    with tempfile.TemporaryDirectory() as tmp:
        for count in MODE_COUNTS:
            path = Path(tmp) / f"p1_{count}.toml"
            path.write_text(base.replace("count = 4", f"count = {count}", 1))
            scene = load_scene(path)
            m = build_plant(scene).system.bodies[0].n_modes
            modes.append((m, *both_kernels(scene, 0.3)))
            print(f"P1 with {m} modes: {modes[-1][1]:.4f} ms per step in Python, "
                  f"{modes[-1][2]:.4f} in the kernel")
        for links in CHAIN_LINKS:
            path = Path(tmp) / f"chain_{links}.toml"
            path.write_text(chain_scene(links))
            scene = load_scene(path)
            n = build_plant(scene).system.n
            chain.append((links, n, *both_kernels(scene, 0.1)))
            print(f"chain of {links}: {n} coordinates, {chain[-1][2]:.4f} ms per step in "
                  f"Python, {chain[-1][3]:.4f} in the kernel")
    return modes, chain


# --- report ---------------------------------------------------------------------------

def write(out: Path, reductions, modes, chain) -> None:
    out.mkdir(parents=True, exist_ok=True)
    with (out / "scaling_reduction.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(reductions[0]))
        w.writeheader()
        w.writerows(reductions)
    with (out / "scaling_step.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["case", "size", "coordinates", "ms_per_step_python", "ms_per_step_native",
                    "python_over_native"])
        w.writerows([("P1_modes", m, m + 6, t, tn, t / tn) for m, t, tn in modes])
        w.writerows([("chain_links", k, n, t, tn, t / tn) for k, n, t, tn in chain])
    lines = []
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for kind, marker in (("plate", "o-"), ("beam", "s-")):
        rows = [r for r in reductions if r["kind"] == kind]
        if len(rows) < 2:
            continue
        dof = [r["dof"] for r in rows]
        t, mem = [r["reduce_s"] for r in rows], [r["peak_rss_mib"] for r in rows]
        big = max(rows, key=lambda r: r["dof"])
        errors = ", ".join(f"{r['first_frequency_error']:.1e}" for r in rows)
        lines.append(f"{kind} reduction ({big['modes']} modes): time ~ DOF^{slope(dof, t):.2f}, "
                     f"{big['reduce_s']:.1f} s and {big['peak_rss_mib']:.0f} MiB peak at "
                     f"{big['dof']} DOF; first frequency error by size: {errors}")
        axes[0].loglog(dof, t, marker, label=f"{kind}: slope {slope(dof, t):.2f}")
        axes[1].loglog(dof, mem, marker, label=kind)
    axes[0].set(xlabel="FE DOF", ylabel="reduction time [s]", title="modal reduction")
    axes[1].set(xlabel="FE DOF", ylabel="peak resident memory [MiB]", title="memory")
    m, t, tn = zip(*modes)
    k, n, tc, tcn = zip(*chain)
    for name, time_, label in (("Python", t, "o-"), ("kernel", tn, "o--")):
        lines.append(f"P1 time per step, {name}: ~ modes^{slope(m, time_):.2f} ({time_[0]:.4f} ms "
                     f"at {m[0]} modes, {time_[-1]:.4f} ms at {m[-1]})")
        axes[2].loglog(m, time_, label, label=f"P1 vs modes, {name}: slope {slope(m, time_):.2f}")
    for name, time_, label in (("Python", tc, "s-"), ("kernel", tcn, "s--")):
        lines.append(f"chain time per step, {name}: ~ links^{slope(k, time_):.2f} ({time_[0]:.4f} "
                     f"ms for 1 link, {time_[-1]:.4f} ms for {k[-1]})")
        axes[2].loglog(k, time_, label, label=f"chain vs links, {name}: slope {slope(k, time_):.2f}")
    lines.append("Python / kernel per step: P1 " + ", ".join(f"{a / b:.0f}x" for a, b in zip(t, tn))
                 + f" ({', '.join(map(str, m))} modes); chain "
                 + ", ".join(f"{a / b:.0f}x" for a, b in zip(tc, tcn)) + f" ({', '.join(map(str, k))} links)")
    axes[2].set(xlabel="modes, or links", ylabel="ms per step (h = 1 ms)", title="time per step")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "scaling.png", dpi=120)
    plt.close(fig)
    (out / "scaling.txt").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    p.add_argument("--quick", action="store_true", help="small meshes only (a smoke run)")
    p.add_argument("--steps-only", action="store_true",
                   help="time per step only; the reduction figures are read from the last run")
    p.add_argument("--reduce-one", nargs=2, metavar=("KIND", "N"), help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.reduce_one:
        print(json.dumps(reduce_once(args.reduce_one[0], int(args.reduce_one[1]))))
        return
    plates = PLATE_DIVISIONS[:2] if args.quick else PLATE_DIVISIONS
    beams = BEAM_ELEMENTS[:2] if args.quick else BEAM_ELEMENTS
    if args.steps_only:
        with (args.out / "scaling_reduction.csv").open() as fh:
            reductions = [{k: v if k == "kind" else int(v) if k in ("n", "dof", "modes")
                           else float(v) for k, v in row.items()} for row in csv.DictReader(fh)]
    else:
        reductions = reduction_rows([("plate", n) for n in plates] + [("beam", n) for n in beams])
    modes, chain = step_rows()
    write(args.out, reductions, modes, chain)


if __name__ == "__main__":
    main()
