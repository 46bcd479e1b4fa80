"""The spin-up beams R6 and R4 against a geometrically exact reference.

The reference is independent of flexfmu: Exudyn's planar ANCF cable elements
(Euler-Bernoulli, geometrically exact; the bench extra), the root node held at the hub and
its slope kept along the hub's x axis. Its own convergence is shown: 8 to 64 elements, steps
of 2 to 0.25 ms, each against the finest. Against it: the scene's one body with stiffening,
with 2, 4 and 8 fixed-interface modes (beside the tip's six constraint modes), without
stiffening (which diverges), and the same beam as N flexible segments welded end to end
without stiffening terms (each deforms less about its own frame, so the chain converges to
the geometrically exact motion: a check from inside flexfmu). Also P2 spun over the top
(1100 + 300 sin 3t N m), with and without stiffening, against eight welded segments and
against Exudyn's cable (the section's rotary inertia and the tip's inertia, which the cable
lacks, left out of both), and what stiffening costs: P2 (5 s) in the native kernel with and
without it, in one run. Written: CSV of the deviations and run times, the pendulum's gaps,
the cost, and the tips' history; with ``--reference FILE`` the finest cable's histories
every 20 ms, which the tests compare with.

    python -m benchmarks.spinup [--out benchmarks/results] [--reference tests/data/spinup_ancf.csv]
"""

from __future__ import annotations

import argparse
import csv
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from flexfmu.errors import FlexfmuError
from flexfmu.mbs.signals import SpinUp
from flexfmu.scene import load_scene
from flexfmu.sim.run import simulate

ROOT = Path(__file__).resolve().parents[1]
LENGTH = 10.0
CHAINS = ((8, 48, 4), (16, 48, 4), (32, 96, 2))   # segments, elements, modes per segment
ANCF_RUNS = ((8, 2e-3), (16, 2e-3), (32, 2e-3), (32, 1e-3), (64, 1e-3), (64, 5e-4), (64, 2.5e-4))
EA, EI, RHO_A = 2.8e7, 1.4e4, 1.2                 # N, N m^2, kg/m (SCENES.md, scene R)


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


def in_hub_frame(omega: int, t, x, y):
    """(v_tip, u_tip) from the tip's global position (x, y) at times t: its displacement
    along the hub frame's y and x axes (SCENES.md)."""
    spin = SpinUp(float(omega), 15.0)
    theta = np.array([spin(time, {}) for time in t])
    return (-np.sin(theta) * x + np.cos(theta) * y,
            np.cos(theta) * x + np.sin(theta) * y - LENGTH)


def hub_frame(result, omega: int):
    """(v_tip, u_tip) of a run with the tip's global position as sensors."""
    return in_hub_frame(omega, result.t, result.values["tip_x"], result.values["tip_y"])


def run_text(text: str, folder: Path, name: str):
    path = folder / f"{name}.toml"
    path.write_text(text)
    t0 = time.perf_counter()
    result = simulate(load_scene(path))
    return result, time.perf_counter() - t0


