"""Exceptions that name what was wrong and where."""

from __future__ import annotations


class FlexfmuError(Exception):
    """Base class of every error flexfmu raises on purpose."""


class InputError(FlexfmuError, ValueError):
    """Bad input data: a file, a field in it, or an argument.

    The message reads ``<where>: <field> = <value>: <reason>`` so that a user
    can find the offending entry without a debugger.
    """

    def __init__(self, reason: str, *, where: str = "", field: str = "", value=None):
        self.reason = reason
        self.where = str(where)
        self.field = field
        self.value = value
        parts = [p for p in (self.where, field and f"{field} = {value!r}") if p]
        super().__init__(": ".join(parts + [reason]))


class SolverError(FlexfmuError, RuntimeError):
    """A numerical procedure failed (singular matrix, no convergence, ...)."""
