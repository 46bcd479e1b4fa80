"""Build the multibody plant of a scene: bodies, markers, joints, loads and sensors."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import InputError
from ..fe.selection import nearest_node
from ..fe.shell import von_mises
from ..fe.solid import von_mises as solid_von_mises
from ..integrate.static import static_equilibrium
from ..mbs import loads as L
from ..mbs.assembly import assemble, remove_redundant
from ..mbs.body import BodyModel
from ..mbs.joint_coordinates import JointCoordinates
from ..mbs.joints import Joint, JointKind, revolute_angle
from ..mbs.markers import Marker
from ..mbs.rotations import frame_from_axis
from ..mbs.system import Configuration, System
from ..modal.cache import reduce_cached
from ..modal.eigen import rigid_body_modes
from ..modal.lumped import lump_point_mass
from ..modal.sid import read_sid
from ..scene import FlexibleBody, Scene
from ..scene.dynamics import COMPONENTS, GROUND, Attachment
from .compile import choose_tree, find_lumps
from .kernel import choose_kernel
from .stiffening_need import choose_stiffening


class MarkerStates:
    """The marker states of one configuration, each computed on first use, once."""

    def __init__(self, system: System, q):
        self.system, self.q, self._known = system, q, {}

    def __getitem__(self, i: int):
        if i not in self._known:
            self._known[i] = self.system.marker_states(self.q, [i])[i]
        return self._known[i]


class Sample:
    """The state at one output instant, as sensors see it; marker states, accelerations
    and multipliers are computed on first use, once."""

    def __init__(self, system: System, q, w, t, inputs):
        self.system, self.q, self.w, self.t, self.inputs = system, q, w, t, inputs
        self.states = MarkerStates(system, q)
        self._positions = {}
        self._velocities = None
        self._dynamics = None

    @property
    def velocities(self) -> list:
        """Velocity coordinates of each marker's body."""
        if self._velocities is None:
            self._velocities = self.system.marker_velocity_blocks(self.w)
        return self._velocities

    def position(self, i: int) -> np.ndarray:
        """Global position of marker i, without its Jacobians."""
        if i not in self._positions:
            self._positions[i] = self.system.marker_position(self.q, i)
        return self._positions[i]

    @property
    def dynamics(self):
        """(w_dot, lambda) at this instant."""
        if self._dynamics is None:
            self._dynamics = self.system.accelerations(self.q, self.w, self.t, self.inputs,
                                                       self.states)
        return self._dynamics


@dataclass
class Plant:
    """A ready-to-integrate system with its initial state and named sensors."""

    scene: Scene
    system: System
    q0: Configuration
    w0: np.ndarray
    sensors: dict                      # name -> callable(Sample) -> float
    inputs: dict
    removed_constraints: list = field(default_factory=list)
    shortcuts: tuple = ()              # what the compile step changed, in words
    scene_bodies: dict = field(default_factory=dict)   # name -> ReducedBody, before compiling
    integrated: object = None          # what generalized-alpha integrates: the system, or
                                       # its JointCoordinates (None: the system)
    sensor_plans: dict = field(default_factory=dict)   # name -> SensorPlan
    kernel: object = None              # the NativePlant that steps it, or None: Python
    engine: str = ""                   # which steps it (native kernel or Python), and why
    lumps: tuple = ()                  # compile.Lump: rigid bodies carried by a flexible one
    stiffening: str = ""               # whether geometric stiffening is on, and why

    def __post_init__(self):
        if self.integrated is None:
            self.integrated = self.system

    @property
    def v0(self) -> np.ndarray:
        """The initial velocities in the integrated coordinates."""
        return self.integrated.reduced_velocities(self.q0, self.w0)

    def sample(self, q, w, inputs, t: float = 0.0) -> Sample:
        return Sample(self.system, q, w, t, inputs)

    def measure(self, q, w, inputs, t: float = 0.0) -> dict:
        sample = self.sample(q, w, inputs, t)
        return {name: fn(sample) for name, fn in self.sensors.items()}


