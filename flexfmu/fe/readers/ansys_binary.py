"""ANSYS binary files through ansys-mapdl-reader (the optional extra ``flexfmu[ansys]``).

- ``.full``: stiffness and mass. Only the upper triangle is stored, and constrained DOFs
  appear as zeroed rows and columns (listed in the file's constraint table).
- ``.rst``: node coordinates and, for a modal analysis, frequencies and mode shapes.
- ``.cdb``: node coordinates of an archive.

The reader is native code that can abort the whole process on a truncated or corrupted
file, so it runs in a child process (:mod:`.ansys_child`), which hands the arrays back as
an ``.npz`` without pickles; a child that dies is reported as an error naming the file.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from ...errors import InputError
from ..model import FEModel
from .common import mirror_triangle, model_from_matrices


def _read_in_child(kind: str, path: Path, what: str) -> dict:
    """The arrays the child reader gives for ``kind`` (full, rst, archive) of ``path``."""
    if importlib.util.find_spec("ansys.mapdl.reader") is None:
        raise InputError("reading ANSYS binary files needs the optional extra: "
                         "pip install 'flexfmu[ansys]'", where=str(path))
    with tempfile.TemporaryDirectory(prefix="flexfmu_ansys_") as tmp:
        out = Path(tmp) / "arrays.npz"
        proc = subprocess.run([sys.executable, "-m", "flexfmu.fe.readers.ansys_child", kind,
                               str(path), str(out)], capture_output=True, text=True)
        if proc.returncode == 0:
            with np.load(out, allow_pickle=False) as data:
                return {k: data[k] for k in data.files}
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    if proc.returncode > 0 and lines:
        reason = lines[-1]
    else:
        reason = (f"the ANSYS reader died (exit status {proc.returncode}): the file is "
                  "truncated or corrupted")
    raise InputError(f"not a readable {what} ({reason})", where=str(path))


def _exists(path) -> Path:
    path = Path(path)
    if not path.is_file():
        raise InputError("file not found", where=str(path))
    return path


def read_archive_nodes(path):
    """Node numbers (N,) and coordinates (N, 3) [model units] of a .cdb archive."""
    path = _exists(path)
    data = _read_in_child("archive", path, "ANSYS archive")
    return data["node_ids"], data["coords"]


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
    data = _read_in_child("rst", path, "ANSYS result file")
    node_ids, coords, freqs = data["node_ids"], data["coords"], data["frequencies_hz"]
    shapes = data["shapes"]                               # (N, ndof, m)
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
    data = _read_in_child("full", path, "ANSYS .full file")
    dof_ref, const, numdof = data["dof_ref"], data["const"], int(data["numdof"])
    shape = tuple(data["shape"])
    k = sp.csr_matrix((data["k_data"], (data["k_row"], data["k_col"])), shape=shape)
    m = sp.csr_matrix((data["m_data"], (data["m_row"], data["m_col"])), shape=shape) \
        if data["m_data"].size else None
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
