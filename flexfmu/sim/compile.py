"""The compile step between a scene and its integrator: the cheapest exact formulation.

- A rigid body welded to a node of a flexible body, with its centre of mass on that node
  and nothing attached to it anywhere else, becomes a point mass of that body
  (:func:`flexfmu.modal.lumped.lump_point_mass`): six coordinates and six constraint
  equations fewer, and a better modal basis for the flexible body.
- Tree joints whose markers move with their bodies' frames alone run in joint
  coordinates (:mod:`flexfmu.mbs.joint_coordinates`): no constraint equations and no
  multipliers for them. ``coordinates = "auto"`` takes those whose velocity map is
  constant (joints to ground at the child's frame origin), where they cost no more per
  step than the constraints they replace; elsewhere the recursive kinematics cost more
  than the smaller system saves (0.62 to 0.84 of the speed on chains of 1 to 32 rigid
  links, ``benchmarks/joint_coordinates.py``), so ``"joint"`` asks for all of them.
- ``method = "auto"`` integrates linear structures fixed to ground exactly
  (:mod:`flexfmu.integrate.modal_exact`) and everything else by generalized-alpha.

``[solver] shortcuts = false`` turns the first two off, so that the general DAE path runs
on the same scene (the tests compare the two).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..fe.selection import nearest_node
from ..integrate.modal_exact import eligible
from ..mbs.joint_coordinates import tree_joints
from ..mbs.joints import JointKind
from ..mbs.system import System
from ..scene import RigidBody, Scene

COINCIDENT = 1e-9        # relative to the flexible body's extent: "on the node"


@dataclass(frozen=True)
class Lump:
    """Rigid body ``rigid`` lumped into flexible body ``flexible`` at node index ``node``,
    replacing the fixed joint ``joint``."""

    rigid: str
    flexible: str
    node: int
    joint: str

    def describe(self) -> str:
        return (f"rigid body {self.rigid!r} lumped into {self.flexible!r} at node index "
                f"{self.node} (fixed joint {self.joint!r} removed)")


def find_lumps(scene: Scene, reduced: dict) -> list[Lump]:
    """The rigid bodies of ``scene`` that can be lumped; ``reduced``: name -> ReducedBody."""
    lumps = []
    for body in scene.rigid_bodies:
        lump = _lump_of(scene, body, reduced)
        if lump is not None:
            lumps.append(lump)
    return lumps


def _lump_of(scene: Scene, body: RigidBody, reduced: dict) -> Lump | None:
    joints = [j for j in scene.joints if body.name in (j.i.body, j.j.body)]
    if len(joints) != 1 or joints[0].kind is not JointKind.FIXED or joints[0].motion is not None:
        return None
    weld = joints[0]
    host = weld.j.body if weld.i.body == body.name else weld.i.body
    if host not in reduced:
        return None
    red = reduced[host]
    tol = COINCIDENT * max(float(np.ptp(red.coords, axis=0).max()), 1e-12)
    try:
        node = nearest_node(red.coords, red.node_ids, body.position, tol=tol)
    except InputError:                       # the centre of mass is not on a node
        return None
    attached = [weld.i.at] + [a.at for a in _attachments(scene) if a.body == body.name]
    if any(np.linalg.norm(np.subtract(at, red.coords[node])) > tol for at in attached):
        return None
    if any(s.joint == weld.name for s in scene.sensors) or \
            any(l.joint == weld.name for l in scene.loads):
        return None
    return Lump(body.name, host, node, weld.name)


def _attachments(scene: Scene):
    for load in scene.loads:
        yield from (a for a in (load.where, load.other) if a is not None)
    yield from (s.where for s in scene.sensors if s.where is not None)


def choose_tree(system: System, coordinates: str) -> list:
    """The tree joints to put in joint coordinates for ``coordinates`` (see above)."""
    if coordinates == "absolute":
        return []
    tree = tree_joints(system)
    if coordinates == "auto":
        tree = [(joint, parent, child) for joint, parent, child in tree
                if system.markers[parent].body < 0 and not np.any(system.markers[child].point)]
    return tree


def choose_method(method: str, system: System) -> str:
    """The integration method for ``method = "auto"``; other methods pass through."""
    if method != "auto":
        return method
    return "modal_exact" if not eligible(system) else "generalized_alpha"