class _Builder:
    """Bodies and markers of the system; rigid bodies lumped into a flexible body (see
    :mod:`.compile`) are addressed through that body."""

    def __init__(self, scene: Scene, cache_dir, reduced: dict):
        self.scene = scene
        self.reduced = {}
        for spec in scene.flexible_bodies:
            body = reduced.get(spec.name) if spec.model is None and spec.sid is None else \
                reduce_body(scene, spec, cache_dir)
            if body is None:
                raise InputError("no reduced body given for this flexible body",
                                 where=scene.file, field=f"bodies.{spec.name}", value=None)
            self.reduced[spec.name] = body
        self.scene_bodies = dict(self.reduced)
        self.lumps = find_lumps(scene, self.reduced) if scene.solver.shortcuts else []
        self.stiffening, self.stiffening_note = choose_stiffening(scene, self._lumped(False))
        self.reduced = self._lumped(self.stiffening)
        self.host = {lump.rigid: lump.flexible for lump in self.lumps}
        self.names = [name for name in scene.bodies if name not in self.host]
        self.bodies, self.positions = [], []
        for name in self.names:
            spec = scene.bodies[name]
            if isinstance(spec, FlexibleBody):
                body = self.reduced[name]
                self.bodies.append(BodyModel.flexible(body, grounded=body.supported))
                self.positions.append(np.zeros(3))
            else:
                self.bodies.append(BodyModel.rigid(name, spec.mass, spec.inertia))
                self.positions.append(np.asarray(spec.position, float))
        self.markers: list[Marker] = []

    def _lumped(self, stiffening: bool) -> dict:
        """name -> ReducedBody of the flexible bodies, the rigid bodies lumped into them."""
        bodies = dict(self.scene_bodies)
        for lump in self.lumps:
            rigid = self.scene.bodies[lump.rigid]
            bodies[lump.flexible] = lump_point_mass(bodies[lump.flexible], lump.node,
                                                    rigid.mass, rigid.inertia,
                                                    stiffening=stiffening)
        return bodies

    def index(self, name: str) -> int:
        """Index in the system of scene body ``name``."""
        return self.names.index(self.host.get(name, name))

    def marker(self, att: Attachment, frame=np.eye(3), field_name="") -> int:
        """Index of the marker at an attachment, with ``frame`` (global = body axes at
        t = 0); a marker equal to an existing one is that one."""
        at = np.asarray(att.at, float)
        if att.body == GROUND:
            new = Marker(-1, at, frame)
        else:
            b = self.index(att.body)
            name = self.names[b]
            if name in self.reduced:
                body = self.reduced[name]
                try:
                    k = nearest_node(body.coords, body.node_ids, at)
                except InputError as exc:
                    raise InputError(exc.reason, where=self.scene.file, field=field_name,
                                     value=list(att.at)) from None
                new = Marker(b, body.coords[k], frame, node=k)
            else:
                new = Marker(b, at - self.positions[b], frame)
        for k, old in enumerate(self.markers):
            if (old.body, old.node) == (new.body, new.node) and np.array_equal(old.point, new.point) \
                    and np.array_equal(old.frame, new.frame):
                return k
        self.markers.append(new)
        return len(self.markers) - 1


def reduce_body(scene: Scene, spec: FlexibleBody, cache_dir=None):
    """The ReducedBody of flexible body ``spec`` of ``scene`` (cached on disk) or of its
    SID file; errors name the scene's key."""
    if spec.sid is not None:
        return read_sid(spec.sid, spec.name)
    try:
        return reduce_cached(_check_supports(scene, spec), spec.reduction, cache_dir=cache_dir)
    except InputError as exc:
        if exc.where:
            raise
        raise InputError(exc.reason, where=scene.file,
                         field=f"bodies.{spec.name}.modes.{exc.field}".rstrip("."),
                         value=exc.value) from None


