"""Command line: ``flexfmu modes SOURCE`` and ``flexfmu run SCENARIO --out DIR``."""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
import warnings
from pathlib import Path

import numpy as np

from . import __version__
from .errors import FlexfmuError, InputError
from .fe.readers import read_full
from .modal.eigen import normal_modes
from .scene import load_scene


def _models(source: Path, nodes: Path | None):
    """(body name, FE model under its own supports) for every flexible body in SOURCE."""
    suffix = source.suffix.lower()
    if suffix == ".toml":
        scene = load_scene(source)
        for b in scene.flexible_bodies:
            if b.sid is not None:
                print(f"{b.name}: read from the SID file {b.sid}, which holds its modes only, "
                      "not its FE model: left out")
        return [(b.name, b.model) for b in scene.flexible_bodies if b.sid is None]
    if suffix == ".full":
        return [(source.stem, read_full(source, nodes=nodes))]
    raise FlexfmuError(f"{source}: unknown kind of file; give a scenario (.toml) or an "
                       "ANSYS .full file")


def cmd_modes(args) -> int:
    if args.csv is not None and args.csv.is_dir():
        raise InputError("is a folder: give the CSV file to write", field="--csv",
                         value=str(args.csv))
    if args.plot is not None:
        from .sim.output import check_folder
        check_folder(args.plot, "--plot")
    rows, figures = [], []
    for body, model in _models(Path(args.source), args.nodes):
        modes = normal_modes(model, args.count)
        if args.plot is not None:
            figures.append((body, model, modes))
        print(f"{body}: {model.n_nodes} nodes, {model.free.size} free DOFs, "
              f"{modes.n_rigid} rigid-body mode(s) left out")
        print(f"  {'mode':>4}  {'frequency [Hz]':>16}")
        for i, f in enumerate(modes.frequencies_hz, start=1):
            print(f"  {i:>4}  {f:>16.6f}")
            rows.append((body, i, f))
    if args.csv:
        from .sim.output import replace_atomically
        text = io.StringIO()
        w = csv.writer(text)
        w.writerow(["body", "mode", "frequency_hz"])
        w.writerows((b, i, repr(float(f))) for b, i, f in rows)
        args.csv.parent.mkdir(parents=True, exist_ok=True)
        replace_atomically({args.csv: lambda fh: fh.write(text.getvalue().encode())})
    if figures:
        from .post.modes import save_mode_figures
        for path in save_mode_figures(figures, args.plot):
            print(f"  figure: {path}")
    return 0


def cmd_run(args) -> int:
    from .post.plots import plot_result
    from .sim.output import prepare, read_csv, write_set
    from .sim.plant import build_plant
    from .sim.run import Result, SimulationFailed, SimulationInterrupted, simulate

    source = Path(args.scenario)
    scene = load_scene(source)
    reference = None
    if args.compare is not None:               # before the run: a bad file costs nothing
        t, values = read_csv(args.compare)
        reference = Result(args.compare.stem, t, values)
    if not (math.isfinite(args.exaggerate) and args.exaggerate > 0):
        raise InputError("must be finite and > 0", field="--exaggerate", value=args.exaggerate)
    prepare(args.out, source.stem)              # before the run: nothing computed is lost
    plant = build_plant(scene)
    try:
        result = simulate(scene, plant=plant, progress=True, motion=args.animate or args.vtk)
    except SimulationFailed as exc:
        interrupted = isinstance(exc, SimulationInterrupted)
        reason = "interrupted" if interrupted else str(exc)
        csv_path, npz_path = write_set(exc.partial, args.out, source.stem, partial=reason)
        print(f"flexfmu: {'stopped' if interrupted else 'error'}: {exc}\n  the "
              f"{exc.partial.t.size} samples so far are in {csv_path} and {npz_path}, "
              "marked as partial", file=sys.stderr)
        return 130 if interrupted else 1
    csv_path, _ = write_set(result, args.out, source.stem)
    print(f"{scene.name}: {result.t.size} samples to {csv_path}; largest constraint "
          f"residual {result.max_constraint_residual:.2g}")
    for label in result.removed_constraints:
        print(f"  redundant constraint removed: {label}")
    if plant.stiffening:
        print(f"  {plant.stiffening}")
    if args.plot or reference is not None:
        figures = plot_result(result, scene, args.out, reference, source.stem)
        for p in figures:
            print(f"  figure: {p}")
        if not figures:
            print("  no figures: the scene has no sensors")
    if args.animate:
        from .post.animate import animate
        for p in animate(result, plant, args.out / f"{source.stem}.gif", args.exaggerate):
            print(f"  animation: {p}")
    if args.vtk:
        from .post.vtk import write_vtk
        pvd, frames = write_vtk(result, plant, args.out, source.stem)
        print(f"  ParaView: {pvd} ({frames} instants)")
    return 0


