"""The one error type of rollmatch's input boundaries, and the physical ranges it enforces."""

from __future__ import annotations

import numpy as np

__all__ = ["InputError", "Range"]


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
