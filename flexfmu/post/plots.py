"""Figures of a run: the sensors grouped by kind and unit, the controller's reference, the
path of every marker with two moving position components, and a reference run overlaid
with the difference (as the paper's validation figures against the exact solution)."""

from __future__ import annotations

import textwrap
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from ..scene.units import sensor_units  # noqa: E402

NEGLIGIBLE = 1e-9     # a signal this small against the largest of its unit is noise
SCALE_SPLIT = 10.0    # signals of one unit whose ranges differ more get panels of their own
PATH_ASPECT = 5.0     # a path is drawn to scale while its two extents differ less than this
KIND_LABELS = {"input": "input", "joint_angle": "joint angle", "joint_rate": "joint rate"}


def display_unit(unit: str) -> str:
    """An FMI unit as a label shows it: N.m -> N m, m/s2 -> m/s^2."""
    return unit.replace(".", " ").replace("s2", "s$^2$") if unit else "-"


def _kinds(scene) -> dict:
    return {s.name: s.kind for s in scene.sensors}


def negligible(result, scene) -> dict:
    """name -> largest |value| of the signals at noise level: below NEGLIGIBLE times the
    largest |value| among the sensors of the same unit (or exactly zero)."""
    units = sensor_units(scene)
    peak = {name: float(np.max(np.abs(v))) if v.size else 0.0 for name, v in result.values.items()}
    largest = defaultdict(float)
    for name, value in peak.items():
        largest[units[name]] = max(largest[units[name]], value)
    return {name: value for name, value in peak.items()
            if value == 0.0 or value <= NEGLIGIBLE * largest[units[name]]}


def groups(result, scene) -> list:
    """Panels as ((kind, unit), sensor names): the sensors of one kind and unit together,
    in the scene's order, split where their ranges differ more than SCALE_SPLIT times
    (so that each is readable); the negligible signals left out."""
    units, kinds, quiet = sensor_units(scene), _kinds(scene), negligible(result, scene)
    by_kind = {}
    for name in result.values:
        if name not in quiet:
            by_kind.setdefault((kinds[name], units[name]), []).append(name)
    panels = []
    for key, names in by_kind.items():
        span = {name: float(np.ptp(result.values[name])) or 1e-300 for name in names}
        clusters = []
        for name in sorted(names, key=span.get):
            if clusters and span[name] <= SCALE_SPLIT * span[clusters[-1][0]]:
                clusters[-1].append(name)
            else:
                clusters.append([name])
        order = {name: k for k, name in enumerate(names)}
        clusters.sort(key=lambda c: min(order[n] for n in c))
        panels += [(key, sorted(c, key=order.get)) for c in clusters]
    return panels


def sensor_figure(result, scene, reference=None) -> Figure:
    """One panel per kind and unit; the controller's reference on its sensor's panel; with
    ``reference`` (a Result), its signals dashed and below each panel their difference."""
    panels = groups(result, scene)
    rows = len(panels) * (2 if reference is not None else 1)
    fig, axes = plt.subplots(max(rows, 1), 1, figsize=(7.5, 1.9 * max(rows, 1) + 1.0),
                             sharex=True, squeeze=False)
    axes = axes[:, 0]
    control = scene.controller
    for k, ((kind, unit), names) in enumerate(panels):
        ax = axes[2 * k if reference is not None else k]
        for n, name in enumerate(names):
            ax.plot(result.t, result.values[name], lw=1.2, color=f"C{n}", label=name)
            if reference is not None and name in reference.values:
                ax.plot(reference.t, reference.values[name], "--", lw=1.0, color="0.15",
                        alpha=0.6, label=f"{name} (reference)")
            if control is not None and name == control.sensor:
                ax.axhline(control.reference, color="0.3", lw=0.8, ls=":",
                           label=f"reference {control.reference:g} {display_unit(unit)}")
        ax.set_ylabel(f"{KIND_LABELS.get(kind, kind)} [{display_unit(unit)}]")
        if reference is not None:
            diff = axes[2 * k + 1]
            both = (result.t >= reference.t[0]) & (result.t <= reference.t[-1])  # no extrapolation
            for n, name in enumerate(names):
                if name in reference.values:
                    other = np.interp(result.t[both], reference.t, reference.values[name])
                    diff.plot(result.t[both], result.values[name][both] - other, lw=1.0,
                              color=f"C{n}", label=f"{name} - reference")
            diff.set_ylabel(f"difference [{display_unit(unit)}]")
            diff.legend(fontsize=8, loc="best")
            diff.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    quiet = negligible(result, scene)
    units = sensor_units(scene)
    if quiet:
        note = "; ".join(f"{name} stays within {value:.2g} {display_unit(units[name])} of 0"
                         for name, value in quiet.items())
        fig.text(0.01, 0.005, f"not drawn: {note}", fontsize=8, va="bottom")
    fig.suptitle("\n".join(textwrap.wrap(f"{result.name}: {scene.description}" if
                                         scene.description else result.name, 80)), fontsize=10)
    fig.tight_layout(rect=(0, 0.03 if quiet else 0, 1, 1))
    return fig