def exudyn_spinup(omega: int, elements: int, h: float):
    """(t, v_tip, u_tip) every 10 ms over the 20 s from Exudyn's ANCF cable: the root node
    held at the origin, its slope r' kept along the hub's x axis by
    r'_x sin theta - r'_y cos theta = 0 (its direction only: the root may stretch)."""
    import exudyn as exu
    from exudyn.beams import GenerateStraightLineANCFCable2D
    from exudyn.itemInterface import (Cable2D, MarkerNodeCoordinates, NodePointGround,
                                      ObjectConnectorCoordinateVector, SensorNode)
    spin = SpinUp(float(omega), 15.0)
    mbs = exu.SystemContainer().AddSystem()
    cable = Cable2D(physicsMassPerLength=RHO_A, physicsBendingStiffness=EI,
                    physicsAxialStiffness=EA)
    nodes = GenerateStraightLineANCFCable2D(
        mbs=mbs, positionOfNode0=[0, 0, 0], positionOfNode1=[LENGTH, 0, 0],
        numberOfElements=elements, cableTemplate=cable, fixedConstraintsNode0=[1, 1, 0, 0])[0]
    ground = mbs.AddMarker(MarkerNodeCoordinates(nodeNumber=mbs.AddNode(NodePointGround())))
    root = mbs.AddMarker(MarkerNodeCoordinates(nodeNumber=nodes[0]))   # x, y, r'_x, r'_y

    def direction(mbs_, t, item, q, q_t, velocity_level):
        theta = spin(t, {})
        return [q[2] * np.sin(theta) - q[3] * np.cos(theta)]

    def jacobian(mbs_, t, item, q, q_t, velocity_level):
        theta = spin(t, {})
        return np.array([[0.0, 0.0, np.sin(theta), -np.cos(theta)]])
    mbs.AddObject(ObjectConnectorCoordinateVector(
        markerNumbers=[ground, root], scalingMarker0=np.zeros((1, 4)),
        constraintUserFunction=direction, jacobianUserFunction=jacobian))
    sensor = mbs.AddSensor(SensorNode(nodeNumber=nodes[-1], storeInternal=True,
                                      outputVariableType=exu.OutputVariableType.Position))
    mbs.Assemble()
    s = exu.SimulationSettings()
    s.timeIntegration.numberOfSteps = int(round(20.0 / h))
    s.timeIntegration.endTime = 20.0
    s.timeIntegration.generalizedAlpha.spectralRadius = 0.8
    s.timeIntegration.adaptiveStep = False     # fixed steps, for the convergence in h
    # Newton's residual is measured against the step's first one, round-off from rest: an
    # absolute floor of 1e-5 N (the tension reaches 2 kN) lets the first steps end
    s.timeIntegration.newton.absoluteTolerance = 1e-5
    s.timeIntegration.verboseMode = 0
    s.solution.file.write = False
    s.solution.sensors.writePeriod = 1e-2
    s.show.statistics = False
    s.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    mbs.SolveDynamic(s, exu.DynamicSolverType.GeneralizedAlpha)
    data = mbs.GetSensorStoredData(sensor)
    return (data[:, 0], *in_hub_frame(omega, data[:, 0], data[:, 1], data[:, 2]))


def ancf_runs(omega: int) -> dict:
    """(elements, h) -> ((v_tip, u_tip), wall) of Exudyn's cable; the last is the finest."""
    runs = {}
    for elements, h in ANCF_RUNS:
        t0 = time.perf_counter()
        t, v, u = exudyn_spinup(omega, elements, h)
        runs[elements, h] = (np.array([v, u]), time.perf_counter() - t0)
    return runs


