"""Build the multibody plant of a scene: bodies, markers, joints, loads and sensors."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..fe import node_at
from ..integrate.static import static_equilibrium
from ..mbs import loads as L
from ..mbs.assembly import assemble, remove_redundant
from ..mbs.body import BodyModel
from ..mbs.joints import Joint, JointKind, revolute_angle
from ..mbs.markers import Marker
from ..mbs.rotations import frame_from_axis
from ..mbs.system import Configuration, System
from ..modal.cache import reduce_cached
from ..modal.eigen import rigid_body_modes
from ..scene import FlexibleBody, Scene
from ..scene.dynamics import COMPONENTS, GROUND, Attachment


@dataclass
class Plant:
    """A ready-to-integrate system with its initial state and named sensors."""

    scene: Scene
    system: System
    q0: Configuration
    w0: np.ndarray
    sensors: dict                      # name -> callable(q, w, inputs) -> float
    inputs: dict
    removed_constraints: list = field(default_factory=list)

    def measure(self, q, w, inputs) -> dict:
        states = self.system.marker_states(q)
        return {name: fn(q, w, inputs, states) for name, fn in self.sensors.items()}


class _Builder:
    def __init__(self, scene: Scene, cache_dir):
        self.scene = scene
        self.names = list(scene.bodies)
        self.bodies, self.positions, self.models = [], [], {}
        for name, spec in scene.bodies.items():
            if isinstance(spec, FlexibleBody):
                model = spec.model
                grounded = bool(model.fixed.any())
                if grounded and rigid_body_modes(model).shape[1]:
                    raise InputError("the supports leave rigid-body motions free: support the "
                                     "body fully, or connect it with joints",
                                     where=scene.file, field=f"bodies.{name}.supports", value=None)
                reduced = reduce_cached(model, spec.reduction, cache_dir=cache_dir)
                self.bodies.append(BodyModel.flexible(reduced, grounded=grounded))
                self.positions.append(np.zeros(3))
                self.models[name] = model
            else:
                self.bodies.append(BodyModel.rigid(name, spec.mass, spec.inertia))
                self.positions.append(np.asarray(spec.position, float))
        self.markers: list[Marker] = []

    def marker(self, att: Attachment, frame=np.eye(3), field_name="") -> int:
        """Index of a new marker at an attachment, with ``frame`` (global = body axes at t = 0)."""
        at = np.asarray(att.at, float)
        if att.body == GROUND:
            self.markers.append(Marker(-1, at, frame))
        else:
            b = self.names.index(att.body)
            if att.body in self.models:
                model = self.models[att.body]
                try:
                    k = node_at(model, at)
                except InputError as exc:
                    raise InputError(exc.reason, where=self.scene.file, field=field_name,
                                     value=list(att.at)) from None
                self.markers.append(Marker(b, model.coords[k], frame, node=k))
            else:
                self.markers.append(Marker(b, at - self.positions[b], frame))
        return len(self.markers) - 1


def build_plant(scene: Scene, *, cache_dir=None) -> Plant:
    """Reduce the flexible bodies (cached), place markers, joints, loads and sensors, and
    assemble the initial state (redundant constraints removed and reported)."""
    bld = _Builder(scene, cache_dir)
    joints, joint_markers = [], {}
    for spec in scene.joints:
        frame = frame_from_axis(spec.axis)
        i = bld.marker(spec.i, frame, f"joints.{spec.name}.at")
        j = bld.marker(spec.j, frame, f"joints.{spec.name}.at")
        joints.append(Joint(spec.name, spec.kind, i, j))
        joint_markers[spec.name] = (i, j, spec.kind)
    loads = []
    for spec in scene.loads:
        if spec.kind == "joint_motor":
            i, j, kind = joint_markers[spec.joint]
            if kind is not JointKind.REVOLUTE:
                raise InputError("a joint motor needs a revolute joint", where=scene.file,
                                 field=f"loads.{spec.name}.joint", value=spec.joint)
            loads.append(L.JointMotor(spec.name, i, j, spec.signal))
        elif spec.kind == "spring_damper":
            i = bld.marker(spec.where, field_name=f"loads.{spec.name}.at_i")
            j = bld.marker(spec.other, field_name=f"loads.{spec.name}.at_j")
            length = spec.length if spec.length is not None else \
                float(np.linalg.norm(np.subtract(spec.other.at, spec.where.at)))
            loads.append(L.SpringDamper(spec.name, i, j, spec.stiffness, spec.damping, length))
        else:
            m = bld.marker(spec.where, field_name=f"loads.{spec.name}.at")
            cls = L.MarkerForce if spec.kind == "force" else L.MarkerTorque
            loads.append(cls(spec.name, m, np.asarray(spec.direction, float), spec.signal))
    sensor_markers = {s.name: bld.marker(s.where, field_name=f"sensors.{s.name}.at")
                      for s in scene.sensors if s.kind in ("position", "velocity", "displacement")}
    system = System(bld.bodies, bld.markers, joints, loads, np.asarray(scene.gravity, float))
    q0 = system.initial_configuration(np.array(bld.positions))
    removed = remove_redundant(system, q0)
    q0, w0 = assemble(system, q0, np.zeros(system.n))
    undeformed = q0
    if scene.solver.initial_state == "static":
        q0, _ = static_equilibrium(system, q0, inputs=scene.inputs)
    sensors = {s.name: _sensor(s, system, bld, sensor_markers.get(s.name), joint_markers,
                               undeformed) for s in scene.sensors}
    return Plant(scene, system, q0, w0, sensors, dict(scene.inputs), removed)


def _sensor(spec, system: System, bld: _Builder, marker, joint_markers, undeformed):
    """Sensor function; displacements are measured from the ``undeformed`` configuration."""
    c = COMPONENTS.get(spec.component)
    if spec.kind == "position":
        return lambda q, w, u, st: float(st[marker].p[c])
    if spec.kind == "velocity":
        blocks = lambda w: system.marker_velocity_blocks(w)[marker]
        return lambda q, w, u, st: float((st[marker].Jp @ blocks(w))[c])
    if spec.kind == "displacement":
        mk = system.markers[marker]
        if spec.frame == "body" and mk.node is not None:
            phi = system.bodies[mk.body].reduced.modes_t[mk.node][c]
            return lambda q, w, u, st: float(phi @ q.a[mk.body])
        p0 = system.marker_states(undeformed)[marker].p[c]
        return lambda q, w, u, st: float(st[marker].p[c] - p0)
    if spec.kind in ("joint_angle", "joint_rate"):
        i, j, kind = joint_markers[spec.joint]
        if kind is not JointKind.REVOLUTE:
            raise InputError("angle and rate sensors need a revolute joint", field=spec.name,
                             value=spec.joint)
        if spec.kind == "joint_angle":
            return lambda q, w, u, st: revolute_angle(st[i], st[j])
        def rate(q, w, u, st):
            v = system.marker_velocity_blocks(w)
            return float(st[i].C[:, 2] @ (st[j].Jr @ v[j] - st[i].Jr @ v[i]))
        return rate
    if spec.kind == "modal":
        b = bld.names.index(spec.where.body)
        if spec.mode > system.bodies[b].n_modes:
            raise InputError(f"the body has {system.bodies[b].n_modes} modes", field=spec.name,
                             value=spec.mode)
        return lambda q, w, u, st: float(q.a[b][spec.mode - 1])
    if spec.kind == "energy":
        return lambda q, w, u, st: system.energy(q, w)[spec.component]
    return lambda q, w, u, st: float(u[spec.signal])
