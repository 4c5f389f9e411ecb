"""The virtual swept-sine test: simulate the nonlinear vehicle under the paper's steer (Table 2),
estimate the FRFs from the simulated signals and compute the six metrics from them."""

from __future__ import annotations

import dataclasses

import numpy as np

from .errors import InputError
from .maneuvers import SineSweep
from .nonlinear import time_outside_slip_range, time_response
from .results import SweepResult, concat
from .spectral import estimate_frf, metrics_from_frf

__all__ = ["sine_sweep", "DEFAULT_TAIL_S", "DEFAULT_STEP_S"]

DEFAULT_TAIL_S = 4.0  # ring-down after the 20 s record, for the FRF estimate [s]
DEFAULT_STEP_S = 0.025  # internal RK4 step [s] (docs/nonlinear.md)
CHUNK = 4096  # designs per simulation chunk (bounded memory)


def sine_sweep(
    vehicle,
    designs=None,
    amplitude_deg=24.5,
    speed_kmh=100.0,
    frequency_hz=0.5,
    sweep: SineSweep | None = None,
    step_s=DEFAULT_STEP_S,
    tail_s=DEFAULT_TAIL_S,
    relaxation_length_mm=0.0,
    progress=None,
    backend=None,
    chunk=None,
    coherence=True,
    metrics_only=False,
) -> SweepResult:
    """Nonlinear swept-sine simulation, FRF estimate and metrics for one or N designs.

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle.
    designs : array_like, shape (N, 4), optional
        Design rows (front/rear spring [N/mm], front/rear bar [N·m/rad]).
    amplitude_deg : float
        Steering-wheel amplitude [deg] (ignored when ``sweep`` is given).
    speed_kmh : float
        Forward speed [km/h].
    frequency_hz : float
        Metric frequency [Hz].
    sweep : SineSweep, optional
        The input; default the paper's Table 2 with ``amplitude_deg``.
    step_s : float
        Internal RK4 step [s].
    tail_s : float
        Ring-down simulated after the record for the FRF estimate [s].
    relaxation_length_mm : float
        Tyre relaxation length [mm] (0: none).
    progress : callable, optional
        Called with the fraction done.
    backend : Backend, optional
        Where chunks of designs are simulated (e.g. :class:`rollmatch.backends.DaskBackend`);
        the results do not depend on it.
    chunk : int, optional
        Designs per task with a backend [-] (default: N split over twice the workers).
    coherence : bool
        Estimate the coherence too (False saves time when only the metrics are wanted).
    metrics_only : bool
        Return only the metrics (``simulation`` and ``frf`` are None): what an optimiser or a
        scale-out backend needs, without shipping every time series back.
    """
    if not (
        isinstance(speed_kmh, int | float) and np.isfinite(speed_kmh) and 1 <= speed_kmh <= 400
    ):
        raise InputError("speed_kmh", speed_kmh, "must be in [1, 400]")
    base = sweep if sweep is not None else SineSweep(amplitude_deg=amplitude_deg)
    sw = dataclasses.replace(base, tail_s=float(tail_s))
    veh = vehicle if designs is None else vehicle.with_designs(designs)
    n_designs = None if designs is None else int(np.asarray(designs).reshape(-1, 4).shape[0])
    if backend is not None and backend.name != "local" and n_designs is not None:
        X = np.asarray(designs, dtype=float).reshape(-1, 4)
        size = chunk or max(1, int(np.ceil(n_designs / (2 * getattr(backend, "n_workers", 2)))))
        args = [(vehicle, X[i : i + size], amplitude_deg, speed_kmh, frequency_hz, sweep, step_s,
                 tail_s, relaxation_length_mm, None, None, None, coherence, metrics_only)
                for i in range(0, n_designs, size)]  # fmt: skip
        return concat(backend.map(_sweep_chunk, args))
    if n_designs is not None and n_designs > CHUNK:
        parts = [
            sine_sweep(vehicle, np.asarray(designs)[i : i + CHUNK], amplitude_deg, speed_kmh,
                       frequency_hz, sweep, step_s, tail_s, relaxation_length_mm,
                       coherence=coherence, metrics_only=metrics_only)
            for i in range(0, n_designs, CHUNK)
        ]  # fmt: skip
        return concat(parts)
    sim = time_response(veh, sw, speed_kmh / 3.6, step_s=step_s,
                        relaxation_length=relaxation_length_mm * 1e-3, progress=progress)  # fmt: skip
    outputs = {
        "yaw_rate": sim.yaw_rate,
        "roll": sim.roll,
        "sideslip": sim.sideslip,
        "lateral_acceleration": sim.lateral_acceleration,
    }
    est = estimate_frf(
        sim.time, sim.steer, outputs, f_max=min(10.0, 0.5 / (sim.time[1] - sim.time[0]))
    )
    met = metrics_from_frf(est, frequency_hz, f_low=base.f0_hz, f_high=base.f_end_hz)
    outside = time_outside_slip_range(veh, sim, speed_kmh / 3.6)
    if outside is not None:
        met = dataclasses.replace(met, extra={**met.extra, "time_outside_slip_range_s": outside})
    if metrics_only:
        return SweepResult(simulation=None, frf=None, metrics=met, sweep=base)
    return SweepResult(simulation=sim.head(base.samples), frf=est, metrics=met, sweep=base)


def _sweep_chunk(args):
    """Worker function (picklable): the sweep of one chunk of designs."""
    return sine_sweep(*args)
