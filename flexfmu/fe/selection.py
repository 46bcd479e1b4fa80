"""Picking nodes by coordinates and fixing their DOFs (supports)."""

from __future__ import annotations

from typing import Iterable

import numpy as np

from ..errors import InputError
from .model import DOF_NAMES, FEModel

DOF_GROUPS = {"all": DOF_NAMES, "translations": DOF_NAMES[:3], "rotations": DOF_NAMES[3:]}


def _tolerance(coords: np.ndarray, tol: float | None) -> float:
    extent = float(np.ptp(coords, axis=0).max()) if coords.shape[0] > 1 else 1.0
    return 1e-6 * max(extent, 1e-12) if tol is None else float(tol)


def nearest_node(coords: np.ndarray, node_ids: np.ndarray, point, *, tol: float | None = None,
                 where: str = "") -> int:
    """Index of the node at ``point`` [m]; error if none lies within ``tol``
    (default 1e-6 of the extent of ``coords``)."""
    p = np.asarray(point, float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InputError("must be three finite numbers [m]", where=where, field="at", value=point)
    dist = np.linalg.norm(coords - p, axis=1)
    i = int(np.argmin(dist))
    if dist[i] > _tolerance(coords, tol):
        raise InputError(f"no node there; nearest is node {node_ids[i]} at "
                         f"{coords[i].tolist()} ({dist[i]:.3g} m away)",
                         where=where, field="at", value=p.tolist())
    return i


def node_at(model: FEModel, point, *, tol: float | None = None) -> int:
    """Index of the model's node at ``point`` [m] (see :func:`nearest_node`)."""
    return nearest_node(model.coords, model.node_ids, point, tol=tol, where=model.source)


def nodes_in_box(model: FEModel, lower, upper, *, tol: float | None = None) -> np.ndarray:
    """Indices of nodes inside the axis-aligned box [lower, upper] [m], at least one."""
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    t = _tolerance(model.coords, tol)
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
