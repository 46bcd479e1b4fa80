"""The finite element model: plain data shared by built-in meshes and imported files."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import cached_property
from typing import Mapping

import numpy as np
import scipy.sparse as sp

from ..errors import InputError

DOF_NAMES = ("ux", "uy", "uz", "rx", "ry", "rz")


@dataclass(frozen=True, eq=False)
class FEModel:
    """A linear FE model with up to six DOFs per node.

    Attributes
    ----------
    node_ids : ndarray, shape (N,)  user-facing node numbers (unique)
    coords : ndarray, shape (N, 3) [m]
    dofs : ndarray, shape (n, 2)  for each matrix row: node index (row of coords) and
        component 0..5 (ux, uy, uz, rx, ry, rz)
    stiffness, mass : csr_matrix, shape (n, n)  symmetric, SI units
    fixed : ndarray of bool, shape (n,)  DOFs held at zero by supports
    node_sets : mapping name -> ndarray of node indices
    elements : element groups of built-in models (for stress recovery); empty if imported
    name, source : labels for reports and error messages (source: the file it was read
        from; empty for built-in meshes, whose scene file names the location instead)
    """

    node_ids: np.ndarray
    coords: np.ndarray
    dofs: np.ndarray
    stiffness: sp.csr_matrix
    mass: sp.csr_matrix
    fixed: np.ndarray
    node_sets: Mapping[str, np.ndarray] = field(default_factory=dict)
    elements: tuple = ()
    name: str = "body"
    source: str = ""

    def __post_init__(self):
        validate_model(self)

    @property
    def n_dof(self) -> int:
        return self.dofs.shape[0]

    @property
    def n_nodes(self) -> int:
        return self.coords.shape[0]

    @cached_property
    def dof_table(self) -> np.ndarray:
        """ndarray (N, 6) of matrix rows per node and component, -1 where a DOF is absent."""
        table = np.full((self.n_nodes, 6), -1, dtype=np.int64)
        table[self.dofs[:, 0], self.dofs[:, 1]] = np.arange(self.n_dof)
        return table

    def element_values(self, connectivity: np.ndarray, values: np.ndarray) -> np.ndarray:
        """(E, 6 nodes, k): the columns of ``values`` (n_dof, k) at the six DOFs of each node
        of each element in ``connectivity`` (E, nodes), node by node; zero at absent DOFs."""
        conn = np.asarray(connectivity)
        rows = self.dof_table[conn].reshape(conn.shape[0], -1)
        return np.where((rows >= 0)[:, :, None], values[np.maximum(rows, 0)], 0.0)

    @property
    def free(self) -> np.ndarray:
        """Indices of the DOFs not fixed by supports."""
        return np.flatnonzero(~self.fixed)

    def node_index(self, node_id: int) -> int:
        """Row of ``coords`` for a user-facing node number."""
        hits = np.flatnonzero(self.node_ids == node_id)
        if hits.size == 0:
            raise InputError("no such node in the model", where=self.source, field="node",
                             value=node_id)
        return int(hits[0])

    def node_set(self, name: str) -> np.ndarray:
        """Node indices of a named set."""
        try:
            return self.node_sets[name]
        except KeyError:
            raise InputError(f"unknown node set; the model has {sorted(self.node_sets)}",
                             where=self.source, field="node set", value=name) from None

    def dofs_of(self, nodes: np.ndarray, components=range(6)) -> np.ndarray:
        """Matrix rows of the given nodes and components that exist in the model."""
        rows = self.dof_table[np.ix_(np.atleast_1d(nodes), list(components))].ravel()
        return rows[rows >= 0]

    def with_fixed(self, fixed: np.ndarray) -> "FEModel":
        return dataclasses.replace(self, fixed=np.asarray(fixed, bool))


def _check_matrix(mat, label: str, n: int, where: str):
    if mat.shape != (n, n):
        raise InputError(f"{label} matrix has shape {mat.shape}, expected ({n}, {n}) from the DOF list",
                         where=where, field=label, value=mat.shape)
    if not np.all(np.isfinite(mat.data)):
        bad = np.flatnonzero(~np.isfinite(mat.data))[0]
        row = np.searchsorted(mat.indptr, bad, side="right") - 1
        raise InputError(f"{label} matrix has a non-finite entry in row {row}",
                         where=where, field=label, value=float(mat.data[bad]))
    asym = abs(mat - mat.T).tocoo()
    scale = abs(mat).max() if mat.nnz else 0.0
    if asym.nnz and asym.data.max() > 1e-9 * scale:
        k = int(np.argmax(asym.data))
        raise InputError(f"{label} matrix is not symmetric (|A - A^T| = {asym.data[k]:.3g} at "
                         f"row {asym.row[k]}, column {asym.col[k]}; largest entry {scale:.3g})",
                         where=where, field=label, value=float(asym.data[k]))


def validate_model(model: FEModel) -> None:
    """Check sizes, finiteness, symmetry and the sign of the mass; raise InputError."""
    where = model.source
    object.__setattr__(model, "node_ids", np.asarray(model.node_ids, dtype=np.int64))
    object.__setattr__(model, "coords", np.asarray(model.coords, dtype=float))
    object.__setattr__(model, "dofs", np.asarray(model.dofs, dtype=np.int64))
    object.__setattr__(model, "fixed", np.asarray(model.fixed, dtype=bool))
    object.__setattr__(model, "stiffness", sp.csr_matrix(model.stiffness))
    object.__setattr__(model, "mass", sp.csr_matrix(model.mass))
    N = model.node_ids.size
    if model.coords.shape != (N, 3):
        raise InputError(f"coordinates have shape {model.coords.shape}, expected ({N}, 3)",
                         where=where, field="coords", value=model.coords.shape)
    if not np.all(np.isfinite(model.coords)):
        bad = int(np.flatnonzero(~np.isfinite(model.coords).all(axis=1))[0])
        raise InputError("node coordinate is not finite", where=where,
                         field=f"node {model.node_ids[bad]}", value=model.coords[bad].tolist())
    if np.unique(model.node_ids).size != N:
        raise InputError("node numbers are not unique", where=where, field="node_ids",
                         value=int(model.node_ids.size - np.unique(model.node_ids).size))
    d = model.dofs
    if d.ndim != 2 or d.shape[1] != 2 or np.any(d[:, 0] < 0) or np.any(d[:, 0] >= N) \
            or np.any(d[:, 1] < 0) or np.any(d[:, 1] > 5):
        raise InputError("DOF list must be (n, 2) rows of node index and component 0..5",
                         where=where, field="dofs", value=d.shape)
    if np.unique(d, axis=0).shape[0] != d.shape[0]:
        raise InputError("a DOF appears twice in the DOF list", where=where, field="dofs",
                         value=d.shape[0])
    n = d.shape[0]
    if model.fixed.shape != (n,):
        raise InputError(f"fixed mask has shape {model.fixed.shape}, expected ({n},)",
                         where=where, field="fixed", value=model.fixed.shape)
    _check_matrix(model.stiffness, "stiffness", n, where)
    _check_matrix(model.mass, "mass", n, where)
    diag = model.mass.diagonal()
    if np.any(diag < 0):
        row = int(np.argmin(diag))
        node, comp = d[row]
        raise InputError("mass matrix is indefinite: negative diagonal entry",
                         where=where, field=f"mass at node {model.node_ids[node]} {DOF_NAMES[comp]}",
                         value=float(diag[row]))
    for name, nodes in model.node_sets.items():
        nodes = np.asarray(nodes)
        if nodes.size and (nodes.min() < 0 or nodes.max() >= N):
            raise InputError("node set refers to nodes outside the model", where=where,
                             field=f"node set {name!r}", value=nodes.tolist()[:10])


MAX_ENTRIES = 5 * 10**7    # element-matrix entries assembled: about 100 bytes each to build


def assemble(coords: np.ndarray, groups, n_nodes: int):
    """Sparse global stiffness and mass of element groups, 6 DOFs per node.

    Each group gives its node ``connectivity`` (E, nn) and ``element_matrices(coords)``
    (two stacks of shape (E, 6 nn, 6 nn)) in global axes. A mesh too big to assemble is
    refused before anything is allocated.
    """
    elements = sum(len(g.connectivity) for g in groups)
    entries = sum(len(g.connectivity) * (6 * np.shape(g.connectivity)[1]) ** 2 for g in groups)
    if entries > MAX_ENTRIES:
        raise InputError(f"the element matrices would hold {entries:.3g} entries (about "
                         f"{entries * 100 / 2**30:.0f} GiB to assemble), more than the "
                         f"{MAX_ENTRIES:.0e} flexfmu assembles: use fewer elements",
                         field="elements", value=elements)
    rows, cols, kv, mv = [], [], [], []
    for g in groups:
        ke, me = g.element_matrices(coords)
        conn = np.asarray(g.connectivity)
        edofs = (6 * conn[:, :, None] + np.arange(6)).reshape(conn.shape[0], -1)
        ne = edofs.shape[1]
        rows.append(np.repeat(edofs, ne, axis=1).ravel())
        cols.append(np.tile(edofs, (1, ne)).ravel())
        kv.append(ke.ravel())
        mv.append(me.ravel())
    n = 6 * n_nodes
    r, c = np.concatenate(rows), np.concatenate(cols)
    K = sp.coo_matrix((np.concatenate(kv), (r, c)), shape=(n, n)).tocsr()
    M = sp.coo_matrix((np.concatenate(mv), (r, c)), shape=(n, n)).tocsr()
    # symmetrise round-off of the element transformations
    return (K + K.T) * 0.5, (M + M.T) * 0.5


def build_model(coords, groups, *, node_sets=None, node_ids=None, name="body") -> FEModel:
    """Assemble element groups on nodes ``coords`` (N, 3) into an FEModel, 6 DOFs per node."""
    coords = np.asarray(coords, float)
    N = coords.shape[0]
    K, M = assemble(coords, groups, N)
    dofs = np.stack([np.repeat(np.arange(N), 6), np.tile(np.arange(6), N)], axis=1)
    ids = np.arange(1, N + 1) if node_ids is None else np.asarray(node_ids)
    return FEModel(node_ids=ids, coords=coords, dofs=dofs, stiffness=K, mass=M,
                   fixed=np.zeros(6 * N, bool), node_sets=dict(node_sets or {}),
                   elements=tuple(groups), name=name)
