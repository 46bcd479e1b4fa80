"""ANSYS binary files through ansys-mapdl-reader (the optional extra ``flexfmu[ansys]``).

- ``.full``: stiffness and mass. Only the upper triangle is stored, and constrained DOFs
  appear as zeroed rows and columns (listed in the file's constraint table).
- ``.rst``: node coordinates and, for a modal analysis, frequencies and mode shapes.
- ``.cdb``: node coordinates of an archive; its SOLID186 elements and their materials, which
  give an imported solid body its geometric stiffness (:func:`with_solid_elements`).

The reader is native code that can abort the whole process on a truncated or corrupted
file, so it runs in a child process (:mod:`.ansys_child`), which hands the arrays back as
an ``.npz`` without pickles; a child that dies is reported as an error naming the file.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from ...errors import InputError
from ..model import FEModel
from ..solid import SolidGroup, assembled_stiffness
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


SOLID186 = 186
HEADER = 10                 # the fields of an archive element before its node numbers
MATCH = 1e-8                # the elements' stiffness against the file's, of its largest entry


def _materials(path: Path) -> dict:
    """{material number: {label: value}} from the archive's MPDATA lines (ANSYS Command
    Reference, MPDATA: R5.0, count, label, material, start location, values)."""
    out = {}
    for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
        if not line.upper().startswith("MPDATA"):
            continue
        fields = [f.strip() for f in line.split(",")]
        try:
            count, label, mat = int(fields[2]), fields[3].upper(), int(fields[4])
            value = float(fields[6])
        except (IndexError, ValueError):
            raise InputError("malformed MPDATA line", where=f"{path}:{number}", value=line)
        if count != 1:
            raise InputError("temperature-dependent material data are not supported",
                             where=f"{path}:{number}", field=f"{label} of material {mat}",
                             value=count)
        out.setdefault(mat, {})[label] = value
    return out


def _isotropic(path: Path, mat: int, props: dict) -> tuple[float, float]:
    """(E, nu) of material ``mat``; an error names what is missing or anisotropic."""
    E = props.get("EX")
    nu = props.get("PRXY", props.get("NUXY"))
    if E is None or nu is None:
        raise InputError("the material needs EX and PRXY (or NUXY)", where=str(path),
                         field=f"material {mat}", value=sorted(props))
    for label in ("EY", "EZ"):
        if label in props and props[label] != E:
            raise InputError("only isotropic materials are supported", where=str(path),
                             field=f"{label} of material {mat}", value=props[label])
    return E, nu


def read_archive_solids(path) -> list:
    """The SOLID186 hexahedra of a .cdb archive, one (node numbers (E, 20), E, nu) per
    material; any other element, or a degenerate (wedge, pyramid, tetrahedron) form, is an
    error naming it."""
    path = _exists(path)
    materials = _materials(path)
    data = _read_in_child("archive", path, "ANSYS archive")
    elements, types = data["elements"], dict(map(tuple, data["element_types"]))
    if elements.shape[0] == 0:
        raise InputError("the archive holds no elements", where=str(path))
    groups = {}
    for row in elements:
        number, kind = int(row[8]), types.get(int(row[1]))
        nodes = row[HEADER:HEADER + 20]
        if kind != SOLID186:
            raise InputError("only SOLID186 elements carry a geometric stiffness here",
                             where=str(path), field=f"element {number}",
                             value=f"element type {kind}")
        if nodes.size != 20 or np.any(nodes <= 0) or np.unique(nodes).size != 20:
            raise InputError("degenerate SOLID186 (wedge, pyramid or tetrahedron) is not "
                             "supported", where=str(path), field=f"element {number}",
                             value=nodes.tolist())
        groups.setdefault(int(row[0]), []).append(nodes)
    out = []
    for mat, rows in sorted(groups.items()):
        if mat not in materials:
            raise InputError("no MPDATA for the material of its elements", where=str(path),
                             field=f"material {mat}", value=None)
        out.append((np.array(rows), *_isotropic(path, mat, materials[mat])))
    return out


def with_solid_elements(model: FEModel, path) -> FEModel:
    """``model`` with the SOLID186 elements of archive ``path`` as its element groups, once
    their stiffness is checked to be the model's (on its free DOFs, to MATCH of its
    largest entry): so the geometric stiffness they give belongs to the same model."""
    path = _exists(path)
    index = {int(n): i for i, n in enumerate(model.node_ids)}
    groups = []
    for node_numbers, E, nu in read_archive_solids(path):
        missing = [int(n) for n in np.unique(node_numbers) if int(n) not in index]
        if missing:
            raise InputError("elements use nodes that the model does not have",
                             where=str(path), field="nodes", value=missing[:10])
        conn = np.vectorize(index.__getitem__, otypes=[np.int64])(node_numbers)
        groups.append(SolidGroup(conn, E, nu))
    K = sum(assembled_stiffness(g, model.coords, model.dof_table[:, :3], model.n_dof)
            for g in groups)
    free = model.free
    reference = abs(model.stiffness[free][:, free]).max()
    difference = abs((K - model.stiffness)[free][:, free]).max() / reference
    if not difference <= MATCH:
        raise InputError(f"its elements and materials do not give the stiffness of "
                         f"{model.source or 'the model'}: another model, material or element "
                         "option (SOLID186 with reduced integration, KEYOPT(2) = 0, is read)",
                         where=str(path), field="largest difference of the stiffness, of its "
                         "largest entry", value=float(f"{difference:.3g}"))
    return replace(model, elements=tuple(groups))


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
