"""Mesh generators for the built-in elements: a straight beam and a rectangular plate."""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .beam import BeamGroup
from .material import Material
from .model import FEModel, build_model
from .section import BeamSection
from .shell import ShellGroup


def _count(value, field: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InputError("must be a whole number >= 1", field=field, value=value)
    return int(value)


def _point(value, field: str) -> np.ndarray:
    p = np.asarray(value, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InputError("must be three finite numbers [m]", field=field, value=value)
    return p


def straight_beam(start, end, n_elements: int, section: BeamSection, material: Material, *,
                  orientation=(0.0, 1.0, 0.0), rotary_inertia: bool = True,
                  lumped: bool = False, name: str = "beam") -> FEModel:
    """Beam from ``start`` to ``end`` [m] in ``n_elements`` equal elements.

    ``orientation`` is a vector in the local x-y plane: section property ``iz`` then
    governs bending towards it. Node sets: ``start``, ``end``, ``all``.
    """
    n = _count(n_elements, "elements")
    p0, p1 = _point(start, "start"), _point(end, "end")
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    coords = p0 + t * (p1 - p0)
    conn = np.stack([np.arange(n), np.arange(1, n + 1)], axis=1)
    group = BeamGroup(conn, section, material, _point(orientation, "orientation"),
                      rotary_inertia=rotary_inertia, lumped=lumped)
    sets = {"start": np.array([0]), "end": np.array([n]), "all": np.arange(n + 1)}
    return build_model(coords, [group], node_sets=sets, name=name)


def rectangular_plate(origin, size, divisions, thickness: float, material: Material, *,
                      lumped: bool = False, name: str = "plate") -> FEModel:
    """Flat plate parallel to X-Y: corner ``origin`` [m], ``size`` = (a, b) [m] along
    X and Y, ``divisions`` = (nx, ny) shell elements.

    Node sets: ``all``, ``boundary``, ``corners`` and the edges ``x0``, ``x1``, ``y0``, ``y1``.
    """
    o = _point(origin, "origin")
    if len(size) != 2:
        raise InputError("must be two lengths [m]", field="size", value=size)
    a, b = (float(s) for s in size)
    if not (a > 0 and b > 0):
        raise InputError("lengths must be > 0", field="size", value=size)
    if len(divisions) != 2:
        raise InputError("must be two element counts", field="elements", value=divisions)
    nx, ny = (_count(d, "elements") for d in divisions)
    x, y = np.meshgrid(np.linspace(0, a, nx + 1), np.linspace(0, b, ny + 1), indexing="ij")
    coords = o + np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    idx = np.arange(x.size).reshape(nx + 1, ny + 1)
    conn = np.stack([idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(),
                     idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()], axis=1)
    group = ShellGroup(conn, float(thickness), material, lumped=lumped)
    edges = {"x0": idx[0, :], "x1": idx[-1, :], "y0": idx[:, 0], "y1": idx[:, -1]}
    sets = {"all": idx.ravel(), "boundary": np.unique(np.concatenate(list(edges.values()))),
            "corners": idx[[0, -1, -1, 0], [0, 0, -1, -1]], **edges}
    return build_model(coords, [group], node_sets=sets, name=name)
