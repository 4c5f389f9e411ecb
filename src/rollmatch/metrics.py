"""The six handling metrics of the paper (eq. 61) from transfer functions or measured FRFs.

Definitions (the contract, ``INTERFACES.md``), all per degree of steering-wheel angle, at the
metric frequency f (0.5 Hz unless asked otherwise):

========================  ===========================================================  ========
key                       definition                                                   unit
========================  ===========================================================  ========
``yaw_rate_gain``         f1 = \\|r/δ_sw\\|                                              1/s
``roll_gain``             f2 = \\|φ/δ_sw\\|                                              deg/deg
``sideslip_gain``         f3 = \\|β/δ_sw\\|, β at the centre of mass                     deg/deg
``yaw_resonance_hz``      f4 = frequency of the highest interior maximum of \\|r/δ_sw\\|  Hz
                          on (0, 4] Hz, exact; NaN when there is none
``ay_delay_s``            f5 = −∠(a_y/δ_sw)/(2πf), a_y = v' + u·r                       s
``yaw_ay_delay_s``        f6 = (∠(r/δ_sw) − ∠(a_y/δ_sw))/(2πf): a_y after r > 0         s
========================  ===========================================================  ========

Phases are unwrapped continuously from their value at zero frequency (0 for a positive static
gain) — the paper's eq. (60) ``(ρ ± 180)/(360 ω)`` is a sign-wrapping device for the same lag
(NOTES item 8).

The yaw-rate resonance is located exactly: \\|H_r(jω)\\|² = P(x)/Q(x) with x = ω² is a ratio of
real polynomials; its stationary points are the roots of g = P'Q − PQ'. The roots are bracketed
on a grid and refined by bisection to machine precision (batched, no loop over designs).
"""

from __future__ import annotations

import numpy as np

from .polynomials import pad_to, polyadd, polyder, polymul, polyval
from .results import METRIC_KEYS, METRIC_SENSE, METRIC_UNITS, Metrics

__all__ = [
    "METRIC_KEYS", "METRIC_SENSE", "METRIC_UNITS", "Metrics", "metrics_from_tf", "yaw_resonance",
    "unwrapped_phase",
]  # fmt: skip

_TWO_PI = 2.0 * np.pi


