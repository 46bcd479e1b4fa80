"""Stability: the largest stable step on P1 with every mode retained, and the energy and
constraint drift over 1000 s of undamped P1.

- Largest stable step: generalized-alpha for several rho_inf over a step ladder (1 s of
  swing each; stable = it finishes and the tip stays within 1 cm of its 2 m circle, as the
  converged run does), with the pendulum's 120 Craig-Bampton modes (all of its FE DOFs but
  the six rigid ones). The explicit DOP853 of the partitioned ODE path has no such step:
  its mean accepted step is reported against the highest mode's period.
- Drift: P1 without structural damping, rho_inf = 1 (no numerical dissipation) at 1 and
  5 ms, 0.95 and 0.8 at 5 ms, for 1000 s; total energy and the largest constraint residual
  sampled every 0.1 s (a run the integrator gives up on is reported with its time). On
  the index-3 DAE the non-dissipative rho_inf = 1 (the trapezoidal rule) is not stable
  (Cardona & Geradin, Comput. Struct. 33 (1989) 801-820); this shows after how long.

    python -m benchmarks.stability [--out benchmarks/results] [--duration 1000]
"""

from __future__ import annotations

import argparse
import csv
import sys
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from conftest import scenario_variant  # noqa: E402

from flexfmu.errors import SolverError  # noqa: E402
from flexfmu.integrate.generalized_alpha import GeneralizedAlpha  # noqa: E402
from flexfmu.integrate.partitioned import PartitionedODE  # noqa: E402
from flexfmu.scene import load_scene  # noqa: E402
from flexfmu.sim.plant import build_plant  # noqa: E402

P1 = "pendulum_free.toml"
ALL_MODES = 114                  # fixed-interface modes: 126 DOF - 12 interface DOF
RHO = (0.0, 0.5, 0.8, 1.0)
STEPS = tuple(1e-4 * 2.0 ** k for k in range(11))        # 0.1 ms .. 102 ms
DOP853_SPAN = 2e-4               # s: the explicit method needs tens of thousands of steps for it


def variant(tmp: Path, *edits) -> Path:
    """P1's scenario file with text edits, in ``tmp``."""
    return scenario_variant(tmp, P1, *edits)


def tip_radius_error(plant, integ, t_end, every=0.01) -> float:
    """Largest |tip radius - 2 m| over the run, sampled every ``every`` s."""
    worst = 0.0
    for t in np.arange(every, t_end + 1e-12, every):
        integ.advance_to(t)
        s = plant.measure(integ.state.q, integ.state.w, integ.inputs, t)
        worst = max(worst, abs(np.hypot(s["tip_x"], s["tip_y"]) - 2.0))
    return worst


def largest_stable_steps(tmp: Path, rows: list, notes: list) -> None:
    plant = build_plant(load_scene(variant(tmp, ("count = 4", f"count = {ALL_MODES}"))))
    f_max = plant.system.bodies[0].natural_modes()[0].max()
    notes.append(f"P1 with {plant.system.bodies[0].n_modes} modes: highest natural frequency "
                 f"{f_max:.4g} Hz (period {1 / f_max:.3g} s)")
    for rho in RHO:
        largest = None
        for h in STEPS:
            integ = GeneralizedAlpha(plant.system, plant.q0, plant.w0, step=h, rho_inf=rho,
                                     inputs=plant.inputs)
            try:
                err = tip_radius_error(plant, integ, 1.0, every=max(0.01, h))
                stable = bool(np.isfinite(err) and err < 0.01)
            except SolverError:
                err, stable = np.inf, False
            rows.append(("generalized_alpha", rho, h, h * f_max, stable, err))
            print(f"rho_inf {rho}: h = {h:.4g} s ({h * f_max:.3g} periods) "
                  f"{'stable' if stable else 'UNSTABLE'} (radius error {err:.3g} m)")
            if not stable:
                break
            largest = h
        notes.append(f"generalized-alpha rho_inf = {rho}: stable up to h = {largest:.4g} s "
                     f"= {largest * f_max:.3g} periods of the highest mode (largest tried "
                     f"{STEPS[-1]:.4g} s)" if largest else f"rho_inf = {rho}: unstable at the "
                     f"smallest step")
    ode = PartitionedODE(plant.system, plant.q0, plant.w0, method="DOP853", rtol=1e-6,
                         atol=1e-8, inputs=plant.inputs)
    t0 = time.perf_counter()
    try:
        ode.advance_to(DOP853_SPAN)
    except SolverError as exc:
        rows.append(("DOP853", "", np.nan, np.nan, False, np.nan))
        notes.append(f"DOP853 (explicit), rtol 1e-6: failed at t = {ode.solver.t:.3g} s after "
                     f"{ode.solver.nfev} evaluations ({exc})")
        return
    wall = time.perf_counter() - t0
    mean_step = DOP853_SPAN / max(ode.solver.nfev / 12, 1)   # DOP853: 12 evaluations a step
    rows.append(("DOP853", "", mean_step, mean_step * f_max, True, np.nan))
    notes.append(f"DOP853 (explicit), rtol 1e-6: mean step {mean_step:.3g} s = "
                 f"{mean_step * f_max:.2g} periods of the highest mode ({wall:.1f} s for "
                 f"{DOP853_SPAN:g} s)")


