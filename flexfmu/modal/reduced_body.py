"""The reduced flexible body: what the multibody solver needs, computed once.

Stored as ``.npz`` without pickles: plain numeric and string arrays, a format version and
the hash of the FE input and reduction settings it came from.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import zipfile
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..fe.model import FEModel
from ..fe.selection import fix
from .craig_bampton import craig_bampton
from .damping import Damping
from .invariants import Invariants, inertia_invariants
from .stiffening import Stiffening, stiffening_terms

FORMAT_VERSION = 5


@dataclass(frozen=True)
class Reduction:
    """How to reduce an FE model.

    Attributes
    ----------
    interface : node indices of the Craig-Bampton interface (empty: free-interface modes)
    n_modes : number of (fixed-interface) normal modes kept, or None
    max_frequency_hz : cut-off frequency of those modes [Hz], or None
    damping : modal damping
    frame : an interface node index the body's reference frame is attached to (its DOFs
        are held for the reduction, so that every mode vanishes there: attached axes, or
        clamped reference conditions), or None for modes with their rigid-body content
        removed (a frame that follows the body's mean motion, close to mean axes)
    """

    interface: tuple = ()
    n_modes: int | None = 10
    max_frequency_hz: float | None = None
    damping: Damping = field(default_factory=Damping)
    frame: int | None = None

    def key(self) -> dict:
        return {"interface": [int(i) for i in self.interface], "n_modes": self.n_modes,
                "max_frequency_hz": self.max_frequency_hz, "damping": asdict(self.damping),
                "frame": self.frame}


@dataclass(frozen=True, eq=False)
class NodeMass:
    """A point mass lumped at a node that moves with it to second order, its foreshortening
    included: at p(q) = x + Phi q + u2(q), u2_i = -q^T H_i q / 2, in body axes, with
    dp/dq = Phi - (H q) (Schwertassek & Wallrapp, sec. 6.4: phi of order 1). The body's
    invariants hold its linear kinematics, p0 = x + Phi q; the body adds the difference.

    mass [kg]; point x (3,) [m]; phi (3, m) [m]; H (3, m, m) [1/m]
    """

    mass: float
    point: np.ndarray
    phi: np.ndarray
    H: np.ndarray

    def position(self, q: np.ndarray) -> np.ndarray:
        """p(q) (3,) [m], body axes."""
        return self.point + self.phi @ q - 0.5 * np.einsum("ikl,k,l->i", self.H, q, q)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """dp/dq (3, m)."""
        return self.phi - self.H @ q


@dataclass(frozen=True, eq=False)
class ReducedBody:
    """A flexible body reduced to m M-orthonormal modes (modal mass = identity).

    Attributes
    ----------
    name, source_hash : label and the hash of the FE data and Reduction it came from
    node_ids : (N,) node numbers; coords : (N, 3) [m] undeformed, body axes
    interface_nodes : (k,) node indices of the interface
    frequencies_hz : (m,) natural frequencies of the orthonormal basis [Hz]
    stiffness : (m,) diagonal modal stiffness omega^2 [1/s^2]
    damping : (m, m) modal damping matrix [1/s]
    modes_t, modes_r : (N, 3, m) translation [m] and rotation [rad] of each node per unit q
    has_rotation : (N,) whether a node carries rotational DOFs
    supported : the FE model had supports (a structure fixed to ground)
    invariants : Invariants
    stress : dict name -> array, modal stress shapes per element group (see the groups)
    stiffening : the first-order geometric stiffening terms (:mod:`.stiffening`), or None
    node_masses : point masses lumped with their nodes' foreshortening (:class:`NodeMass`;
        with stiffening)
    """

    name: str
    source_hash: str
    node_ids: np.ndarray
    coords: np.ndarray
    interface_nodes: np.ndarray
    frequencies_hz: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    modes_t: np.ndarray
    modes_r: np.ndarray
    has_rotation: np.ndarray
    supported: bool
    invariants: Invariants
    stress: dict
    stiffening: Stiffening | None = None
    node_masses: tuple = ()

    @property
    def n_modes(self) -> int:
        return self.stiffness.size

    def save(self, path) -> Path:
        """Write to ``path`` (.npz) atomically."""
        path = Path(path)
        arrays = {
            "format_version": np.array(FORMAT_VERSION), "name": np.array(self.name),
            "source_hash": np.array(self.source_hash), "node_ids": self.node_ids,
            "coords": self.coords, "interface_nodes": self.interface_nodes,
            "frequencies_hz": self.frequencies_hz, "stiffness": self.stiffness,
            "damping": self.damping, "modes_t": self.modes_t, "modes_r": self.modes_r,
            "has_rotation": self.has_rotation, "supported": np.array(self.supported),
            **self.invariants.as_arrays("inv_"),
            **{"stress_" + k: v for k, v in self.stress.items()},
        }
        if self.stiffening is not None:
            arrays.update(stiffening_inertial=self.stiffening.inertial,
                          stiffening_nodal=self.stiffening.nodal,
                          stiffening_nodes=self.stiffening.nodes)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz")
        os.close(fd)
        np.savez(tmp, **arrays)
        os.replace(tmp, path)
        return path

    @classmethod
    def load(cls, path) -> "ReducedBody":
        """Read a file written by :meth:`save`; checks the format version and shapes."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                d = {k: data[k] for k in data.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            raise InputError(f"cannot read reduced body ({type(exc).__name__}: {exc})",
                             where=str(path)) from None
        version = int(d.get("format_version", -1))
        if version != FORMAT_VERSION:
            raise InputError(f"unsupported format version (this flexfmu reads {FORMAT_VERSION})",
                             where=str(path), field="format_version", value=version)
        try:
            body = cls(
                name=str(d["name"]), source_hash=str(d["source_hash"]), node_ids=d["node_ids"],
                coords=d["coords"], interface_nodes=d["interface_nodes"],
                frequencies_hz=d["frequencies_hz"], stiffness=d["stiffness"],
                damping=d["damping"], modes_t=d["modes_t"], modes_r=d["modes_r"],
                has_rotation=d["has_rotation"], supported=bool(d["supported"]),
                invariants=Invariants.from_arrays(d, "inv_"),
                stress={k[7:]: v for k, v in d.items() if k.startswith("stress_")},
                stiffening=Stiffening(d["stiffening_inertial"], d["stiffening_nodal"],
                                      d["stiffening_nodes"])
                if "stiffening_inertial" in d else None)
        except KeyError as exc:
            raise InputError("reduced body file lacks a field", where=str(path),
                             field=str(exc), value=None) from None
        m, N = body.stiffness.size, body.node_ids.size
        for name, shape in (("modes_t", (N, 3, m)), ("modes_r", (N, 3, m)), ("coords", (N, 3)),
                            ("damping", (m, m)), ("frequencies_hz", (m,))):
            if getattr(body, name).shape != shape:
                raise InputError(f"has shape {getattr(body, name).shape}, expected {shape}",
                                 where=str(path), field=name, value=None)
        st = body.stiffening
        if st is not None and (st.inertial.shape != (12, m, m) or
                               st.nodal.shape != (st.nodes.size, 3, m, m)):
            raise InputError("stiffening terms of the wrong shape", where=str(path),
                             field="stiffening_inertial", value=list(st.inertial.shape))
        return body


