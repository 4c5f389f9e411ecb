"""FRF estimation from time series: H1 = S_xy/S_xx with coherence, batched over designs.

Default estimator (``method="etfe"``, chirp-aware): H1 over a single segment that is the whole
record — the swept sine followed by a zero-input ring-down tail
(:attr:`rollmatch.maneuvers.SineSweep.tail_s`) — with a rectangular window, zero-padded
``pad`` times: H = S_xy/S_xx = Y(f)/X(f). For a linear system that starts at rest and has rung
down at the end of the record this is exact at every frequency (the DTFT of y is H·X); the zero
padding only interpolates the spectrum finely (0.0102 Hz for the paper's sweep plus its 4 s
tail with ``pad=4`` and a fast FFT length). Measured on the paper sedan at 1° (docs/nonlinear.md):
≤ 0.063 % in gain and ≤ 0.039° in phase
against the analytic FRF over 0.3–2 Hz, whereas Welch-averaged H1 with Hann segments is off by
3.3–10.9 % there (the chirp is not stationary: each segment sees another frequency band, and the
window weights the band edges differently in S_xy and S_xx), and without the tail the single
segment is off by 3.7–5.0 % (the truncated free response).

The coherence γ² = |S_xy|²/(S_xx·S_yy) comes from Welch segments (``nperseg``, Hann, 75 %
overlap, ``scipy.signal``) — with one segment it would be identically 1. It shows where the sweep
excites and where the vehicle departs from linear behaviour.

``method="welch"`` gives the segment-averaged H1 of ``scipy.signal.csd``/``welch`` itself, for
stationary (e.g. random) inputs.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from .errors import InputError
from .results import OUTPUTS, FRFEstimate, Metrics

__all__ = ["estimate_frf", "metrics_from_frf"]


def estimate_frf(time, steer, outputs: dict, method="etfe", nperseg=1024, pad=4, f_max=None,
                 coherence=True):  # fmt: skip
    """FRF estimate with coherence of each output against the steering-wheel angle.

    Parameters
    ----------
    time : ndarray (T,)
        Uniform sample times [s].
    steer : ndarray (T,)
        Steering-wheel angle [rad].
    outputs : dict
        ``{"yaw_rate": (..., T), "roll": ..., "sideslip": ..., "lateral_acceleration": ...}``
        in SI units (rad/s, rad, rad, m/s²).
    method : {"etfe", "welch"}
        Estimator (module docstring).
    nperseg : int
        Welch segment length for the coherence (and for ``"welch"``) [samples].
    pad : int
        Zero-padding factor of the whole-record transform [-].
    f_max : float, optional
        Keep frequencies up to this [Hz].
    coherence : bool
        Compute the Welch coherence (False: NaN, faster; the metrics do not need it).

    Returns
    -------
    FRFEstimate
    """
    t = np.asarray(time, dtype=float)
    if t.ndim != 1 or t.size < 16:
        raise InputError("time", t.shape, "must be a 1-D array of at least 16 samples")
    if method not in ("etfe", "welch"):
        raise InputError("method", method, "must be 'etfe' or 'welch'")
    fs = 1.0 / (t[1] - t[0])
    x = np.asarray(steer, dtype=float)
    nperseg = int(min(nperseg, t.size))
    kw = dict(fs=fs, window="hann", nperseg=nperseg, noverlap=3 * nperseg // 4, detrend="constant")
    res, coh = {}, {}
    if coherence or method == "welch":
        fw, sxx = signal.welch(x, **kw)
        for k in OUTPUTS:
            y = np.asarray(outputs[k], dtype=float)
            _, sxy = signal.csd(x, y, **kw)  # conj(X)·Y: H1 = S_xy/S_xx
            _, syy = signal.welch(y, **kw)
            with np.errstate(divide="ignore", invalid="ignore"):
                coh[k] = np.nan_to_num(np.clip(np.abs(sxy) ** 2 / (sxx * syy), 0.0, 1.0))
                res[k] = sxy / sxx
        f = fw
    if method == "etfe":
        from scipy.fft import next_fast_len, rfft

        nfft = next_fast_len(t.size * max(int(pad), 1), real=True)
        f = np.fft.rfftfreq(nfft, 1 / fs)
        top = f.size if f_max is None else int(np.searchsorted(f, f_max, side="right"))
        f = f[:top]
        X = rfft(x, n=nfft)[:top]
        xx = (X * np.conj(X)).real
        for k in OUTPUTS:
            Y = rfft(np.asarray(outputs[k], dtype=float), n=nfft, axis=-1)[..., :top]
            with np.errstate(divide="ignore", invalid="ignore"):
                res[k] = Y * np.conj(X) / xx
            if coherence:
                flat = np.atleast_2d(coh[k]).reshape(-1, fw.size)
                coh[k] = np.stack([np.interp(f, fw, c) for c in flat]).reshape(
                    np.shape(coh[k])[:-1] + f.shape
                )
            else:
                coh[k] = np.full(res[k].shape, np.nan)
    keep = (f > 0) if f_max is None else (f > 0) & (f <= f_max)
    return FRFEstimate(
        frequency_hz=f[keep],
        coherence={k: v[..., keep] for k, v in coh.items()},
        method=method,
        **{k: v[..., keep] for k, v in res.items()},
    )


def metrics_from_frf(est: FRFEstimate, frequency_hz=0.5, f_low=0.2, f_high=3.8, model="nonlinear"):
    """The six metrics from an estimated FRF (same keys and definitions as the analytic ones).

    Gains and phases at ``frequency_hz`` are interpolated linearly (gain, unwrapped phase);
    phases are unwrapped from the lowest excited frequency ``f_low`` (where the phase is small,
    so the unwrapping starts on the branch through 0 at zero frequency); the yaw-rate peak is
    the highest interior maximum of the gain on [f_low, min(f_high, 4 Hz)] refined by a parabola
    through the three points around it (NaN at an edge).

    Parameters
    ----------
    est : FRFEstimate
        Estimated FRFs per rad of steering-wheel angle.
    frequency_hz : float
        Metric frequency [Hz].
    f_low, f_high : float
        Excited band of the sweep [Hz].
    model : str
        Recorded in the result.
    """
    f = est.frequency_hz
    band = (f >= f_low - 1e-12) & (f <= min(f_high, 4.0) + 1e-12)
    fb = f[band]
    if not fb[0] <= frequency_hz <= fb[-1]:
        raise InputError(
            "frequency_hz", frequency_hz, f"must lie in the excited band {f_low}–{f_high} Hz"
        )
    w = 2 * np.pi * frequency_hz

    j = int(np.clip(np.searchsorted(fb, frequency_hz) - 1, 0, fb.size - 2))
    wgt = (frequency_hz - fb[j]) / (fb[j + 1] - fb[j])

    def interp(a):  # linear interpolation on the common grid, all designs at once
        return (1.0 - wgt) * a[..., j] + wgt * a[..., j + 1]

    h = {k: getattr(est, k)[..., band] for k in OUTPUTS}
    gains = {k: interp(np.abs(v)) for k, v in h.items()}
    ph = {k: np.unwrap(np.angle(v), axis=-1) for k, v in h.items()}
    ph_ay = interp(ph["lateral_acceleration"])
    ph_r = interp(ph["yaw_rate"])
    # peak of |r|
    g = np.abs(h["yaw_rate"])
    i = np.argmax(g, axis=-1)
    inner = (i > 0) & (i < fb.size - 1)
    ic = np.clip(i, 1, fb.size - 2)
    y0 = np.take_along_axis(g, (ic - 1)[..., None], -1)[..., 0]
    y1 = np.take_along_axis(g, ic[..., None], -1)[..., 0]
    y2 = np.take_along_axis(g, (ic + 1)[..., None], -1)[..., 0]
    denom = y0 - 2 * y1 + y2
    with np.errstate(divide="ignore", invalid="ignore"):
        shift = np.where(denom != 0, 0.5 * (y0 - y2) / denom, 0.0)
    df = fb[1] - fb[0]
    f4 = np.where(inner, fb[ic] + shift * df, np.nan)
    status = np.where(np.isnan(f4), "no-peak", "ok")
    return Metrics(
        yaw_rate_gain=gains["yaw_rate"],
        roll_gain=gains["roll"],
        sideslip_gain=gains["sideslip"],
        yaw_resonance_hz=f4,
        ay_delay_s=-ph_ay / w,
        yaw_ay_delay_s=(ph_r - ph_ay) / w,
        status=status,
        model=model,
        frequency_hz=float(frequency_hz),
    )
