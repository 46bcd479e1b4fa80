"""The unit of each quantity a scene names: its sensors and its inputs (SI, written as
FMI 2.0 writes units: "N.m", "m/s2")."""

from __future__ import annotations

from ..mbs.signals import Input
from .scene import Scene

SENSOR_UNITS = {"position": "m", "displacement": "m", "velocity": "m/s",
                "acceleration": "m/s2", "joint_angle": "rad", "joint_rate": "rad/s",
                "reaction": "N", "stress": "Pa", "energy": "J", "modal": ""}
LOAD_UNITS = {"force": "N", "torque": "N.m", "joint_motor": "N.m"}


def input_units(scene: Scene) -> dict:
    """Unit of each input, from the load (or joint motion) its signal drives."""
    units = {}
    for load in scene.loads:
        if isinstance(load.signal, Input):
            units[load.signal.name] = LOAD_UNITS.get(load.kind, "")
    for joint in scene.joints:
        if isinstance(joint.motion, Input):
            units[joint.motion.name] = "rad" if joint.kind.value == "revolute" else "m"
    return units


def sensor_units(scene: Scene) -> dict:
    """Unit of each sensor: from its kind, or for an input sensor that input's."""
    inputs = input_units(scene)
    return {s.name: inputs.get(s.signal, "") if s.kind == "input" else SENSOR_UNITS[s.kind]
            for s in scene.sensors}
