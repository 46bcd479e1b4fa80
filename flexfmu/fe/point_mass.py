"""Point mass and rotary inertia at a node (a lumped mass inside a body's FE model)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError


@dataclass(frozen=True)
class PointMassGroup:
    """Rigid point masses attached to nodes, centre of mass at the node.

    Attributes
    ----------
    nodes : ndarray, shape (P,)  node indices
    mass : ndarray, shape (P,) [kg]
    inertia : ndarray, shape (P, 3, 3) [kg m^2]  about the node, global axes
    """

    nodes: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray

    kind = "point_mass"

    def __post_init__(self):
        nodes = np.atleast_1d(np.asarray(self.nodes, dtype=np.int64))
        mass = np.broadcast_to(np.asarray(self.mass, float), nodes.shape).copy()
        inertia = np.broadcast_to(np.asarray(self.inertia, float), nodes.shape + (3, 3)).copy()
        if not (np.all(np.isfinite(mass)) and np.all(mass > 0)):
            raise InputError("point mass must be finite and > 0", field="mass", value=mass.tolist())
        for p, j in enumerate(inertia):
            if not np.allclose(j, j.T, rtol=1e-12, atol=0.0) or np.linalg.eigvalsh(j).min() < 0:
                raise InputError("inertia tensor must be symmetric positive semi-definite",
                                 field=f"inertia of point mass {p}", value=j.tolist())
        object.__setattr__(self, "nodes", nodes)
        object.__setattr__(self, "mass", mass)
        object.__setattr__(self, "inertia", inertia)

    @property
    def connectivity(self) -> np.ndarray:
        return self.nodes[:, None]

    def element_matrices(self, coords):
        """Zero stiffness and the 6x6 nodal mass, each shape (P, 6, 6)."""
        m = np.zeros((self.nodes.size, 6, 6))
        i = np.arange(3)
        m[:, i, i] = self.mass[:, None]
        m[:, 3:, 3:] = self.inertia
        return np.zeros_like(m), m

    def stress_shapes(self, coords, u_elem):
        return {}
