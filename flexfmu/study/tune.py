"""``flexfmu tune``: the controller gains that minimise a study's objective, the sum of one
metric over the study's variants (a payload range, say), found by scipy's differential
evolution with each generation's candidates evaluated in parallel on the cluster, then
polished locally; written back as a scenario file."""

from __future__ import annotations

import re
from pathlib import Path

from scipy.optimize import differential_evolution

from ..errors import InputError
from ..scene import load_scene
from ..sim.output import check_folder
from ..sim.run import simulate
from .metrics import evaluate, reference_runs
from .sweep import close_client, open_client, plant_for, reduce_variants


class Objective:
    """The sum over the study's variants of the objective metric, at gains x (a picklable
    callable: the cluster's workers evaluate it; a failed run counts as infinite)."""

    def __init__(self, study, reduced: list, references: dict):
        self.study, self.reduced, self.references = study, reduced, references
        self.metric = next(m for m in study.metrics if m.name == study.tuning.objective)

    def __call__(self, x) -> float:
        gains = dict(zip(self.study.tuning.gains, map(float, x)))
        total = 0.0
        for variant, reduced in zip(self.study.variants, self.reduced):
            try:
                scene, plant = plant_for(self.study.scenario,
                                      {**self.study.values(variant), **gains}, reduced)
                r = simulate(scene, plant=plant)
            except Exception:  # noqa: BLE001 - gains the plant cannot run with are a bad candidate
                return float("inf")
            total += evaluate(self.metric, r.t, r.values, self.references)
        return total


def tuned_scenario(scenario: Path, gains: dict) -> str:
    """The scenario's text with its [controller] gains replaced (comments kept)."""
    text = scenario.read_text(encoding="utf-8-sig")
    for key, value in gains.items():
        table, name = key.rsplit(".", 1)
        section = re.search(rf"^\[{re.escape(table)}\][^\n]*\n(.*?)(?=^\[|\Z)", text,
                            re.M | re.S)
        line = re.compile(rf"^(\s*{re.escape(name)}\s*=\s*)[^#\n]*?(\s*(#.*)?)$", re.M)
        if section is None or not line.search(section.group(1)):
            raise InputError("not found in the scenario's text", where=str(scenario),
                             field=key, value=value)
        body = line.sub(lambda m: f"{m.group(1)}{value!r}{m.group(2)}", section.group(1),
                        count=1)
        text = text[:section.start(1)] + body + text[section.end(1):]
    return text


def tune(study, out, *, scheduler: str | None = None, workers: int | None = None):
    """(path of the tuned scenario, gains, objective value)."""
    tuning = study.tuning
    if tuning is None:
        raise InputError("has no [tune] table (gains, objective)", where=study.file,
                         field="tune", value=None)
    outside = [k for k in tuning.gains if not k.startswith("controller.")]
    if outside:
        raise InputError("tune varies the controller's gains (controller.<key>); sweep the "
                         "plant's values instead", where=study.file, field="tune.gains",
                         value=outside)
    out = check_folder(out, "--out")
    bodies, names = reduce_variants(study, study.variants)
    objective = Objective(study, [{n: bodies[h] for n, h in mine.items()} for mine in names],
                          reference_runs(study))
    client = open_client(scheduler, workers)
    try:
        def evaluate_all(fn, candidates):
            return client.gather(client.map(fn, list(candidates), pure=False))

        found = differential_evolution(objective, list(tuning.gains.values()),
                                       maxiter=tuning.maxiter, popsize=tuning.popsize,
                                       seed=tuning.seed, workers=evaluate_all,
                                       updating="deferred", polish=True, tol=1e-8)
    finally:
        close_client(client)
    gains = dict(zip(tuning.gains, map(float, found.x)))
    path = out / f"{Path(study.scenario).stem}_tuned.toml"
    path.write_text(tuned_scenario(Path(study.scenario), gains))
    load_scene(path)                                  # what was written reads back
    return path, gains, float(found.fun)