def _check_supports(scene: Scene, spec: FlexibleBody):
    model = spec.model
    if model.fixed.any() and rigid_body_modes(model).shape[1]:
        raise InputError("the supports leave rigid-body motions free: support the body fully, "
                         "or connect it with joints", where=scene.file,
                         field=f"bodies.{spec.name}.supports", value=None)
    return model


def build_plant(scene: Scene, *, cache_dir=None, reduced: dict | None = None) -> Plant:
    """Reduce the flexible bodies (cached), place markers, joints, loads and sensors, and
    assemble the initial state (redundant constraints removed and reported).

    ``reduced``: name -> ReducedBody for a scene read with ``with_fe=False``."""
    bld = _Builder(scene, cache_dir, reduced or {})
    scene = replace(scene, solver=replace(scene.solver, stiffening=bld.stiffening))
    joints, joint_markers = [], {}
    removed_joints = {lump.joint for lump in bld.lumps}
    for spec in (j for j in scene.joints if j.name not in removed_joints):
        frame = frame_from_axis(spec.axis)
        i = bld.marker(spec.i, frame, f"joints.{spec.name}.at")
        j = bld.marker(spec.j, frame, f"joints.{spec.name}.at")
        joints.append(Joint(spec.name, spec.kind, i, j, spec.motion))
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
            loads.append(L.MarkerLoad(spec.name, m, np.asarray(spec.direction, float),
                                      spec.signal, torque=spec.kind == "torque"))
    sensor_markers = {s.name: bld.marker(s.where, field_name=f"sensors.{s.name}.at")
                      for s in scene.sensors
                      if s.kind in ("position", "velocity", "acceleration", "displacement")}
    if scene.solver.stiffening:
        for body in bld.bodies:
            if body.n_modes and body.reduced.stiffening is None:
                raise InputError("this body has no geometric stiffening terms: built-in beams "
                                 "and shells carry them, and ANSYS bodies given their "
                                 "SOLID186 elements (fe.elements); and the body needs a node "
                                 "to hold it at (a frame or interface node, or supports)",
                                 where=scene.file,
                                 field=f"bodies.{body.name}", value=None)
    system = System(bld.bodies, bld.markers, joints, loads, np.asarray(scene.gravity, float),
                    stiffening=scene.solver.stiffening)
    q0 = system.initial_configuration(np.array(bld.positions))
    removed = remove_redundant(system, q0)
    q0, w0 = assemble(system, q0, np.zeros(system.n), inputs=scene.inputs)
    undeformed = q0
    if scene.solver.initial_state == "static":
        q0, _ = static_equilibrium(system, q0, inputs=scene.inputs)
    plans = {s.name: _sensor_plan(s, system, bld, sensor_markers.get(s.name), joint_markers,
                                  undeformed) for s in scene.sensors}
    sensors = {name: _evaluator(plan, system) for name, plan in plans.items()}
    shortcuts = [lump.describe() for lump in bld.lumps]
    # the stiffening forces need the absolute accelerations: no joint coordinates with them
    tree = choose_tree(system, scene.solver.coordinates) \
        if scene.solver.shortcuts and not scene.solver.stiffening else []
    integrated = JointCoordinates(system, tree, q0) if tree else system
    shortcuts += [f"joint {joint.name!r} ({joint.kind.value}) in joint coordinates: "
                  f"{len(joint.equations)} constraint equations gone" for joint, _, _ in tree]
    plant = Plant(scene, system, q0, w0, sensors, dict(scene.inputs), removed,
                  tuple(shortcuts), bld.scene_bodies, integrated, plans, lumps=tuple(bld.lumps),
                  stiffening=bld.stiffening_note)
    plant.kernel, plant.engine = choose_kernel(plant)
    return plant


