"""A reduced body is computed once per FE input and reduction, then read from disk. The
cache is best-effort: a damaged file is computed again and a folder that cannot be written
is left alone, each with a warning; neither stops a run."""

from __future__ import annotations

import os
import warnings
from pathlib import Path

from ..errors import InputError
from ..fe.model import FEModel
from .reduced_body import ReducedBody, Reduction, reduce, source_hash


def default_cache_dir() -> Path:
    """``$FLEXFMU_CACHE_DIR``, else ``$XDG_CACHE_HOME/flexfmu``, else ``~/.cache/flexfmu``."""
    if os.environ.get("FLEXFMU_CACHE_DIR"):
        return Path(os.environ["FLEXFMU_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "flexfmu"


class CacheWarning(UserWarning):
    """The reduced-body cache could not be read or written; the run goes on without it."""


def reduce_cached(model: FEModel, reduction: Reduction = Reduction(), *,
                  cache_dir=None) -> ReducedBody:
    """:func:`reduce`, reusing ``<cache_dir>/<name>-<hash>.npz`` when it exists."""
    key = source_hash(model, reduction)
    path = Path(cache_dir or default_cache_dir()) / f"{model.name}-{key[:20]}.npz"
    if path.is_file():
        try:
            body = ReducedBody.load(path)
        except InputError as exc:
            warnings.warn(CacheWarning(f"{exc}; computing it again"), stacklevel=2)
            body = None
        if body is not None and body.source_hash == key:
            return body
    body = reduce(model, reduction)
    try:
        body.save(path)
    except OSError as exc:
        warnings.warn(CacheWarning(f"the reduced body is not cached: cannot write {path} "
                                   f"({exc.strerror or exc})"), stacklevel=2)
    return body