def cmd_sweep(args) -> int:
    from .study.spec import load_study
    from .study.sweep import sweep
    study = load_study(args.study)
    table, rows = sweep(study, args.out, scheduler=args.scheduler, workers=args.workers,
                        via=args.via)
    failed = [r for r in rows if r["error"]]
    print(f"{study.name}: {len(rows)} runs to {table}" +
          (f"; {len(failed)} failed (their error is in the table)" if failed else ""))
    return 0


def cmd_tune(args) -> int:
    from .study.spec import load_study
    from .study.tune import tune
    study = load_study(args.study)
    path, gains, value = tune(study, args.out, scheduler=args.scheduler, workers=args.workers)
    print(f"{study.name}: {study.tuning.objective} = {value:.6g} at " +
          ", ".join(f"{k} = {v:.6g}" for k, v in gains.items()) + f"; scenario {path}")
    return 0


def _assignments(items) -> dict:
    """NAME=VALUE pairs of the command line as numbers."""
    out = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        try:
            number = float(value)
        except ValueError:
            number = None
        if not sep or number is None or not math.isfinite(number):
            raise InputError("must be NAME=NUMBER", field="--inputs", value=item)
        out[name] = number
    return out


def cmd_linearize(args) -> int:
    from .sim.linearize import linearize
    model = linearize(load_scene(args.scenario), _assignments(args.inputs), args.at)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    path = model.save(args.out)
    poles = np.linalg.eigvals(model.A)
    print(f"{path}: {len(model.states)} states, {len(model.inputs)} inputs, "
          f"{len(model.outputs)} outputs; poles up to {np.abs(poles).max() / 2 / np.pi:.4g} Hz, "
          f"{int(np.sum(np.abs(poles) < 1e-6))} at zero, {int(np.sum(poles.real > 1e-9))} "
          "unstable")
    return 0


