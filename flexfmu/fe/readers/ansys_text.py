"""ANSYS text exports: Harwell-Boeing (HBMAT), Matrix Market (*SMAT / *EXPORT), the DOF
``.mapping`` file that both come with, and node coordinates from an NLIST listing."""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np
import scipy.io

from ...errors import InputError
from ..model import FEModel
from .common import ANSYS_DOF_LABELS, is_triangular, mirror_triangle, model_from_matrices

_INT = re.compile(r"^[+-]?\d+$")


def _lines(path):
    path = Path(path)
    try:
        return path.read_text(errors="strict").splitlines()
    except FileNotFoundError:
        raise InputError("file not found", where=str(path)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read as text ({exc})", where=str(path)) from None


def read_mapping(path):
    """Equation -> (node number, component) from an ANSYS ``.mapping`` file.

    Data lines are ``<equation> <node> <label>`` with labels UX, UY, UZ, ROTX, ROTY, ROTZ;
    header lines are skipped. Returns arrays ``nodes`` (n,) and ``components`` (n,)
    ordered by equation number (1..n, each exactly once).
    """
    eqs, nodes, comps = [], [], []
    for no, line in enumerate(_lines(path), start=1):
        tok = line.split()
        if not tok or not _INT.match(tok[0]):
            continue
        if len(tok) < 3 or not _INT.match(tok[1]):
            raise InputError("expected '<equation> <node> <DOF label>'", where=f"{path}:{no}",
                             field="line", value=line.strip())
        label = tok[2].upper()
        if label not in ANSYS_DOF_LABELS:
            raise InputError(f"unsupported DOF label; supported: {list(ANSYS_DOF_LABELS)}",
                             where=f"{path}:{no}", field="DOF", value=tok[2])
        eqs.append(int(tok[0]))
        nodes.append(int(tok[1]))
        comps.append(ANSYS_DOF_LABELS[label])
    if not eqs:
        raise InputError("no DOF lines found", where=str(path))
    eqs = np.array(eqs)
    if sorted(eqs.tolist()) != list(range(1, eqs.size + 1)):
        raise InputError("equation numbers must be 1..n, each once", where=str(path),
                         field="equations", value=[int(eqs.min()), int(eqs.max()), int(eqs.size)])
    order = np.argsort(eqs)
    return np.array(nodes)[order], np.array(comps)[order]


def read_nlist(path):
    """Node numbers (N,) and coordinates (N, 3) from an NLIST listing.

    Lines starting with an integer are nodes: ``NODE X Y Z`` (further columns, such as
    the rotation angles, are ignored); titles and page headers are skipped.
    """
    ids, xyz = [], []
    for no, line in enumerate(_lines(path), start=1):
        tok = line.split()
        if not tok or not _INT.match(tok[0]):
            continue
        try:
            p = [float(t) for t in tok[1:4]]
        except ValueError:
            p = []
        if len(p) != 3 or not np.all(np.isfinite(p)):
            raise InputError("expected 'NODE X Y Z' with finite coordinates",
                             where=f"{path}:{no}", field="line", value=line.strip())
        ids.append(int(tok[0]))
        xyz.append(p)
    if not ids:
        raise InputError("no node lines found", where=str(path))
    ids = np.array(ids)
    unique, counts = np.unique(ids, return_counts=True)
    if np.any(counts > 1):
        raise InputError("node listed twice", where=str(path), field="node",
                         value=int(unique[counts > 1][0]))
    return ids, np.array(xyz)


def _read_hb(path):
    """Harwell-Boeing matrix; a symmetric (RSA) file stores one triangle, mirrored here.

    scipy reads the unsymmetric type only, so a symmetric file is relabelled for it."""
    lines = _lines(path)
    if len(lines) < 4:
        raise InputError("too short for a Harwell-Boeing header", where=str(path))
    mxtype = lines[2][:3].upper()
    if mxtype not in ("RSA", "RUA"):
        raise InputError("only real assembled matrices (RSA, RUA) are supported",
                         where=str(path), field="matrix type", value=lines[2][:3])
    lines[2] = "RUA" + lines[2][3:]
    try:
        A = scipy.io.hb_read(io.StringIO("\n".join(lines) + "\n"))
    except Exception as exc:
        raise InputError(f"malformed Harwell-Boeing file ({exc})", where=str(path)) from None
    return mirror_triangle(A) if mxtype == "RSA" else A


def _read_mm(path):
    try:
        A = scipy.io.mmread(str(path))
    except FileNotFoundError:
        raise InputError("file not found", where=str(path)) from None
    except Exception as exc:
        raise InputError(f"malformed Matrix Market file ({exc})", where=str(path)) from None
    A = scipy.sparse.csr_matrix(A)
    # a 'general' file holding one triangle only (as *EXPORT may write) is mirrored
    if is_triangular(A) and (A - A.T).nnz:
        A = mirror_triangle(A)
    return A


LARGEST_ENTRY = 1e150    # beyond it a product of two entries overflows double precision


def _check_entries(A, label: str, path) -> None:
    """Finite entries of a plausible size and a symmetric matrix, named with its own file."""
    values = A.data
    if not np.all(np.isfinite(values)):
        raise InputError("holds non-finite entries", where=str(path), field=label, value=None)
    if values.size and np.abs(values).max() > LARGEST_ENTRY:
        raise InputError(f"holds an entry of magnitude {np.abs(values).max():.3g}, beyond "
                         f"{LARGEST_ENTRY:g} (products of such entries overflow)",
                         where=str(path), field=label, value=None)
    asym = abs(A - A.T).max() if A.nnz else 0.0
    if asym > 1e-9 * max(abs(A).max(), 1e-300):
        raise InputError(f"is not symmetric (largest |A - A^T| = {asym:.3g})", where=str(path),
                         field=label, value=None)


def _from_exports(read, stiffness, mass, mapping, nodes, name) -> FEModel:
    K, M = read(stiffness), read(mass)
    dof_nodes, dof_comps = read_mapping(mapping)
    for label, A, path in (("stiffness", K, stiffness), ("mass", M, mass)):
        if A.shape != (dof_nodes.size, dof_nodes.size):
            raise InputError(f"{label} matrix is {A.shape[0]}x{A.shape[1]} but the mapping "
                             f"lists {dof_nodes.size} equations", where=str(path),
                             field=label, value=A.shape)
        _check_entries(A, label, path)
    node_ids, coords = read_nlist(nodes)
    return model_from_matrices(K, M, dof_nodes, dof_comps, node_ids, coords,
                               source=str(stiffness), name=name)


def read_harwell_boeing(stiffness, mass, mapping, nodes, *, name=None) -> FEModel:
    """FE model from HBMAT exports of K and M, their .mapping file and an NLIST listing."""
    return _from_exports(_read_hb, stiffness, mass, mapping, nodes, name)


def read_matrix_market(stiffness, mass, mapping, nodes, *, name=None) -> FEModel:
    """FE model from Matrix Market exports of K and M, a .mapping file and an NLIST listing."""
    return _from_exports(_read_mm, stiffness, mass, mapping, nodes, name)