def drift(tmp: Path, duration: float, rho: float, h: float):
    """Total energy [J] and largest constraint residual every 0.1 s of undamped P1, up to
    ``duration`` or the time the integrator gave up (returned with the reason)."""
    path = variant(tmp, ("damping = { beta = 1e-3 }", "damping = { beta = 0.0 }"))
    plant = build_plant(load_scene(path))
    integ = GeneralizedAlpha(plant.system, plant.q0, plant.w0, step=h, rho_inf=rho,
                             inputs=plant.inputs)
    t = np.round(np.arange(0.0, duration + 1e-9, 0.1), 10)
    energy, residual = np.full(t.size, np.nan), np.full(t.size, np.nan)
    failure = ""
    for k, tk in enumerate(t):
        try:
            integ.advance_to(tk)
        except SolverError as exc:
            failure = str(exc)
            break
        s = integ.state
        energy[k] = plant.system.energy(s.q, s.w)["total"]
        phi, _ = plant.system.constraints(s.q, t=tk, inputs=integ.inputs)
        residual[k] = np.abs(phi).max()
    return t, energy, residual, failure


DRIFT_RUNS = ((1.0, 1e-3), (1.0, 5e-3), (0.95, 5e-3), (0.8, 5e-3))     # (rho_inf, h [s])


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    p.add_argument("--duration", type=float, default=1000.0, help="drift run length [s]")
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rows, notes = [], []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        largest_stable_steps(tmp, rows, notes)
        runs = {}
        for rho, h in DRIFT_RUNS:
            t0 = time.perf_counter()
            runs[rho, h] = t, e, res, failure = drift(tmp, args.duration, rho, h)
            ok = np.isfinite(e)
            reached = t[ok][-1]
            notes.append(f"undamped P1, rho_inf = {rho}, h = {h:g} s, {reached:g} of "
                         f"{args.duration:g} s ({time.perf_counter() - t0:.0f} s wall): energy "
                         f"change {e[ok][-1] - e[0]:.3g} J, largest excursion "
                         f"{np.abs(e[ok] - e[0]).max():.3g} J (swing energy scale, m g L of tip "
                         f"and beam: {50 * 9.81 * 2 + 15.4 * 9.81:.0f} J); largest constraint "
                         f"residual {np.nanmax(res):.2g}" + (f"; stopped: {failure}" if failure else ""))
            print(notes[-1])
    with (args.out / "stability_steps.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["method", "rho_inf", "step_s", "periods_of_highest_mode", "stable",
                    "tip_radius_error_m"])
        w.writerows(rows)
    with (args.out / "stability_drift.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t_s"] + [f"{k}_rho{rho}_h{h:g}" for rho, h in runs
                              for k in ("energy_J", "residual")])
        t = next(iter(runs.values()))[0]
        for k in range(t.size):
            w.writerow([t[k]] + [x for run in runs.values() for x in (run[1][k], run[2][k])])
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    for rho in RHO:
        pts = [r for r in rows if r[0] == "generalized_alpha" and r[1] == rho]
        axes[0].semilogx([r[2] for r in pts], [1.0 if r[4] else 0.0 for r in pts], "o-",
                         label=f"rho_inf {rho}")
    axes[0].set(xlabel="step h [s]", ylabel="stable (1) / not (0)",
                title="P1, all 120 modes: stability")
    for (rho, h), (t, e, res, _) in runs.items():
        axes[1].plot(t, e - e[0], label=f"rho_inf {rho}, h {h:g} s")
        axes[2].semilogy(t, np.maximum(res, 1e-18), label=f"rho_inf {rho}, h {h:g} s")
    axes[1].set_yscale("symlog", linthresh=1e-2)       # the 0.1 J drift beside the breakdowns
    axes[1].set(xlabel="t [s]", ylabel="E - E(0) [J]", title="undamped P1: energy")
    axes[2].set(xlabel="t [s]", ylabel="max |Phi|", title="constraint residual")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(args.out / "stability.png", dpi=120)
    plt.close(fig)
    (args.out / "stability.txt").write_text("\n".join(notes) + "\n")
    print("\n".join(notes))


if __name__ == "__main__":
    main()
