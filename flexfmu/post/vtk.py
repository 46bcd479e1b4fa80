"""A run as a ParaView time series: ``<stem>.pvd`` naming one ``.vtu`` file per body and
instant (written by meshio). Flexible bodies are their FE mesh (beam lines, shell quads,
an imported solid's 20-node hexahedra, or the nodes of an imported model without its
elements) with the nodal ``displacement`` [m] from the first instant and, where the body
has stress modes, ``stress`` [Pa] on the elements (the largest fibre stress of a beam
element, the larger surface von Mises stress of a shell, the von Mises stress at a solid
element's centre) and on the nodes (the mean of the elements around each); rigid bodies
are one point with their axes ``axis_x``, ``axis_y``, ``axis_z``."""

from __future__ import annotations

from pathlib import Path
from xml.etree import ElementTree

import meshio
import numpy as np

from ..fe.shell import von_mises
from ..fe.solid import von_mises as solid_von_mises
from ..scene import FlexibleBody
from .modes import model_cells

MAX_FRAMES = 1000     # instants written at most: every k-th sample beyond that


def frame_indices(n_samples: int, max_frames: int = MAX_FRAMES) -> np.ndarray:
    """The samples written: all of them, or every k-th (and the last) when there are more
    than ``max_frames``."""
    stride = max(1, -(-n_samples // max_frames))
    keep = np.arange(0, n_samples, stride)
    return keep if keep[-1] == n_samples - 1 else np.append(keep, n_samples - 1)


def mesh_cells(scene, name: str, n_nodes: int) -> list:
    """meshio cell blocks of scene body ``name``'s FE mesh (vertices without elements)."""
    spec = scene.bodies[name]
    blocks = model_cells(spec.model) if isinstance(spec, FlexibleBody) and spec.model else []
    return blocks or [("vertex", np.arange(n_nodes)[:, None])]


STRESS_OF = {"line": "beam_stress", "quad": "shell_stress", "hexahedron20": "solid_stress"}


def _element_stress(reduced, cells: list, a: np.ndarray) -> list:
    """Per cell block the stress measure at modal coordinates a (k, m): (k, E) [Pa]; empty
    unless every block has stress modes."""
    if not all(STRESS_OF.get(kind) in reduced.stress for kind, _ in cells):
        return []
    out = []
    for kind, _ in cells:
        shapes = reduced.stress[STRESS_OF[kind]]
        if kind == "hexahedron20":                  # von Mises at the element centre
            out.append(solid_von_mises(np.einsum("esm,km->kes", shapes, a)[..., None])[..., 0])
            continue
        s = np.einsum("escm,km->kesc", shapes, a)
        out.append(np.abs(s).sum(axis=3).max(axis=2) if kind == "line" else
                   von_mises(s[..., None])[..., 0].max(axis=2))
    return out


def nodal_average(cells: list, per_cell: list, n_nodes: int) -> np.ndarray:
    """(k, N): each node's mean of a cell field (k, E) per block over the cells it is in."""
    total = np.zeros((per_cell[0].shape[0], n_nodes))
    count = np.zeros(n_nodes)
    for (_, block), values in zip(cells, per_cell):
        for corner in np.asarray(block).T:
            np.add.at(total.T, corner, values.T)
            np.add.at(count, corner, 1.0)
    return total / np.maximum(count, 1.0)


def write_vtk(result, plant, folder, stem: str) -> tuple[Path, int]:
    """Write ``folder/<stem>.pvd`` and ``folder/<stem>_vtk/*.vtu`` from ``result.motion``;
    returns the .pvd path and the number of instants written."""
    folder = Path(folder)
    keep = frame_indices(result.motion.t.size)
    motion, system = result.motion.at(keep), plant.system
    series = folder / f"{stem}_vtk"
    series.mkdir(parents=True, exist_ok=True)
    collection = ElementTree.Element("VTKFile", type="Collection", version="0.1")
    datasets = ElementTree.SubElement(collection, "Collection")
    parts = []          # (name, points (k, N, 3), cells, point data per frame, stress)
    for b, body in enumerate(system.bodies):
        if body.reduced is not None:
            x = motion.node_positions(system, b)
            cells = mesh_cells(plant.scene, body.name, x.shape[1])
            stress = _element_stress(body.reduced, cells, motion.a[b])
            fields = {"displacement": x - x[:1]}
            if stress:
                fields["stress"] = nodal_average(cells, stress, x.shape[1])
            parts.append((body.name, x, cells, fields, stress))
    for name, (r, axes) in motion.rigid_frames(plant).items():
        parts.append((name, r[:, None, :], [("vertex", np.array([[0]]))],
                      {f"axis_{label}": axes[:, None, :, j] for j, label in enumerate("xyz")},
                      []))
    for part, (name, x, cells, fields, stress) in enumerate(parts):
        for frame, t in enumerate(motion.t):
            file = series / f"{name}_{frame:05d}.vtu"
            cell_data = {"stress": [s[frame] for s in stress]} if stress else {}
            meshio.write(file, meshio.Mesh(x[frame], cells, cell_data=cell_data, point_data={
                key: value[frame] for key, value in fields.items()}), file_format="vtu")
            ElementTree.SubElement(datasets, "DataSet", timestep=repr(float(t)),
                                   part=str(part), name=name, file=f"{series.name}/{file.name}")
    pvd = folder / f"{stem}.pvd"
    ElementTree.ElementTree(collection).write(pvd, xml_declaration=True, encoding="utf-8")
    return pvd, keep.size
