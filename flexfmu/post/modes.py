"""Mode shape figures: one panel per mode of a body, with its frequency. A beam is drawn as
the undeformed and the deformed line in the plane its mode moves in, a shell as the
deformed surface coloured by the displacement, other models as their nodes."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.tri import Triangulation  # noqa: E402

from ..modal.reduced_body import node_vectors  # noqa: E402

DRAWN_SIZE = 0.15     # the largest displacement drawn, as a fraction of the body's size
# the twelve edges of a 20-node brick (meshio's hexahedron20), each through its mid-edge node
HEX20_EDGES = [pair for i, j, mid in ((0, 1, 8), (1, 2, 9), (2, 3, 10), (3, 0, 11), (4, 5, 12),
                                      (5, 6, 13), (6, 7, 14), (7, 4, 15), (0, 4, 16),
                                      (1, 5, 17), (2, 6, 18), (3, 7, 19))
               for pair in ((i, mid), (mid, j))]


def mode_figure(name: str, coords: np.ndarray, shapes: np.ndarray, frequencies_hz,
                cells: list, what: str) -> Figure:
    """Every mode in one figure: ``shapes`` (N, 3, m) nodal translations of the nodes
    ``coords`` (N, 3) [m], each scaled so that its largest is DRAWN_SIZE of the body's size;
    ``cells``: meshio-style (kind, connectivity) blocks, "quad" drawn as a surface,
    "hexahedron20" as its edges; ``what`` says which modes these are."""
    m = shapes.shape[2]
    columns = 2 if m > 1 else 1
    rows = math.ceil(m / columns)
    quads = [np.asarray(block) for kind, block in cells if kind == "quad"]
    edges = np.array([(c[i], c[j]) for kind, block in cells if kind == "hexahedron20"
                      for c in np.asarray(block) for i, j in HEX20_EDGES]).reshape(-1, 2)
    fig = plt.figure(figsize=(5.2 * columns, 2.6 * rows + 0.6))
    size = float(np.linalg.norm(np.ptp(coords, axis=0))) or 1.0
    for k in range(m):
        d = shapes[:, :, k]
        peak = float(np.linalg.norm(d, axis=1).max())
        scale = DRAWN_SIZE * size / peak if peak > 0 else 0.0
        if quads:
            ax = fig.add_subplot(rows, columns, k + 1, projection="3d")
            _shell(ax, coords, np.concatenate(quads), d, scale)
        else:
            ax = fig.add_subplot(rows, columns, k + 1)
            _line(ax, coords, d, scale, edges)
        ax.set_title(f"mode {k + 1}: {frequencies_hz[k]:.4g} Hz", fontsize=9)
    fig.suptitle(f"{name}: {m} {what} (shapes scaled to {DRAWN_SIZE:.0%} of its size "
                 f"{size:.3g} m)", fontsize=10)
    fig.tight_layout()
    return fig


def _line(ax, x, d, scale, edges) -> None:
    """Nodes along the body's longest direction e against the displacement across it, in
    the direction n it is largest in (undeformed and deformed, in metres); a mode that
    moves along e only (axial) against that displacement. With ``edges`` (k, 2) (a solid)
    those are drawn in the same plane instead of the nodes in their order along e."""
    centred = x - x.mean(axis=0)
    e = np.linalg.svd(centred, full_matrices=False)[2][0]
    along, across = d @ e, d - np.outer(d @ e, e)
    order = np.argsort(centred @ e)
    s = (centred @ e)[order]
    if np.abs(across).max() > 1e-3 * np.abs(along).max():
        n = np.linalg.svd(across, full_matrices=False)[2][0]
        if len(edges):
            plane = np.stack([centred @ e, centred @ n], axis=1)
            moved = plane + scale * np.stack([along, d @ n], axis=1)
            ax.add_collection(LineCollection(plane[edges], colors="0.6", linewidths=0.6))
            ax.add_collection(LineCollection(moved[edges], linewidths=1.0))
            ax.autoscale()
        else:
            base = (centred @ n)[order]
            ax.plot(s, base, color="0.6", lw=1.0)
            ax.plot(s + scale * along[order], base + scale * (d @ n)[order], "-o", ms=2.5,
                    lw=1.4)
        label = "xyz"[int(np.argmax(np.abs(n)))] if np.abs(n).max() > 0.99 else "across"
        ax.set_ylabel(f"{label} [m]", fontsize=8)
    else:
        ax.axhline(0.0, color="0.6", lw=1.0)
        ax.plot(s, scale * along[order], "-o", ms=2.5, lw=1.4)
        ax.set_ylabel("axial [m]", fontsize=8)
    ax.set_xlabel("along the body [m]", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(alpha=0.3)


def _shell(ax, coords, quads, d, scale) -> None:
    """The deformed surface (quads split in two), coloured by the displacement normal to
    the undeformed mid-surface, -1 to 1 of its largest."""
    triangles = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    x = coords + scale * d
    normal = np.linalg.svd(coords - coords.mean(axis=0), full_matrices=False)[2][2]
    w = d @ normal
    tri = Triangulation(x[:, 0], x[:, 1], triangles)
    surface = ax.plot_trisurf(tri, x[:, 2], cmap="coolwarm", linewidth=0.1, antialiased=True)
    surface.set_array(w[triangles].mean(axis=1) / (np.abs(w).max() or 1.0))
    surface.set_clim(-1.0, 1.0)
    ax.set_xlabel("x [m]", fontsize=7)
    ax.set_ylabel("y [m]", fontsize=7)
    ax.set_zlabel("z [m]", fontsize=7)
    ax.tick_params(labelsize=6)


def model_cells(model) -> list:
    """(kind, connectivity) blocks of an FE model's elements (meshio cell types; none for an
    imported model without its elements)."""
    kinds = {"beam": "line", "shell": "quad", "solid": "hexahedron20"}
    return [(kinds[g.kind], np.asarray(g.connectivity)) for g in model.elements
            if g.kind in kinds]


def save_mode_figures(bodies, folder) -> list:
    """Write ``<body>_modes.png`` per (name, FE model, eigen.Modes) into ``folder``: the
    normal modes under the body's own supports; returns the paths."""
    paths = []
    for name, model, modes in bodies:
        fig = mode_figure(name, model.coords, node_vectors(model, modes.shapes, slice(0, 3)),
                          modes.frequencies_hz, model_cells(model), "modes under its supports")
        paths.append(Path(folder) / f"{name}_modes.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    return paths
