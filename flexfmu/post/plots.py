"""Figures of a run: every sensor against time, and the tip path of a pendulum."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def plot_result(result, out_dir) -> list[Path]:
    """Write ``<name>_sensors.png`` (and ``<name>_tip_path.png`` when tip_x and tip_y
    are sensors); returns the paths (none for a scene without sensors)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    names = list(result.values)
    if not names:
        return []
    fig, axes = plt.subplots(len(names), 1, figsize=(7, 2.2 * len(names) + 0.5), sharex=True,
                             squeeze=False)
    for ax, name in zip(axes[:, 0], names):
        ax.plot(result.t, result.values[name], lw=1.2)
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(result.name)
    fig.tight_layout()
    paths = [out_dir / f"{result.name}_sensors.png"]
    fig.savefig(paths[0], dpi=120)
    plt.close(fig)
    if {"tip_x", "tip_y"} <= set(names):
        fig, ax = plt.subplots(figsize=(5, 5))
        ax.plot(result.values["tip_x"], result.values["tip_y"], lw=1.2)
        ax.set_xlabel("tip_x [m]")
        ax.set_ylabel("tip_y [m]")
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.set_title(f"{result.name}: tip path")
        paths.append(out_dir / f"{result.name}_tip_path.png")
        fig.savefig(paths[-1], dpi=120)
        plt.close(fig)
    return paths
