"""The virtual swept-sine test: simulate the nonlinear vehicle under the paper's steer (Table 2),
estimate the FRFs from the simulated signals and compute the six metrics from them."""

from __future__ import annotations

import dataclasses

import numpy as np

from rollmatch.core.conditions import AMPLITUDE_DEG, FREQUENCY_HZ, SPEED_KMH
from rollmatch.core.errors import InputError
from rollmatch.core.results import OUTPUTS, SweepResult, concat
from rollmatch.manoeuvres.inputs import SineSweep, SteppedSine
from rollmatch.manoeuvres.spectral import estimate_frf, metrics_from_frf
from rollmatch.metrics.added import FunctionResponse, with_added_metrics
from rollmatch.models.nonlinear import time_outside_slip_range, time_response

__all__ = ["sine_sweep", "stepped_sine_response", "DEFAULT_TAIL_S", "DEFAULT_STEP_S"]

DEFAULT_TAIL_S = 4.0  # ring-down after the 20 s record, for the FRF estimate [s]
DEFAULT_STEP_S = 0.025  # internal RK4 step [s] (docs/nonlinear.md)
CHUNK = 4096  # designs per simulation chunk (bounded memory)


def sine_sweep(
    vehicle,
    designs=None,
    *,
    speed_kmh=SPEED_KMH,
    frequency_hz=FREQUENCY_HZ,
    amplitude_deg=AMPLITUDE_DEG,
    sweep: SineSweep | None = None,
    step_s=None,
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
    speed_kmh, frequency_hz, amplitude_deg : float
        Manoeuvre: speed [km/h], metric frequency [Hz], steering-wheel amplitude [deg] (ignored when
        ``sweep`` is given).
    sweep : SineSweep, optional
        The input; default the paper's Table 2 with ``amplitude_deg``.
    step_s : float, optional
        Internal RK4 step [s]; default :data:`DEFAULT_STEP_S`, or with a relaxation length
        σ/(4u) where that is shorter (the lag state's time constant σ/u needs it: at 25 ms and
        σ/u = 18 ms the a_y FRF is 0.6 % off near 2 Hz; at 4.5 ms it is within 0.03 %,
        ``tests/test_describing_function.py``).
    tail_s : float
        Ring-down simulated after the record for the FRF estimate [s].
    relaxation_length_mm : float
        Tyre relaxation length [mm] (0: none).
    progress : callable, optional
        Called with the fraction done.
    backend : Backend, optional
        Where chunks of designs are simulated (e.g. :class:`rollmatch.studies.backends.DaskBackend`);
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
    if step_s is None:
        step_s = default_step(relaxation_length_mm, speed_kmh)
    veh = vehicle if designs is None else vehicle.with_designs(designs)
    n_designs = None if designs is None else int(np.asarray(designs).reshape(-1, 4).shape[0])
    if backend is not None and backend.name != "local" and n_designs is not None:
        X = np.asarray(designs, dtype=float).reshape(-1, 4)
        size = chunk or max(1, int(np.ceil(n_designs / (2 * getattr(backend, "n_workers", 2)))))
        opts = dict(speed_kmh=speed_kmh, frequency_hz=frequency_hz, amplitude_deg=amplitude_deg,
                    sweep=sweep, step_s=step_s, tail_s=tail_s,
                    relaxation_length_mm=relaxation_length_mm, coherence=coherence,
                    metrics_only=metrics_only)
        args = [(vehicle, X[i : i + size], opts) for i in range(0, n_designs, size)]
        return concat(backend.map(_sweep_chunk, args))
    if n_designs is not None and n_designs > CHUNK:
        parts = [
            sine_sweep(vehicle, np.asarray(designs)[i : i + CHUNK], speed_kmh=speed_kmh,
                       frequency_hz=frequency_hz, amplitude_deg=amplitude_deg, sweep=sweep,
                       step_s=step_s, tail_s=tail_s, relaxation_length_mm=relaxation_length_mm,
                       coherence=coherence, metrics_only=metrics_only)
            for i in range(0, n_designs, CHUNK)
        ]
        return concat(parts)
    sim = time_response(veh, sw, speed_kmh / 3.6, step_s=step_s,
                        relaxation_length=relaxation_length_mm * 1e-3, progress=progress)
    outputs = {
        "yaw_rate": sim.yaw_rate,
        "roll": sim.roll,
        "sideslip": sim.sideslip,
        "lateral_acceleration": sim.lateral_acceleration,
    }
    # the metrics need only the excited band: for them alone, the estimate ends there
    f_top = min(10.0, 0.5 / (sim.time[1] - sim.time[0]))
    est = estimate_frf(sim.time, sim.steer, outputs, coherence=coherence,
                       f_max=min(f_top, base.f_end_hz + 0.05) if metrics_only else f_top)
    met = metrics_from_frf(est, frequency_hz, f_low=base.f0_hz, f_high=base.f_end_hz)
    met = with_added_metrics(met, lambda: FunctionResponse(met.model, met.frequency_hz,
                                                           est.interpolate))
    outside = time_outside_slip_range(veh, sim, speed_kmh / 3.6)
    if outside is not None:
        met = dataclasses.replace(met, extra={**met.extra, "time_outside_slip_range_s": outside})
    if metrics_only:
        return SweepResult(simulation=None, frf=None, metrics=met, sweep=base)
    return SweepResult(simulation=sim.head(base.samples), frf=est, metrics=met, sweep=base)


def default_step(relaxation_length_mm=0.0, speed_kmh=SPEED_KMH):
    """The default internal RK4 step [s]: :data:`DEFAULT_STEP_S`, or a quarter of the tyre
    lag's time constant σ/u where that is shorter.

    Parameters
    ----------
    relaxation_length_mm : float
        Tyre relaxation length σ [mm] (0: none).
    speed_kmh : float
        Forward speed u [km/h].
    """
    if relaxation_length_mm and relaxation_length_mm > 0:
        tau = relaxation_length_mm * 1e-3 / (abs(float(speed_kmh)) / 3.6)
        return min(DEFAULT_STEP_S, 0.25 * tau)
    return DEFAULT_STEP_S


def _sweep_chunk(args):
    """Worker function (picklable): the sweep of one chunk of designs."""
    vehicle, designs, opts = args
    return sine_sweep(vehicle, designs, **opts)


# -- the stepped sine (ISO 7401 continuous sinusoidal input) ------------------------------------
#: harmonics fitted per period (1: the response; 2, 3: its distortion)
HARMONICS = 3


def _harmonics(t, y, f, t_end, n_periods):
    """Least-squares Fourier coefficients (harmonics 1..HARMONICS, complex, e^{jωt} phase
    convention: y ≈ Re Σ H_k e^{jkωt}) of y (E, T) over the last ``n_periods`` whole periods
    before ``t_end`` (E,) of each element's frequency f (E,)."""
    w = 2 * np.pi * f[:, None]
    win = (t[None, :] > t_end[:, None] - n_periods / f[:, None] - 1e-12) & (
        t[None, :] <= t_end[:, None] + 1e-12)
    cols = [np.ones_like(w * t)]
    for k in range(1, HARMONICS + 1):
        cols += [np.cos(k * w * t), np.sin(k * w * t)]
    B = np.stack(cols, axis=-1) * win[..., None]  # (E, T, 2K+1)
    G = np.einsum("etk,etl->ekl", B, B)
    rhs = np.einsum("etk,et->ek", B, y)
    c = np.linalg.solve(G, rhs[..., None])[..., 0]
    # a cos + b sin = Re[(a − j b) e^{jωt}]
    return np.stack([c[:, 2 * k - 1] - 1j * c[:, 2 * k] for k in range(1, HARMONICS + 1)], -1)


def stepped_sine_response(vehicle, frequencies_hz, *, speed_kmh=SPEED_KMH,
                          amplitude_deg=AMPLITUDE_DEG, step_s=DEFAULT_STEP_S, tol=1e-4, n_periods=2, ramp_s=2.0,
                          settle_s=6.0, max_s=160.0, samples_per_period=64):
    """First-harmonic FRFs of the nonlinear model under steady sines, batched.

    Every batch element of ``vehicle`` (designs repeated per frequency by the caller) is driven
    by its own sine ``A·w(t)·sin(2π f t)`` (a raised-cosine fade-in ``w`` over ``ramp_s``), all
    in one integration. The response's harmonics 1–3 are fitted by least squares over the last
    ``n_periods`` whole periods, and again over the ``n_periods`` periods before them; an element
    has settled when the first harmonic of every output changed by less than ``tol`` (relative)
    between the two windows. Unsettled elements are simulated again for twice as long, up to
    ``max_s``.

    Parameters
    ----------
    vehicle : Vehicle
        Batched vehicle, one element per (design, frequency) pair.
    frequencies_hz : array_like, shape (E,)
        Each element's frequency [Hz].
    speed_kmh : float
        Forward speed [km/h].
    amplitude_deg : float
        Steering-wheel amplitude [deg].
    step_s : float
        Internal RK4 step [s] (capped at 1/20 of the highest frequency's period).
    tol : float
        Settling tolerance on the first harmonic between two windows [-].
    n_periods : int
        Whole periods per window [-].
    ramp_s : float
        Fade-in time [s].
    settle_s : float
        First guess of the settling time after the fade-in [s].
    max_s : float
        Longest simulation [s].
    samples_per_period : int
        Output samples per period of the highest frequency [-].

    Returns
    -------
    H : dict
        ``{output: complex (E,)}`` first harmonic per rad of steering-wheel amplitude.
    distortion : dict
        ``{output: (E,)}`` sqrt(|H2|² + |H3|²)/|H1| [-].
    settled : ndarray of bool (E,)
    """
    f = np.asarray(frequencies_hz, dtype=float)
    amp = np.deg2rad(amplitude_deg)
    u = speed_kmh / 3.6
    h = min(float(step_s), 1.0 / (20.0 * float(f.max())))
    dt = 1.0 / (samples_per_period * float(f.max()))
    n = f.size
    H = {k: np.zeros(n, complex) for k in OUTPUTS}
    dist = {k: np.zeros(n) for k in OUTPUTS}
    settled = np.zeros(n, bool)
    todo = np.arange(n)
    duration = ramp_s + settle_s + 2 * n_periods / f.min()
    from rollmatch.models.nonlinear import _slice_vehicle_index

    while todo.size:
        veh = _slice_vehicle_index(vehicle, todo, n)
        ff = f[todo]
        span = max(ramp_s + settle_s, 0.0) + 2 * n_periods / ff.min()
        span = min(max(duration, span), max_s)
        steer = SteppedSine(ff, amp, span, dt, ramp_s)
        sim = time_response(veh, steer, u, step_s=h)
        t = sim.time
        t_end = np.full(ff.shape, t[-1])
        last, before = {}, {}
        for k in OUTPUTS:
            y = np.atleast_2d(getattr(sim, k))
            last[k] = _harmonics(t, y, ff, t_end, n_periods)
            before[k] = _harmonics(t, y, ff, t_end - n_periods / ff, n_periods)
        change = np.max([np.abs(last[k][:, 0] - before[k][:, 0])
                         / (np.abs(last[k][:, 0]) + 1e-12 * amp) for k in OUTPUTS], axis=0)
        ok = change < tol
        done = ok | (span >= max_s - 1e-9)
        for k in OUTPUTS:
            h1 = last[k][:, 0] / (-1j * amp)  # the input A·sin(ωt) is the phasor −j·A
            H[k][todo[done]] = h1[done]
            dist[k][todo[done]] = (np.sqrt(np.sum(np.abs(last[k][:, 1:]) ** 2, axis=-1))
                                   / np.maximum(np.abs(last[k][:, 0]), 1e-300))[done]
        settled[todo[done]] = ok[done]
        todo = todo[~done]
        duration = 2 * span
    return H, dist, settled