def marker_paths(result, scene) -> dict:
    """(body, at) -> {component: sensor name} for the position sensors of each marker with
    at least two components that move."""
    quiet = negligible(result, scene)
    markers = defaultdict(dict)
    for s in scene.sensors:
        if s.kind == "position" and s.name not in quiet and s.name in result.values:
            markers[(s.where.body, tuple(s.where.at))][s.component] = s.name
    return {key: comps for key, comps in markers.items() if len(comps) >= 2}


def path_figure(result, components: dict, title: str) -> Figure:
    """The path in the plane of the two components that move most; drawn to scale while
    their extents are within PATH_ASPECT of each other, else each axis at its own scale
    (and the title says so)."""
    ranked = sorted(components.items(), key=lambda kv: -float(np.ptp(result.values[kv[1]])))
    (cx, nx), (cy, ny) = ranked[:2]
    if "xyz".index(cx) > "xyz".index(cy):
        (cx, nx), (cy, ny) = (cy, ny), (cx, nx)
    x, y = result.values[nx], result.values[ny]
    fig, ax = plt.subplots(figsize=(5.5, 5))
    ax.plot(x, y, lw=1.2)
    ax.plot(x[:1], y[:1], "o", color="C2", label=f"t = {result.t[0]:g} s")
    ax.plot(x[-1:], y[-1:], "s", color="C3", label=f"t = {result.t[-1]:g} s")
    ax.set_xlabel(f"{nx}: {cx} [m]")
    ax.set_ylabel(f"{ny}: {cy} [m]")
    spans = sorted([float(np.ptp(x)), float(np.ptp(y))])
    to_scale = spans[0] > 0 and spans[1] / spans[0] < PATH_ASPECT
    if to_scale:
        ax.set_aspect("equal", adjustable="datalim")
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(MaxNLocator(5))
    ax.ticklabel_format(useOffset=True, style="sci", scilimits=(-3, 4))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title + ("" if to_scale else "\n(axes not to scale)"), fontsize=10)
    fig.tight_layout()
    return fig


def plot_result(result, scene, out_dir, reference=None, stem: str | None = None) -> list[Path]:
    """Write ``<stem>_sensors.png`` and ``<stem>_path_<sensor>.png`` per marker path (stem:
    the run's name unless given); returns the paths (none for a scene without sensors)."""
    out_dir, stem = Path(out_dir), stem or result.name
    out_dir.mkdir(parents=True, exist_ok=True)
    if not result.values:
        return []
    paths = []
    figures = [(f"{stem}_sensors.png", sensor_figure(result, scene, reference))]
    for (body, at), components in marker_paths(result, scene).items():
        first = sorted(components.values())[0]
        title = f"{result.name}: path of {body} at {list(at)}"
        figures.append((f"{stem}_path_{first}.png", path_figure(result, components, title)))
    for file, fig in figures:
        paths.append(out_dir / file)
        fig.savefig(paths[-1], dpi=120)
        plt.close(fig)
    return paths