@dataclass(frozen=True, eq=False)
class SensorPlan:
    """A sensor in the terms of the system, read by both the Python path and the native
    kernel. ``kind``: position, velocity, displacement (global, from ``data`` = [p0]),
    node_displacement (body axes: ``data`` = the node's shape row), modal (``index`` = mode),
    joint_angle, joint_rate (markers ``marker``, ``other``), input (``name``), beam_stress
    (``data`` (2, 3, m)), shell_stress (``data`` (3, m)), solid_stress (``data`` (6, m)),
    acceleration, reaction (``index`` = active constraint row), energy (``name`` =
    component). With stiffening, position and displacement sensors at an interface node
    add its foreshortening, body axes
    u2_i = -a^T H_i a / 2 with ``foreshortening`` H (3, m, m): the geometric stiffness of
    a unit force along body axis i at the node is the second-order displacement it works on
    (virtual work on the unit-force case, :mod:`flexfmu.modal.stiffening`)."""

    kind: str
    marker: int = -1
    other: int = -1
    body: int = -1
    index: int = 0
    data: np.ndarray | None = None
    name: str = ""
    foreshortening: np.ndarray | None = None


def _sensor_plan(spec, system: System, bld: _Builder, marker, joint_markers, undeformed):
    """The plan of one sensor; displacements are measured from ``undeformed``."""
    c = COMPONENTS.get(spec.component, 0)
    if spec.kind in ("velocity", "acceleration"):
        return SensorPlan(spec.kind, marker=marker, index=c)
    if spec.kind == "position":
        return SensorPlan(spec.kind, marker=marker, index=c,
                          foreshortening=system.node_terms(marker))
    if spec.kind == "displacement":
        mk = system.markers[marker]
        H = system.node_terms(marker)
        if spec.frame == "body" and mk.node is not None:
            phi = system.bodies[mk.body].reduced.modes_t[mk.node][c]
            return SensorPlan("node_displacement", body=mk.body, index=c, data=phi,
                              foreshortening=H)
        p0 = system.marker_position(undeformed, marker)[c]
        return SensorPlan("displacement", marker=marker, index=c, data=np.array([p0]),
                          foreshortening=H)
    if spec.kind in ("joint_angle", "joint_rate"):
        i, j, kind = joint_markers[spec.joint]
        if kind is not JointKind.REVOLUTE:
            raise InputError("angle and rate sensors need a revolute joint", field=spec.name,
                             value=spec.joint)
        return SensorPlan(spec.kind, marker=i, other=j)
    if spec.kind == "reaction":
        return SensorPlan("reaction", index=_reaction_row(system, spec))
    if spec.kind == "modal":
        b = bld.index(spec.where.body)
        if spec.mode > system.bodies[b].n_modes:
            raise InputError(f"the body has {system.bodies[b].n_modes} modes", field=spec.name,
                             value=spec.mode)
        return SensorPlan("modal", body=b, index=spec.mode - 1)
    if spec.kind == "stress":
        return _stress(system, bld, spec)
    if spec.kind == "energy":
        return SensorPlan("energy", name=spec.component)
    return SensorPlan("input", name=spec.signal)


