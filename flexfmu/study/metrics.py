"""The metrics of a run (spec.Metric) from its sensor histories."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..sim.output import read_csv


def _integral(t: np.ndarray, y: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t))) if t.size > 1 else 0.0


def evaluate(metric, t: np.ndarray, values: dict, references: dict) -> float:
    """One metric of a run; ``references``: CSV path -> (t, values) of reference runs."""
    y = values[metric.sensor]
    if metric.kind == "final":
        return float(y[-1])
    if metric.kind == "peak":
        return float(np.abs(y).max())
    if metric.kind == "settling_time":          # nan: still outside the band at the end
        outside = np.flatnonzero(np.abs(y - metric.reference) > metric.band)
        if not outside.size:
            return float(t[0])
        return float("nan") if outside[-1] == t.size - 1 else float(t[outside[-1] + 1])
    error = y - metric.reference
    if metric.kind == "rms_difference":
        rt, rv = references[metric.against]
        error = y - np.interp(t, rt, rv[metric.sensor])
    if metric.kind == "ise":
        return _integral(t, error ** 2)
    duration = float(t[-1] - t[0])
    return float(np.sqrt(_integral(t, error ** 2) / duration)) if duration > 0 else \
        float(np.abs(error).max())


def reference_runs(study) -> dict:
    """The reference CSVs the metrics name (paths relative to the study file)."""
    base = Path(study.file).parent
    return {m.against: read_csv(base / m.against) for m in study.metrics
            if m.kind == "rms_difference"}