def pendulum_gaps(folder: Path) -> dict:
    """The spun-over P2's one-body tip [m] at 1, 3 and 5 s, without and with stiffening,
    against eight welded segments (the scene) and against Exudyn's cable of 32 elements at
    0.125 ms (the inertias it lacks left out of both); and that cable's own convergence,
    against 16 elements at 0.25 ms."""
    from benchmarks.exudyn_peer import exudyn_pendulum
    from benchmarks.frames import segmented
    from benchmarks.models import without_rotary_inertia

    def spin(text, on):
        text = text.replace("offset = 1000.0", "offset = 1100.0")
        return text.replace("rho_inf = 0.8", f"rho_inf = 0.8\nstiffening = {str(on).lower()}")

    def gap(run, ref):
        d = np.hypot(run[1] - np.interp(run[0], ref[0], ref[1]),
                     run[2] - np.interp(run[0], ref[0], ref[2]))
        return [float(d[run[0] <= t + 1e-9].max()) for t in (1, 3, 5)]

    def tip(result):
        return result.t, result.values["tip_x"], result.values["tip_y"]
    torque = lambda t: 1100.0 + 300.0 * np.sin(3.0 * t)
    base = (ROOT / "scenarios" / "pendulum_torque.toml").read_text()
    chain = tip(run_text(spin(segmented(8, attached=False), False), folder, "p2_chain")[0])
    cable = exudyn_pendulum(32, 1.25e-4, 5.0, False, torque)
    gaps = {"cable of 16 elements at 0.25 ms, against the cable":
            gap(exudyn_pendulum(16, 2.5e-4, 5.0, False, torque), cable)}
    for on in (False, True):
        name = "stiffening" if on else "linear"
        gaps[f"{name}, against the chain"] = gap(tip(run_text(spin(base, on), folder, "p2")[0]),
                                                chain)
        gaps[f"{name}, against the cable"] = gap(
            tip(run_text(without_rotary_inertia(spin(base, on)), folder, "p2_bare")[0]), cable)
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
    p.add_argument("--reference", type=Path, default=None,
                   help="write the finest cable's v_tip, u_tip of R6 and R4 every 20 ms here")
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    warnings.simplefilter("ignore", DeprecationWarning)   # Exudyn's renamed helpers
    rows, histories = [], {}

    def row(omega, model, tip, exact, wall):
        rows.append((f"R{omega}", model, *np.abs(tip - exact).max(axis=1), wall))
    with tempfile.TemporaryDirectory() as tmp:
        for omega in (6, 4):
            runs = ancf_runs(omega)
            exact = runs[ANCF_RUNS[-1]][0]
            histories[omega] = {"reference": exact}
            for (elements, h), (tip, wall) in runs.items():
                row(omega, f"ANCF cable, {elements} elements, h = {h * 1e3:g} ms", tip, exact, wall)
            for n, elements, modes in CHAINS:
                result, wall = run_text(segmented(omega, n, elements, modes), Path(tmp),
                                        f"chain_{omega}_{n}")
                row(omega, f"chain of {n} segments", np.array(hub_frame(result, omega)), exact,
                    wall)
            for modes in (2, 4, 8):
                result, wall = run_text(variant(omega, modes=modes), Path(tmp), f"one_{modes}")
                tip = np.array([result.values["v_tip"], result.values["u_tip"]])
                row(omega, f"one body, stiffening, {modes} modes", tip, exact, wall)
                if modes == 4:
                    histories[omega].update(t=result.t, stiffening=tip)
            try:
                result, wall = run_text(variant(omega, stiffening=False), Path(tmp), "linear")
                row(omega, "one body, linear",
                    np.array([result.values["v_tip"], result.values["u_tip"]]), exact, wall)
            except FlexfmuError as exc:
                rows.append((f"R{omega}", "one body, linear", np.inf, np.inf, np.nan))
                print(f"R{omega} linear: {str(exc).splitlines()[0][-100:]}")
    with (args.out / "spinup.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["scene", "model", "max_dev_v_tip_m", "max_dev_u_tip_m", "wall_s"])
        w.writerows([s, m, f"{dv:.3e}", f"{du:.3e}", f"{wall:.3f}"] for s, m, dv, du, wall in rows)
    for r in rows:
        print(f"{r[0]} {r[1]:40s} v {r[2]:.2e} m  u {r[3]:.2e} m  {r[4]:.2f} s")
    if args.reference:
        every = slice(None, None, 2)
        columns = [histories[6]["t"][every]] + [histories[o]["reference"][k][every]
                                                for o in (6, 4) for k in (0, 1)]
        np.savetxt(args.reference, np.column_stack(columns), fmt="%.9e", delimiter=",",
                   header=f"t_s,v_tip_R6_m,u_tip_R6_m,v_tip_R4_m,u_tip_R4_m\n"
                          f"python -m benchmarks.spinup: Exudyn ANCF cable, "
                          f"{ANCF_RUNS[-1][0]} elements, h = {ANCF_RUNS[-1][1]:g} s")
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
        print(f"P2 spun over, {name}: " + ", ".join(f"{g:.2e}" for g in values)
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
            ax.plot(h["t"], h["reference"][row], "k-", lw=2, label="geometrically exact (ANCF cable)")
            ax.plot(h["t"], h["stiffening"][row], "C1--", label="one body with stiffening")
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        axes[0, col].set_title(f"R{omega}: spin-up to {omega} rad/s in 15 s")
        axes[1, col].set_xlabel("t [s]")
    axes[0, 0].legend(loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