def cmd_export_sid(args) -> int:
    from .modal.sid import write_sid
    from .sim.plant import reduce_body
    scene = load_scene(args.scenario)
    spec = next((b for b in scene.flexible_bodies if b.name == args.body), None)
    if spec is None:
        raise InputError(f"no such flexible body; the scene has "
                         f"{[b.name for b in scene.flexible_bodies]}", where=args.scenario,
                         field="bodies", value=args.body)
    body = reduce_body(scene, spec)
    try:
        path = write_sid(body, args.output)
    except InputError as exc:
        raise InputError(exc.reason, where=args.scenario, field=f"bodies.{args.body}.{exc.field}",
                         value=None) from None
    print(f"{args.body}: {body.n_modes} modes, {body.node_ids.size} nodes to {path}")
    return 0


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="flexfmu",
        description="Flexible multibody dynamics: FE models, modal reduction, simulation, FMU.")
    p.add_argument("--version", action="version", version=f"flexfmu {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    m = sub.add_parser(
        "modes", help="natural frequencies of the flexible bodies in a scenario or FE file",
        description="Natural frequencies of each flexible body's FE model under the supports "
                    "the scene (or file) puts on that body directly, lowest first; rigid-body "
                    "modes are left out.")
    m.add_argument("source", help="scenario file (.toml) or ANSYS stiffness/mass file (.full)")
    m.add_argument("--count", type=int, default=10, help="modes per body (default 10)")
    m.add_argument("--csv", type=Path, help="also write columns body,mode,frequency_hz here")
    m.add_argument("--plot", type=Path, metavar="DIR",
                   help="also draw each body's mode shapes, with their frequencies, into DIR")
    m.add_argument("--nodes", type=Path, help="node coordinates for a .full file (.rst, .cdb or "
                   "NLIST text; default: a .rst or .cdb of the same name beside it)")
    m.set_defaults(func=cmd_modes)
    r = sub.add_parser(
        "run", help="simulate a scenario and write its sensors",
        description="Simulate SCENARIO and write DIR/<stem>.csv (header t,<sensors>, one row "
                    "per output instant) and DIR/<stem>.npz.")
    r.add_argument("scenario", help="scenario file (.toml)")
    r.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    r.add_argument("--plot", action="store_true", help="also write PNG figures")
    r.add_argument("--animate", action="store_true",
                   help="also write DIR/<stem>.gif (and .mp4 where ffmpeg exists): the bodies "
                        "in motion")
    r.add_argument("--exaggerate", type=float, default=1.0, metavar="FACTOR",
                   help="draw the elastic deformation FACTOR times larger in the animation "
                        "(default 1: to scale)")
    r.add_argument("--vtk", action="store_true",
                   help="also write DIR/<stem>.pvd with DIR/<stem>_vtk/*.vtu: a ParaView time "
                        "series of the bodies (displacement, stress)")
    r.add_argument("--compare", type=Path, metavar="REF.csv",
                   help="draw a reference run (a CSV as this command writes) over the "
                        "figures, with the difference (implies --plot)")
    r.set_defaults(func=cmd_run)
    w = sub.add_parser(
        "sweep", help="run every variant of a study on dask.distributed",
        description="Run the variants of STUDY (docs/study_format.md) as tasks on a Dask "
                    "cluster and write DIR/<study>.csv (a row per run: its values, metrics "
                    "and error), DIR/<study>_summary.png and DIR/<study>_runs.jsonl; run again, "
                    "it runs only what is missing.")
    tu = sub.add_parser(
        "tune", help="the controller gains that minimise a study's objective",
        description="Differential evolution over the [tune] gains of STUDY, the candidates of "
                    "each generation run in parallel on a Dask cluster; writes "
                    "DIR/<scenario>_tuned.toml.")
    for command in (w, tu):
        command.add_argument("study", type=Path, help="study file (.toml)")
        command.add_argument("--out", type=Path, required=True, metavar="DIR",
                             help="output folder")
        command.add_argument("--scheduler", metavar="ADDRESS",
                             help="a running Dask scheduler (default: a local cluster of "
                                  "processes)")
        command.add_argument("--workers", type=int, metavar="N",
                             help="worker processes of the local cluster (default: the cores)")
    lin = sub.add_parser(
        "linearize", help="the plant linearized about an operating point (A, B, C, D)",
        description="The open-loop plant of SCENARIO (its controller left out) linearized in "
                    "minimal coordinates about its static equilibrium under the inputs, its "
                    "initial state or the state its run reaches at a time: x' = A x + B u, "
                    "y = C x + D u with the scene's inputs and "
                    "sensors, written as .npz or MATLAB .mat (ss(A, B, C, D)).")
    lin.add_argument("scenario", help="scenario file (.toml)")
    lin.add_argument("--at", default="static", metavar="static|initial|t=T",
                     help="the operating point: the static equilibrium (default), the initial "
                          "state, or the state the scene's run reaches at T seconds")
    lin.add_argument("--inputs", nargs="*", metavar="NAME=VALUE",
                     help="input values at the operating point (default: the scene's)")
    lin.add_argument("--out", type=Path, required=True, metavar="FILE",
                     help="the model: FILE.npz or FILE.mat")
    lin.set_defaults(func=cmd_linearize)
    sid = sub.add_parser(
        "export-sid", help="write a flexible body as Standard Input Data (SID)",
        description="Write the reduced flexible body BODY of SCENARIO (as the scene reduces "
                    "it, before any rigid body is lumped into it) as a SID text file: its "
                    "inertia invariants, modal mass, stiffness and damping, and the node "
                    "shapes (docs/sid.md). A scene reads it back with `sid = \"FILE\"`.")
    sid.add_argument("scenario", help="scenario file (.toml)")
    sid.add_argument("body", help="name of a flexible body of the scene")
    sid.add_argument("-o", "--output", type=Path, required=True, metavar="FILE",
                     help="the SID file to write")
    sid.set_defaults(func=cmd_export_sid)
    w.add_argument("--via", choices=("process", "fmu"), default="process",
                   help="run in-process (default) or through the scenario's FMU, built once "
                        "into DIR (then only controller.* and output.* can vary)")
    w.set_defaults(func=cmd_sweep)
    tu.set_defaults(func=cmd_tune)
    return p


def _warning_line(message, category, filename, lineno, line=None) -> str:
    """Warnings as one line a user reads, not a source location."""
    return f"flexfmu: warning: {message}\n"


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    shown, warnings.formatwarning = warnings.formatwarning, _warning_line
    try:
        return args.func(args)
    except FlexfmuError as exc:
        print(f"flexfmu: error: {exc}", file=sys.stderr)
        return 2
    finally:
        warnings.formatwarning = shown
