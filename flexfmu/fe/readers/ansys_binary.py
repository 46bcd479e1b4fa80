"""ANSYS binary files through ansys-mapdl-reader (the optional extra ``flexfmu[ansys]``).

- ``.full``: stiffness and mass. Only the upper triangle is stored, and constrained DOFs
  appear as zeroed rows and columns (listed in the file's constraint table).
- ``.rst``: node coordinates and, for a modal analysis, frequencies and mode shapes.
- ``.cdb``: node coordinates of an archive.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import InputError
from ..model import FEModel
from .common import mirror_triangle, model_from_matrices


def _reader(path):
    try:
        from ansys.mapdl import reader
    except ImportError:
        raise InputError("reading ANSYS binary files needs the optional extra: "
                         "pip install 'flexfmu[ansys]'", where=str(path)) from None
    return reader


def _exists(path) -> Path:
    path = Path(path)
    if not path.is_file():
        raise InputError("file not found", where=str(path))
    return path


def read_archive_nodes(path):
    """Node numbers (N,) and coordinates (N, 3) [model units] of a .cdb archive."""
    path = _exists(path)
    try:
        archive = _reader(path).Archive(str(path))
    except Exception as exc:              # the reader raises bare exceptions on bad files
        raise InputError(f"not a readable ANSYS archive ({exc})", where=str(path)) from None
    return np.asarray(archive.nnum), np.asarray(archive.nodes, float)[:, :3]


@dataclass(frozen=True)
class ModalResult:
    """Modal solution of an ANSYS .rst: node numbers (N,), coordinates (N, 3),
    frequencies (m,) [Hz], translations (N, 3, m) and, if present, rotations (N, 3, m)."""

    node_ids: np.ndarray
    coords: np.ndarray
    frequencies_hz: np.ndarray
    translations: np.ndarray
    rotations: np.ndarray | None


def read_rst_modes(path) -> ModalResult:
    """Mode shapes, frequencies and node coordinates of a modal .rst result."""
    path = _exists(path)
    try:
        rst = _reader(path).read_binary(str(path))
        node_ids = np.asarray(rst.mesh.nnum)
        coords = np.asarray(rst.mesh.nodes, float)[:, :3]
        sets = []
        for i in range(rst.nsets):
            nn, d = rst.nodal_solution(i)
            if not np.array_equal(nn, node_ids):
                order = {int(n): k for k, n in enumerate(nn)}
                d = d[[order[int(n)] for n in node_ids]]
            sets.append(np.asarray(d, float))
        freqs = np.asarray(rst.time_values, float)
    except InputError:
        raise
    except Exception as exc:
        raise InputError(f"not a readable ANSYS result file ({exc})", where=str(path)) from None
    shapes = np.stack(sets, axis=2)                       # (N, ndof, m)
    if not np.all(np.isfinite(shapes)):
        raise InputError("mode shapes contain NaN or infinite values", where=str(path),
                         field="nodal solution", value=None)
    rotations = shapes[:, 3:6] if shapes.shape[1] >= 6 else None
    return ModalResult(node_ids, coords, freqs, shapes[:, :3], rotations)


def _node_coordinates(path: Path, nodes):
    """Coordinates from ``nodes`` (.rst, .cdb or NLIST text), else a sibling file of the
    same stem (.rst, then .cdb)."""
    if nodes is None:
        for suffix in (".rst", ".cdb"):
            if path.with_suffix(suffix).is_file():
                nodes = path.with_suffix(suffix)
                break
        else:
            raise InputError("a .full file holds no node coordinates: give a node file "
                             "(.rst, .cdb or NLIST text) or place one of the same name beside it",
                             where=str(path))
    nodes = _exists(nodes)
    if nodes.suffix.lower() == ".rst":
        res = read_rst_modes(nodes)
        return res.node_ids, res.coords
    if nodes.suffix.lower() in (".cdb", ".dat"):
        return read_archive_nodes(nodes)
    from .ansys_text import read_nlist
    return read_nlist(nodes)


def read_full(path, *, nodes=None, name: str | None = None) -> FEModel:
    """FE model (K, M, constraints) of an ANSYS .full file, coordinates from ``nodes``."""
    path = _exists(path)
    try:
        full = _reader(path).read_binary(str(path))
        dof_ref, k, m = full.load_km(as_sparse=True, sort=True)
        const = np.asarray(full.const)
        numdof = int(full._header["numdof"])
    except InputError:
        raise
    except Exception as exc:
        raise InputError(f"not a readable ANSYS .full file ({exc})", where=str(path)) from None
    if numdof not in (3, 6) or dof_ref[:, 1].max() >= numdof:
        raise InputError("only structural models with UX, UY, UZ (and ROTX, ROTY, ROTZ) "
                         "are supported", where=str(path), field="DOFs per node", value=numdof)
    if m is None or m.nnz == 0:
        raise InputError("the file holds no mass matrix (write it from a modal analysis)",
                         where=str(path), field="mass", value=None)
    node_ids, coords = _node_coordinates(path, nodes)
    return model_from_matrices(mirror_triangle(k), mirror_triangle(m), dof_ref[:, 0],
                               dof_ref[:, 1], node_ids, coords, source=str(path),
                               fixed_pairs=[tuple(c) for c in const], name=name)
