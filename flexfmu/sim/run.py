"""Simulation driver: integrate a plant over the output grid, closing the scene's
controller loop at its own sampling instants."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from ..errors import InputError, SolverError
from ..integrate.generalized_alpha import GeneralizedAlpha
from ..integrate.modal_exact import ModalExact
from ..integrate.partitioned import PartitionedODE
from ..mbs.system import Configuration
from ..native.binding import EVENT_CONTROL, EVENT_RECORD
from ..scene import Scene
from .compile import choose_method
from .motion import Motion
from .pid import DiscretePID
from .plant import Plant, build_plant
from .watch import DeformationWatch


@dataclass(frozen=True)
class Result:
    """Sensor histories: ``t`` (k,) [s] and ``values`` name -> (k,); the constraint
    equations removed as redundant, the largest constraint residual at the samples,
    (when asked for) the bodies' positions at the samples, a :class:`Motion`, and the
    state the run ended in."""

    name: str
    t: np.ndarray
    values: dict
    removed_constraints: tuple = ()
    max_constraint_residual: float = 0.0
    motion: Motion | None = None
    final: FinalState | None = None


@dataclass
class FinalState:
    """Where a run ended: time [s], positions, the velocities of all bodies, the inputs."""

    t: float
    q: Configuration
    w: np.ndarray
    inputs: dict


class SimulationFailed(SolverError):
    """The integration stopped; ``partial`` holds the samples up to the last good one."""

    def __init__(self, message: str, partial: Result):
        super().__init__(message)
        self.partial = partial


class SimulationInterrupted(SimulationFailed):
    """The run was interrupted (Ctrl-C); ``partial`` holds the samples so far."""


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


def events(scene: Scene):
    """The instants a run stops at (the output grid and the controller's), and for each
    whether the controller samples there and whether it is an output instant."""
    out_t = grid(scene.output.end_time, scene.output.interval)
    ctrl = scene.controller
    times = out_t if ctrl is None else np.union1d(out_t, grid(scene.output.end_time, ctrl.period))
    control = _on_grid(times, ctrl.period) if ctrl is not None else np.zeros(times.size, bool)
    record = _on_grid(times, scene.output.interval)
    return times, control, record


def simulate(scene: Scene, *, plant: Plant | None = None, progress: bool = False,
             motion: bool = False) -> Result:
    """Run ``scene`` from its initial state to ``[output].end_time``, in the native kernel
    when the plant has one (``Plant.kernel``), else in Python; ``motion``: also record the
    bodies' positions at the samples (``Result.motion``)."""
    if scene.output is None:
        raise InputError("the scene has no [output] table (end_time, interval)", where=scene.file,
                         field="output", value=None)
    plant = plant or build_plant(scene)
    times, control, record = events(scene)
    # disable=None: tqdm shows the bar on a terminal only
    bar = tqdm(total=float(times[-1]), disable=None if progress else True, delay=1.0, unit="s",
               bar_format="{l_bar}{bar}| {n:.3f}/{total:.3f} s [{elapsed}<{remaining}]")
    try:
        run = _run_native if runs_native(plant, scene.solver) else _run_python
        return run(scene, plant, times, control, record, bar, motion)
    finally:
        bar.close()


def runs_native(plant: Plant, solver) -> bool:
    """Whether the native kernel runs ``plant`` under the settings ``solver`` (those of the
    scene given to :func:`simulate`, which may differ from the plant's own)."""
    return plant.kernel is not None and solver.kernel != "python" and \
        choose_method(solver.method, plant.system) == "generalized_alpha"


def _run_python(scene: Scene, plant: Plant, times, control, record, bar, motion) -> Result:
    integ = make_integrator(plant, scene.solver)
    ctrl = scene.controller
    pid = None if ctrl is None else DiscretePID(ctrl.kp, ctrl.ki, ctrl.kd, ctrl.period,
                                                ctrl.reference)
    watch = DeformationWatch(plant.system)
    rows = []              # (t, sensor values, positions or None): one append per row, so
    drift = [0.0]          # a Ctrl-C between two statements leaves whole rows only

    def result():
        table = np.array([values for _, values, _ in rows]).reshape(len(rows), len(plant.sensors))
        t = np.array([t for t, _, _ in rows])
        positions = Motion.from_configurations(t, [q for _, _, q in rows], plant.system) \
            if motion else None
        s = integ.state
        final = FinalState(float(s.t), s.q.copy(), integ.system.full_velocities(s.q, s.w),
                           dict(integ.inputs))
        return Result(scene.name, t,
                      {name: table[:, k].copy() for k, name in enumerate(plant.sensors)},
                      tuple(plant.removed_constraints), max(drift), positions, final)

    t = times[0]
    try:
        for t, controls, records in zip(times, control, record):
            integ.advance_to(t)
            s = integ.state
            # one sample per instant: the controller's sensor, the outputs and the constraint
            # check share its marker states; input sensors see the controller's new value,
            # since the sample holds the live input dictionary
            sample = plant.sample(s.q, integ.system.full_velocities(s.q, s.w), integ.inputs, t)
            if controls:
                integ.inputs[ctrl.output] = pid.update(plant.sensors[ctrl.sensor](sample))
            if records:
                watch.check(t, s.q)
                if plant.system.n_constraints:
                    phi, _ = plant.system.constraints(s.q, sample.states, t, integ.inputs)
                    drift.append(float(np.abs(phi).max()) if phi.size else 0.0)
                rows.append((t, [fn(sample) for fn in plant.sensors.values()],
                             s.q.copy() if motion else None))
                bar.update(float(t) - bar.n)
    except SolverError as exc:
        raise SimulationFailed(_failed(scene, plant, str(exc)), result()) from None
    except KeyboardInterrupt:
        raise SimulationInterrupted(f"{scene.file}: interrupted at t = {t:.6g} s",
                                    result()) from None
    _report_halvings(scene, getattr(integ, "n_rejected", 0))
    return result()


CHUNK = 2000        # events per kernel call: the progress bar and Ctrl-C act between calls


def _run_native(scene: Scene, plant: Plant, times, control, record, bar, motion) -> Result:
    """The same run in the native kernel: it steps, samples and closes the PID loop;
    Python checks the deformation range on the recorded positions."""
    instance = plant.kernel.instance()
    s = scene.solver
    instance.set_solver(s.step, s.rho_inf, s.newton_tol, s.tolerance, s.reuse_jacobian)
    flags = np.where(control, EVENT_CONTROL, 0) | np.where(record, EVENT_RECORD, 0)
    watch = DeformationWatch(plant.system)
    chunks = []           # (times, sensor rows, residuals, Motion or None): one append
    failure, interrupted = None, False              # per kernel call
    try:
        for start in range(0, times.size, CHUNK):
            part = slice(start, start + CHUNK)
            values, drift, positions, failure = instance.run_events(times[part], flags[part])
            done = times[part][record[part]][:len(values)]
            moved = Motion.from_rows(plant.system, done, positions)
            chunks.append((done, values, drift, moved if motion else None))
            watch.check_motion(moved)
            if failure:
                break
            bar.update(float(times[part][-1]) - bar.n)
    except KeyboardInterrupt:                 # between two kernel calls: the rows so far
        interrupted = True
    recorded_t = np.concatenate([c[0] for c in chunks]) if chunks else np.zeros(0)
    table = np.concatenate([c[1] for c in chunks]) if chunks else \
        np.zeros((0, len(plant.sensors)))
    residual = max([0.0] + [float(d.max()) for _, _, d, _ in chunks if d.size])
    positions = Motion.joined([c[3] for c in chunks], plant.system) if motion else None
    ended = Motion.from_rows(plant.system, [instance.t], instance.positions())
    final = FinalState(instance.t, ended.configuration(0), instance.velocities(),
                       {name: instance.input(name) for name in plant.kernel.inputs})
    result = Result(scene.name, recorded_t,
                    {name: table[:, k].copy() for k, name in enumerate(plant.sensors)},
                    tuple(plant.removed_constraints), residual, positions, final)
    if interrupted:
        raise SimulationInterrupted(f"{scene.file}: interrupted at t = {instance.t:.6g} s",
                                    result)
    if failure:
        raise SimulationFailed(_failed(scene, plant, failure), result)
    _report_halvings(scene, instance.counters["rejected"])
    return result


class StepWarning(UserWarning):
    """Fixed steps that Newton failed on and that went on in halves."""


def _report_halvings(scene: Scene, failed: int) -> None:
    """Warn once where fixed generalized-alpha steps had to be split to pass."""
    s = scene.solver
    if failed and s.tolerance is None:
        warnings.warn(StepWarning(
            f"{scene.file}: {failed} fixed step(s) of {s.step:g} s failed in Newton and went "
            f"on as halves (down to {s.step / 2**GeneralizedAlpha.HALVINGS:.3g} s where "
            "needed); a shorter [solver] step avoids it"), stacklevel=3)


def _failed(scene: Scene, plant: Plant, message: str) -> str:
    """A failed run's message, with what to try where fixed generalized-alpha steps failed
    (a step too long for the model's stiffest motion can throw Newton off)."""
    s = scene.solver
    if s.tolerance is None and choose_method(s.method, plant.system) == "generalized_alpha":
        message += (f"; with fixed steps of {s.step:g} s: a shorter [solver] step, or "
                    "error-controlled steps ([solver] tolerance), may pass")
    return f"{scene.file}: {message}"


def _on_grid(t: np.ndarray, interval: float) -> np.ndarray:
    """Whether each instant is a multiple of ``interval`` (to 1e-9 relative)."""
    k = np.round(t / interval)
    return np.abs(t - k * interval) <= 1e-9 * np.maximum(interval, np.abs(t))
