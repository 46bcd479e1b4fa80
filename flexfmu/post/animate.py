"""An animation of a run: the bodies in motion, seen along the global axis they move least
in, the elastic deformation to scale or exaggerated by a stated factor; flexible bodies as
their mesh lines, rigid bodies as lines from their centre to their joints' and loads'
points. A GIF (pillow), and an MP4 too where ffmpeg is on the PATH."""

from __future__ import annotations

import shutil
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

from .modes import HEX20_EDGES  # noqa: E402
from .vtk import mesh_cells  # noqa: E402

FPS = 25              # frames per second of playback, and of simulated time where it can
MIN_FRAMES = 50       # a shorter run plays in slow motion
MAX_FRAMES = 500      # a longer run plays faster than real time
EDGES = {"line": [(0, 1)], "quad": [(0, 1), (1, 2), (2, 3), (3, 0)], "vertex": [],
         "hexahedron20": HEX20_EDGES}


def _frames(t: np.ndarray) -> np.ndarray:
    """Sample indices for FPS frames per simulated second, within MIN_FRAMES and
    MAX_FRAMES (and the samples there are)."""
    duration = float(t[-1] - t[0]) if t.size > 1 else 0.0
    n = int(np.clip(round(duration * FPS) + 1, MIN_FRAMES, MAX_FRAMES))
    return np.unique(np.searchsorted(t, np.linspace(t[0], t[-1], n)).clip(0, t.size - 1))


def _view(points: np.ndarray, moves: np.ndarray) -> tuple[int, int]:
    """The two global axes drawn: the one the bodies extend most along, then the one,
    of the other two, they move most along."""
    first = int(np.argmax(np.ptp(points.reshape(-1, 3), axis=0)))
    others = [k for k in range(3) if k != first]
    second = others[int(np.argmax([np.ptp(moves.reshape(-1, 3)[:, k]) for k in others]))]
    return tuple(sorted((first, second)))


def animate(result, plant, path, scale: float = 1.0) -> list[Path]:
    """Write ``path`` (.gif) and, with ffmpeg, the same as .mp4; returns the files."""
    motion, system = result.motion.at(_frames(result.motion.t)), plant.system
    shapes = []         # (points (k, N, 3), segments as point index pairs)
    for b, body in enumerate(system.bodies):
        if body.reduced is not None:
            x = motion.node_positions(system, b, scale)
            pairs = [(c[i], c[j]) for kind, block in mesh_cells(plant.scene, body.name, x.shape[1])
                     for c in block for i, j in EDGES[kind]]
        else:               # a rigid body: its centre to each of its joints' and loads' points
            local = np.array([np.zeros(3)] + [m.point for m in system.markers if m.body == b])
            x = motion.r[:, b, None, :] + np.einsum("kij,nj->kni", motion.A[:, b], local)
            pairs = [(0, n) for n in range(1, len(local))]
        shapes.append((x, np.array(pairs, int).reshape(-1, 2)))
    rigid = {name: r for name, (r, _) in motion.rigid_frames(plant, scale).items()}
    everything = np.concatenate([x.reshape(-1, 3) for x, _ in shapes] +
                                [r for r in rigid.values()] + [np.zeros((1, 3))])
    moves = np.concatenate([(x - x[:1]).reshape(-1, 3) for x, _ in shapes] +
                           [r - r[:1] for r in rigid.values()] + [np.zeros((1, 3))])
    i, j = _view(everything, moves)
    low, high = everything.min(axis=0), everything.max(axis=0)
    width, height = float(high[i] - low[i]), float(high[j] - low[j])
    pad = 0.05 * max(width, height, 1e-9)
    ratio = (height + 2 * pad) / (width + 2 * pad)       # the figure takes the scene's shape
    fig, ax = plt.subplots(figsize=(6.4, float(np.clip(6.4 * ratio, 1.6, 6.4)) + 1.1))
    ax.set_xlim(low[i] - pad, high[i] + pad)
    ax.set_ylim(low[j] - pad, high[j] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel(f"{'xyz'[i]} [m]")
    ax.set_ylabel(f"{'xyz'[j]} [m]")
    ax.grid(alpha=0.3)
    ax.plot([0], [0], "k+", ms=10)
    lines = [ax.add_collection(LineCollection([], lw=2.0, color=f"C{k}"))
             for k in range(len(shapes))]
    drawn = [body.name for body in system.bodies]          # a body's dot takes its line's colour
    dots = {name: ax.plot([], [], "o", ms=8, label=name, color=f"C{drawn.index(name)}"
                          if name in drawn else f"C{(len(shapes) + k) % 10}")[0]
            for k, name in enumerate(rigid)}
    clock = ax.text(0.02, 0.95, "", transform=ax.transAxes, fontsize=9, va="top")
    flexible = any(body.reduced is not None for body in system.bodies)
    elastic = "" if not flexible else "elastic deformation to scale" if scale == 1 else \
        f"elastic deformation x {scale:g}"
    speed = (motion.t[-1] - motion.t[0]) * FPS / max(motion.t.size - 1, 1)
    pace = "" if abs(speed - 1) < 0.05 else f"played at {speed:.2g} x real time"
    notes = ", ".join(n for n in (elastic, pace) if n)
    ax.set_title(result.name + (f" ({notes})" if notes else ""), fontsize=10)
    if dots:
        ax.legend(fontsize=8, loc="upper center")

    def draw(frame):
        for line, (x, pairs) in zip(lines, shapes):
            line.set_segments(x[frame][pairs][:, :, [i, j]])
        for name, dot in dots.items():
            dot.set_data([rigid[name][frame, i]], [rigid[name][frame, j]])
        clock.set_text(f"t = {motion.t[frame]:.3f} s")
        return [*lines, *dots.values(), clock]

    fig.tight_layout()
    movie = FuncAnimation(fig, draw, frames=motion.t.size, blit=True)
    path = Path(path)
    files = [path.with_suffix(".gif")]
    movie.save(files[0], writer=PillowWriter(fps=FPS))
    if shutil.which("ffmpeg"):
        files.append(path.with_suffix(".mp4"))
        movie.save(files[1], writer=FFMpegWriter(fps=FPS))
    plt.close(fig)
    return files
