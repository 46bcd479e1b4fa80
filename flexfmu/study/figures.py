"""The summary figure of a sweep: each metric against each parameter, one dot per run."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def summary_figure(study, rows: list, path) -> None:
    parameters, metrics = list(study.parameters), [m.name for m in study.metrics]
    ok = [r for r in rows if not r["error"]]
    fig, axes = plt.subplots(len(metrics), len(parameters), squeeze=False,
                             figsize=(3.4 * len(parameters) + 0.8, 2.5 * len(metrics) + 0.8))
    for i, metric in enumerate(metrics):
        for j, parameter in enumerate(parameters):
            ax = axes[i, j]
            y = np.array([r[metric] for r in ok], float)
            ax.plot([r[parameter] for r in ok], y, "o", ms=3, alpha=0.7)
            if not np.isfinite(y).any():
                ax.text(0.5, 0.5, "no finite values", transform=ax.transAxes, ha="center",
                        fontsize=8, color="0.4")
            ax.grid(alpha=0.3)
            if i == len(metrics) - 1:
                ax.set_xlabel(parameter, fontsize=8)
            if j == 0:
                ax.set_ylabel(metric, fontsize=8)
            ax.tick_params(labelsize=7)
    failed = len(rows) - len(ok)
    fig.suptitle(f"{study.name}: {len(rows)} runs" + (f", {failed} failed" if failed else ""),
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
