"""The one error type of rollmatch's input boundaries, and the physical ranges it enforces."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["InputError", "Range", "check_number", "check_settings", "setting_defaults"]


class InputError(ValueError):
    """A bad input: names the field, the offending value and the rule it breaks.

    Parameters
    ----------
    field : str
        Where the bad value is, e.g. ``"paper-sedan.toml: front.track_mm"`` or ``"--speed-kmh"``.
    value : object
        The value that was given.
    rule : str
        What is wrong / what is allowed, e.g. ``"must be > 0"``.
    """

    def __init__(self, field: str, value, rule: str):
        self.field = field
        self.value = value
        self.rule = rule
        super().__init__(f"{field}: {rule} (got {value!r})")


class Range(tuple):
    """The physical range of a key, in file units: ``(low, high, why)``; ``low`` is excluded
    when ``open_low`` (a quantity that must be > 0 but may be tiny, e.g. a design's spring)."""

    def __new__(cls, low, high, why, open_low=False):
        return super().__new__(cls, (float(low), float(high), why, bool(open_low)))

    @property
    def text(self) -> str:
        low, high, why, open_low = self
        return f"must be in {'(' if open_low else '['}{low:g}, {high:g}] ({why})"

    def contains(self, arr) -> bool:
        low, high, _, open_low = self
        return bool(np.all((arr > low) if open_low else (arr >= low)) and np.all(arr <= high))


def check_number(where: str, value, rule: Range):
    """Validate one number (or array) against its physical range; return it as float or float
    array.

    Parameters
    ----------
    where : str
        The field, for the error message.
    value : float or array_like
        The value as read.
    rule : Range
        Its physical range.
    """
    if isinstance(value, bool) or not isinstance(value, int | float | np.ndarray | np.number):
        raise InputError(where, value, "must be a number")
    if isinstance(value, int | float | np.floating) and not isinstance(value, np.ndarray):
        x = float(value)  # a scalar (most keys): the same checks without array machinery
        if not math.isfinite(x):
            raise InputError(where, value, "must be finite (no NaN or inf)")
        low, high, _, open_low = rule
        if not ((x > low if open_low else x >= low) and x <= high):
            raise InputError(where, value, rule.text)
        return x
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise InputError(where, value, "must be finite (no NaN or inf)")
    if not rule.contains(arr):
        raise InputError(where, value, rule.text)
    return float(arr) if arr.ndim == 0 else arr



def setting_defaults(table: dict) -> dict:
    """The defaults of a procedure's settings table ({name: (default, Range)}).

    Parameters
    ----------
    table : dict
        The procedure's settings table.
    """
    return {k: v[0] for k, v in table.items()}


def check_settings(table: dict, **values) -> dict:
    """Validate a procedure's settings against ``table`` ({name: (default, Range)}): each a
    float in its range, or None where the default is None (an optional setting).

    Parameters
    ----------
    table : dict
        The procedure's settings table.
    **values
        The settings as given, by name.
    """
    out = {}
    for key, val in values.items():
        default, rule = table[key]
        out[key] = None if (val is None and default is None) else float(
            check_number(key, val, rule))
    return out
