"""The plant image: the compiled plant as one versioned file of named arrays, which the
native kernel reads and checks (the format: docs/plant_image.md).

Layout, little-endian: ``FXPLANT\\0``, u32 version, u32 record count; per record a
24-byte NUL-padded name, u32 type (1 float64, 2 int64, 3 bytes), u32 0, u64 item count and
the items padded to 8 bytes; last, the CRC-32 of every byte before it as a u64.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

from ..errors import InputError
from ..mbs import loads as L
from ..mbs import signals as S
from ..mbs.joint_coordinates import JointCoordinates
from ..mbs.joints import JointKind
from .compile import choose_method

MAGIC = b"FXPLANT\0"
VERSION = 3
F64, I64, BYTES = 1, 2, 3
NAME_SIZE = 24
MAX_ITERATIONS = 30          # GeneralizedAlpha's default

JOINT_KINDS = {JointKind.FIXED: 0, JointKind.REVOLUTE: 1, JointKind.SPHERICAL: 2,
               JointKind.PRISMATIC: 3}
SENSOR_KINDS = {"position": 0, "velocity": 1, "displacement": 2, "node_displacement": 3,
                "modal": 4, "joint_angle": 5, "joint_rate": 6, "input": 7, "beam_stress": 8,
                "shell_stress": 9, "energy": 10, "reaction": 11, "acceleration": 12,
                "solid_stress": 13}
ENERGY_PARTS = ("kinetic", "gravity", "elastic", "total")


def encode(records: dict) -> bytes:
    """The image of ``records``: name -> float64 array, int64 array or bytes."""
    out = [MAGIC, struct.pack("<II", VERSION, len(records))]
    for name, value in records.items():
        if isinstance(value, bytes):
            kind, data, count = BYTES, value, len(value)
        else:
            array = np.asarray(value)
            kind = I64 if array.dtype.kind in "iub" else F64
            data = np.ascontiguousarray(array, "<i8" if kind == I64 else "<f8").tobytes()
            count = array.size
        out.append(struct.pack("<24sIIQ", name.encode("ascii"), kind, 0, count))
        out.append(data + b"\0" * (-len(data) % 8))
    body = b"".join(out)
    return body + struct.pack("<Q", zlib.crc32(body))


def decode(image: bytes) -> dict:
    """The records of an image (checked as the kernel checks the frame of the file)."""
    if len(image) < 24 or image[:8] != MAGIC:
        raise InputError("not a flexfmu plant image", field="image", value=len(image))
    if struct.unpack_from("<Q", image, len(image) - 8)[0] != zlib.crc32(image[:-8]):
        raise InputError("checksum mismatch: the file is truncated or corrupted", field="image",
                         value=len(image))
    version, n = struct.unpack_from("<II", image, 8)
    if version != VERSION:
        raise InputError(f"format version {version}, this flexfmu reads {VERSION}",
                         field="image", value=version)
    records, pos = {}, 16
    for _ in range(n):
        name, kind, _, count = struct.unpack_from("<24sIIQ", image, pos)
        pos += 40
        size = count if kind == BYTES else 8 * count
        data = image[pos:pos + size]
        records[name.rstrip(b"\0").decode("ascii")] = data if kind == BYTES else \
            np.frombuffer(data, "<i8" if kind == I64 else "<f8")
        pos += size + (-size % 8)
    return records


def coverage(plant) -> list[str]:
    """What of ``plant`` the native kernel does not run, in words (empty: it runs all)."""
    solver = plant.scene.solver
    reasons = []
    method = choose_method(solver.method, plant.system)
    if method != "generalized_alpha":
        reasons.append(f"the method {method!r} (the kernel integrates by generalized-alpha)")
    if isinstance(plant.integrated, JointCoordinates) and solver.coordinates == "joint":
        reasons.append('coordinates = "joint" (the kernel works in absolute coordinates)')
    for name, plan in plant.sensor_plans.items():
        if plan.kind not in SENSOR_KINDS:
            reasons.append(f"the {plan.kind} sensor {name!r}")
    return reasons


class _Signals:
    """The distinct signals of the plant, numbered in order of first use."""

    def __init__(self, inputs: list):
        self.inputs, self.items, self.ints, self.floats, self.tables = inputs, {}, [], [], []

    def index(self, signal) -> int:
        if id(signal) in self.items:
            return self.items[id(signal)]
        kind, index, count, values = self._describe(signal)
        self.items[id(signal)] = len(self.ints)
        self.ints.append([kind, index, count])
        self.floats.append(values + [0.0] * (4 - len(values)))
        return self.items[id(signal)]

    def _describe(self, signal):
        if isinstance(signal, S.Step):
            return 1, 0, 0, [signal.value, signal.t0]
        if isinstance(signal, S.Constant):
            return 0, 0, 0, [signal.value]
        if isinstance(signal, S.Sine):
            return 2, 0, 0, [signal.amplitude, signal.omega, signal.phase, signal.offset]
        if isinstance(signal, S.Table):
            offset = sum(len(t) for t in self.tables)
            self.tables.append(list(signal.times) + list(signal.values))
            return 3, offset, len(signal.times), []
        if isinstance(signal, S.Input):
            return 4, self.inputs.index(signal.name), 0, []
        if isinstance(signal, S.SpinUp):
            return 5, 0, 0, [signal.omega, signal.ramp_time]
        raise InputError("this signal type has no native form", field="signal",
                         value=type(signal).__name__)


def plant_image(plant) -> bytes:
    """The image of a plant that :func:`coverage` finds fully covered."""
    system, scene, solver = plant.system, plant.scene, plant.scene.solver
    inputs, sensors = list(plant.inputs), list(plant.sensor_plans)
    signals = _Signals(inputs)
    body_i, body_f, node_mass_f = [], [], []
    for body in system.bodies:
        inv, m = body.inv, body.n_modes
        body_i += [int(body.grounded), m, len(body.node_masses)]
        body_f += [np.atleast_1d(inv.mass), inv.first_moment, inv.translation_rotation,
                   inv.inertia, inv.translation_coupling, inv.rotation_coupling,
                   *body.mode_sum_tables(), body.stiffness, body.damping]
        node_mass_f += [[nm.mass, *nm.point, *nm.phi.ravel(), *nm.H.ravel()]
                        for nm in body.node_masses]
    marker_i, marker_f = [], []
    for mk in system.markers:
        marker_i += [mk.body, int(mk.node is not None)]
        marker_f += [mk.point, mk.frame]
        if mk.node is not None:
            red = system.bodies[mk.body].reduced
            m = system.bodies[mk.body].n_modes
            marker_f += [red.modes_t[mk.node] if m else np.zeros(0),
                         red.modes_r[mk.node] if m else np.zeros(0)]
    joint_i = []
    for joint in system.joints:
        motion = -1 if joint.motion is None else signals.index(joint.motion)
        joint_i += [JOINT_KINDS[joint.kind], joint.marker_i, joint.marker_j, motion]
    load_i, load_f = [], []
    for load in system.loads:
        if isinstance(load, L.MarkerLoad):
            load_i += [1 if load.torque else 0, load.marker, -1, signals.index(load.signal)]
            load_f += list(np.asarray(load.direction, float))
        elif isinstance(load, L.JointMotor):
            load_i += [2, load.marker_i, load.marker_j, signals.index(load.signal)]
            load_f += [0.0, 0.0, 0.0]
        else:
            load_i += [3, load.marker_i, load.marker_j, -1]
            load_f += [load.stiffness, load.damping, load.length]
    sensor_i, sensor_f = [], []
    for name in sensors:
        plan = plant.sensor_plans[name]
        kind = SENSOR_KINDS[plan.kind]
        data = np.zeros(0) if plan.data is None else np.asarray(plan.data, float).ravel()
        if plan.kind in ("position", "velocity", "displacement", "acceleration"):
            a, b = plan.marker, plan.index
        elif plan.kind in ("joint_angle", "joint_rate"):
            a, b = plan.marker, plan.other
        elif plan.kind == "input":
            a, b = inputs.index(plan.name), 0
        elif plan.kind == "energy":
            a, b = 0, ENERGY_PARTS.index(plan.name)
        elif plan.kind == "reaction":
            a, b = plan.index, 0
        else:
            a, b = plan.body, plan.index
        quadratic = plan.foreshortening is not None
        if quadratic:
            data = np.concatenate([data, np.asarray(plan.foreshortening, float).ravel()])
        sensor_i += [kind, a, b, int(quadratic), data.size]
        sensor_f.append(data)
    stress_i, stress_f = [], []
    for b, H, row, sign, load in system.stress_points:
        if load is None:
            stress_i += [b, 0, *system.point_rows(row), int(sign)]
        else:
            stress_i += [b, 1, system.loads.index(load), -1, -1, 1]
        stress_f.append(H)
    ctrl = scene.controller
    controller_i = [sensors.index(ctrl.sensor), inputs.index(ctrl.output)] if ctrl else [0, 0]
    controller_f = [ctrl.kp, ctrl.ki, ctrl.kd, ctrl.period, ctrl.reference] if ctrl else \
        [0.0, 0.0, 0.0, 1.0, 0.0]
    q0 = plant.q0
    initial = [np.concatenate([q0.r[b], q0.A[b].ravel(), q0.a[b]])
               for b in range(len(system.bodies))] + [plant.w0]
    names = b"".join(n.encode("utf-8") + b"\0" for n in inputs + sensors)
    dims = [len(system.bodies), len(system.markers), len(system.joints), len(system.loads),
            len(signals.ints), len(inputs), len(sensors), len(system.active_rows),
            int(ctrl is not None), MAX_ITERATIONS, int(solver.reuse_jacobian),
            int(system.stiffening)]
    flat = lambda parts: np.concatenate([np.asarray(p, float).ravel() for p in parts]) \
        if parts else np.zeros(0)
    return encode({
        "dims": np.array(dims, np.int64),
        "solver": [solver.step, solver.rho_inf, solver.newton_tol, solver.tolerance or 0.0],
        "gravity": np.asarray(system.gravity, float),
        "body_i": np.array(body_i, np.int64), "body_f": flat(body_f),
        "node_mass_f": flat(node_mass_f),
        "stiffening": flat([b.reduced.stiffening.inertial for b in system.bodies
                            if system.stiffening and b.n_modes]),
        "stress_i": np.array(stress_i, np.int64), "stress_f": flat(stress_f),
        "marker_i": np.array(marker_i, np.int64), "marker_f": flat(marker_f),
        "signal_i": np.array(signals.ints, np.int64).reshape(-1),
        "signal_f": np.array(signals.floats, float).reshape(-1),
        "tables": flat(signals.tables),
        "joint_i": np.array(joint_i, np.int64), "active_rows": np.asarray(system.active_rows, np.int64),
        "load_i": np.array(load_i, np.int64), "load_f": np.array(load_f, float),
        "input_start": np.array([plant.inputs[n] for n in inputs], float),
        "initial": flat(initial),
        "controller_i": np.array(controller_i, np.int64), "controller_f": np.array(controller_f, float),
        "sensor_i": np.array(sensor_i, np.int64), "sensor_f": flat(sensor_f),
        "names": names,
    })
