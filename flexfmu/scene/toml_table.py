"""Strict, typed access to a TOML table that names the file and key path in every error."""

from __future__ import annotations

import difflib
import math
import re
import tomllib
from pathlib import Path

from ..errors import InputError

_MISSING = object()


MAX_SCENARIO_BYTES = 16 * 2**20      # a scenario is text of a few kB; FE data sits beside it


def read_toml(path, overrides: dict | None = None) -> "Table":
    """The root table of a scenario file: UTF-8 text (a leading byte-order mark is allowed),
    TOML; anything else is an error that says what the file is instead. ``overrides``:
    dotted key -> number, set before the file is read (see :func:`override`)."""
    path = Path(path)
    if path.is_dir():
        raise InputError("is a folder, not a scenario file (.toml)", where=str(path))
    if path.suffix.lower() != ".toml":
        raise InputError(f"is not a scenario file: a .toml file is expected (FE files such as "
                         f"{path.suffix or 'this'} go in a scenario's [bodies.<name>.fe])",
                         where=str(path))
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise InputError("file not found", where=str(path)) from None
    except OSError as exc:
        raise InputError(f"cannot read the scenario file ({exc.strerror})", where=str(path)) from None
    if len(raw) > MAX_SCENARIO_BYTES:
        raise InputError(f"is {len(raw)} bytes, more than a scenario file holds", where=str(path))
    if raw[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise InputError("is UTF-16 text: save it as UTF-8", where=str(path))
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"is not UTF-8 text (byte {exc.start}): save it as UTF-8",
                         where=str(path)) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not valid TOML ({exc})", where=str(path)) from None
    for key, value in (overrides or {}).items():
        override(data, key, value, str(path))
    return Table(data, str(path), "")


def override(data: dict, key: str, value, where: str) -> None:
    """Set the number at dotted ``key`` of a scenario's data to ``value`` (see
    :func:`number_at`; an integer stays one)."""
    node, last, old = _number_at(data, key, where)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError("must be a finite number", where=where, field=key, value=value)
    if isinstance(old, int) and float(value) != int(value):
        raise InputError(f"must be a whole number (the scenario has {old})", where=where,
                         field=key, value=value)
    node[last] = int(value) if isinstance(old, int) else float(value)


def number_at(data: dict, key: str, where: str):
    """The number at dotted ``key`` of a scenario's data: tables by their keys, an array of
    tables ([[joints]], [[loads]], [[sensors]]) by the entry's name, e.g.
    ``bodies.tip_mass.mass``, ``controller.kp``, ``loads.motor.signal.value``; an error
    naming the key unless it exists and holds a number."""
    return _number_at(data, key, where)[2]


def _number_at(data: dict, key: str, where: str):
    node, parts = data, key.split(".")
    for depth, part in enumerate(parts[:-1]):
        if isinstance(node, list):
            named = [t for t in node if isinstance(t, dict) and t.get("name") == part]
            node = named[0] if len(named) == 1 else None
        else:
            node = node.get(part) if isinstance(node, dict) else None
        if node is None:
            raise InputError("no such table in the scenario", where=where,
                             field=".".join(parts[:depth + 1]), value=part)
    last = parts[-1]
    old = node.get(last) if isinstance(node, dict) else None
    if isinstance(old, bool) or not isinstance(old, (int, float)):
        raise InputError("is not a number in the scenario: only numbers can vary",
                         where=where, field=key, value=old)
    return node, last, old


class Table:
    """A TOML table; every key read is recorded so :meth:`done` can reject unknown keys."""

    def __init__(self, data: dict, file: str, prefix: str):
        self.data, self.file, self.prefix = data, file, prefix
        self._used: set[str] = set()

    def path(self, key: str) -> str:
        return f"{self.prefix}.{key}" if self.prefix else key

    def error(self, key: str, reason: str, value=None) -> InputError:
        return InputError(reason, where=self.file, field=self.path(key), value=value)

    def __contains__(self, key):
        return key in self.data

    def raw(self, key, default=_MISSING):
        self._used.add(key)
        if key not in self.data:
            if default is _MISSING:
                near = difflib.get_close_matches(key, [k for k in self.data if k not in self._used], 1)
                hint = f" (is {near[0]!r} a misspelling of it?)" if near else ""
                raise self.error(key, "required key is missing" + hint)
            return default
        return self.data[key]

    def number(self, key, default=_MISSING, *, positive=False, minimum=None) -> float:
        v = self.raw(key, default)
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.error(key, "must be a finite number", v)
        if positive and v <= 0:
            raise self.error(key, "must be > 0", v)
        if minimum is not None and v < minimum:
            raise self.error(key, f"must be >= {minimum}", v)
        return float(v)

    def integer(self, key, default=_MISSING, *, minimum=None) -> int:
        v = self.raw(key, default)
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, int) or (minimum is not None and v < minimum):
            raise self.error(key, "must be a whole number" + (f" >= {minimum}" if minimum is not None else ""), v)
        return v

    def string(self, key, default=_MISSING, *, choices=None) -> str:
        v = self.raw(key, default)
        if not isinstance(v, str):
            raise self.error(key, "must be a string", v)
        if choices is not None and v not in choices:
            raise self.error(key, f"must be one of {sorted(choices)}", v)
        return v

    def boolean(self, key, default=_MISSING) -> bool:
        v = self.raw(key, default)
        if not isinstance(v, bool):
            raise self.error(key, "must be true or false", v)
        return v

    def name(self, key, default=_MISSING) -> str:
        """A name that becomes a CSV column, an FMU variable or a file name: a letter or
        underscore, then letters, digits and underscores."""
        v = self.string(key, default)
        check_name(v, lambda reason: self.error(key, reason, v))
        return v

    def numbers(self, key, default=_MISSING, *, length=None) -> list[float]:
        v = self.raw(key, default)
        ok = isinstance(v, list) and all(
            not isinstance(x, bool) and isinstance(x, (int, float)) and math.isfinite(x) for x in v)
        if not ok or (length is not None and len(v) != length):
            what = f"{length} finite numbers" if length else "a list of finite numbers"
            raise self.error(key, f"must be {what}", v)
        return [float(x) for x in v]

    def table(self, key, default=_MISSING) -> "Table":
        v = self.raw(key, default)
        if not isinstance(v, dict):
            raise self.error(key, "must be a table", v)
        return Table(v, self.file, self.path(key))

    def tables(self, key) -> list["Table"]:
        """An array of tables (``[[key]]``); empty if absent."""
        v = self.raw(key, [])
        if not isinstance(v, list) or not all(isinstance(x, dict) for x in v):
            raise self.error(key, "must be an array of tables ([[...]])", v)
        return [Table(x, self.file, f"{self.path(key)}[{i}]") for i, x in enumerate(v)]

    def items(self):
        """(name, Table) for every sub-table, marking all keys as used."""
        for key in self.data:
            yield key, self.table(key)

    def done(self) -> None:
        """Raise on keys that were never read: a misspelt option must not pass silently."""
        unknown = sorted(set(self.data) - self._used)
        if unknown:
            raise self.error(unknown[0], f"unknown key (known here: {sorted(self._used)})",
                             self.data[unknown[0]])


NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def check_name(value, error) -> None:
    """Raise ``error(reason)`` unless ``value`` is identifier-like (see :meth:`Table.name`)."""
    if not isinstance(value, str) or not NAME.fullmatch(value):
        raise error("must be a name: a letter or underscore, then letters, digits and "
                    "underscores (it becomes a column, a variable or a file name)")