def _evaluator(plan: SensorPlan, system: System):
    """The Python function of a Sample for a sensor plan."""
    kind, marker, c = plan.kind, plan.marker, plan.index
    H = plan.foreshortening
    if H is not None:                    # second-order displacement of the node, body axes
        b = system.markers[marker].body if marker >= 0 else plan.body
        shortening = lambda s: -0.5 * np.einsum("k,ikl,l->i", s.q.a[b], H, s.q.a[b])
        if kind == "node_displacement":
            return lambda s: float(plan.data @ s.q.a[b] + shortening(s)[c])
        offset = 0.0 if kind == "position" else plan.data[0]
        return lambda s: float(s.position(marker)[c] + (s.q.A[b] @ shortening(s))[c] - offset)
    if kind == "position":
        return lambda s: float(s.position(marker)[c])
    if kind == "velocity":
        return lambda s: float((s.states[marker].Jp @ s.velocities[marker])[c])
    if kind == "acceleration":
        return _acceleration(system, marker, c)
    if kind == "node_displacement":
        return lambda s: float(plan.data @ s.q.a[plan.body])
    if kind == "displacement":
        p0 = plan.data[0]
        return lambda s: float(s.position(marker)[c] - p0)
    i, j = plan.marker, plan.other
    if kind == "joint_angle":
        return lambda s: revolute_angle(s.states[i], s.states[j])
    if kind == "joint_rate":
        return lambda s: float(s.states[i].C[:, 2] @ (s.states[j].Jr @ s.velocities[j]
                                                       - s.states[i].Jr @ s.velocities[i]))
    if kind == "reaction":
        return lambda s: float(s.dynamics[1][c])
    if kind == "modal":
        return lambda s: float(s.q.a[plan.body][c])
    if kind == "beam_stress":      # largest |N/A| + |Mz cy/Iz| + |My cz/Iy| of the two ends
        return lambda s: float(np.abs(plan.data @ s.q.a[plan.body]).sum(axis=1).max())
    if kind == "shell_stress":
        return lambda s: float(von_mises((plan.data @ s.q.a[plan.body])[:, None])[0])
    if kind == "solid_stress":
        return lambda s: float(solid_von_mises((plan.data @ s.q.a[plan.body])[:, None])[0])
    if kind == "energy":
        return lambda s: system.energy(s.q, s.w)[plan.name]
    return lambda s: float(s.inputs[plan.name])


def _acceleration(system: System, marker: int, c: int):
    """a_P = Jp w_dot + J_dot_p w (the second term from System.rate_along)."""
    body = system.markers[marker].body
    if body < 0:
        return lambda s: 0.0
    sl = system.body_slice(body)

    def acc(s):
        w_dot, _ = s.dynamics
        jp_dot = system.rate_along(s.q, s.w, lambda qq: system.marker_states(qq, [marker])[marker].Jp)
        return float((s.states[marker].Jp @ w_dot[sl] + jp_dot @ s.w[sl])[c])
    return acc


def _reaction_row(system: System, spec) -> int:
    """The active constraint row of the force [N] on body j of a joint, global axes: the
    multiplier of its dx, dy or dz row."""
    start = 0
    for joint in system.joints:
        if joint.name == spec.joint:
            break
        start += len(joint.equations)
    if joint.kind is JointKind.PRISMATIC:
        raise InputError("reaction sensors need a joint with a coincident point", field=spec.name,
                         value=spec.joint)
    row = start + COMPONENTS[spec.component]
    active = np.flatnonzero(system.active_rows == row)
    if active.size == 0:
        raise InputError("this reaction component was removed as a redundant constraint, so it "
                         "is not unique", field=spec.name, value=spec.joint)
    return int(active[0])


def _stress(system: System, bld: _Builder, spec):
    """Recovered stress at the element nearest ``at``: the largest fibre stress of a beam
    (the larger of its two ends), the von Mises stress on a shell surface or at a solid's
    element centre [Pa]."""
    b = bld.index(spec.where.body)
    red = system.bodies[b].reduced
    kinds = [k for k in ("beam", "shell", "solid")
             if red is not None and f"{k}_centres" in red.stress]
    if not kinds:
        raise InputError("the body has no stress recovery (rigid, imported without its "
                         "elements, or sections without extreme fibre distances)",
                         field=spec.name, value=spec.where.body)
    at = np.asarray(spec.where.at, float)
    distance = {k: np.linalg.norm(red.stress[f"{k}_centres"] - at, axis=1) for k in kinds}
    kind = min(kinds, key=lambda k: distance[k].min())
    shapes = red.stress[f"{kind}_stress"][int(np.argmin(distance[kind]))]   # (2, 3, m)
    if kind == "beam":
        return SensorPlan("beam_stress", body=b, data=shapes)
    if kind == "solid":
        return SensorPlan("solid_stress", body=b, data=shapes)
    return SensorPlan("shell_stress", body=b, data=shapes[0 if spec.component == "top" else 1])
