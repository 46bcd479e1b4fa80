"""A peer side by side: P1 and P3 in flexfmu and in Exudyn, in one run on one machine.

Exudyn (``pip install -e '.[bench]'``) models the pendulum with planar ANCF cable elements
(Euler-Bernoulli, no rotary inertia; the scene's damping beta K as bending and axial
damping beta EI, beta EA), the 50 kg tip as a point mass on the end node, the
revolute joint as the root node's position held, and integrates with its generalized-alpha
(rho_inf = 0.8, as the scene; its default step reduction where Newton fails). P3's PID
runs in a pre-step function every 1 ms (zero-order hold), as in flexfmu, whose plant is
built once and not timed (the reduction is a pre-processing step, like an FMU's). Each
tool's error is measured against its own converged run (a finer step and a richer model:
Exudyn with 32 elements, flexfmu with 14 Craig-Bampton modes), because the two models
differ (by 1e-3 m on P1's free swing, 1e-5 m on P3: the section's and the tip's rotary
inertia, which the cable lacks, and ANCF's geometrically exact strain against linear
FFRF); that difference is reported, and again with those inertias left out of flexfmu's
model. Each tool runs a coarser model as well
(Exudyn 8 and 16 elements; flexfmu the scene's 10 modes and 3 fixed-interface modes of the
root interface alone), and the cheapest run within the target is compared, where its model
stays within it at every finer step it was run at (an error a coarse step happens to cancel
does not count). Wall times are medians of 3.

    python -m benchmarks.exudyn_peer [--out benchmarks/results]
"""

from __future__ import annotations

import argparse
import csv
import tempfile
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

from flexfmu.scene import load_scene
from flexfmu.sim.plant import build_plant
from flexfmu.sim.run import simulate

from .models import MODELS, REFERENCE_MODEL, scenario_with_modes, without_rotary_inertia

ROOT = Path(__file__).resolve().parents[1]
E, RHO, AREA, IZ, L, TIP = 207e9, 7700.0, 0.1 * 0.01, 0.01 * 0.1 ** 3 / 12, 2.0, 50.0
BETA = 1e-3                       # s: the scene's stiffness-proportional damping D = beta K
PID = dict(reference=0.05, period=1e-3, kp=5000.0, ki=7000.0, kd=1300.0)
TARGET = 5e-5                     # m: the accuracy at which the tools are compared


def exudyn_pendulum(elements: int, h: float, end_time: float, pid: bool, torque=None):
    """(t, tip_x, tip_y) on a 1 ms grid from Exudyn's ANCF model of scene P; ``torque``: the
    motor torque [N m] as a function of t, in place of the PID (or of none)."""
    import exudyn as exu
    from exudyn.itemInterface import (Cable2D, LoadTorqueVector, MarkerBodyRigid,
                                      ObjectMassPoint2D, SensorNode)
    from exudyn.beams import GenerateStraightLineANCFCable2D

    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    cable = Cable2D(physicsMassPerLength=RHO * AREA, physicsBendingStiffness=E * IZ,
                    physicsAxialStiffness=E * AREA, physicsBendingDamping=BETA * E * IZ,
                    physicsAxialDamping=BETA * E * AREA)
    nodes, objects = GenerateStraightLineANCFCable2D(
        mbs=mbs, positionOfNode0=[0, 0, 0], positionOfNode1=[L, 0, 0],
        numberOfElements=elements, cableTemplate=cable, massProportionalLoad=[0, -9.81, 0],
        fixedConstraintsNode0=[1, 1, 0, 0])[:2]
    tip = mbs.AddObject(ObjectMassPoint2D(mass=TIP, nodeNumber=nodes[-1]))
    mbs.AddLoad(_gravity_on(mbs, tip))
    root = mbs.AddMarker(MarkerBodyRigid(bodyNumber=objects[0], localPosition=[0, 0, 0]))
    motor = mbs.AddLoad(LoadTorqueVector(markerNumber=root, loadVector=[0, 0, 0]) if torque is None
                        else LoadTorqueVector(markerNumber=root, loadVector=[0, 0, 0],
                                              loadVectorUserFunction=lambda mbs_, t, v: [0, 0, torque(t)]))
    sensor = mbs.AddSensor(SensorNode(nodeNumber=nodes[-1], storeInternal=True,
                                      outputVariableType=exu.OutputVariableType.Position))
    if pid:
        state = {"integral": 0.0, "previous": None, "next": 0.0}

        def pre_step(mbs_, t):
            if t >= state["next"] - 1e-12:               # the 1 ms zero-order hold
                e = PID["reference"] - mbs_.GetNodeOutput(nodes[-1], exu.OutputVariableType.Position)[1]
                state["integral"] += PID["period"] * e
                d = 0.0 if state["previous"] is None else (e - state["previous"]) / PID["period"]
                state["previous"] = e
                tau = PID["kp"] * e + PID["ki"] * state["integral"] + PID["kd"] * d
                mbs_.SetLoadParameter(motor, "loadVector", [0, 0, tau])
                state["next"] += PID["period"]
            return True
        mbs.SetPreStepUserFunction(pre_step)
    mbs.Assemble()
    s = exu.SimulationSettings()
    s.timeIntegration.numberOfSteps = int(round(end_time / h))
    s.timeIntegration.endTime = end_time
    s.timeIntegration.generalizedAlpha.spectralRadius = 0.8
    s.timeIntegration.newton.useModifiedNewton = True
    s.timeIntegration.verboseMode = 0
    s.solution.file.write = False
    s.solution.sensors.writePeriod = 1e-3
    s.timeIntegration.adaptiveStep = True        # Exudyn's default: shorter steps where Newton fails
    s.show.statistics = False
    s.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    mbs.SolveDynamic(s, exu.DynamicSolverType.GeneralizedAlpha)
    data = mbs.GetSensorStoredData(sensor)
    return data[:, 0], data[:, 1], data[:, 2]


