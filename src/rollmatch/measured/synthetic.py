"""Synthetic test-track logs: the nonlinear model's swept sine or step steer as a data logger
would record it — sensor noise, offsets, irregular timestamps, a dropout and an accelerometer
away from the CG — for the tests' round trips and the worked example (whose files say that
they are synthetic).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rollmatch.core.conditions import AMPLITUDE_DEG, SPEED_KMH
from rollmatch.physics.suspension import GRAVITY

__all__ = ["Truth", "sweep_truth", "step_truth", "sine_truths", "synthetic_log", "OFFSETS"]

#: the sensor offsets of a synthetic log (file units): steer [deg], yaw rate [deg/s],
#: a_y [m/s²], roll [deg], sideslip [deg]
OFFSETS = {"steering_wheel_angle": 0.8, "yaw_rate": 0.3, "lateral_acceleration": 0.15,
           "roll_angle": 0.2, "sideslip_angle": 0.1}


@dataclass(frozen=True)
class Truth:
    """A simulated run at a fine, uniform rate: what the sensors see before they err.

    Attributes
    ----------
    time : ndarray (T,)
        [s].
    steer, yaw_rate, roll, lateral_acceleration, sideslip : ndarray (T,)
        SI, ISO 8855.
    speed : float
        [m/s].
    """

    time: np.ndarray
    steer: np.ndarray
    yaw_rate: np.ndarray
    roll: np.ndarray
    lateral_acceleration: np.ndarray
    sideslip: np.ndarray
    speed: float


def _truth(vehicle, steer, speed_kmh):
    from rollmatch.analysis import simulate

    sim = simulate(vehicle, steer, speed_kmh=speed_kmh)
    return Truth(time=sim.time, steer=sim.steer, yaw_rate=sim.yaw_rate, roll=sim.roll,
                 lateral_acceleration=sim.lateral_acceleration, sideslip=sim.sideslip,
                 speed=speed_kmh / 3.6)


def sweep_truth(vehicle, *, speed_kmh=SPEED_KMH, amplitude_deg=AMPLITUDE_DEG, tail_s=6.0,
                rate_hz=1000.0) -> Truth:
    """The paper's swept sine (Table 2) with a ring-down tail, simulated at ``rate_hz``.

    Parameters
    ----------
    vehicle : Vehicle
        The car.
    speed_kmh, amplitude_deg : float
        [km/h], [deg].
    tail_s : float
        Straight-ahead ring-down after the sweep [s].
    rate_hz : float
        Output rate of the simulation [Hz].
    """
    from rollmatch.manoeuvres.inputs import SineSweep

    base = SineSweep(amplitude_deg=amplitude_deg)
    sw = SineSweep(amplitude_deg=amplitude_deg, samples=int(base.duration_s * rate_hz) + 1,
                   tail_s=tail_s)
    return _truth(vehicle, sw, speed_kmh)


def step_truth(vehicle, *, speed_kmh=80.0, amplitude_deg=40.0, hold_s=4.0, ramp_s=0.15,
               rate_hz=1000.0) -> Truth:
    """An ISO 7401 step steer (a 1 s straight start, the ramp, ``hold_s`` held).

    Parameters
    ----------
    vehicle : Vehicle
        The car.
    speed_kmh, amplitude_deg : float
        [km/h], [deg].
    hold_s, ramp_s : float
        Time held after the ramp and the ramp's length [s].
    rate_hz : float
        Output rate of the simulation [Hz].
    """
    from rollmatch.manoeuvres.inputs import StepSteer

    dur = 1.0 + ramp_s + hold_s
    st = StepSteer(amplitude_deg=amplitude_deg, start_s=1.0, ramp_s=ramp_s, duration_s=dur,
                   samples=int(dur * rate_hz) + 1)
    return _truth(vehicle, st, speed_kmh)


@dataclass(frozen=True)
class _Sine:
    """A steady sine after a straight start, faded in (a steering input: ``time()``,
    ``__call__``)."""

    frequency_hz: float
    amplitude_rad: float
    duration_s: float
    dt: float
    start_s: float = 1.0
    ramp_s: float = 2.0

    def time(self):
        return np.arange(int(round(self.duration_s / self.dt)) + 1) * self.dt

    def __call__(self, t):
        tau = np.asarray(t, dtype=float) - self.start_s
        w = np.where(tau < self.ramp_s, 0.5 - 0.5 * np.cos(np.pi * np.clip(tau, 0, None)
                                                           / self.ramp_s), 1.0)
        return np.where(tau > 0, self.amplitude_rad * w * np.sin(2 * np.pi * self.frequency_hz
                                                                 * tau), 0.0)


def sine_truths(vehicle, frequencies_hz, *, speed_kmh=SPEED_KMH, amplitude_deg=AMPLITUDE_DEG,
                periods=10, rate_hz=1000.0) -> list:
    """A stepped sine as a test track drives it: per frequency one run, a 1 s straight
    start, a 2 s fade-in, then ``periods`` steady periods (at least 6 s).

    Parameters
    ----------
    vehicle : Vehicle
        The car.
    frequencies_hz : sequence of float
        [Hz].
    speed_kmh, amplitude_deg : float
        [km/h], [deg].
    periods : int
        Steady periods per run [-].
    rate_hz : float
        Output rate of the simulation [Hz].
    """
    out = []
    for f in frequencies_hz:
        dur = 3.0 + max(periods / f, 6.0)
        out.append(_truth(vehicle, _Sine(float(f), np.deg2rad(amplitude_deg), dur,
                                         1.0 / rate_hz), speed_kmh))
    return out


def synthetic_log(truths, *, seed=0, snr_db=20.0, rate_hz=100.0, jitter_s=0.001,
                  dropout_s=None, dropout_length_s=0.2, accelerometer_m=(0.5, 0.0, 0.0),
                  convention="ISO", angle_unit="deg", ay_unit="m/s²", offsets=True,
                  gap_s=2.0):
    """A log (pandas DataFrame with unit-carrying headers) of one or more runs.

    Parameters
    ----------
    truths : Truth or list of Truth
        The runs, written one after another ``gap_s`` apart (the gap holds no samples).
    seed : int
        Seed of the noise, jitter and dropout [-].
    snr_db : float or dict
        Signal-to-noise ratio of every channel [dB] (a dict: per channel, the others
        noiseless): white noise of RMS 10^(−snr/20) times the channel's RMS over the run.
    rate_hz : float
        Nominal logging rate [Hz].
    jitter_s : float
        Standard deviation of the sampling instants about the nominal ones [s] (clipped at
        ±0.3 of the interval); the timestamps record the true instants.
    dropout_s : float, optional
        Start of a dropout (no rows) in the first run [s]; default a time drawn uniformly in
        6–16 s (None and ``dropout_length_s`` 0: none).
    dropout_length_s : float
        Its length [s].
    accelerometer_m : tuple
        Accelerometer position from the CG (ahead, left, up) [m].
    convention : {"ISO", "SAE"}
        Signs of the written channels.
    angle_unit : {"deg", "rad"}
        Unit of the angles (and of the rates: per s).
    ay_unit : {"m/s²", "g"}
        Unit of the lateral acceleration.
    offsets : bool
        Add the sensor offsets :data:`OFFSETS`.
    gap_s : float
        Time between runs [s].
    """
    import pandas as pd

    rng = np.random.default_rng(seed)
    truths = truths if isinstance(truths, list | tuple) else [truths]
    frames = []
    t_shift = 0.0
    for j, tr in enumerate(truths):
        dt = 1.0 / rate_hz
        n = int(np.floor((tr.time[-1] - tr.time[0]) * rate_hz))
        ti = tr.time[0] + np.arange(n) * dt
        ti = ti + np.clip(rng.normal(0.0, jitter_s, n), -0.3 * dt, 0.3 * dt) if jitter_s else ti
        ti = np.clip(ti, tr.time[0], tr.time[-1])
        fine = tr.time
        rdot = np.gradient(tr.yaw_rate, fine)
        pdot = np.gradient(np.gradient(tr.roll, fine), fine)
        x, y, z = accelerometer_m
        f_acc = ((tr.lateral_acceleration + x * rdot - z * pdot - y * tr.yaw_rate**2)
                 * np.cos(tr.roll) + GRAVITY * np.sin(tr.roll))
        sig = {"steering_wheel_angle": tr.steer, "yaw_rate": tr.yaw_rate,
               "lateral_acceleration": f_acc, "roll_angle": tr.roll,
               "sideslip_angle": tr.sideslip}
        vals = {}
        for k, v in sig.items():
            s = np.interp(ti, fine, v)  # the truth at 1 kHz: linear is within 1e-4 at 4 Hz
            rms = np.sqrt(np.mean(v**2))
            db = snr_db.get(k, np.inf) if isinstance(snr_db, dict) else snr_db
            s = s + rng.normal(0.0, rms * 10 ** (-db / 20), n)
            if offsets:
                off = OFFSETS[k]
                s = s + (np.deg2rad(off) if k != "lateral_acceleration" else off)
            vals[k] = s
        speed = tr.speed + rng.normal(0.0, 0.05, n)  # a wheel-speed signal's noise [m/s]
        keep = np.ones(n, bool)
        if j == 0 and dropout_length_s:
            start = rng.uniform(6.0, 16.0) if dropout_s is None else dropout_s
            keep = ~((ti >= start) & (ti < start + dropout_length_s))
        sign = -1.0 if convention == "SAE" else 1.0
        ang = 1.0 if angle_unit == "rad" else 180 / np.pi
        au = 1.0 / GRAVITY if ay_unit == "g" else 1.0
        a_u = "rad" if angle_unit == "rad" else "deg"
        frames.append(pd.DataFrame({
            "time [s]": ti[keep] + t_shift,
            f"steering_wheel_angle [{a_u}]": sign * ang * vals["steering_wheel_angle"][keep],
            "speed [km/h]": 3.6 * speed[keep],
            f"yaw_rate [{a_u}/s]": sign * ang * vals["yaw_rate"][keep],
            f"lateral_acceleration [{ay_unit}]": sign * au * vals["lateral_acceleration"][keep],
            f"roll_angle [{a_u}]": ang * vals["roll_angle"][keep],
            f"sideslip_angle [{a_u}]": sign * ang * vals["sideslip_angle"][keep],
        }))
        t_shift += tr.time[-1] - tr.time[0] + gap_s
    return pd.concat(frames, ignore_index=True)
