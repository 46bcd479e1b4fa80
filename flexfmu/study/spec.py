"""A study file (TOML): the base scenario, the numbers to vary and how (a design), the
metrics kept per run and, for ``flexfmu tune``, the gains and the objective."""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.stats import qmc

from ..errors import InputError
from ..scene import load_scene
from ..scene.toml_table import Table, number_at, read_toml

DESIGNS = ("grid", "lhs", "sobol", "list")
METRIC_KINDS = ("final", "peak", "settling_time", "rms_error", "ise", "rms_difference")


@dataclass(frozen=True)
class Metric:
    """A number per run from one sensor: ``final`` value, ``peak`` |value|,
    ``settling_time`` [s] (the last instant outside reference +- band, 0 if never),
    ``rms_error`` and ``ise`` (integral of the squared error [unit^2 s], trapezoidal) about
    ``reference``, ``rms_difference`` from the same sensor of a reference run (a CSV)."""

    name: str
    sensor: str
    kind: str
    reference: float = 0.0
    band: float = 0.0
    against: str = ""


@dataclass(frozen=True)
class Tuning:
    """The gains (dotted keys) with their ranges, the metric whose sum over the study's
    variants is minimised, and the optimiser's budget."""

    gains: dict
    objective: str
    maxiter: int = 30
    popsize: int = 10
    seed: int = 0


@dataclass(frozen=True)
class Study:
    name: str
    file: str
    scenario: Path
    design: str
    parameters: dict                 # dotted key -> list of values, or (min, max)
    fixed: dict = field(default_factory=dict)      # dotted key -> value, for every run
    samples: int = 0
    seed: int = 0
    metrics: tuple = ()
    histories: bool = False
    tuning: Tuning | None = None
    variants: list = field(default_factory=list)   # dict per run: dotted key -> value

    def values(self, variant: dict) -> dict:
        """Everything a run sets in the scenario: the fixed values and the variant's."""
        return {**self.fixed, **variant}


def _parameter(t: Table, key: str, design: str):
    v = t.raw(key)
    if design in ("grid", "list"):
        if not (isinstance(v, list) and v and all(isinstance(x, (int, float))
                                                    and not isinstance(x, bool) for x in v)):
            raise t.error(key, f"the {design} design takes a list of numbers", v)
        return [float(x) if isinstance(x, float) else x for x in v]
    if not isinstance(v, dict) or set(v) != {"min", "max"}:
        raise t.error(key, f"the {design} design takes {{ min = ..., max = ... }}", v)
    sub = t.table(key)
    low, high = sub.number("min"), sub.number("max")
    sub.done()
    if not low < high:
        raise t.error(key, "needs min < max", v)
    return (low, high)


def design_variants(design: str, parameters: dict, samples: int, seed: int, where: str) -> list:
    """The runs: one dict of dotted key -> value each, in a fixed order."""
    keys = list(parameters)
    if design == "grid":
        return [dict(zip(keys, values)) for values in itertools.product(*parameters.values())]
    if design == "list":
        sizes = {len(v) for v in parameters.values()}
        if len(sizes) != 1:
            raise InputError("the list design needs lists of one length", where=where,
                             field="parameters", value={k: len(v) for k, v in parameters.items()})
        return [dict(zip(keys, values)) for values in zip(*parameters.values())]
    sampler = qmc.LatinHypercube(d=len(keys), seed=seed) if design == "lhs" else \
        qmc.Sobol(d=len(keys), scramble=True, seed=seed)
    unit = sampler.random(samples)
    low, high = np.array([parameters[k] for k in keys]).T
    points = qmc.scale(unit, low, high)
    return [dict(zip(keys, map(float, row))) for row in points]


def _metric(t: Table, name: str) -> Metric:
    kind = t.string("kind", choices=METRIC_KINDS)
    needs_reference = kind in ("settling_time", "rms_error", "ise")
    m = Metric(name, t.string("sensor"), kind,
               t.number("reference") if needs_reference else 0.0,
               t.number("band", positive=True) if kind == "settling_time" else 0.0,
               t.string("against") if kind == "rms_difference" else "")
    t.done()
    return m


def load_study(path) -> Study:
    """Read and check a study file: the scenario it names is read too (with the first
    variant's values), so that a wrong key or sensor is an error before any run."""
    path = Path(path)
    root = read_toml(path)
    head = root.table("study")
    name = head.name("name", path.stem)
    scenario = (path.parent / head.string("scenario")).resolve()
    design = head.string("design", "grid", choices=DESIGNS)
    samples = head.integer("samples", minimum=1) if design in ("lhs", "sobol") else 0
    seed = head.integer("seed", 0, minimum=0)
    head.done()
    ptable = root.table("parameters", {})
    parameters = {key: _parameter(ptable, key, design) for key in list(ptable.data)}
    ftable = root.table("fixed", {})
    fixed = {key: ftable.number(key) for key in list(ftable.data)}
    if set(fixed) & set(parameters):
        raise ftable.error(sorted(set(fixed) & set(parameters))[0],
                           "is a parameter too: give it in one table")
    metrics = tuple(_metric(t, key) for key, t in root.table("metrics", {}).items())
    out = root.table("output", {})
    histories = out.boolean("histories", False)
    out.done()
    tuning = None
    if "tune" in root:
        tt = root.table("tune")
        gains_table = tt.table("gains")
        gains = {}
        for key in list(gains_table.data):
            v = gains_table.raw(key)
            if not (isinstance(v, list) and len(v) == 2 and all(
                    isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
                    and v[0] < v[1]):
                raise gains_table.error(key, "a gain takes its range [low, high]", v)
            gains[key] = (float(v[0]), float(v[1]))
        tuning = Tuning(gains, tt.string("objective"), tt.integer("maxiter", 30, minimum=1),
                        tt.integer("popsize", 10, minimum=2), tt.integer("seed", 0, minimum=0))
        tt.done()
        if tuning.objective not in {m.name for m in metrics}:
            raise tt.error("objective", f"must be one of the metrics {[m.name for m in metrics]}",
                           tuning.objective)
        if set(gains) & set(parameters):
            raise tt.error("gains", "a gain cannot also be a swept parameter",
                           sorted(set(gains) & set(parameters)))
    root.done()
    variants = design_variants(design, parameters, samples, seed, str(path)) if parameters \
        else [{}]
    data = read_toml(scenario).data
    for key in [*parameters, *(tuning.gains if tuning else [])]:
        number_at(data, key, str(scenario))          # each key names a number of the scenario
    scene = load_scene(scenario, overrides=fixed)
    sensors = {s.name for s in scene.sensors}
    for m in metrics:
        if m.sensor not in sensors:
            raise InputError(f"no such sensor in {scenario.name}; it has {sorted(sensors)}",
                             where=str(path), field=f"metrics.{m.name}.sensor", value=m.sensor)
    if scene.output is None:
        raise InputError("the scenario has no [output] (end_time, interval) to run to",
                         where=str(path), field="study.scenario", value=str(scenario))
    return Study(name, str(path), scenario, design, parameters, fixed, samples, seed,
                 metrics, histories, tuning, variants)
