"""``flexfmu sweep``: every variant of a study as a task on dask.distributed, the results
gathered into one table.

- The client reduces each distinct flexible body once (by the hash of its FE data and
  reduction) and scatters the reduced bodies to the workers; a task reads its variant of
  the scenario without FE work and builds its plant from them.
- A worker keeps the plants it built (a few, by structure) and reuses one for a variant that
  differs only in its controller.
- Each finished run is appended to ``DIR/<study>_runs.jsonl`` at once: a sweep started again
  runs only what is missing, and a task lost with its worker is run again by Dask.
- A run that fails is a row with its error.
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
from dataclasses import replace
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ..errors import FlexfmuError, InputError
from ..modal.reduced_body import source_hash
from ..scene import load_scene
from ..sim.kernel import choose_kernel
from ..sim.output import check_folder
from ..sim.plant import build_plant, reduce_body
from ..sim.run import simulate
from .metrics import evaluate, reference_runs
from .via_fmu import check_variable, run_fmu

PLANTS_KEPT = 8       # plants a worker keeps for reuse
CONNECT_TIMEOUT = 10  # s: how long a --scheduler address is tried


def run_key(study, variant: dict, via: str) -> str:
    """What a run's row depends on: the scenario's text, the variant, metrics, engine."""
    h = hashlib.sha1(Path(study.scenario).read_bytes())
    h.update(json.dumps([sorted(study.values(variant).items()),
                         [m.__dict__ for m in study.metrics], via],
                        sort_keys=True, default=str).encode())
    return h.hexdigest()[:16]


def reduce_variants(study, variants: list, cache_dir=None) -> tuple[dict, list]:
    """(hash -> ReducedBody for every distinct flexible body, and per variant its body
    name -> hash), each reduced once; when no variant changes a material or a flexible
    body's table, all share the bodies of the scenario with the study's fixed values. A
    variant that cannot be read or reduced gets no bodies: its task meets the same error
    and records it."""
    bodies = {}

    def reduced_of(scene) -> dict:
        mine = {}
        for spec in scene.flexible_bodies:
            key = source_hash(spec.model, spec.reduction) if spec.sid is None else \
                f"sid {spec.sid.resolve()}"
            if key not in bodies:
                bodies[key] = reduce_body(scene, spec, cache_dir)
            mine[spec.name] = key
        return mine

    base = load_scene(study.scenario, overrides=study.fixed)
    fe = ("materials.", *(f"bodies.{b.name}." for b in base.flexible_bodies))
    if not any(k.startswith(fe) for variant in variants for k in variant):
        return bodies, [reduced_of(base)] * len(variants)
    names = []
    for variant in variants:
        try:
            names.append(reduced_of(load_scene(study.scenario, overrides=study.values(variant))))
        except FlexfmuError:
            names.append({})
    return bodies, names


_plants: dict = {}    # this process's plants: structure -> Plant (a worker's reuse)


def plant_for(scenario, variant: dict, reduced: dict):
    """A plant for the variant: one built before for the same scenario and values except
    the controller's, with the kernel's controller taken from this variant, or a new one."""
    scene = load_scene(scenario, with_fe=False, overrides=variant)
    structure = json.dumps([str(scenario), sorted((k, v) for k, v in variant.items()
                                                  if not k.startswith("controller."))])
    plant = _plants.get(structure)
    if plant is None:
        plant = build_plant(scene, reduced=reduced)
        if len(_plants) >= PLANTS_KEPT:
            _plants.pop(next(iter(_plants)))
        _plants[structure] = plant
    elif plant.scene.controller != scene.controller:
        plant = replace(plant, scene=scene)
        plant.kernel, plant.engine = choose_kernel(plant)
    return scene, plant


def run_variant(study, variant: dict, reduced: dict, references: dict, run: int, key: str,
                histories: str | None, fmu: str | None = None) -> dict:
    """One run as a table row: run number, key, the variant's values, the metrics, error;
    in-process from the reduced bodies, or through ``fmu``."""
    row = {"run": run, "key": key, **variant, "error": ""}
    try:
        if fmu is None:
            scene, plant = plant_for(study.scenario, study.values(variant), reduced)
            result = simulate(scene, plant=plant)
            t, values = result.t, result.values
        else:
            t, values = run_fmu(fmu, load_scene(study.scenario, with_fe=False,
                                                overrides=study.values(variant)))
        for m in study.metrics:
            row[m.name] = evaluate(m, t, values, references)
        if histories:
            np.savez(Path(histories) / f"run_{run:05d}.npz", t=t,
                     **{f"sensor_{k}": v for k, v in values.items()})
    except Exception as exc:  # noqa: BLE001 - a study records every failure as its row
        row["error"] = f"{type(exc).__name__}: {exc}"
        for m in study.metrics:
            row.setdefault(m.name, float("nan"))
    return row


def open_client(scheduler: str | None, workers: int | None):
    """A dask.distributed Client: of the scheduler at ``scheduler``, or of a LocalCluster
    of ``workers`` processes (default: the machine's cores), one thread each."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise InputError("needs dask.distributed: pip install -e '.[sweep]'",
                         field="flexfmu sweep", value=None) from None
    if scheduler:
        try:
            return Client(scheduler, timeout=CONNECT_TIMEOUT)
        except OSError as exc:
            raise InputError(f"no Dask scheduler answers there ({exc})", field="--scheduler",
                             value=scheduler) from None
    if workers is not None and workers < 1:
        raise InputError("must be at least 1", field="--workers", value=workers)
    n = workers or os.cpu_count() or 1
    return Client(LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=None))


