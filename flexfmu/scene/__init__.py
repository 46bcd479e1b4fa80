"""Scenario files: TOML in, a validated :class:`Scene` out."""

from .bodies import FlexibleBody, RigidBody
from .scene import Scene, load_scene

__all__ = ["FlexibleBody", "RigidBody", "Scene", "load_scene"]
