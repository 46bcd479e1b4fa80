"""Linear static solution K u = f on the free DOFs."""

from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla

from ..errors import InputError, SolverError
from .model import FEModel
from .selection import dof_components


def nodal_load(model: FEModel, node: int, **components: float) -> np.ndarray:
    """Load vector (n,) with forces [N] / moments [N m] at one node, e.g. ``uy=-100``."""
    f = np.zeros(model.n_dof)
    for name, value in components.items():
        (c,) = dof_components([name], where=model.source)
        row = model.dof_table[node, c]
        if row < 0:
            raise InputError("the node has no such DOF", where=model.source, field=name, value=node)
        f[row] += value
    return f


def solve_static(model: FEModel, load: np.ndarray) -> np.ndarray:
    """Displacements u (n,) [m, rad] under ``load`` (n,) [N, N m], zero on fixed DOFs."""
    f = np.asarray(load, float)
    if f.shape != (model.n_dof,) or not np.all(np.isfinite(f)):
        raise InputError(f"load must be {model.n_dof} finite numbers", where=model.source,
                         field="load", value=f.shape)
    free = model.free
    K = model.stiffness[free][:, free].tocsc()
    try:
        lu = spla.splu(K)
    except RuntimeError as exc:
        raise SolverError(f"{model.source or model.name}: stiffness is singular on the free DOFs ({exc}); "
                          "the supports do not stop every rigid-body motion") from None
    u = np.zeros(model.n_dof)
    u[free] = lu.solve(f[free])
    if not np.all(np.isfinite(u)):
        raise SolverError(f"{model.source or model.name}: static solution is not finite; the stiffness is "
                          "singular on the free DOFs (a mechanism or missing support)")
    return u
