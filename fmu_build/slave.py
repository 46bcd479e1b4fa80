"""The FMI 2.0 co-simulation slave: maps FMI calls onto a flexfmu plant; no physics here.

The FMU's resources hold ``plant/interface.json`` (variables, units, files), the scenario
file and the reduced bodies (.npz); instantiation reads them and does no FE work.

The FMU's binary (fmi2_python.c) turns an exception into fmi2Error with its message, a
do_step() that returns False into fmi2Discard, and a set_real() that returns True into
fmi2Warning. Every call is checked against the FMI 2.0 state machine (section 4.2.4) as the
native runtime does it: misuse raises FmiCallError, a sentence naming the call and the state.
A failed step or a non-finite input is not raised: it is logged and the step answers
fmi2Discard, which leaves the instance at its last communication point.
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
from flexfmu.integrate.generalized_alpha import GeneralizedAlpha, IntegratorState, check_settings

from .interface import BASE_UNITS

class FmiCallError(Exception):
    """A call the FMI 2.0 state machine does not allow, or a value it refuses."""


INSTANTIATED, INITIALIZATION, STEP_COMPLETE, TERMINATED = (
    "instantiated", "initialization mode", "step complete", "terminated")
ANY = (INSTANTIATED, INITIALIZATION, STEP_COMPLETE, TERMINATED)


class FlexfmuSlave(Fmi2Slave):
    """Base of the generated model class (whose name is the FMU's model identifier).

    The plant and its integrator exist from instantiation, at the initial state: outputs
    read in any state are the plant's, and a state saved before initialization holds all
    of it. Setting up the experiment moves the start time; ending initialization applies
    the solver parameters."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.plant_dir = Path(self.resources) / "plant"
        self.interface = json.loads((self.plant_dir / "interface.json").read_text())
        self.description = self.interface["description"]
        self.values: dict[str, float] = {}
        self.causality: dict[int, str] = {}
        for v in self.interface["parameters"]:
            self._register(v, Fmi2Causality.parameter, Fmi2Variability.fixed, Fmi2Initial.exact)
        for v in self.interface["inputs"]:
            self._register(v, Fmi2Causality.input, Fmi2Variability.continuous, None)
        for v in self.interface["outputs"]:
            self._register(v, Fmi2Causality.output, Fmi2Variability.continuous, None)
        self.mode = INSTANTIATED
        self.start_time = 0.0
        self.rejected: dict[str, float] = {}      # non-finite inputs set since the last step
        self.solver_seconds = 0.0                 # wall time in the plant, for the host's log
        self.steps_done = 0
        self._build()

    def _register(self, v, causality, variability, initial):
        name = v["name"]
        self.values[name] = float(v.get("start", 0.0))
        self.causality[len(self.vars)] = causality.name
        self.register_variable(Real(
            name, start=v.get("start") if causality != Fmi2Causality.output else None,
            causality=causality, variability=variability, initial=initial,
            description=v["description"], getter=lambda: self.values[name],
            setter=None if causality == Fmi2Causality.output else
            (lambda value: self._set(name, value))))

    def _set(self, name: str, value: float) -> None:
        if name.startswith("solver_"):
            try:
                check_settings(**{name.removeprefix("solver_"): value})
            except FlexfmuError as exc:
                raise FmiCallError(f"{name} = {value!r} rejected: {exc.reason}") from None
        elif not math.isfinite(value):
            self.log(f"{name} = {value!r} rejected: inputs must be finite; steps are "
                     "discarded until a finite value is set", Fmi2Status.warning)
            self.rejected[name] = value
            return
        self.rejected.pop(name, None)
        self.values[name] = float(value)

    def _allowed(self, call: str, *modes: str) -> None:
        if self.mode not in modes:
            raise FmiCallError(f"{call} is not allowed in the {self.mode} state")

    # --- FMI life cycle -----------------------------------------------------------------

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._allowed("fmi2SetupExperiment", INSTANTIATED)
        if not math.isfinite(start_time):
            raise FmiCallError(f"start time {start_time!r} s is not finite")
        self.start_time = float(start_time)

    def enter_initialization_mode(self):
        self._allowed("fmi2EnterInitializationMode", INSTANTIATED)
        self._new_integrator()                      # at the start time
        self.mode = INITIALIZATION

    def exit_initialization_mode(self):
        """Parameters may be set until initialization ends: the integrator takes them now."""
        self._allowed("fmi2ExitInitializationMode", INITIALIZATION)
        self._new_integrator()
        self.mode = STEP_COMPLETE

    def terminate(self):
        self._allowed("fmi2Terminate", INITIALIZATION, STEP_COMPLETE)
        self.mode = TERMINATED
        self.log(f"solver time {self.solver_seconds:.6f} s in {self.steps_done} steps")

    def _build(self) -> None:
        """The plant (stepped in Python: this is the Python runtime) and its integrator."""
        try:
            scene = load_scene(self.plant_dir / self.interface["scene"], with_fe=False)
            scene = replace(scene, solver=replace(scene.solver, kernel="python"))
            reduced = {name: ReducedBody.load(self.plant_dir / file)
                       for name, file in self.interface["bodies"].items()}
            self.plant = build_plant(scene, reduced=reduced)
            self._new_integrator()
        except FlexfmuError as exc:
            self.log(f"instantiation failed: {exc}", Fmi2Status.error)
            raise

    def _new_integrator(self) -> None:
        """The integrator at the start time with the parameters and inputs set so far."""
        self.integrator = GeneralizedAlpha(
            self.plant.integrated, self.plant.q0, self.plant.v0, t0=self.start_time,
            step=self.values["solver_step"], rho_inf=self.values["solver_rho_inf"],
            newton_tol=self.values["solver_newton_tol"], inputs=self._inputs())
        self._update_outputs(self.start_time)

    # --- variables ----------------------------------------------------------------------

    def get_real(self, vrs):
        self._allowed("fmi2GetReal", *ANY)
        self._known(vrs)
        return super().get_real(vrs)

    def set_real(self, vrs, values) -> bool:
        """Set the values; True if one was rejected with a warning (fmi2Warning)."""
        self._allowed("fmi2SetReal", INSTANTIATED, INITIALIZATION, STEP_COMPLETE)
        self._known(vrs)
        for vr in vrs:
            if self.causality[vr] == "output":
                raise FmiCallError(f"value reference {vr} ({self.vars[vr].name}) is an "
                                   "output: it cannot be set")
            if self.causality[vr] == "parameter" and self.mode == STEP_COMPLETE:
                raise FmiCallError(f"{self.vars[vr].name} is a fixed parameter: it can be set "
                                   "only before initialization ends")
        super().set_real(vrs, values)
        return any(self.vars[vr].name in self.rejected for vr in vrs)

    def _known(self, vrs) -> None:
        for vr in vrs:
            if vr not in self.vars:
                raise FmiCallError(f"no real variable has value reference {vr}")

    def _only_reals(self, call: str, vrs) -> list:
        self._allowed(call, *ANY)
        if len(vrs):
            raise FmiCallError(f"{call}: this FMU has only real variables")
        return []

    def get_integer(self, vrs):
        return self._only_reals("fmi2GetInteger", vrs)

    def get_boolean(self, vrs):
        return self._only_reals("fmi2GetBoolean", vrs)

    def set_integer(self, vrs, values):
        self._only_reals("fmi2SetInteger", vrs)

    def set_boolean(self, vrs, values):
        self._only_reals("fmi2SetBoolean", vrs)

    # --- stepping -----------------------------------------------------------------------

    def do_step(self, current_time: float, step_size: float) -> bool:
        self._allowed("fmi2DoStep", STEP_COMPLETE)
        if not (math.isfinite(step_size) and step_size > 0):
            self.log(f"communication step {step_size!r} s discarded: it must be finite and > 0",
                     Fmi2Status.discard)
            return False
        if self.rejected:
            self.log(f"step at t = {current_time:.9g} s discarded: non-finite inputs "
                     f"{self.rejected}", Fmi2Status.discard)
            return False
        if abs(current_time - self.integrator.t) > 1e-9 * max(1.0, abs(current_time)):
            self.log(f"step discarded: it starts at t = {current_time:.12g} s but the FMU is at "
                     f"t = {self.integrator.t:.12g} s", Fmi2Status.discard)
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
        self._allowed("fmi2GetFMUstate", *ANY)
        s = self.integrator.state
        return {"mode": self.mode, "start_time": self.start_time, "values": dict(self.values),
                "rejected": dict(self.rejected), "integrator": {
                    "t": s.t, "q": _as_lists(s.q), "w": s.w.tolist(), "w_dot": s.w_dot.tolist(),
                    "acc": s.acc.tolist(), "lam": s.lam.tolist(), "state_inputs": dict(s.inputs),
                    "newton_rate": s.newton_rate, "rate_age": s.rate_age,
                    "q_eval": None if s.q_eval is None else _as_lists(s.q_eval),
                    "h": self.integrator.h, "inputs": dict(self.integrator.inputs)}}

    def _set_fmu_state(self, state: dict) -> None:
        """The whole state, into an instance in any state: a state restored straight after
        fmi2Instantiate (fmusim's --initial-fmu-state-file) steps on from where it was saved."""
        self._allowed("fmi2SetFMUstate", *ANY)
        if not isinstance(state, dict) or set(state) != {"mode", "start_time", "values",
                                                         "rejected", "integrator"}:
            raise FmiCallError("fmi2SetFMUstate: not a state of this FMU")
        if state["mode"] not in ANY:
            raise FmiCallError(f"fmi2SetFMUstate: no FMI state is called {state['mode']!r}")
        self.mode, self.start_time = state["mode"], state["start_time"]
        self.values.update(state["values"])
        self.rejected = dict(state["rejected"])
        g = state["integrator"]
        self._new_integrator()                      # the parameters the state was saved with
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
