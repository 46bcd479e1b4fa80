"""A scene read from a TOML scenario file (see ``docs/scenario_format.md``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .bodies import FlexibleBody, RigidBody, read_body, read_material
from .toml_table import read_toml


@dataclass(frozen=True)
class Scene:
    name: str
    description: str
    file: str
    bodies: dict = field(default_factory=dict)

    @property
    def flexible_bodies(self) -> list[FlexibleBody]:
        return [b for b in self.bodies.values() if isinstance(b, FlexibleBody)]

    @property
    def rigid_bodies(self) -> list[RigidBody]:
        return [b for b in self.bodies.values() if isinstance(b, RigidBody)]


def load_scene(path) -> Scene:
    """Read and validate a scenario file; errors name the file, key and value."""
    path = Path(path)
    root = read_toml(path)
    head = root.table("scene")
    name = head.string("name", path.stem)
    description = head.string("description", "")
    head.done()
    materials = {k: read_material(t) for k, t in root.table("materials", {}).items()}
    bodies_table = root.table("bodies")
    bodies = {k: read_body(t, k, materials, path.parent) for k, t in bodies_table.items()}
    if not bodies:
        raise bodies_table.error("", "a scene needs at least one body")
    root.done()
    return Scene(name=name, description=description, file=str(path), bodies=bodies)