def source_hash(model: FEModel, reduction: Reduction) -> str:
    """SHA-256 of the FE data (nodes, DOFs, supports, K, M, element groups) and the
    reduction settings."""
    h = hashlib.sha256()
    h.update(f"flexfmu reduced body v{FORMAT_VERSION}".encode())
    for arr in (model.node_ids, model.coords, model.dofs, model.fixed):
        h.update(np.ascontiguousarray(arr).tobytes())
    for mat in (model.stiffness, model.mass):
        mat = mat.tocsr()
        mat.sort_indices()
        for arr in (mat.indptr, mat.indices, mat.data):
            h.update(np.ascontiguousarray(arr).tobytes())
    for group in model.elements:   # the element data behind the stresses and stiffening
        h.update(group.kind.encode())
        for f in fields(group):
            value = getattr(group, f.name)
            h.update(np.ascontiguousarray(value).tobytes() if isinstance(value, np.ndarray)
                     else repr(value).encode())
    h.update(json.dumps(reduction.key(), sort_keys=True).encode())
    return h.hexdigest()


def node_vectors(model: FEModel, shapes: np.ndarray, components: slice) -> np.ndarray:
    """(N, 3, m): the DOFs ``components`` (translations 0:3 or rotations 3:6) of each node in
    the columns of ``shapes`` (FE DOF order), zero where a node has no such DOF."""
    out = np.zeros((model.n_nodes, 3, shapes.shape[1]))
    rows = model.dof_table[:, components]
    present = rows >= 0
    out[present] = shapes[rows[present]]
    return out


def stress_shapes(model: FEModel, shapes: np.ndarray) -> dict:
    """Modal stress shapes of every element group that recovers stresses, with the element
    centres (``<kind>_centres``, (E, 3) [m]) that locate them."""
    out = {}
    for group in model.elements:
        if not hasattr(group, "stress_shapes"):
            continue
        shapes_of_group = group.stress_shapes(model.coords,
                                              model.element_values(group.connectivity, shapes))
        if shapes_of_group:
            out.update(shapes_of_group)
            out[f"{group.kind}_centres"] = model.coords[np.asarray(group.connectivity)].mean(axis=1)
    return out


def reduce(model: FEModel, reduction: Reduction = Reduction()) -> ReducedBody:
    """Reduce ``model`` (under its supports) to an orthonormal Craig-Bampton body; with a
    frame node, the Craig-Bampton basis of the model held at that node. Both span the same
    motions together with the rigid ones: they differ in where the frame sits."""
    interface = np.asarray(reduction.interface, dtype=np.int64)
    held = model
    if reduction.frame is not None:
        if reduction.frame not in reduction.interface:
            raise InputError("the frame node must be one of the interface nodes",
                             where=model.source, field="frame", value=reduction.frame)
        if model.fixed.any():
            raise InputError("a body on supports has no floating frame to attach",
                             where=model.source, field="frame", value=reduction.frame)
        held = fix(model, [reduction.frame])
        interface = interface[interface != reduction.frame]
    modes = craig_bampton(held, interface, reduction.n_modes,
                          max_frequency_hz=reduction.max_frequency_hz)
    shapes = modes.shapes
    all_interface = np.asarray(reduction.interface, dtype=np.int64)
    reference = reduction.frame if reduction.frame is not None else \
        (int(all_interface[0]) if all_interface.size else None)
    return ReducedBody(
        name=model.name, source_hash=source_hash(model, reduction), node_ids=model.node_ids,
        coords=model.coords, interface_nodes=np.asarray(reduction.interface, dtype=np.int64),
        frequencies_hz=modes.frequencies_hz, stiffness=modes.omega2,
        damping=reduction.damping.matrix(modes.omega2),
        modes_t=node_vectors(model, shapes, slice(0, 3)),
        modes_r=node_vectors(model, shapes, slice(3, 6)),
        has_rotation=(model.dof_table[:, 3:] >= 0).any(axis=1), supported=bool(model.fixed.any()),
        invariants=inertia_invariants(model, shapes), stress=stress_shapes(model, shapes),
        stiffening=stiffening_terms(model, shapes, reference, all_interface))
