"""Simulation driver: integrate a plant over the output grid, closing the scene's
controller loop at its own sampling instants."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ..errors import InputError, SolverError
from ..integrate.generalized_alpha import GeneralizedAlpha
from ..integrate.modal_exact import ModalExact
from ..integrate.partitioned import PartitionedODE
from ..scene import Scene
from .compile import choose_method
from .pid import DiscretePID
from .plant import Plant, build_plant
from .watch import DeformationWatch


@dataclass(frozen=True)
class Result:
    """Sensor histories: ``t`` (k,) [s] and ``values`` name -> (k,); the constraint
    equations removed as redundant, and the largest constraint residual at the samples."""

    name: str
    t: np.ndarray
    values: dict
    removed_constraints: tuple = ()
    max_constraint_residual: float = 0.0

    def write_csv(self, path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        names = list(self.values)
        table = np.column_stack([self.t] + [self.values[n] for n in names])
        np.savetxt(path, table, delimiter=",", header=",".join(["t"] + names), comments="",
                   fmt="%.17g")
        return path

    def write_npz(self, path) -> Path:
        path = Path(path)
        np.savez(path, t=self.t, **{f"sensor_{k}": v for k, v in self.values.items()})
        return path


class SimulationFailed(SolverError):
    """The integration stopped; ``partial`` holds the samples up to the last good one."""

    def __init__(self, message: str, partial: Result):
        super().__init__(message)
        self.partial = partial


def grid(end_time: float, interval: float) -> np.ndarray:
    """0, interval, ..., end_time (end_time included when it is a multiple)."""
    n = int(np.floor(end_time / interval + 1e-9))
    return np.arange(n + 1) * interval


def make_integrator(plant: Plant, solver=None):
    """The integrator ``solver`` (default: the plant scene's) describes: exact modal
    integration, generalized-alpha, or a coordinate-partitioned ODE method."""
    s = plant.scene.solver if solver is None else solver
    method = choose_method(s.method, plant.system)
    if method == "modal_exact":
        return ModalExact(plant.system, plant.q0, plant.w0, inputs=plant.inputs)
    if method == "generalized_alpha":
        return GeneralizedAlpha(plant.integrated, plant.q0, plant.v0, step=s.step,
                                rho_inf=s.rho_inf, newton_tol=s.newton_tol,
                                tolerance=s.tolerance, reuse_across_steps=s.reuse_jacobian,
                                inputs=plant.inputs)
    return PartitionedODE(plant.system, plant.q0, plant.w0, method=method, rtol=s.rtol,
                          atol=s.atol, max_step=s.max_step or np.inf, inputs=plant.inputs)


def simulate(scene: Scene, *, plant: Plant | None = None, progress: bool = False) -> Result:
    """Run ``scene`` from its initial state to ``[output].end_time``."""
    if scene.output is None:
        raise InputError("the scene has no [output] table (end_time, interval)", where=scene.file,
                         field="output", value=None)
    plant = plant or build_plant(scene)
    integ = make_integrator(plant, scene.solver)
    out_t = grid(scene.output.end_time, scene.output.interval)
    ctrl = scene.controller
    pid = None
    events = out_t
    if ctrl is not None:
        pid = DiscretePID(ctrl.kp, ctrl.ki, ctrl.kd, ctrl.period, ctrl.reference)
        events = np.union1d(out_t, grid(scene.output.end_time, ctrl.period))
        sample_every = ctrl.period
    watch = DeformationWatch(plant.system)
    record = {name: [] for name in plant.sensors}
    recorded_t = []
    drift = [0.0]
    # disable=None: tqdm shows the bar on a terminal only
    bar = tqdm(total=float(out_t[-1]), disable=None if progress else True, delay=1.0, unit="s",
               bar_format="{l_bar}{bar}| {n:.3f}/{total:.3f} s [{elapsed}<{remaining}]")

    def result():
        return Result(scene.name, np.array(recorded_t), {k: np.array(v) for k, v in record.items()},
                      tuple(plant.removed_constraints), max(drift))

    for t in events:
        try:
            integ.advance_to(t)
        except SolverError as exc:
            bar.close()
            raise SimulationFailed(f"{scene.file}: {exc}", result()) from None
        s = integ.state
        # one sample per instant: the controller's sensor, the outputs and the constraint
        # check share its marker states; input sensors see the controller's new value,
        # since the sample holds the live input dictionary
        sample = plant.sample(s.q, integ.system.full_velocities(s.q, s.w), integ.inputs, t)
        if pid is not None and _on_grid(t, sample_every):
            integ.inputs[ctrl.output] = pid.update(plant.sensors[ctrl.sensor](sample))
        if _on_grid(t, scene.output.interval):
            watch.check(t, s.q)
            if plant.system.n_constraints:
                phi, _ = plant.system.constraints(s.q, sample.states, t, integ.inputs)
                drift.append(float(np.abs(phi).max()) if phi.size else 0.0)
            for name, fn in plant.sensors.items():
                record[name].append(fn(sample))
            recorded_t.append(t)
            bar.update(float(t) - bar.n)
    bar.close()
    return result()


def _on_grid(t: float, interval: float) -> bool:
    k = round(t / interval)
    return abs(t - k * interval) <= 1e-9 * max(interval, abs(t))
