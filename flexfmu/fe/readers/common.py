"""Turning matrices, a DOF map and node coordinates into an FEModel."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import scipy.sparse as sp

from ...errors import InputError
from ..model import FEModel

ANSYS_DOF_LABELS = {"UX": 0, "UY": 1, "UZ": 2, "ROTX": 3, "ROTY": 4, "ROTZ": 5}


def model_from_matrices(K, M, dof_nodes, dof_comps, node_ids, coords, *, source: str,
                        fixed_pairs=(), name: str | None = None) -> FEModel:
    """FEModel from matrices whose row i belongs to node number ``dof_nodes[i]``,
    component ``dof_comps[i]``. ``fixed_pairs``: (node number, component) held at zero.

    Rows whose stiffness and mass diagonals are both zero are taken as constrained:
    that is how ANSYS stores constrained DOFs in .full files and their exports.
    """
    node_ids = np.asarray(node_ids, dtype=np.int64)
    index = {int(n): i for i, n in enumerate(node_ids)}
    missing = sorted({int(n) for n in dof_nodes} - set(index))
    if missing:
        raise InputError(f"the matrices use {len(missing)} node(s) that have no coordinates",
                         where=source, field="node", value=missing[:10])
    dofs = np.stack([[index[int(n)] for n in dof_nodes], np.asarray(dof_comps)], axis=1)
    K, M = sp.csr_matrix(K), sp.csr_matrix(M)
    fixed = (K.diagonal() == 0) & (M.diagonal() == 0)
    row_of = {(int(n), int(c)): i for i, (n, c) in enumerate(zip(dof_nodes, dof_comps))}
    for n, c in fixed_pairs:
        if (int(n), int(c)) in row_of:
            fixed[row_of[int(n), int(c)]] = True
    return FEModel(node_ids=node_ids, coords=np.asarray(coords, float), dofs=dofs,
                   stiffness=K, mass=M, fixed=fixed, node_sets={"all": np.arange(node_ids.size)},
                   name=name or Path(source).stem, source=source)


def mirror_triangle(T) -> sp.csr_matrix:
    """Full symmetric matrix from one stored triangle (upper or lower)."""
    T = sp.csr_matrix(T)
    return (T + T.T - sp.diags(T.diagonal())).tocsr()


def is_triangular(T) -> bool:
    T = sp.coo_matrix(T)
    return bool(np.all(T.row <= T.col) or np.all(T.row >= T.col))
