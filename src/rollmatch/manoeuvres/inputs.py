"""Steering inputs: the :class:`SteeringInput` protocol and its implementations, the paper's
swept-sine steer (Table 2), a step steer, a constant steer and the stepped sine's sines.

A steering input is what :func:`rollmatch.simulate` (and every nonlinear test) drives the car
with: a frozen dataclass, validated once in ``__post_init__`` (a bad field raises
:class:`~rollmatch.InputError` naming it), with ``time()`` (the output sample times [s]) and
``__call__(t)`` (the steering-wheel angle [rad] at times ``t`` [s]; an array (N, T) for one
input per design). To add one, write such a class here and list it in
:data:`STEERING_INPUTS`: ``tests/test_registries.py`` runs the protocol's contract over every
entry.

Swept sine (linear chirp), the paper's Table 2: 20 s recorded at 2048 samples, 100 km/h,
steering-wheel amplitude 24.5°, 0.2 → 3.8 Hz at 0.2 Hz/s, starting at t0 = 2 s::

    δ_sw(t) = A·w(τ)·sin(2π(f0·τ + ½·k·τ²)),  τ = t − t0 ≥ 0;  δ_sw = 0 before t0

The instantaneous frequency is f0 + k·τ (3.8 Hz at t = 20 s); the phase starts at 0 so the
angle is continuous at t0. ``w`` is an optional raised-cosine fade-in over ``fade_in_s``
seconds (default 0: none, as in the paper).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from rollmatch.core.conditions import AMPLITUDE_DEG
from rollmatch.core.errors import InputError
from rollmatch.inputs.vehicle import as_batch

__all__ = ["SteeringInput", "SineSweep", "StepSteer", "ConstantSteer", "SteppedSine",
           "SineWithDwell", "ScaledInput", "STEERING_INPUTS", "as_batch"]


@runtime_checkable
class SteeringInput(Protocol):
    """A steering-wheel input of the nonlinear model."""

    def time(self) -> np.ndarray:
        """Output sample times [s], increasing, from 0."""

    def __call__(self, t):
        """Steering-wheel angle [rad] at times ``t`` [s]: the shape of ``t``, or (N,) + its
        shape for one input per design."""


def _finite(name, v):
    if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
        raise InputError(name, v, "must be a finite number [deg]")


def _positive(name, v, allow_zero=False):
    ok = isinstance(v, int | float) and not isinstance(v, bool) and np.isfinite(v)
    if not ok or (v < 0 if allow_zero else v <= 0):
        raise InputError(name, v, "must be a finite number " + (">= 0" if allow_zero else "> 0"))


@dataclass(frozen=True)
class SineSweep:
    """The swept-sine steer of the paper's Table 2 (all parameters configurable).

    Parameters
    ----------
    amplitude_deg : float
        Steering-wheel amplitude A [deg].
    f0_hz : float
        Start frequency [Hz].
    rate_hz_per_s : float
        Sweep rate k [Hz/s].
    start_s : float
        Start time t0 [s].
    duration_s : float
        Record length [s].
    samples : int
        Number of output samples over the record (t = linspace(0, duration, samples)).
    fade_in_s : float
        Raised-cosine fade-in of the amplitude [s] (0: none).
    tail_s : float
        Zero-input ring-down simulated after the record [s] (at the same sampling rate); used by
        the FRF estimator so that the response is complete (see :mod:`rollmatch.manoeuvres.spectral`).
    """

    amplitude_deg: float = AMPLITUDE_DEG
    f0_hz: float = 0.2
    rate_hz_per_s: float = 0.2
    start_s: float = 2.0
    duration_s: float = 20.0
    samples: int = 2048
    fade_in_s: float = 0.0
    tail_s: float = 0.0

    def __post_init__(self):
        _positive("amplitude_deg", self.amplitude_deg)
        _positive("f0_hz", self.f0_hz)
        _positive("rate_hz_per_s", self.rate_hz_per_s, allow_zero=True)
        _positive("start_s", self.start_s, allow_zero=True)
        _positive("duration_s", self.duration_s)
        _positive("fade_in_s", self.fade_in_s, allow_zero=True)
        _positive("tail_s", self.tail_s, allow_zero=True)
        if not isinstance(self.samples, int) or self.samples < 16:
            raise InputError("samples", self.samples, "must be an integer >= 16")
        if self.start_s >= self.duration_s:
            raise InputError("start_s", self.start_s, f"must be < duration_s ({self.duration_s})")
        if self.f_end_hz > 0.5 * self.samples / self.duration_s:
            raise InputError(
                "rate_hz_per_s", self.rate_hz_per_s, "the sweep ends above the Nyquist frequency"
            )

    @property
    def f_end_hz(self) -> float:
        """Frequency at the end of the record [Hz]."""
        return self.f0_hz + self.rate_hz_per_s * (self.duration_s - self.start_s)

    def time(self) -> np.ndarray:
        """Output sample times [s]: the record, then the ring-down tail if any."""
        t = np.linspace(0.0, self.duration_s, self.samples)
        n_tail = int(round(self.tail_s / (t[1] - t[0])))
        return np.concatenate([t, t[-1] + (t[1] - t[0]) * np.arange(1, n_tail + 1)])

    def __call__(self, t):
        """Steering-wheel angle [rad] at times ``t`` [s] (0 before the start and in the tail)."""
        t = np.asarray(t, dtype=float)
        tau = np.maximum(t - self.start_s, 0.0)
        ph = 2 * np.pi * (self.f0_hz * tau + 0.5 * self.rate_hz_per_s * tau**2)
        w = 1.0
        if self.fade_in_s > 0:
            w = 0.5 - 0.5 * np.cos(np.pi * np.clip(tau / self.fade_in_s, 0.0, 1.0))
        on = (t >= self.start_s) & (t <= self.duration_s * (1 + 1e-12))
        return np.where(on, np.deg2rad(self.amplitude_deg) * w * np.sin(ph), 0.0)


@dataclass(frozen=True)
class StepSteer:
    """A ramp-to-step steer: 0 until ``start_s``, then a linear ramp to the amplitude.

    Parameters
    ----------
    amplitude_deg : float
        Final steering-wheel angle [deg].
    start_s : float
        Start of the ramp [s].
    ramp_s : float
        Ramp duration [s].
    duration_s : float
        Record length [s].
    samples : int
        Output samples [-].
    """

    amplitude_deg: float = 10.0
    start_s: float = 0.5
    ramp_s: float = 0.2
    duration_s: float = 6.0
    samples: int = 601

    def __post_init__(self):
        _finite("amplitude_deg", self.amplitude_deg)
        _positive("start_s", self.start_s, allow_zero=True)
        _positive("ramp_s", self.ramp_s)
        _positive("duration_s", self.duration_s)
        if self.start_s + self.ramp_s > self.duration_s:
            raise InputError("ramp_s", self.ramp_s, "the ramp must end within duration_s "
                             f"({self.duration_s} s, from start_s = {self.start_s} s)")
        if isinstance(self.samples, bool) or not isinstance(self.samples, int) or self.samples < 2:
            raise InputError("samples", self.samples, "must be an integer >= 2")

    def time(self) -> np.ndarray:
        """Output sample times [s]."""
        return np.linspace(0.0, self.duration_s, self.samples)

    def __call__(self, t):
        """Steering-wheel angle [rad]."""
        x = np.clip((np.asarray(t, dtype=float) - self.start_s) / self.ramp_s, 0.0, 1.0)
        return np.deg2rad(self.amplitude_deg) * x


@dataclass(frozen=True)
class ConstantSteer(StepSteer):
    """A constant steering-wheel angle from t = 0 (steady-state checks).

    Parameters
    ----------
    amplitude_deg : float
        Steering-wheel angle [deg].
    start_s : float
        Start of the steer [s] (default 0).
    ramp_s : float
        Ramp duration [s] (default 1 ns: a step).
    duration_s : float
        Record length [s].
    samples : int
        Output samples [-].
    """

    start_s: float = 0.0
    ramp_s: float = 1e-9


@dataclass(frozen=True)
class SteppedSine:
    """The stepped sine's input (ISO 7401 continuous sinusoidal steer): one sine of its own
    frequency per batch element, faded in over ``ramp_s`` (raised cosine).

    Parameters
    ----------
    frequencies_hz : array_like, shape (N,)
        One frequency per batch element (design) [Hz].
    amplitude_rad : float
        Steering-wheel amplitude [rad].
    duration_s : float
        Record length [s].
    dt : float
        Output sample interval [s].
    ramp_s : float
        Fade-in [s].
    """

    frequencies_hz: np.ndarray
    amplitude_rad: float
    duration_s: float
    dt: float
    ramp_s: float

    def __post_init__(self):
        f = np.array(self.frequencies_hz, dtype=float).reshape(-1)
        if not (f.size and np.all(np.isfinite(f)) and np.all(f > 0)):
            raise InputError("frequencies_hz", self.frequencies_hz, "must be finite and > 0 Hz")
        f.setflags(write=False)
        object.__setattr__(self, "frequencies_hz", f)
        for name in ("amplitude_rad", "duration_s", "dt", "ramp_s"):
            _positive(name, float(getattr(self, name)))
            object.__setattr__(self, name, float(getattr(self, name)))
        if self.ramp_s > self.duration_s:
            raise InputError("ramp_s", self.ramp_s, f"must be <= duration_s ({self.duration_s})")

    def time(self) -> np.ndarray:
        """Output sample times [s]."""
        n = int(np.ceil(self.duration_s / self.dt - 1e-9)) + 1
        return np.arange(n) * self.dt

    def __call__(self, t):
        """Steering-wheel angle [rad], (N,) + the shape of ``t`` (one row per frequency)."""
        t = np.asarray(t, dtype=float)
        ramp = np.where(t < self.ramp_s, 0.5 - 0.5 * np.cos(np.pi * np.clip(t, 0, None)
                                                             / self.ramp_s), 1.0)
        f = self.frequencies_hz
        if t.ndim == 0:
            return self.amplitude_rad * ramp * np.sin(2 * np.pi * f * t)
        return self.amplitude_rad * ramp * np.sin(2 * np.pi * f[:, None] * t)


@dataclass(frozen=True)
class SineWithDwell:
    """The sine with dwell of FMVSS 126 / UN R13-H: three quarters of a sine of
    ``frequency_hz``, a dwell of ``dwell_s`` at its second peak, then its last quarter back to
    zero; 0 before ``start_s`` and after.

    Parameters
    ----------
    amplitude_deg : float
        Steering-wheel amplitude [deg] (the first lobe's sign: > 0 first to the left).
    frequency_hz : float
        Frequency of the sine [Hz] (the regulation: 0.7).
    dwell_s : float
        Dwell at the second peak [s] (the regulation: 0.5).
    start_s : float
        Start of the steer [s].
    after_s : float
        Record after the steer's completion [s].
    dt : float
        Output sample interval [s].
    """

    amplitude_deg: float = 100.0
    frequency_hz: float = 0.7
    dwell_s: float = 0.5
    start_s: float = 0.2
    after_s: float = 2.0
    dt: float = 0.005

    def __post_init__(self):
        _finite("amplitude_deg", self.amplitude_deg)
        _positive("frequency_hz", self.frequency_hz)
        _positive("dwell_s", self.dwell_s, allow_zero=True)
        _positive("start_s", self.start_s, allow_zero=True)
        _positive("after_s", self.after_s, allow_zero=True)
        _positive("dt", self.dt)
        if self.dt > 0.25 / self.frequency_hz:
            raise InputError("dt", self.dt, "must resolve the sine (<= a quarter period)")

    @property
    def steer_s(self) -> float:
        """Duration of the steer, from its beginning to its completion [s]."""
        return 1.0 / self.frequency_hz + self.dwell_s

    def time(self) -> np.ndarray:
        """Output sample times [s]."""
        end = self.start_s + self.steer_s + self.after_s
        return np.arange(int(np.floor(end / self.dt + 1e-9)) + 1) * self.dt

    def __call__(self, t):
        """Steering-wheel angle [rad]."""
        tau = np.asarray(t, dtype=float) - self.start_s
        w = 2 * np.pi * self.frequency_hz
        q3 = 0.75 / self.frequency_hz
        shape = np.where(tau < q3, np.sin(w * tau),
                         np.where(tau < q3 + self.dwell_s, -1.0,
                                  np.sin(w * (tau - self.dwell_s))))
        on = (tau >= 0) & (tau <= self.steer_s)
        return np.where(on, np.deg2rad(self.amplitude_deg) * shape, 0.0)


class ScaledInput:
    """A steering input with one amplitude per design: ``unit``'s angle × ``scale`` (N,).

    Parameters
    ----------
    unit : SteeringInput
        The input's shape (an amplitude of 1 rad, or any: it is multiplied).
    scale : array_like, shape (N,)
        The factor of each design [-].
    """

    def __init__(self, unit, scale):
        self.unit = unit
        self.scale = np.asarray(scale, dtype=float).reshape(-1)

    def time(self) -> np.ndarray:
        """Output sample times [s]."""
        return self.unit.time()

    def __call__(self, t):
        """Steering-wheel angle [rad], (N,) + the shape of ``t``."""
        d = np.asarray(self.unit(t), dtype=float)
        return self.scale * d if d.ndim == 0 else self.scale[:, None] * d[None, :]


#: every steering input of the package (the protocol's contract test runs over them)
STEERING_INPUTS = (SineSweep, StepSteer, ConstantSteer, SteppedSine, SineWithDwell)

