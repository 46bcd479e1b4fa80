"""Scene tables beyond the bodies: joints, loads, inputs, sensors, solver, output, control."""

from __future__ import annotations

from dataclasses import dataclass

from ..mbs import signals
from ..mbs.joints import JointKind
from .toml_table import Table

GROUND = "ground"


@dataclass(frozen=True)
class Attachment:
    """A place on a body: ``body`` name (or "ground") and a global point ``at`` [m] in the
    initial configuration (on a flexible body it must be a node)."""
    body: str
    at: tuple


@dataclass(frozen=True)
class JointSpec:
    name: str
    kind: JointKind
    i: Attachment
    j: Attachment
    axis: tuple
    motion: object = None          # signal prescribing the joint coordinate, or None


@dataclass(frozen=True)
class LoadSpec:
    name: str
    kind: str                       # force, torque, joint_motor, spring_damper
    where: Attachment | None
    direction: tuple
    signal: object
    joint: str = ""
    other: Attachment | None = None
    stiffness: float = 0.0
    damping: float = 0.0
    length: float | None = None


@dataclass(frozen=True)
class SensorSpec:
    name: str
    kind: str
    where: Attachment | None = None
    component: str = ""
    joint: str = ""
    mode: int = 0
    signal: str = ""
    frame: str = "global"


ODE_METHODS = ("RK45", "DOP853", "Radau", "BDF", "LSODA")


@dataclass(frozen=True)
class SolverSpec:
    """``generalized_alpha`` (step, rho_inf, newton_tol), ``modal_exact`` (linear structures
    fixed to ground), a coordinate-partitioned ODE method of scipy (rtol, atol, max_step),
    or ``auto``: modal_exact where it applies, else generalized_alpha. ``shortcuts``: let
    the compile step lump welded rigid bodies into flexible ones and use joint coordinates
    (``flexfmu.sim.compile``); ``coordinates``: which tree joints get joint coordinates
    (``auto``: where that is cheaper, ``joint``: all that can, ``absolute``: none);
    ``kernel``: what steps generalized-alpha (``native``: the compiled kernel, ``python``: the
    reference path, ``auto``: the kernel where it covers the scene); ``stiffening``: the
    flexible bodies' first-order geometric stiffening (:mod:`flexfmu.modal.stiffening`;
    ``auto``: where the scene's prescribed spins need it, :mod:`flexfmu.sim.stiffening_need`)."""
    method: str = "auto"
    step: float = 1e-3
    rho_inf: float = 0.8
    newton_tol: float = 1e-10
    initial_state: str = "assembled"       # or "static": static equilibrium under the t = 0 loads
    rtol: float = 1e-8
    atol: float = 1e-10
    max_step: float | None = None          # None: no limit
    tolerance: float | None = None         # generalized-alpha error control; None: fixed step
    reuse_jacobian: bool = False
    shortcuts: bool = True
    coordinates: str = "auto"
    kernel: str = "auto"                   # native, python, or auto: native where it covers
    stiffening: bool | str = "auto"       # true, false, or auto


@dataclass(frozen=True)
class OutputSpec:
    end_time: float
    interval: float = 1e-3


@dataclass(frozen=True)
class PIDSpec:
    """Discrete PID of SCENES.md P3: e_k = reference - sensor(t_k),
    tau_k = kp e_k + ki I_k + kd (e_k - e_{k-1}) / h, held over [t_k, t_k + h)."""
    output: str
    sensor: str
    reference: float
    period: float
    kp: float
    ki: float
    kd: float


SENSOR_KINDS = ("position", "velocity", "acceleration", "displacement", "joint_angle",
                "joint_rate", "reaction", "modal", "stress", "energy", "input")
COMPONENTS = {"x": 0, "y": 1, "z": 2}


def read_attachment(t: Table, body_key="body", at_key="at") -> Attachment:
    return Attachment(t.string(body_key), tuple(t.numbers(at_key, length=3)))


def read_signal(t: Table):
    kind = t.string("type", choices=("constant", "step", "sine", "table", "spinup", "input"))
    if kind == "constant":
        s = signals.Constant(t.number("value"))
    elif kind == "step":
        s = signals.Step(t.number("value"), t.number("t0", 0.0))
    elif kind == "sine":
        s = signals.Sine(t.number("amplitude"), t.number("omega"), t.number("phase", 0.0),
                         t.number("offset", 0.0))
    elif kind == "table":
        times, values = t.numbers("times"), t.numbers("values")
        if len(times) != len(values) or len(times) < 1 or any(b <= a for a, b in zip(times, times[1:])):
            raise t.error("times", "needs as many strictly increasing times as values", times)
        s = signals.Table(tuple(times), tuple(values))
    elif kind == "spinup":
        s = signals.SpinUp(t.number("omega"), t.number("ramp_time", positive=True))
    else:
        s = signals.Input(t.string("name"))
    t.done()
    return s


