"""Finite element layer: materials, sections, elements, meshes, FE models, readers.

Knows nothing of modal reduction or multibody dynamics.
"""

from .beam import BeamGroup
from .material import Material
from .mesh import rectangular_plate, straight_beam
from .model import DOF_NAMES, FEModel, build_model
from .point_mass import PointMassGroup
from .section import BeamSection
from .selection import fix, node_at, nodes_in_box
from .shell import ShellGroup
from .static import nodal_load, solve_static

__all__ = [
    "BeamGroup", "BeamSection", "DOF_NAMES", "FEModel", "Material", "PointMassGroup",
    "ShellGroup", "build_model", "fix", "nodal_load", "node_at", "nodes_in_box",
    "rectangular_plate", "solve_static", "straight_beam",
]
