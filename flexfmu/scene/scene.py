"""A scene read from a TOML scenario file (see ``docs/scenario_format.md``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .bodies import FlexibleBody, RigidBody, read_body, read_material
from .dynamics import (MAX_SAMPLES, OutputSpec, PIDSpec, SolverSpec, read_controller, read_joint,
                       read_load, read_output, read_sensor, read_solver)
from ..mbs.signals import Input
from .toml_table import NAME, check_name, read_toml


@dataclass(frozen=True)
class Scene:
    name: str
    description: str
    file: str
    bodies: dict = field(default_factory=dict)
    gravity: tuple = (0.0, 0.0, 0.0)
    joints: tuple = ()
    loads: tuple = ()
    inputs: dict = field(default_factory=dict)
    sensors: tuple = ()
    solver: SolverSpec = field(default_factory=SolverSpec)
    output: OutputSpec | None = None
    controller: PIDSpec | None = None

    @property
    def flexible_bodies(self) -> list[FlexibleBody]:
        return [b for b in self.bodies.values() if isinstance(b, FlexibleBody)]

    @property
    def rigid_bodies(self) -> list[RigidBody]:
        return [b for b in self.bodies.values() if isinstance(b, RigidBody)]


def load_scene(path, *, with_fe: bool = True, overrides: dict | None = None) -> Scene:
    """Read and validate a scenario file; errors name the file, key and value.

    With ``with_fe=False`` flexible bodies are not meshed or reduced (their reduced
    bodies are given to the plant instead, as in an FMU). ``overrides``: dotted key ->
    number, the file's values replaced (a study's variant; see ``toml_table.override``)."""
    path = Path(path)
    root = read_toml(path, overrides)
    head = root.table("scene")
    name = head.name("name", path.stem if NAME.fullmatch(path.stem) else "scene")
    description = head.string("description", "")
    gravity = tuple(head.numbers("gravity", [0.0, 0.0, 0.0], length=3))
    head.done()
    materials = {k: read_material(t) for k, t in root.table("materials", {}).items()}
    bodies_table = root.table("bodies")
    bodies = {k: read_body(t, k, materials, path.parent, with_fe=with_fe)
              for k, t in bodies_table.items()}
    if not bodies:
        raise bodies_table.error("", "a scene needs at least one body")
    for key in bodies:
        check_name(key, lambda reason: bodies_table.error(key, reason, key))
    inputs_table = root.table("inputs", {})
    for key in inputs_table.data:
        check_name(key, lambda reason: inputs_table.error(key, reason, key))
    inputs = {k: inputs_table.number(k) for k in list(inputs_table.data)}
    scene = Scene(
        name=name, description=description, file=str(path), bodies=bodies, gravity=gravity,
        joints=tuple(read_joint(t) for t in root.tables("joints")),
        loads=tuple(read_load(t) for t in root.tables("loads")),
        inputs=inputs,
        sensors=tuple(read_sensor(t) for t in root.tables("sensors")),
        solver=read_solver(root.table("solver") if "solver" in root else None),
        output=read_output(root.table("output")) if "output" in root else None,
        controller=read_controller(root.table("controller")) if "controller" in root else None)
    root.done()
    check_names(scene, root)
    return scene


def check_names(scene: Scene, root) -> None:
    """Every name a joint, load, sensor or controller refers to must exist."""
    bodies = set(scene.bodies) | {"ground"}
    joints = {j.name for j in scene.joints}
    sensors = [s.name for s in scene.sensors]
    def need(ok, key, value, what):
        if not ok:
            raise root.error(key, f"no such {what}", value)
    for j in scene.joints:
        need(j.i.body in bodies, f"joints.{j.name}.body_i", j.i.body, "body")
        need(j.j.body in bodies, f"joints.{j.name}.body_j", j.j.body, "body")
    for l in scene.loads:
        for att in (l.where, l.other):
            if att is not None:
                need(att.body in bodies, f"loads.{l.name}.body", att.body, "body")
        if l.joint:
            need(l.joint in joints, f"loads.{l.name}.joint", l.joint, "joint")
        if isinstance(l.signal, Input):
            need(l.signal.name in scene.inputs, f"loads.{l.name}.signal.name", l.signal.name,
                 "input (declare it under [inputs])")
    for s in scene.sensors:
        if s.where is not None:
            need(s.where.body in bodies, f"sensors.{s.name}.body", s.where.body, "body")
        if s.joint:
            need(s.joint in joints, f"sensors.{s.name}.joint", s.joint, "joint")
        if s.kind == "input":
            need(s.signal in scene.inputs, f"sensors.{s.name}.input", s.signal, "input")
    for kind, names in (("joint", [j.name for j in scene.joints]),
                        ("load", [l.name for l in scene.loads]), ("sensor", sensors)):
        repeated = sorted({n for n in names if names.count(n) > 1})
        if repeated:
            raise root.error(f"{kind}s", f"{kind} names must be unique; repeated", repeated)
    if "t" in sensors:
        raise root.error("sensors", "the name t is the time column of the results", "t")
    for s in scene.sensors:
        if s.kind in ("stress", "modal") and not isinstance(scene.bodies.get(s.where.body),
                                                            FlexibleBody):
            raise root.error(f"sensors.{s.name}.body", f"a {s.kind} sensor needs a flexible "
                             "body", s.where.body)
    c = scene.controller
    if c is not None:
        need(c.output in scene.inputs, "controller.output", c.output, "input")
        need(c.sensor in sensors, "controller.sensor", c.sensor, "sensor")
        if scene.output is not None and scene.output.end_time / c.period > MAX_SAMPLES:
            raise root.error("controller.period", f"gives {scene.output.end_time / c.period:.3g} "
                             f"samples over the run, more than {MAX_SAMPLES:.0e}", c.period)