def read_joint(t: Table) -> JointSpec:
    kind = JointKind(t.string("type", choices=[k.value for k in JointKind]))
    at = tuple(t.numbers("at", length=3))
    # at_j: where the joint sits on body j when that differs from ``at`` in the initial
    # placement; assembly then moves the bodies until the joint closes
    at_j = tuple(t.numbers("at_j", list(at), length=3))
    spec = JointSpec(t.name("name"), kind, Attachment(t.string("body_i"), at),
                     Attachment(t.string("body_j"), at_j),
                     tuple(t.numbers("axis", [0.0, 0.0, 1.0], length=3)))
    if max(abs(x) for x in spec.axis) == 0:
        raise t.error("axis", "must not be zero", list(spec.axis))
    if "motion" in t:
        if kind not in (JointKind.REVOLUTE, JointKind.PRISMATIC):
            raise t.error("motion", "only revolute and prismatic joints have a coordinate to "
                          "prescribe", kind.value)
        spec = JointSpec(spec.name, kind, spec.i, spec.j, spec.axis, read_signal(t.table("motion")))
    t.done()
    return spec


def read_load(t: Table) -> LoadSpec:
    kind = t.string("type", choices=("force", "torque", "joint_motor", "spring_damper"))
    name = t.name("name")
    if kind == "joint_motor":
        spec = LoadSpec(name, kind, None, (0.0, 0.0, 1.0), read_signal(t.table("signal")),
                        joint=t.string("joint"))
    elif kind == "spring_damper":
        spec = LoadSpec(name, kind, read_attachment(t, "body_i", "at_i"), (0.0, 0.0, 0.0), None,
                        other=read_attachment(t, "body_j", "at_j"),
                        stiffness=t.number("stiffness", minimum=0.0),
                        damping=t.number("damping", 0.0, minimum=0.0),
                        length=t.number("length", None, minimum=0.0))
    else:
        spec = LoadSpec(name, kind, read_attachment(t), tuple(t.numbers("direction", length=3)),
                        read_signal(t.table("signal")))
    t.done()
    return spec


def read_sensor(t: Table) -> SensorSpec:
    kind = t.string("type", choices=SENSOR_KINDS)
    name = t.name("name")
    if kind in ("position", "velocity", "acceleration", "displacement"):
        spec = SensorSpec(name, kind, read_attachment(t),
                          t.string("component", choices=tuple(COMPONENTS)),
                          frame=t.string("frame", "global", choices=("global", "body"))
                          if kind == "displacement" else "global")
    elif kind in ("joint_angle", "joint_rate"):
        spec = SensorSpec(name, kind, joint=t.string("joint"))
    elif kind == "reaction":
        spec = SensorSpec(name, kind, joint=t.string("joint"),
                          component=t.string("component", choices=tuple(COMPONENTS)))
    elif kind == "stress":
        spec = SensorSpec(name, kind, read_attachment(t),
                          component=t.string("surface", "top", choices=("top", "bottom")))
    elif kind == "modal":
        spec = SensorSpec(name, kind, Attachment(t.string("body"), (0.0, 0.0, 0.0)),
                          mode=t.integer("mode", minimum=1))
    elif kind == "energy":
        spec = SensorSpec(name, kind, component=t.string(
            "component", "total", choices=("kinetic", "gravity", "elastic", "total")))
    else:
        spec = SensorSpec(name, kind, signal=t.string("input", name))
    t.done()
    return spec


def _stiffening(t: Table) -> bool | str:
    v = t.raw("stiffening", "auto")
    if isinstance(v, bool) or v == "auto":
        return v
    raise t.error("stiffening", 'must be true, false or "auto"', v)


def read_solver(t: Table | None) -> SolverSpec:
    if t is None:
        return SolverSpec()
    spec = SolverSpec(t.string("method", "auto",
                               choices=("auto", "generalized_alpha", "modal_exact") + ODE_METHODS),
                      t.number("step", 1e-3, positive=True), t.number("rho_inf", 0.8, minimum=0.0),
                      t.number("newton_tol", 1e-10, positive=True),
                      t.string("initial_state", "assembled", choices=("assembled", "static")),
                      t.number("rtol", 1e-8, positive=True), t.number("atol", 1e-10, positive=True),
                      t.number("max_step", None, positive=True),
                      t.number("tolerance", None, positive=True),
                      t.boolean("reuse_jacobian", False), t.boolean("shortcuts", True),
                      t.string("coordinates", "auto", choices=("auto", "joint", "absolute")),
                      t.string("kernel", "auto", choices=("auto", "native", "python")),
                      _stiffening(t))
    if spec.rho_inf > 1:
        raise t.error("rho_inf", "must lie in [0, 1]", spec.rho_inf)
    t.done()
    return spec


MAX_SAMPLES = 10**8     # output rows of one run: 0.8 GB per sensor column


def read_output(t: Table) -> OutputSpec:
    spec = OutputSpec(t.number("end_time", positive=True), t.number("interval", 1e-3, positive=True))
    if spec.interval > spec.end_time:
        raise t.error("interval", f"is longer than end_time = {spec.end_time!r}: the run would "
                      "give one sample", spec.interval)
    if spec.end_time / spec.interval > MAX_SAMPLES:
        raise t.error("interval", f"gives {spec.end_time / spec.interval:.3g} samples over "
                      f"end_time = {spec.end_time!r}, more than {MAX_SAMPLES:.0e}: take a longer "
                      "interval or a shorter run", spec.interval)
    t.done()
    return spec


def read_controller(t: Table) -> PIDSpec:
    t.string("type", choices=("pid",))
    spec = PIDSpec(t.string("output"), t.string("sensor"), t.number("reference"),
                   t.number("period", positive=True), t.number("kp"), t.number("ki"),
                   t.number("kd"))
    if spec.period < 1e-9:
        raise t.error("period", "is shorter than 1 ns", spec.period)
    t.done()
    return spec
