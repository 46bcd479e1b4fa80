"""A reduced body is computed once per FE input and reduction, then read from disk."""

from __future__ import annotations

import os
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


def reduce_cached(model: FEModel, reduction: Reduction = Reduction(), *,
                  cache_dir=None) -> ReducedBody:
    """:func:`reduce`, reusing ``<cache_dir>/<name>-<hash>.npz`` when it exists."""
    key = source_hash(model, reduction)
    path = Path(cache_dir or default_cache_dir()) / f"{model.name}-{key[:20]}.npz"
    if path.exists():
        try:
            body = ReducedBody.load(path)
        except InputError:
            body = None                        # stale or damaged: recompute and overwrite
        if body is not None and body.source_hash == key:
            return body
    body = reduce(model, reduction)
    body.save(path)
    return body
