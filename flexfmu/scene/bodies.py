"""Scene bodies: the FE model of a flexible body (built-in mesh or imported file), its
supports and reduction settings, and rigid bodies."""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..fe import BeamSection, FEModel, Material, fix, node_at, nodes_in_box
from ..fe.mesh import rectangular_plate, straight_beam
from ..fe.readers import read_full, read_harwell_boeing, read_matrix_market, with_solid_elements
from ..modal.damping import Damping
from ..modal.reduced_body import Reduction
from .toml_table import Table

MESHES = ("beam", "plate", "ansys_full", "harwell_boeing", "matrix_market")


@contextmanager
def located(table: Table, key: str = ""):
    """Give errors raised below a table's key the file and key path they came from."""
    try:
        yield
    except InputError as exc:
        if exc.where:
            raise
        # a named key already locates the error; otherwise the error's own field is a
        # key of this table
        field = table.path(key) if key else table.path(exc.field) if exc.field else table.prefix
        raise InputError(exc.reason, where=table.file, field=field, value=exc.value) from None


@dataclass(frozen=True)
class FlexibleBody:
    """A flexible body: its FE model with the body's own supports applied, and how to
    reduce it; or the SID file (``sid``) of a body reduced elsewhere. Model and reduction
    are None when the scene was read for a precomputed reduced body, or from a SID."""

    name: str
    model: FEModel | None
    reduction: Reduction | None
    sid: Path | None = None


@dataclass(frozen=True)
class RigidBody:
    """Mass [kg], inertia (3, 3) [kg m^2] about the centre of mass, position (3,) [m]."""

    name: str
    mass: float
    inertia: np.ndarray
    position: np.ndarray


def read_material(t: Table) -> Material:
    with located(t):
        m = Material(t.number("density", positive=True), t.number("youngs_modulus", positive=True),
                     t.number("poisson_ratio"))
    t.done()
    return m


def _section(t: Table) -> BeamSection:
    shape = t.string("shape", choices=("rectangle", "circle", "general"))
    with located(t):
        if shape == "rectangle":
            s = BeamSection.rectangle(t.number("height_y", positive=True),
                                      t.number("width_z", positive=True))
        elif shape == "circle":
            s = BeamSection.circle(t.number("diameter", positive=True))
        else:
            s = BeamSection(t.number("area", positive=True), t.number("iy", positive=True),
                            t.number("iz", positive=True), t.number("torsion_constant", positive=True),
                            t.number("cy", None, positive=True), t.number("cz", None, positive=True))
    t.done()
    return s


def _file(t: Table, key: str, base: Path, *, required: bool = True) -> Path | None:
    """Path of a file named in ``key``, relative to the scenario file."""
    if not required and key not in t:
        t.raw(key, None)
        return None
    p = base / t.string(key)
    if not p.is_file():
        raise t.error(key, "file not found", str(p))
    return p


def build_fe(t: Table, name: str, materials: dict, base: Path) -> FEModel:
    """FE model of one body from its ``fe`` table."""
    mesh = t.string("mesh", choices=MESHES)
    with located(t):
        if mesh in ("beam", "plate"):
            mat_name = t.string("material")
            if mat_name not in materials:
                raise t.error("material", f"no such material; defined: {sorted(materials)}", mat_name)
            material = materials[mat_name]
            lumped = t.string("mass_matrix", "consistent", choices=("consistent", "lumped")) == "lumped"
        if mesh == "beam":
            model = straight_beam(
                t.numbers("start", length=3), t.numbers("end", length=3),
                t.integer("elements", minimum=1), _section(t.table("section")), material,
                orientation=t.numbers("orientation", [0.0, 1.0, 0.0], length=3),
                rotary_inertia=t.boolean("rotary_inertia", True), lumped=lumped, name=name)
        elif mesh == "plate":
            model = rectangular_plate(
                t.numbers("origin", [0.0, 0.0, 0.0], length=3), t.numbers("size", length=2),
                _divisions(t), t.number("thickness", positive=True), material,
                lumped=lumped, name=name)
        elif mesh == "ansys_full":
            model = read_full(_file(t, "file", base), nodes=_file(t, "nodes", base, required=False),
                              name=name)
        else:
            reader = read_harwell_boeing if mesh == "harwell_boeing" else read_matrix_market
            model = reader(*(_file(t, k, base) for k in ("stiffness", "mass", "mapping", "nodes")),
                           name=name)
        if mesh not in ("beam", "plate"):
            elements = _file(t, "elements", base, required=False)
            if elements is not None:
                model = with_solid_elements(model, elements)
    t.done()
    return model


def _divisions(t: Table) -> list[int]:
    """Plate ``elements``: one count for both directions, or [nx, ny]."""
    v = t.raw("elements")
    counts = [v, v] if isinstance(v, int) else v
    if not (isinstance(counts, list) and len(counts) == 2
            and all(isinstance(x, int) and not isinstance(x, bool) and x >= 1 for x in counts)):
        raise t.error("elements", "must be a count or two counts [nx, ny], each >= 1", v)
    return counts


