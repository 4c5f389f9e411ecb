"""Preparing a log for estimation, each step recorded: time base, segments, offsets, zero-phase
low-pass filtering, the accelerometer's roll and lever-arm corrections, speed flags.

1. **Time**: increasing (checked when read); the nominal sample interval is the median one.
2. **Segments**: a gap in the timestamps or a run of NaN samples longer than
   ``max_fill`` nominal samples splits the log; shorter NaN runs are bridged by the cubic
   spline of the resampling (never more than ``max_fill`` samples).
3. **Resampling**: each segment onto a uniform grid at ``rate_hz`` (default the nominal rate)
   by a cubic spline through the recorded samples (irregular timestamps are the recorded
   sampling instants).
4. **Offsets**: the straight-ahead start (the first ``offset_s`` of the log, where the steer
   must be quiet) is taken as zero for every channel but the speed.
5. **Filtering**: a zero-phase (forward-backward) 4th-order Butterworth low-pass at
   ``cutoff_hz``, the same on every channel, so the FRF of an output to the steer is not
   changed by it.
6. **Accelerometer**: a sensor fixed in the body at (x, y, z) from the CG reads
   f = (a_y + x·ṙ − z·ṗ − y·r²)·cos φ + g·sin φ; the lateral acceleration at the CG is
   recovered as a_y = (f − g·sin φ)/cos φ − x·ṙ + z·ṗ + y·r² (ṙ, ṗ by central differences
   of the filtered signals; the roll terms need the roll angle channel).
7. **Speed**: a segment whose speed leaves ``speed_tolerance_kmh`` of its mean (or of
   ``speed_kmh`` when given) is flagged.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rollmatch.core.errors import InputError
from rollmatch.measured.logs import MeasuredLog
from rollmatch.physics.suspension import GRAVITY

__all__ = ["PreparedLog", "Segment", "prepare_log", "MAX_FILL", "CUTOFF_HZ"]

#: the most consecutive missing samples bridged by interpolation [-]
MAX_FILL = 3
#: the low-pass filter's default cut-off [Hz]
CUTOFF_HZ = 10.0
#: the shortest segment kept [s]
MIN_SEGMENT_S = 1.0


@dataclass(frozen=True)
class Segment:
    """A stretch of a log without gaps, uniformly sampled.

    Attributes
    ----------
    time : ndarray (T,)
        [s], uniform.
    channels : dict
        {canonical name: ndarray (T,)} SI, ISO 8855, prepared (module docstring).
    speed_kmh : float
        Mean speed [km/h].
    speed_ok : bool
        Whether the speed stayed within the tolerance.
    """

    time: np.ndarray
    channels: dict
    speed_kmh: float
    speed_ok: bool = True

    @property
    def duration_s(self) -> float:
        """The segment's length [s]."""
        return float(self.time[-1] - self.time[0])


