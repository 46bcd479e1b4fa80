"""A run's files as one set, ``DIR/<stem>.csv`` and ``DIR/<stem>.npz``: the folder is
checked before the run, and the files are written under temporary names and then renamed,
so that it holds the whole new set or, after a failure or an interrupt, a new set that says
it is partial (a last CSV line ``# partial: <reason>``, an NPZ entry ``partial``); never a
new file beside an old one."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from ..errors import InputError

SUFFIXES = (".csv", ".npz")


def check_folder(folder, option: str) -> Path:
    """Create ``folder`` and check that files can be written there (raises InputError
    naming the command-line ``option`` and what is in the way)."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise InputError("is a file, not a folder", field=option, value=str(folder))
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".flexfmu.", suffix=".probe"):
            pass
    except OSError as exc:
        raise InputError(f"cannot write there ({exc.strerror})", field=option,
                         value=str(folder)) from None
    return folder


def prepare(folder, stem: str) -> Path:
    """:func:`check_folder` for ``--out``, and that nothing but files is in the way of the
    set."""
    folder = check_folder(folder, "--out")
    for suffix in SUFFIXES:
        target = folder / f"{stem}{suffix}"
        if target.exists() and not target.is_file():
            raise InputError("is in the way of the output file (not a regular file)",
                             field="--out", value=str(target))
    return folder


def replace_atomically(writers: dict) -> list[Path]:
    """Write each ``path: write(file object)`` under a temporary name beside it, then rename
    them all into place (the first path last); nothing is left behind on failure."""
    paths = list(writers)
    temporary = [p.with_name(f".{p.name}.tmp") for p in paths]
    try:
        for tmp, write in zip(temporary, writers.values()):
            with tmp.open("wb") as fh:
                write(fh)
        for tmp, path in zip(temporary[::-1], paths[::-1]):
            os.replace(tmp, path)
    finally:
        for tmp in temporary:
            tmp.unlink(missing_ok=True)
    return paths


def write_set(result, folder, stem: str, *, partial: str | None = None) -> tuple[Path, Path]:
    """Write the CSV (header ``t,<sensors>``) and the NPZ of ``result``; ``partial``: the
    reason the run stopped early, recorded in both. Returns (csv path, npz path)."""
    folder = Path(folder)
    names = list(result.values)
    table = np.column_stack([result.t] + [result.values[n] for n in names]) if result.t.size \
        else np.zeros((0, 1 + len(names)))
    arrays = {"t": result.t, **{f"sensor_{k}": v for k, v in result.values.items()}}
    if partial is not None:
        arrays["partial"] = np.array(partial)

    def write_csv(fh):
        np.savetxt(fh, table, delimiter=",", header=",".join(["t"] + names), comments="",
                   fmt="%.17g")
        if partial is not None:
            fh.write(f"# partial: {partial}\n".encode())

    csv_path, npz_path = (folder / f"{stem}{suffix}" for suffix in SUFFIXES)
    replace_atomically({csv_path: write_csv, npz_path: lambda fh: np.savez(fh, **arrays)})
    return csv_path, npz_path


def read_csv(path) -> tuple[np.ndarray, dict]:
    """(t, name -> values) of a run's CSV as :func:`write_set` writes it (header
    ``t,<sensors>``, ``#`` lines ignored), checked: a clear error names what is wrong."""
    path = Path(path)
    if not path.is_file():
        raise InputError("no such file", field="--compare", value=str(path))
    try:
        lines = [line for line in path.read_text(encoding="utf-8").splitlines()
                 if line.strip() and not line.startswith("#")]
    except UnicodeDecodeError:
        raise InputError("is not UTF-8 text: not a run's CSV", where=str(path), field="file",
                         value=path.name) from None
    header = lines[0].split(",") if lines else []
    if not header or header[0] != "t" or len(set(header)) != len(header):
        raise InputError("the first line must be t,<sensor names> (distinct)", where=str(path),
                         field="header", value=lines[0] if lines else "")
    try:
        table = np.array([[float(x) for x in line.split(",")] for line in lines[1:]], float)
    except ValueError as exc:
        raise InputError(f"not a number: {exc}", where=str(path), field="rows",
                         value=None) from None
    if table.ndim != 2 or table.shape[1] != len(header) or not np.all(np.isfinite(table)):
        raise InputError(f"needs rows of {len(header)} finite numbers", where=str(path),
                         field="rows", value=table.shape)
    if np.any(np.diff(table[:, 0]) <= 0):
        raise InputError("t must increase from row to row", where=str(path), field="t",
                         value=None)
    return table[:, 0], {name: table[:, k] for k, name in enumerate(header) if k}