def select_nodes(t: Table, model: FEModel) -> np.ndarray:
    """Nodes chosen by exactly one of ``nodes`` (set name), ``at`` (point),
    ``box`` ([lower, upper]) or ``node_ids`` (node numbers)."""
    given = [k for k in ("nodes", "at", "box", "node_ids") if k in t]
    if len(given) != 1:
        raise t.error("nodes", "give exactly one of nodes, at, box, node_ids", given)
    key = given[0]
    with located(t, key):
        if key == "nodes":
            return model.node_set(t.string("nodes"))
        if key == "at":
            return np.array([node_at(model, t.numbers("at", length=3))])
        if key == "box":
            box = t.raw("box")
            corners = isinstance(box, list) and len(box) == 2 and all(
                isinstance(c, list) and len(c) == 3 and all(
                    not isinstance(x, bool) and isinstance(x, (int, float)) and np.isfinite(x)
                    for x in c) for c in box)
            if not corners or any(lo > hi for lo, hi in zip(*box)):
                raise t.error("box", "must be [[xmin, ymin, zmin], [xmax, ymax, zmax]] with "
                              "each min <= max", box)
            return nodes_in_box(model, *box)
        ids = t.raw("node_ids")
        if not isinstance(ids, list) or not ids:
            raise t.error("node_ids", "must be a list of node numbers", ids)
        return np.array([model.node_index(i) for i in ids])


def apply_supports(tables: list[Table], model: FEModel) -> FEModel:
    for s in tables:
        nodes = select_nodes(s, model)
        dofs = s.raw("dofs", ["all"])
        dofs = [dofs] if isinstance(dofs, str) else dofs        # one name or group: "all"
        if not (isinstance(dofs, list) and dofs and all(isinstance(x, str) for x in dofs)):
            raise s.error("dofs", 'must be DOF names, e.g. ["ux", "uy"], or "all"', dofs)
        with located(s, "dofs"):
            model = fix(model, nodes, dofs)
        s.done()
    return model


def read_reduction(t: Table | None, model: FEModel) -> Reduction:
    if t is None:
        return Reduction()
    interface = []
    entries = t.raw("interface", [])
    if not isinstance(entries, list):
        raise t.error("interface", "must be a list of node set names or points [x, y, z]",
                      entries)
    for i, entry in enumerate(entries):
        interface.extend(_nodes_of(t, f"interface[{i}]", entry, model))
    frame = None
    if "frame" in t:
        nodes = _nodes_of(t, "frame", t.raw("frame"), model)
        if len(nodes) != 1 or nodes[0] not in interface:
            raise t.error("frame", "must name one node of the interface", t.raw("frame"))
        frame = nodes[0]
    damping = Damping()
    if "damping" in t:
        d = t.table("damping")
        ratio = d.raw("ratio", ())
        if isinstance(ratio, (int, float)) and not isinstance(ratio, bool):
            ratio = (d.number("ratio"),)
        elif ratio != ():
            ratio = tuple(d.numbers("ratio"))
        with located(d):
            damping = Damping(beta=d.number("beta", 0.0, minimum=0.0), ratio=ratio)
        d.done()
    count = t.integer("count", 10 if "max_frequency_hz" not in t else None, minimum=1)
    reduction = Reduction(interface=tuple(dict.fromkeys(interface)), n_modes=count,
                          max_frequency_hz=t.number("max_frequency_hz", None, positive=True),
                          damping=damping, frame=frame)
    t.done()
    return reduction


def _nodes_of(t: Table, key: str, entry, model: FEModel) -> list[int]:
    """Node indices of a node set name or a point [x, y, z]."""
    if isinstance(entry, str):
        with located(t, key):
            return model.node_set(entry).tolist()
    if isinstance(entry, list):
        with located(t, key):
            return [node_at(model, entry)]
    raise t.error(key, "must be a node set name or a point [x, y, z]", entry)


def read_body(t: Table, name: str, materials: dict, base: Path, *, with_fe: bool = True):
    kind = t.string("type", choices=("flexible", "rigid"))
    if kind == "rigid":
        inertia = np.asarray(t.numbers("inertia", length=3))
        body = RigidBody(name, t.number("mass", positive=True), np.diag(inertia),
                         np.asarray(t.numbers("position", length=3)))
        if np.any(inertia < 0):
            raise t.error("inertia", "principal inertias must be >= 0", inertia.tolist())
    elif "sid" in t:                         # a body reduced elsewhere, in SID format
        extra = [key for key in ("fe", "supports", "modes") if key in t]
        if extra:
            raise t.error(extra[0], "a body read from a SID file has its FE model and "
                          "modes there; remove this key", None)
        body = FlexibleBody(name, None, None, sid=_file(t, "sid", base) if with_fe else None)
        if not with_fe:
            t.raw("sid")
    elif not with_fe:                       # validated when the reduced body was made
        for key in ("fe", "supports", "modes"):
            t.raw(key, None)
        body = FlexibleBody(name, None, None)
    else:
        model = build_fe(t.table("fe"), name, materials, base)
        model = apply_supports(t.tables("supports"), model)
        reduction = read_reduction(t.table("modes") if "modes" in t else None, model)
        body = FlexibleBody(name, model, reduction)
    t.done()
    return body