def close_client(client) -> None:
    """Close the client and the LocalCluster it started, if it did."""
    client.close()
    cluster = getattr(client, "cluster", None)
    if cluster is not None:
        cluster.close()


def _done(runs_file: Path) -> dict:
    """key -> row of the runs already in the file; a line torn by an interrupted write is
    dropped from the file, so that the rows appended next start on a line of their own."""
    rows, lines = {}, []
    if runs_file.is_file():
        text = runs_file.read_text()
        for line in text.splitlines():
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            rows[row["key"]] = row
            lines.append(line)
        if len(lines) != len(text.splitlines()) or (text and not text.endswith("\n")):
            runs_file.write_text("".join(line + "\n" for line in lines))
    return rows


def sweep(study, out, *, scheduler: str | None = None, workers: int | None = None,
          via: str = "process", progress: bool = True) -> tuple[Path, list]:
    """Run the variants of ``study`` not yet in ``out``, in-process or ``via`` "fmu" (the
    FMU of the scenario, built once into ``out``); write the table (CSV, and Parquet when
    pyarrow is there) and the summary figure. Returns (CSV path, rows)."""
    out = check_folder(out, "--out")
    if via == "fmu":
        check_variable(study)
    runs_file = out / f"{study.name}_runs.jsonl"
    histories = None
    if study.histories:
        histories = out / f"{study.name}_histories"
        histories.mkdir(exist_ok=True)
    keys = [run_key(study, v, via) for v in study.variants]
    done = _done(runs_file)
    todo = [k for k, key in enumerate(keys) if key not in done]
    if todo:
        fmu = None
        if via == "fmu":
            from fmu_build.build import build_fmu
            fmu = str(build_fmu(study.scenario, out / f"{study.name}.fmu"))
            bodies, names = {}, [{} for _ in todo]
        else:
            bodies, names = reduce_variants(study, [study.variants[k] for k in todo])
        references = reference_runs(study)
        client = open_client(scheduler, workers)
        try:
            shipped = client.scatter(bodies, broadcast=True) if bodies else {}
            futures = [client.submit(run_variant, study, study.variants[k],
                                     {name: shipped[h] for name, h in mine.items()},
                                     references, k, keys[k], str(histories) if histories else None,
                                     fmu, key=f"run-{keys[k]}", pure=False)
                       for k, mine in zip(todo, names)]
            _collect(client, futures, runs_file, done, progress)
        finally:
            close_client(client)
    rows = [done[key] for key in keys]
    return write_table(study, out, rows), rows


def _collect(client, futures, runs_file: Path, done: dict, progress: bool) -> None:
    """Append each row as its run finishes (whatever the order), with a progress bar."""
    from distributed import as_completed
    with runs_file.open("a") as fh, tqdm(total=len(futures), disable=None if progress else True,
                                         unit="run") as bar:
        for future in as_completed(futures):
            row = future.result()
            fh.write(json.dumps(row) + "\n")
            fh.flush()
            done[row["key"]] = row
            bar.update(1)


def write_table(study, out: Path, rows: list) -> Path:
    """``<study>.csv`` (and ``.parquet`` with pyarrow) of the rows, and the summary figure."""
    columns = ["run", *study.parameters, *(m.name for m in study.metrics), "error"]
    path = out / f"{study.name}.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        for row in rows:
            w.writerow([repr(row[c]) if isinstance(row[c], float) else row[c] for c in columns])
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        pass
    else:
        pq.write_table(pa.Table.from_pydict({c: [r[c] for r in rows] for c in columns}),
                       out / f"{study.name}.parquet")
    if study.parameters and study.metrics:
        from .figures import summary_figure
        summary_figure(study, rows, out / f"{study.name}_summary.png")
    return path
