"""Picking nodes by coordinates and fixing their DOFs (supports)."""

from __future__ import annotations

from typing import Iterable

import numpy as np

from ..errors import InputError
from .model import DOF_NAMES, FEModel

DOF_GROUPS = {"all": DOF_NAMES, "translations": DOF_NAMES[:3], "rotations": DOF_NAMES[3:]}


def _tolerance(model: FEModel, tol: float | None) -> float:
    extent = float(np.ptp(model.coords, axis=0).max()) if model.n_nodes > 1 else 1.0
    return 1e-6 * max(extent, 1e-12) if tol is None else float(tol)


def node_at(model: FEModel, point, *, tol: float | None = None) -> int:
    """Index of the node at ``point`` [m]; error if none lies within ``tol``
    (default 1e-6 of the model's extent)."""
    p = np.asarray(point, float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InputError("must be three finite numbers [m]", where=model.source, field="at",
                         value=point)
    dist = np.linalg.norm(model.coords - p, axis=1)
    i = int(np.argmin(dist))
    if dist[i] > _tolerance(model, tol):
        raise InputError(f"no node there; nearest is node {model.node_ids[i]} at "
                         f"{model.coords[i].tolist()} ({dist[i]:.3g} m away)",
                         where=model.source, field="at", value=p.tolist())
    return i


def nodes_in_box(model: FEModel, lower, upper, *, tol: float | None = None) -> np.ndarray:
    """Indices of nodes inside the axis-aligned box [lower, upper] [m], at least one."""
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    t = _tolerance(model, tol)
    inside = np.all((model.coords >= lo - t) & (model.coords <= hi + t), axis=1)
    if not inside.any():
        raise InputError("no node inside the box", where=model.source, field="box",
                         value=[lo.tolist(), hi.tolist()])
    return np.flatnonzero(inside)


def dof_components(names: Iterable[str], *, where: str = "") -> list[int]:
    """Components 0..5 for DOF names such as ``ux`` or ``rz``, or the groups
    ``all``, ``translations``, ``rotations``."""
    if isinstance(names, str):
        names = [names]
    out = []
    for name in names:
        expanded = DOF_GROUPS.get(name, (name,))
        for n in expanded:
            if n not in DOF_NAMES:
                raise InputError(f"unknown DOF; use {list(DOF_NAMES)} or {list(DOF_GROUPS)}",
                                 where=where, field="dofs", value=name)
            out.append(DOF_NAMES.index(n))
    return sorted(set(out))


def fix(model: FEModel, nodes, dofs=("all",)) -> FEModel:
    """A copy of ``model`` with the given DOFs of ``nodes`` held at zero."""
    rows = model.dofs_of(np.atleast_1d(nodes), dof_components(dofs, where=model.source))
    fixed = model.fixed.copy()
    fixed[rows] = True
    return model.with_fixed(fixed)
