"""The plant linearized about an operating point, in minimal coordinates: x' = A x + B u,
y = C x + D u, for control design on the linear model first.

The coordinates are the independent ones of generalized coordinate partitioning (Wehage &
Haug 1982; flexfmu.integrate.partitioned): the velocity coordinates that QR with column
pivoting of Phi_q leaves independent, with their position increments, so the constraints
are eliminated and the model has no spurious zero eigenvalues. x = [x_I, w_I]; the
Jacobians are central differences of the partitioned ODE and of the sensors. The operating
point is the static equilibrium under the given inputs (velocities zero), the scene's
initial state, or the state a run of the scene reaches at a time T. The scene's controller is left out: the input it drives stays an input (the
open-loop plant).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..integrate.partitioned import PartitionedODE
from ..integrate.static import static_equilibrium
from ..scene import Scene
from ..scene.units import input_units, sensor_units
from .plant import build_plant
from .run import simulate

STEP = 1e-6           # central-difference step on positions [m, rad, modal], velocities, inputs
AXES = ("x", "y", "z")


@dataclass
class LinearModel:
    """A (n, n), B (n, p), C (q, n), D (q, p) with the names and units of the states, the
    inputs and the outputs, and the operating point (states zero there, inputs u0)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: list
    state_units: list
    inputs: list
    input_units: list
    outputs: list
    output_units: list
    u0: np.ndarray
    y0: np.ndarray

    def arrays(self) -> dict:
        return {"A": self.A, "B": self.B, "C": self.C, "D": self.D,
                "states": np.array(self.states), "state_units": np.array(self.state_units),
                "inputs": np.array(self.inputs), "input_units": np.array(self.input_units),
                "outputs": np.array(self.outputs), "output_units": np.array(self.output_units),
                "u0": self.u0, "y0": self.y0}

    def save(self, path) -> Path:
        """``.npz`` or MATLAB ``.mat`` (scipy.io; ``ss(A, B, C, D)`` takes the arrays)."""
        path = Path(path)
        if path.suffix == ".mat":
            from scipy.io import savemat
            savemat(path, {k: (v.astype(object) if v.dtype.kind == "U" else v)
                           for k, v in self.arrays().items()})
        elif path.suffix == ".npz":
            np.savez(path, **self.arrays())
        else:
            raise InputError("must end in .npz or .mat", field="--out", value=str(path))
        return path

    def state_space(self):
        """A python-control StateSpace (``pip install control``)."""
        import control
        return control.ss(self.A, self.B, self.C, self.D, states=self.states,
                          inputs=self.inputs, outputs=self.outputs)


def _coordinate_names(system) -> list:
    """(name, unit) of each velocity coordinate of the system: body.r_x ... body.mode_k."""
    out = []
    for body in system.bodies:
        if not body.grounded:
            out += [(f"{body.name}.r_{a}", "m") for a in AXES]
            out += [(f"{body.name}.theta_{a}", "rad") for a in AXES]
        out += [(f"{body.name}.mode_{k + 1}", "m kg^0.5") for k in range(body.n_modes)]
    return out


def operating_time(at: str) -> float | None:
    """T of ``at`` = "t=T" [s] (None for "static" and "initial"); an error otherwise."""
    if at in ("static", "initial"):
        return None
    try:
        t = float(at.removeprefix("t=")) if at.startswith("t=") else None
    except ValueError:
        t = None
    if t is None or not (np.isfinite(t) and t > 0):
        raise InputError('must be "static", "initial" or "t=T" with T > 0 [s]', field="--at",
                         value=at)
    return t


def linearize(scene: Scene, inputs: dict | None = None, at: str = "static") -> LinearModel:
    """The open-loop plant of ``scene`` linearized about its static equilibrium (``at``
    "static"), its initial state ("initial") or the state its run (with its controller)
    reaches at time T ("t=T"), under the inputs there updated by ``inputs``. Away from an
    equilibrium A and B are the Jacobians at that state, about which
    x' = f(x0, u0) + A dx + B du."""
    t_run = operating_time(at)
    if t_run is not None:
        out = replace(scene.output, end_time=t_run, interval=min(scene.output.interval, t_run))
        final = simulate(replace(scene, output=out)).final
        scene = replace(scene, inputs=final.inputs)
    inputs = {**scene.inputs, **(inputs or {})}
    unknown = sorted(set(inputs) - set(scene.inputs))
    if unknown:
        raise InputError(f"not an input of the scene (it has {sorted(scene.inputs)})",
                         where=scene.file, field="--inputs", value=unknown)
    scene = replace(scene, controller=None, inputs=inputs,
                    solver=replace(scene.solver, kernel="python", coordinates="absolute"))
    plant = build_plant(scene)
    system = plant.system
    if at == "static":
        q_star, w_star = static_equilibrium(system, plant.q0, inputs=inputs)[0], np.zeros(system.n)
    elif at == "initial":
        q_star, w_star = plant.q0, plant.w0
    else:
        q_star, w_star = final.q, final.w
    ode = PartitionedODE(system, q_star, w_star, inputs=inputs)
    k = ode.ind.size
    names = list(inputs)

    def rhs(y, u):
        ode.inputs = dict(zip(names, u))
        return ode.rhs(0.0, y)

    def outputs(y, u):
        ode.inputs = dict(zip(names, u))
        _, q, w = ode.full_state(y, 0.0)
        measured = plant.measure(q, w, ode.inputs)
        return np.array([measured[s.name] for s in scene.sensors])

    y0 = np.concatenate([np.zeros(k), w_star[ode.ind]])
    u0 = np.array([inputs[u] for u in names], float)
    A, C = (_jacobian(f, y0, u0, 0) for f in (rhs, outputs))
    B, D = (_jacobian(f, y0, u0, 1) for f in (rhs, outputs))
    coordinates = _coordinate_names(system)
    positions = [coordinates[i] for i in ode.ind]
    units_in, units_out = input_units(scene), sensor_units(scene)
    return LinearModel(A, B, C, D, [n for n, _ in positions] + [f"d/dt {n}" for n, _ in positions],
                       [u for _, u in positions] + [f"{u}/s" for _, u in positions],
                       names, [units_in.get(u, "") for u in names],
                       [s.name for s in scene.sensors], [units_out[s.name] for s in scene.sensors],
                       u0, outputs(y0, u0))


def _jacobian(f, y, u, wrt: int) -> np.ndarray:
    """Central differences of f(y, u) with respect to y (wrt 0) or u (wrt 1)."""
    x = (y, u)[wrt]
    columns = []
    for j in range(x.size):
        step = STEP * max(1.0, abs(x[j]))
        plus, minus = x.copy(), x.copy()
        plus[j] += step
        minus[j] -= step
        args_p, args_m = ((plus, u), (minus, u)) if wrt == 0 else ((y, plus), (y, minus))
        columns.append((f(*args_p) - f(*args_m)) / (2 * step))
    return np.column_stack(columns) if columns else np.zeros((f(y, u).size, 0))
