"""The added metrics (registered with a ``compute`` function) of any fidelity's result.

Each fidelity hands :func:`with_added_metrics` its response to a sinusoidal steer as a
:class:`FunctionResponse` (exact transfer functions, the describing function at each
frequency, the swept sine's FRF estimate, or a stepped sine at each frequency asked for); the
added metrics land in :attr:`rollmatch.Metrics.extra` under their keys, NaN for unstable
designs, and from there in every table that lists metrics.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from rollmatch.core.errors import InputError
from rollmatch.core.registry import added_metrics

__all__ = ["FunctionResponse", "with_added_metrics"]


@dataclasses.dataclass(frozen=True)
class FunctionResponse:
    """A :class:`~rollmatch.core.registry.Response` from a function of frequency.

    Attributes
    ----------
    model : str
        The fidelity.
    frequency_hz : float
        The metric frequency [Hz].
    function : callable
        ``function(frequency_hz) -> {output: complex (N,)}`` per rad of steering-wheel angle.
    """

    model: str
    frequency_hz: float
    function: Callable

    def at(self, frequency_hz: float) -> dict:
        """{output: complex gain per rad of steering-wheel angle} at ``frequency_hz`` [Hz]."""
        f = float(frequency_hz)
        if not (np.isfinite(f) and f >= 0.0):
            raise InputError("frequency_hz", frequency_hz, "must be a finite frequency >= 0 Hz")
        return self.function(f)


def with_added_metrics(m, response: Callable | FunctionResponse):
    """``m`` (a :class:`~rollmatch.Metrics`) with every added metric in its ``extra``.

    Parameters
    ----------
    m : Metrics
        A fidelity's metrics.
    response : FunctionResponse or callable
        The response the metrics are computed from, or a function of no argument that makes
        it (called only when a metric is registered).
    """
    specs = added_metrics()
    if not specs:
        return m
    if not isinstance(response, FunctionResponse):
        response = response()
    stable = np.asarray(m.status) != "unstable"
    extra = dict(m.extra)
    for spec in specs:
        value = np.asarray(spec.compute(response), dtype=float)
        extra[spec.key] = np.where(stable, np.broadcast_to(value, stable.shape), np.nan)[()]
    return dataclasses.replace(m, extra=extra)