@dataclass(frozen=True)
class PreparedLog:
    """A log ready for estimation: its segments and what was done to it.

    Attributes
    ----------
    source : str
        The file's name.
    rate_hz : float
        The uniform sampling rate [Hz].
    segments : list of Segment
        In time order.
    steps : list of str
        Each preparation step with its numbers, in order.
    flags : list of str
        What makes the log weaker (a speed out of tolerance, a steer that was not quiet at
        the start, a missing roll angle for the accelerometer).
    offsets : dict
        {channel: the offset removed (SI)}.
    noise_density : dict
        {channel: one-sided noise density in the straight-ahead start [SI²/Hz]} (the steer's
        corrects the FRF for the noise of its input, :mod:`rollmatch.measured.estimate`).
    """

    source: str
    rate_hz: float
    segments: list
    steps: list = field(default_factory=list)
    flags: list = field(default_factory=list)
    offsets: dict = field(default_factory=dict)
    noise_density: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-ready summary."""
        return {"source": self.source, "rate_hz": self.rate_hz,
                "segments": [{"start_s": float(s.time[0]), "end_s": float(s.time[-1]),
                              "speed_kmh": s.speed_kmh, "speed_ok": s.speed_ok}
                             for s in self.segments],
                "steps": list(self.steps), "flags": list(self.flags),
                "offsets": {k: float(v) for k, v in self.offsets.items()},
                "noise_density": {k: float(v) for k, v in self.noise_density.items()}}


def prepare_log(log: MeasuredLog, *, rate_hz=None, cutoff_hz=CUTOFF_HZ, offset_s=1.0,
                max_fill=MAX_FILL, speed_kmh=None, speed_tolerance_kmh=2.0) -> PreparedLog:
    """Prepare a log (module docstring): segments, uniform rate, offsets, filter,
    accelerometer corrections, speed flags.

    Parameters
    ----------
    log : MeasuredLog
        From :func:`rollmatch.measured.logs.read_log`.
    rate_hz : float, optional
        Uniform rate [Hz] (default: the log's nominal rate).
    cutoff_hz : float
        Low-pass cut-off [Hz] (below 0.45 of the rate); None: no filter.
    offset_s : float
        Length of the straight-ahead start taken as zero [s] (0: no offsets removed).
    max_fill : int
        Most consecutive missing samples bridged [-].
    speed_kmh : float, optional
        The stated test speed [km/h] (default: each segment's mean).
    speed_tolerance_kmh : float
        Allowed departure of the speed [km/h].
    """
    from scipy import interpolate, signal

    name = log.source
    t = np.asarray(log.time, dtype=float)
    steps, flags = [], []
    dt0 = float(np.median(np.diff(t)))
    if rate_hz is None:  # the nominal rate, a whole number of Hz where it is within 1 % of one
        rate = 1.0 / dt0
        rate = float(np.round(rate)) if abs(rate - np.round(rate)) < 0.01 * rate else rate
    else:
        rate = float(rate_hz)
    if not (np.isfinite(rate) and rate > 0):
        raise InputError(f"{name}: rate_hz", rate_hz, "must be > 0")
    if cutoff_hz is not None and not 0 < cutoff_hz < 0.45 * rate:
        raise InputError(f"{name}: cutoff_hz", cutoff_hz,
                         f"must be in (0, {0.45 * rate:g}) Hz (0.45 of the {rate:g} Hz rate)")
    dts = np.diff(t)
    regular = dts < 1.5 * dt0
    jitter = float(np.max(np.abs(dts[regular] - dt0))) if regular.any() else 0.0
    n_gaps = int((~regular).sum())
    steps.append(f"time: {t.size} samples over {t[-1] - t[0]:.2f} s, nominal interval "
                 f"{dt0 * 1e3:.3f} ms, largest departure {jitter * 1e3:.3f} ms, {n_gaps} "
                 f"gap(s) longer than 1.5 intervals"
                 + (f" (longest {np.max(dts) * 1e3:.0f} ms)" if n_gaps else ""))
    chans = {k: np.asarray(v, dtype=float) for k, v in log.channels.items()}
    if "sideslip_angle" not in chans and "lateral_velocity" in chans:
        vx = chans.get("longitudinal_velocity", chans["speed"])
        chans["sideslip_angle"] = np.arctan2(chans["lateral_velocity"], vx)
        steps.append("sideslip: atan(v_y/v_x) from the velocity channels")
    # an optional channel mostly missing is left out (named) rather than splitting the log
    from rollmatch.measured.logs import REQUIRED

    for k in list(chans):
        miss = float(np.mean(~np.isfinite(chans[k])))
        if k in REQUIRED and miss > 0.5:
            raise InputError(f"{name}: column {log.columns.get(k, k)!r}", f"{miss:.0%} missing",
                             f"the {k} channel is mostly NaN: too little to estimate from")
        if k not in REQUIRED and miss > 0.2:
            flags.append(f"{k}: {miss:.0%} of column {log.columns.get(k, k)!r} missing, the "
                         "channel left out")
            del chans[k]
    # rows with every channel present; runs of missing rows or gaps split the log
    bad = np.zeros(t.size, bool)
    for v in chans.values():
        bad |= ~np.isfinite(v)
    good = np.flatnonzero(~bad)
    if good.size < 16:
        raise InputError(f"{name}: rows", int(good.size), "fewer than 16 rows with every "
                         "channel present")
    tg = t[good]
    # a break where the time between kept samples exceeds max_fill + 1 nominal intervals
    brk = np.flatnonzero(np.diff(tg) > (max_fill + 1.5) * dt0)
    bounds = np.split(np.arange(good.size), brk + 1)
    n_nan = int(bad.sum())
    short = [b for b in bounds if tg[b[-1]] - tg[b[0]] < MIN_SEGMENT_S or b.size < 16]
    bounds = [b for b in bounds if not (tg[b[-1]] - tg[b[0]] < MIN_SEGMENT_S or b.size < 16)]
    steps.append(f"segments: {len(bounds)} (split at gaps or NaN runs longer than {max_fill} "
                 f"samples; {n_nan} samples with a missing value"
                 + (f"; {len(short)} shorter than {MIN_SEGMENT_S:g} s dropped" if short else "")
                 + ")")
    steps.append(f"resampled: each segment at {rate:g} Hz by a cubic spline through its "
                 "samples")
    # offsets from the straight-ahead start
    offsets, noise = {}, {}
    if offset_s > 0:
        win = good[tg <= tg[0] + offset_s]
        sw = chans["steering_wheel_angle"][good]
        # quiet: the means of the window's halves (sensor noise averaged out) differ by less
        # than 5 % of the largest steer after it
        half = max(win.size // 2, 1)
        spread = abs(float(np.mean(sw[half:win.size]) - np.mean(sw[:half])))
        full = float(np.max(np.abs(sw - np.mean(sw[:win.size]))))
        if win.size < 5 or (full > 0 and spread > 0.05 * full):
            flags.append(f"offsets: the first {offset_s:g} s is not straight ahead (steer "
                         f"varies by {np.rad2deg(spread):.2f} deg): no offsets removed")
        else:
            for k, v in chans.items():
                if k in ("speed", "longitudinal_velocity"):
                    continue
                offsets[k] = float(np.mean(v[win]))
                # the sensor's noise density there (straight ahead: all of it is noise; the
                # samples' own scatter about their trend, taken as white up to Nyquist)
                tw = t[win] - t[win][0]
                resid = v[win] - np.polyval(np.polyfit(tw, v[win], 1), tw)
                noise[k] = float(2.0 * np.var(resid, ddof=2) * dt0)
            steps.append(f"offsets: the first {offset_s:g} s taken as zero ("
                         + ", ".join(f"{k} {_file_unit(k, o)}" for k, o in offsets.items())
                         + ")")
    for k, o in offsets.items():
        chans[k] = chans[k] - o
    sos = None
    if cutoff_hz is not None:
        sos = signal.butter(4, cutoff_hz, fs=rate, output="sos")
        steps.append(f"filter: zero-phase 4th-order Butterworth low-pass at {cutoff_hz:g} Hz")
    pos = tuple(log.accelerometer_m)
    has_roll = "roll_angle" in chans
    if pos[2] and not (has_roll or "roll_rate" in chans):
        flags.append("accelerometer: no roll angle or rate channel, its height's z·ṗ term is "
                     "left in")
    if any(pos) or has_roll:
        parts = []
        if has_roll:
            parts.append("gravity g·sin φ removed")
        if any(pos):
            parts.append(f"lever arm ({pos[0]:g}, {pos[1]:g}, {pos[2]:g}) m from the CG")
        steps.append("accelerometer: " + ", ".join(parts))
    if not has_roll:
        flags.append("accelerometer: no roll angle channel, the gravity component of body "
                     "roll stays in the lateral acceleration")
    segs = []
    for idx in bounds:
        rows = good[idx]
        ts = t[rows]
        n = int(np.floor((ts[-1] - ts[0]) * rate + 1e-9)) + 1
        tu = ts[0] + np.arange(n) / rate
        out = {}
        for k, v in chans.items():
            y = interpolate.CubicSpline(ts, v[rows])(tu)
            if sos is not None and n > 27:
                y = signal.sosfiltfilt(sos, y)
            out[k] = y
        a = out["lateral_acceleration"]
        if has_roll:
            phi = out["roll_angle"]
            a = (a - GRAVITY * np.sin(phi)) / np.cos(phi)
        if any(pos):
            r = out["yaw_rate"]
            a = a - pos[0] * np.gradient(r, 1 / rate) + pos[1] * r**2
            p = out.get("roll_rate")
            if p is None and has_roll:
                p = np.gradient(out["roll_angle"], 1 / rate)
            if pos[2] and p is not None:
                a = a + pos[2] * np.gradient(p, 1 / rate)
        out["lateral_acceleration"] = a
        u = out["speed"] * 3.6
        mean = float(np.mean(u))
        ref = mean if speed_kmh is None else float(speed_kmh)
        dev = float(np.max(np.abs(u - ref)))
        ok = dev <= speed_tolerance_kmh
        if not ok:
            flags.append(f"speed: segment {len(segs) + 1} ({tu[0]:.2f}–{tu[-1]:.2f} s) departs "
                         f"{dev:.2f} km/h from {ref:.2f} km/h (tolerance "
                         f"{speed_tolerance_kmh:g} km/h)")
        segs.append(Segment(time=tu, channels=out, speed_kmh=mean, speed_ok=ok))
    if not segs:
        raise InputError(f"{name}: time", float(t[-1] - t[0]),
                         f"no stretch of at least {MIN_SEGMENT_S:g} s without gaps")
    return PreparedLog(source=name, rate_hz=rate, segments=segs, steps=steps, flags=flags,
                       offsets=offsets, noise_density=noise)


def _file_unit(k, v):
    from rollmatch.measured.logs import CHANNELS

    kind = CHANNELS[k]
    if kind == "angle":
        return f"{np.rad2deg(v):.3g} deg"
    if kind == "rate":
        return f"{np.rad2deg(v):.3g} deg/s"
    if kind == "acceleration":
        return f"{v:.3g} m/s²"
    return f"{v:.3g} m/s"