def _even_odd(num):
    """Split N(jω) = E(x) + jω·O(x) (x = ω²) of a real polynomial N(s): returns (E, O)."""
    n = num.shape[-1]
    k = np.arange(n)
    sign = np.where((k // 2) % 2 == 0, 1.0, -1.0)  # j^k = (-1)^(k//2) * (1 or j)
    c = num * sign
    return c[..., 0::2], c[..., 1::2]


def _gain_squared_polys(num, den):
    """|N(jω)|² and |D(jω)|² as real polynomials in x = ω²."""

    def sq(p):
        e, o = _even_odd(p)
        ee = polymul(e, e)
        if o.shape[-1] == 0:
            return ee
        oo = polymul(o, o)
        xoo = np.concatenate([np.zeros(oo.shape[:-1] + (1,)), oo], -1)
        n = max(ee.shape[-1], xoo.shape[-1])
        return pad_to(ee, n) + pad_to(xoo, n)

    return sq(num), sq(den)


def yaw_resonance(num, den, f_max=4.0, n_grid=24, f_min=0.02, iterations=40):
    """Exact frequency of the highest interior maximum of \\|num/den\\|(jω) on (0, f_max].

    Parameters
    ----------
    num, den : ndarray
        Batched polynomial coefficients in s (increasing powers), ``s`` in rad/s.
    f_max : float
        Upper end of the search interval [Hz].
    n_grid : int
        Bracketing grid size (log-spaced from ``f_min``) [-].
    f_min : float
        Lowest bracketing frequency [Hz]; a maximum below it counts as the static limit.
    iterations : int
        Safeguarded Newton steps on g = P'Q − PQ' inside the bracket (quadratic convergence;
        a step that leaves the bracket is replaced by bisection).

    Returns
    -------
    ndarray
        Peak frequency [Hz], NaN where \\|H\\| has no interior maximum in (0, f_max].
    """
    # work on a (designs, coefficients) batch: a single design is a batch of one
    batch = np.broadcast_shapes(np.shape(num)[:-1], np.shape(den)[:-1])
    num = np.broadcast_to(num, batch + np.shape(num)[-1:]).reshape(-1, np.shape(num)[-1])
    den = np.broadcast_to(den, batch + np.shape(den)[-1:]).reshape(-1, np.shape(den)[-1])
    # scale s = 2π·σ so that x = σ² is the frequency in Hz squared: better conditioning
    scale = _TWO_PI ** np.arange(max(num.shape[-1], den.shape[-1]))
    p, q = _gain_squared_polys(num * scale[: num.shape[-1]], den * scale[: den.shape[-1]])
    # normalise each polynomial to its largest coefficient (scale-free sign tests)
    p = p / np.max(np.abs(p), axis=-1, keepdims=True)
    q = q / np.max(np.abs(q), axis=-1, keepdims=True)
    g = polyadd(polymul(polyder(p), q), -polymul(p, polyder(q)))
    dg = polyder(g)
    f = np.geomspace(f_min, f_max, n_grid)
    x = f**2
    gx = polyval(g, x)
    # maxima: g changes sign from + to − between grid points
    cross = (gx[..., :-1] > 0) & (gx[..., 1:] <= 0)
    n_cross = cross.sum(axis=-1)
    idx = np.argmax(cross, axis=-1)  # the first (and usually only) maximum
    multi = n_cross > 1
    if np.any(multi):  # several local maxima: take the highest
        ratio = polyval(p[multi], x) / polyval(q[multi], x)
        score = np.where(cross[multi], np.maximum(ratio[..., :-1], ratio[..., 1:]), -np.inf)
        idx[multi] = np.argmax(score, axis=-1)
    found = n_cross > 0
    lo = x[idx]
    hi = x[np.minimum(idx + 1, n_grid - 1)]
    xr = 0.5 * (lo + hi)
    done = ~found
    for _ in range(iterations):  # rtsafe: Newton inside the bracket, else bisection
        gm = polyval(g, xr[..., None])[..., 0]
        up = gm > 0
        lo = np.where(up, xr, lo)
        hi = np.where(up, hi, xr)
        with np.errstate(divide="ignore", invalid="ignore"):
            xn = xr - gm / polyval(dg, xr[..., None])[..., 0]
        ok = (xn >= lo) & (xn <= hi)
        xnew = np.where(ok, xn, 0.5 * (lo + hi))
        converged = (np.abs(xnew - xr) <= 1e-14 * np.abs(xr)) | (gm == 0)
        xr = np.where(done, xr, xnew)
        done |= converged
        if np.all(done):
            break
    return np.where(found, np.sqrt(xr), np.nan).reshape(batch)


def unwrapped_phase(num, den, f, n_steps=16):
    """Phase of num/den at jω = j2πf, unwrapped continuously from ω = 0 [rad].

    Parameters
    ----------
    num, den : ndarray
        Batched polynomial coefficients in s.
    f : float
        Frequency [Hz].
    n_steps : int
        Steps from 0 to f along which the phase is followed; a design whose phase moves by
        more than π/2 in a step is followed again on an 8× finer path.
    """
    s = 1j * _TWO_PI * np.linspace(0.0, f, n_steps + 1)
    return _follow_phase(polyval(num, s) / polyval(den, s), num, den, f, n_steps)


def _follow_phase(h, num, den, f, n_steps):
    """Continuous phase of samples h (..., n+1) on [0, f]: angle(h0) + Σ angle(h_k+1/h_k)."""
    inc = np.angle(h[..., 1:] * np.conj(h[..., :-1]))
    ph = np.angle(h[..., 0]) + inc.sum(axis=-1)
    steep = np.any(np.abs(inc) > 0.5 * np.pi, axis=-1)
    if np.any(steep) and n_steps < 1024:
        ph = np.asarray(ph).copy()
        ph[steep] = unwrapped_phase(num[steep], den[steep], f, n_steps * 8)
    return ph


def metrics_from_tf(tf, frequency_hz=0.5, f_max=4.0, model="linear", stable=None, extra=None):
    """The six metrics of :data:`METRIC_KEYS` from batched transfer functions.

    Parameters
    ----------
    tf : rollmatch.linear.TransferFunctions
        Per rad of steering-wheel angle.
    frequency_hz : float
        Metric frequency f [Hz].
    f_max : float
        Upper end of the yaw-resonance search [Hz].
    model : str
        Name of the fidelity, recorded in the result.
    stable : ndarray of bool, optional
        Per-design stability; unstable designs get NaN metrics and status ``"unstable"``.
    extra : dict, optional
        Further per-design arrays to carry in the result.
    """
    n_steps = 8  # phase followed in 8 steps to f (refined where a step exceeds π/2)
    sg = 1j * _TWO_PI * np.linspace(0.0, frequency_hz, n_steps + 1)
    d = polyval(tf.den, sg)
    h_r = polyval(tf.yaw_rate, sg) / d
    h_ay = polyval(tf.lateral_acceleration, sg) / d
    s = sg[-1]
    d1 = d[..., -1]
    yaw = np.abs(h_r[..., -1])  # (rad/s)/rad == (deg/s)/deg
    roll = np.abs(polyval(tf.roll, s) / d1)
    beta = np.abs(polyval(tf.sideslip, s) / d1)
    w = _TWO_PI * frequency_hz
    ph_ay = _follow_phase(h_ay, tf.lateral_acceleration, tf.den, frequency_hz, n_steps)
    ph_r = _follow_phase(h_r, tf.yaw_rate, tf.den, frequency_hz, n_steps)
    ph_ay_r = ph_ay - ph_r
    f4 = yaw_resonance(tf.yaw_rate, tf.den, f_max=f_max)
    out = {
        "yaw_rate_gain": yaw,
        "roll_gain": roll,
        "sideslip_gain": beta,
        "yaw_resonance_hz": f4,
        "ay_delay_s": -ph_ay / w,
        "yaw_ay_delay_s": -ph_ay_r / w,
    }
    status = np.where(np.isnan(f4), "no-peak", "ok")
    if stable is not None:
        st = np.broadcast_to(stable, yaw.shape)
        status = np.where(st, status, "unstable")
        for k in out:
            out[k] = np.where(st, out[k], np.nan)
    return Metrics(
        **out, status=status, model=model, frequency_hz=float(frequency_hz), extra=extra or {}
    )