def exu_error():
    import exudyn
    return exudyn.SolverError


def _gravity_on(mbs, mass_point):
    """Gravity on the tip mass point (the cable's own is a mass-proportional load)."""
    from exudyn.itemInterface import LoadMassProportional, MarkerBodyMass
    marker = mbs.AddMarker(MarkerBodyMass(bodyNumber=mass_point))
    return LoadMassProportional(markerNumber=marker, loadVector=[0, -9.81, 0])


def flexfmu_pendulum(scene, plant, h: float, end_time: float):
    """(t, tip_x, tip_y), sampled every max(h, 1 ms) (a finer grid would cap the step);
    the plant's scene says which kernel steps it."""
    scene = replace(scene, solver=replace(scene.solver, step=h, kernel=plant.scene.solver.kernel),
                    output=replace(scene.output, end_time=end_time, interval=max(h, 1e-3)))
    r = simulate(scene, plant=plant)
    return r.t, r.values["tip_x"], r.values["tip_y"]


def timed(fn, *args):
    walls, out = [], None
    for _ in range(3):
        t0 = time.perf_counter()
        out = fn(*args)
        walls.append(time.perf_counter() - t0)
    return float(np.median(walls)), out


def deviation(run, reference) -> float:
    """Largest tip distance of ``run`` from ``reference`` at the run's samples (the
    reference, on the 1 ms grid, holds them all)."""
    t = run[0][run[0] <= reference[0][-1] + 1e-9]
    ref_x, ref_y = (np.interp(t, reference[0], c) for c in reference[1:])
    return float(np.hypot(run[1][:t.size] - ref_x, run[2][:t.size] - ref_y).max())


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = p.parse_args(argv)
    warnings.simplefilter("ignore", DeprecationWarning)   # Exudyn's renamed helpers
    rows, notes = [], []
    folder = Path(tempfile.mkdtemp())
    for case, file, end, pid in (("P1", "pendulum_free.toml", 3.0, False),
                                 ("P3", "pendulum_pid.toml", 10.0, True)):
        reference = load_scene(scenario_with_modes(file, REFERENCE_MODEL, folder))
        ref_flex = flexfmu_pendulum(reference, build_plant(reference), 1.25e-4, end)
        ref_exu = exudyn_pendulum(32, 2.5e-5, end, pid)
        bare = folder / f"bare_{file}"
        bare.write_text(without_rotary_inertia(Path(reference.file).read_text()))
        bare_scene = load_scene(bare)
        bare_flex = flexfmu_pendulum(bare_scene, build_plant(bare_scene), 1.25e-4, end)
        notes.append(f"{case}: converged flexfmu and Exudyn models differ by "
                     f"{deviation(ref_flex, ref_exu):.3g} m; by "
                     f"{deviation(bare_flex, ref_exu):.3g} m with the rotary inertias the "
                     "cable lacks left out of flexfmu's")
        for name, model in MODELS.items():
            scene = load_scene(scenario_with_modes(file, model, folder))
            kernels = ("native", "python") if model is None else ("native",)
            for kernel in kernels:
                plant = build_plant(replace(scene, solver=replace(scene.solver, kernel=kernel)))
                steps = (4e-3, 2e-3, 1e-3) if case == "P1" else \
                    ((1e-3, 5e-4, 2.5e-4) if kernel == "native" else (1e-3,))
                for h in steps:
                    wall, run = timed(flexfmu_pendulum, scene, plant, h, end)
                    rows.append((case, f"flexfmu-{kernel}", name, h, wall,
                                 deviation(run, ref_flex)))
        for elements, h in ((8, 1e-4), (8, 2e-4), (16, 1e-4)):
            model = f"ANCF Cable2D, {elements} elements"
            try:
                wall, run = timed(exudyn_pendulum, elements, h, end, pid)
            except exu_error() as exc:                 # reported, not hidden
                rows.append((case, "exudyn", model + f" (failed: {exc})", h, np.nan, np.nan))
                continue
            rows.append((case, "exudyn", model, h, wall, deviation(run, ref_exu)))
        for r in (r for r in rows if r[0] == case):
            print(f"{r[0]} {r[1]:15s} {r[2]:58s} h = {r[3]:g} s: {r[4]:.4f} s, error {r[5]:.3g} m")
        # within the target, and so at every finer step of the same model: an error that
        # a coarse step happens to cancel does not qualify a model that misses the target
        ok = [r for r in rows if r[0] == case and all(
            o[5] <= TARGET for o in rows if o[:3] == r[:3] and o[3] <= r[3])]
        best = {tool: min((r for r in ok if r[1] == tool), key=lambda r: r[4], default=None)
                for tool in ("flexfmu-native", "flexfmu-python", "exudyn")}
        exu = best["exudyn"]
        for tool in ("flexfmu-native", "flexfmu-python"):
            if best[tool] and exu:
                notes.append(f"{case} at {TARGET:g} m: {tool} {best[tool][4]:.4f} s "
                             f"(h = {best[tool][3]:g} s), Exudyn {exu[4]:.3f} s ({exu[2]}, "
                             f"h = {exu[3]:g} s): Exudyn / {tool} = {exu[4] / best[tool][4]:.2f}")
                print(notes[-1])
    args.out.mkdir(parents=True, exist_ok=True)
    with (args.out / "exudyn_peer.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["case", "tool", "model", "step_s", "wall_s", "max_tip_error_m"])
        w.writerows(rows)
    (args.out / "exudyn_peer.txt").write_text("\n".join(notes) + "\n")
    print("\n".join(notes))


if __name__ == "__main__":
    main()
