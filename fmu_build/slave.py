"""The FMI 2.0 co-simulation slave: maps FMI calls onto a flexfmu plant; no physics here.

The FMU's resources hold ``plant/interface.json`` (variables, units, files), the scenario
file and the reduced bodies (.npz); instantiation reads them and does no FE work.

pythonfmu turns any Python exception into fmi2Fatal, so bad inputs and failed steps are
not raised: they are logged (with status error) and the step answers fmi2Discard, which
leaves the instance usable and the outputs at their last good values.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import replace
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement

import numpy as np
from pythonfmu import Fmi2Slave, Real
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability

from flexfmu.errors import FlexfmuError
from flexfmu.mbs.system import Configuration
from flexfmu.modal.reduced_body import ReducedBody
from flexfmu.scene import load_scene
from flexfmu.sim.plant import build_plant
from flexfmu.integrate.generalized_alpha import GeneralizedAlpha, IntegratorState

from .interface import BASE_UNITS

class FlexfmuSlave(Fmi2Slave):
    """Base of the generated model class (whose name is the FMU's model identifier)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.plant_dir = Path(self.resources) / "plant"
        self.interface = json.loads((self.plant_dir / "interface.json").read_text())
        self.description = self.interface["description"]
        self.values: dict[str, float] = {}
        for v in self.interface["parameters"]:
            self._register(v, Fmi2Causality.parameter, Fmi2Variability.fixed, Fmi2Initial.exact)
        for v in self.interface["inputs"]:
            self._register(v, Fmi2Causality.input, Fmi2Variability.continuous, None)
        for v in self.interface["outputs"]:
            self._register(v, Fmi2Causality.output, Fmi2Variability.continuous, None)
        self.integrator = None
        self.plant = None
        self.rejected: dict[str, float] = {}      # non-finite values set since the last step
        self.solver_seconds = 0.0                 # wall time in the plant, for the host's log
        self.steps_done = 0

    def _register(self, v, causality, variability, initial):
        name = v["name"]
        self.values[name] = float(v.get("start", 0.0))
        self.register_variable(Real(
            name, start=v.get("start") if causality != Fmi2Causality.output else None,
            causality=causality, variability=variability, initial=initial,
            description=v["description"], getter=lambda: self.values[name],
            setter=None if causality == Fmi2Causality.output else
            (lambda value: self._set(name, value))))

    def _set(self, name: str, value: float) -> None:
        if not math.isfinite(value):
            self.log(f"{name} = {value!r} rejected: inputs and parameters must be finite; the "
                     "next step will be discarded until a finite value is set", Fmi2Status.error)
            self.rejected[name] = value
            return
        self.rejected.pop(name, None)
        self.values[name] = float(value)

    # --- FMI life cycle -----------------------------------------------------------------

    def exit_initialization_mode(self):
        """Build the plant now: parameters may be set until initialization ends."""
        self._build()
        self._update_outputs(0.0)

    def _build(self) -> None:
        """The plant (stepped in Python: this is the Python runtime) and its integrator."""
        try:
            scene = load_scene(self.plant_dir / self.interface["scene"], with_fe=False)
            scene = replace(scene, solver=replace(scene.solver, kernel="python"))
            reduced = {name: ReducedBody.load(self.plant_dir / file)
                       for name, file in self.interface["bodies"].items()}
            self.plant = build_plant(scene, reduced=reduced)
            self.integrator = GeneralizedAlpha(
                self.plant.integrated, self.plant.q0, self.plant.v0,
                step=self.values["solver_step"], rho_inf=self.values["solver_rho_inf"],
                newton_tol=self.values["solver_newton_tol"], inputs=self._inputs())
        except FlexfmuError as exc:
            self.log(f"initialization failed: {exc}", Fmi2Status.error)
            raise

    def do_step(self, current_time: float, step_size: float) -> bool:
        if not (math.isfinite(step_size) and step_size > 0):
            self.log(f"communication step {step_size!r} s discarded: it must be finite and > 0",
                     Fmi2Status.error)
            return False
        if self.rejected:
            self.log(f"step at t = {current_time:.9g} s discarded: non-finite inputs "
                     f"{self.rejected}", Fmi2Status.error)
            return False
        if abs(current_time - self.integrator.t) > 1e-9 * max(1.0, abs(current_time)):
            self.log(f"step discarded: it starts at t = {current_time:.12g} s but the FMU is at "
                     f"t = {self.integrator.t:.12g} s", Fmi2Status.error)
            return False
        clock = time.perf_counter()
        start = self.integrator.get_state()
        self.integrator.inputs.update(self._inputs())
        t_end = current_time + step_size
        try:
            self.integrator.advance_to(t_end)
        except FlexfmuError as exc:
            self.integrator.set_state(start)           # back to the last communication point
            self.log(f"t = {current_time:.9g} s: step of {step_size:g} s failed: {exc}",
                     Fmi2Status.discard)
            return False
        self._update_outputs(t_end)
        self.solver_seconds += time.perf_counter() - clock
        self.steps_done += 1
        return True

    def terminate(self):
        self.log(f"solver time {self.solver_seconds:.6f} s in {self.steps_done} steps")

    def _inputs(self) -> dict:
        return {v["name"]: self.values[v["name"]] for v in self.interface["inputs"]}

    def _update_outputs(self, t: float) -> None:
        s = self.integrator.state
        w = self.plant.integrated.full_velocities(s.q, s.w)
        measured = self.plant.measure(s.q, w, self.integrator.inputs, t)
        for v in self.interface["outputs"]:
            self.values[v["name"]] = measured[v["name"]]

    # --- FMU state: the whole integrator state, not only the variables ----------------

    def _get_fmu_state(self) -> dict:
        state = {"values": dict(self.values), "integrator": None}
        if self.integrator is not None:
            s = self.integrator.state
            state["integrator"] = {
                "t": s.t, "q": _as_lists(s.q), "w": s.w.tolist(), "w_dot": s.w_dot.tolist(),
                "acc": s.acc.tolist(), "lam": s.lam.tolist(), "state_inputs": dict(s.inputs),
                "newton_rate": s.newton_rate, "rate_age": s.rate_age,
                "q_eval": None if s.q_eval is None else _as_lists(s.q_eval),
                "h": self.integrator.h, "inputs": dict(self.integrator.inputs)}
        return state

    def _set_fmu_state(self, state: dict) -> None:
        """The whole state, into an instance at any stage: one not yet initialized builds
        its plant first (a state restored straight after fmi2Instantiate steps on)."""
        self.values.update(state["values"])
        g = state["integrator"]
        if g is None:
            return
        if self.integrator is None:
            self._build()
        self.integrator.set_state(IntegratorState(
            g["t"], _configuration(g["q"]), np.array(g["w"]), np.array(g["w_dot"]),
            np.array(g["acc"]), np.array(g["lam"]), dict(g["state_inputs"]), g["newton_rate"],
            g["rate_age"], None if g["q_eval"] is None else _configuration(g["q_eval"])))
        self.integrator.h = g["h"]
        self.integrator.inputs = dict(g["inputs"])

    # --- model description: units and the initial unknowns pythonfmu leaves out ---------

    def to_xml(self, model_options=dict()) -> Element:
        root = super().to_xml(model_options)
        units = {v["name"]: v["unit"] for group in ("parameters", "inputs", "outputs")
                 for v in self.interface[group] if v.get("unit")}
        for sv in root.iter("ScalarVariable"):
            if sv.get("name") in units:
                sv.find("Real").set("unit", units[sv.get("name")])
        definitions = Element("UnitDefinitions")
        for name in sorted(set(units.values())):
            SubElement(SubElement(definitions, "Unit", name=name), "BaseUnit",
                       {k: str(e) for k, e in BASE_UNITS[name].items()})
        root.insert(list(root).index(root.find("CoSimulation")) + 1, definitions)
        # outputs are functions of the state only: no direct feedthrough from the inputs
        structure = root.find("ModelStructure")
        outputs = structure.find("Outputs")
        if outputs is not None:
            initial = SubElement(structure, "InitialUnknowns")
            for unknown in outputs:
                unknown.set("dependencies", "")
                SubElement(initial, "Unknown", index=unknown.get("index"), dependencies="")
        return root


def _as_lists(q: Configuration) -> dict:
    return {"r": q.r.tolist(), "A": q.A.tolist(), "a": [x.tolist() for x in q.a]}


def _configuration(d: dict) -> Configuration:
    return Configuration(np.array(d["r"]), np.array(d["A"]), [np.array(x) for x in d["a"]])
