"""FRF estimation from time series: H1 = S_xy/S_xx with coherence, batched over designs.

Default estimator (``method="etfe"``, chirp-aware): H1 over a single segment that is the whole
record — the swept sine followed by a zero-input ring-down tail
(:attr:`rollmatch.manoeuvres.inputs.SineSweep.tail_s`) — with a rectangular window, zero-padded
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

from rollmatch._kernels.loader import compiled
from rollmatch._kernels.policy import NUMBA_MIN
from rollmatch.core.conditions import FREQUENCY_HZ
from rollmatch.core.errors import InputError
from rollmatch.core.results import OUTPUTS, FRFEstimate
from rollmatch.metrics.handling import metrics_result, six_metrics

__all__ = ["estimate_frf", "metrics_from_frf", "yaw_peak_fit", "RESOLVED_BAND"]

#: a swept-sine f4 is "resolved" when its uncertainty band is at most this fraction of f4
RESOLVED_BAND = 0.2


def estimate_frf(time, steer, outputs: dict, method="etfe", nperseg=1024, pad=4, f_max=None,
                 coherence=True):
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
        from scipy import signal  # here: its import costs 0.3-0.5 s that the metrics need not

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
        def dft(a):
            # the zero-padded transform, rows in cache-sized chunks on all cores, only the
            # bins up to f_max kept (measured 3x faster than one call on all rows); the chunks
            # are copied into one buffer whose padding stays zero (scipy's n= would allocate
            # and zero a padded copy of every chunk)
            a = np.asarray(a, dtype=float)
            rows = a.reshape(-1, a.shape[-1])
            out = np.empty((rows.shape[0], top), dtype=complex)
            buf = np.zeros((min(256, rows.shape[0]), nfft))
            for i in range(0, rows.shape[0], 256):
                b = buf[: min(256, rows.shape[0] - i)]
                b[:, : rows.shape[1]] = rows[i:i + 256]
                out[i:i + 256] = rfft(b, axis=-1, workers=-1)[:, :top]
            return out.reshape(a.shape[:-1] + (top,))

        X = dft(x)
        with np.errstate(divide="ignore", invalid="ignore"):
            gain = np.conj(X) / (X * np.conj(X)).real  # H = Y·conj(X)/|X|²
        for k in OUTPUTS:
            with np.errstate(divide="ignore", invalid="ignore"):
                res[k] = dft(outputs[k]) * gain
            if coherence:
                flat = np.atleast_2d(coh[k]).reshape(-1, fw.size)
                coh[k] = np.stack([np.interp(f, fw, c) for c in flat]).reshape(
                    np.shape(coh[k])[:-1] + f.shape
                )
            else:
                coh[k] = np.full(res[k].shape, np.nan)
    keep = (f > 0) if f_max is None else (f > 0) & (f <= f_max)
    on = np.flatnonzero(keep)  # f ascends: one slice (views, no copies)
    keep = slice(on[0], on[-1] + 1) if on.size else slice(0, 0)
    return FRFEstimate(
        frequency_hz=f[keep],
        coherence={k: v[..., keep] for k, v in coh.items()},
        method=method,
        **{k: v[..., keep] for k, v in res.items()},
    )


def metrics_from_frf(est: FRFEstimate, frequency_hz=FREQUENCY_HZ, f_low=0.2, f_high=3.8, model="nonlinear"):
    """The six metrics from an estimated FRF (same keys and definitions as the analytic ones).

    Gains and phases at ``frequency_hz`` are interpolated linearly (gain, unwrapped phase);
    phases are unwrapped from the lowest excited frequency ``f_low`` (where the phase is small,
    so the unwrapping starts on the branch through 0 at zero frequency); the yaw-rate peak is
    the peak of a rational model (numerator degree 3, denominator 4: the linear model's
    structure) fitted to the estimated r/δ on [f_low, min(f_high, 2 Hz)] by least squares
    (Levy, then Sanathanan–Koerner iterations), located exactly on the fit (NaN without an
    interior peak), with its uncertainty band ``yaw_resonance_low_hz``–``yaw_resonance_high_hz``
    (where the fitted gain is within the fit's relative RMS residual of its peak) and
    ``yaw_resonance_resolved`` (band no wider than 20 % of f4).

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

    j = int(np.clip(np.searchsorted(fb, frequency_hz) - 1, 0, fb.size - 2))
    wgt = (frequency_hz - fb[j]) / (fb[j + 1] - fb[j])

    def interp(a):  # linear interpolation on the common grid, all designs at once
        return (1.0 - wgt) * a[..., j] + wgt * a[..., j + 1]

    on = np.flatnonzero(band)  # f ascends: the band is one slice (views, no copies)
    h = {k: getattr(est, k)[..., on[0]:on[-1] + 1] for k in OUTPUTS}
    gains = {k: interp(np.abs(v[..., : j + 2])) for k, v in h.items()}
    # phases unwrapped from f_low up to the metric frequency's bins (the rest of the band
    # would not change them)
    ph_ay = interp(np.unwrap(np.angle(h["lateral_acceleration"][..., : j + 2]), axis=-1))
    ph_r = interp(np.unwrap(np.angle(h["yaw_rate"][..., : j + 2]), axis=-1))
    # f4: peak of a rational fit (the linear model's structure: 3 zeros, 4 poles) to r/δ over
    # f_low..2 Hz; its uncertainty: where the fitted gain is within the fit's relative RMS
    # residual (the estimate's ripple) of its peak
    f4, lo4, hi4, ripple, ratio = yaw_peak_fit(fb, h["yaw_rate"], f_max=min(f_high, 2.0))
    resolved = (hi4 - lo4) <= RESOLVED_BAND * f4
    return metrics_result(
        six_metrics(frequency_hz, gains, ph_ay, ph_r, f4), frequency_hz, model,
        extra={"yaw_peak_ratio": ratio, "yaw_resonance_low_hz": lo4,
               "yaw_resonance_high_hz": hi4, "yaw_resonance_resolved": resolved,
               "frf_ripple": ripple},
    )




def yaw_peak_fit(f, h, f_max=2.0, n_num=3, n_den=4, iterations=6):
    r"""Peak of a rational fit to an estimated yaw-rate FRF, with its uncertainty band.

    Parameters
    ----------
    f : ndarray (F,)
        Frequencies of the estimate [Hz] (the excited band).
    h : ndarray (..., F)
        Estimated r/δ [1/s].
    f_max : float
        Upper end of the fitted band [Hz].
    n_num, n_den : int
        Degrees of the fitted numerator and denominator [-].
    iterations : int
        Sanathanan–Koerner re-weightings after Levy's linear fit [-].

    Returns
    -------
    f4, low, high : ndarray (...)
        Peak of the fit and the band where the fitted gain is within ``ripple`` of it [Hz].
    ripple : ndarray (...)
        Relative RMS residual of the fit [-].
    peak_ratio : ndarray (...)
        ISO 7401's resonance peak ratio of the fit, \|H(f4)\|/\|H(0)\| [-].
    """
    from rollmatch.core.polynomials import polyval
    from rollmatch.metrics.handling import yaw_resonance

    sel = f <= f_max + 1e-12
    w0 = 2 * np.pi
    s = 1j * 2 * np.pi * f[sel] / w0  # scaled: s/ω0, |s| <= f_max
    hh = np.atleast_2d(h)[..., sel]
    shape = np.shape(h)[:-1]
    hh = hh.reshape(-1, hh.shape[-1])
    n = hh.shape[0]
    kernel = compiled("spectral", "peak_fit") if n >= NUMBA_MIN["spectral.peak_fit"] else None
    if kernel is not None:
        f_min = max(float(f[0]), 0.02)
        grid = np.linspace(f[0], f_max, 1201)
        res = kernel(np.ascontiguousarray(hh, dtype=complex), np.ascontiguousarray(s.imag),
                     n_num, n_den, iterations, np.geomspace(f_min, f_max, 24) ** 2, w0, grid,
                     np.ascontiguousarray((1j * 2 * np.pi * grid / w0).imag),
                     (2 * np.pi) ** np.arange(max(n_num + 1, n_den + 1)))
        f4, low, high, ripple, ratio = (r.reshape(shape) for r in res)
        return f4, low, high, ripple, ratio
    weight = np.ones_like(hh)
    powers_b = np.stack([s**k for k in range(n_num + 1)], -1)  # (F, nb)
    powers_a = np.stack([s**k for k in range(1, n_den + 1)], -1)  # (F, na)
    for _ in range(iterations + 1):
        M = np.concatenate([np.broadcast_to(powers_b, hh.shape + powers_b.shape[-1:]),
                            -hh[..., None] * powers_a], -1) / weight[..., None]
        rhs = hh / weight
        Mr = np.concatenate([M.real, M.imag], axis=1)
        rr = np.concatenate([rhs.real, rhs.imag], axis=1)
        G = np.einsum("nfk,nfl->nkl", Mr, Mr)
        c = np.linalg.solve(G + 1e-14 * np.trace(G, axis1=1, axis2=2)[:, None, None]
                            * np.eye(G.shape[-1]), np.einsum("nfk,nf->nk", Mr, rr)[..., None])[..., 0]
        b = c[:, : n_num + 1]
        a = np.concatenate([np.ones((n, 1)), c[:, n_num + 1 :]], axis=1)
        weight = polyval(a, s)
    fit = polyval(b, s) / polyval(a, s)
    ripple = np.sqrt(np.mean(np.abs(hh - fit) ** 2 / np.abs(hh) ** 2, axis=-1))
    # back to s in rad/s: coefficient k scales by ω0^-k
    scale_b = w0 ** -np.arange(n_num + 1)
    scale_a = w0 ** -np.arange(n_den + 1)
    f4 = yaw_resonance(b * scale_b, a * scale_a, f_max=f_max, f_min=max(float(f[0]), 0.02))
    grid = np.linspace(f[0], f_max, 1201)
    sg = 1j * 2 * np.pi * grid / w0
    g = np.abs(polyval(b, sg) / polyval(a, sg))
    peak = np.max(g, axis=-1, keepdims=True)
    inside = g >= peak * (1.0 - ripple[:, None])
    low = np.where(inside, grid, np.inf).min(axis=-1)
    high = np.where(inside, grid, -np.inf).max(axis=-1)
    f4f = f4.reshape(-1)
    low = np.where(np.isnan(f4f), np.nan, np.minimum(low, f4f))  # the band contains the peak
    high = np.where(np.isnan(f4f), np.nan, np.maximum(high, f4f))
    with np.errstate(invalid="ignore", divide="ignore"):
        s4 = (1j * np.nan_to_num(f4f) * 2 * np.pi / w0)[:, None]
        ratio = np.abs(polyval(b, s4)[:, 0] / polyval(a, s4)[:, 0]) / np.abs(b[:, 0] / a[:, 0])
    ratio = np.where(np.isnan(f4f), np.nan, ratio)
    return (f4.reshape(shape), low.reshape(shape), high.reshape(shape), ripple.reshape(shape),
            ratio.reshape(shape))
