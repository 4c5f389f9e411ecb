"""The six handling metrics of the paper (eq. 61) from transfer functions or measured FRFs.

Definitions (``docs/interfaces.md``), all per degree of steering-wheel angle, at the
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
(paper-notes item 8).

The yaw-rate resonance is located exactly: \\|H_r(jω)\\|² = P(x)/Q(x) with x = ω² is a ratio of
real polynomials; its stationary points are the roots of g = P'Q − PQ'. The roots are bracketed
on a grid and refined by safeguarded Newton steps (bisection where a step leaves the bracket)
to machine precision (batched, no loop over designs).

:func:`six_metrics` is the one definition of the six from a response at the metric frequency;
every fidelity's path (this module's transfer functions, the describing function, the stepped
sine, the swept sine's FRF estimate) assembles its metrics through it, and :func:`metrics_result`
gives every one of them the same status rule.
"""

from __future__ import annotations

import numpy as np

from rollmatch._kernels.loader import compiled
from rollmatch._kernels.policy import NUMBA_MIN
from rollmatch.core.conditions import FREQUENCY_HZ
from rollmatch.core.polynomials import pad_to, polyadd, polyder, polymul, polyval
from rollmatch.core.registry import metric, metric_keys
from rollmatch.core.results import METRIC_KEYS, METRIC_SENSE, METRIC_UNITS, Metrics
from rollmatch.physics.suspension import GRAVITY

__all__ = [
    "METRIC_KEYS", "METRIC_SENSE", "METRIC_UNITS", "Metrics", "metrics_from_tf", "yaw_resonance",
    "unwrapped_phase", "companion_metrics", "COMPANION_UNITS", "six_metrics", "metrics_result",
]


def six_metrics(frequency_hz, gains: dict, ay_phase, yaw_phase, yaw_resonance_hz) -> dict:
    r"""The six metrics (paper eq. 61; :data:`METRIC_KEYS`) from a response at the metric
    frequency.

    Parameters
    ----------
    frequency_hz : float
        Metric frequency f [Hz].
    gains : dict
        ``yaw_rate`` [1/s], ``roll`` [-], ``sideslip`` [-]: \|H\| per rad (= per degree) of
        steering-wheel angle at f.
    ay_phase, yaw_phase : array_like
        Phases of a_y/δ_sw and r/δ_sw at f [rad], unwrapped continuously from their
        zero-frequency values (paper-notes items 8, 9).
    yaw_resonance_hz : array_like
        f4, found by the fidelity's own method [Hz] (NaN: no interior peak).

    Returns
    -------
    dict
        ``{key: array}``: f5 = −∠a_y/(2πf), f6 = (∠r − ∠a_y)/(2πf) (a_y after r > 0).
    """
    w = _TWO_PI * frequency_hz
    return {"yaw_rate_gain": gains["yaw_rate"], "roll_gain": gains["roll"],
            "sideslip_gain": gains["sideslip"], "yaw_resonance_hz": yaw_resonance_hz,
            "ay_delay_s": -ay_phase / w, "yaw_ay_delay_s": (yaw_phase - ay_phase) / w}


def metrics_result(values: dict, frequency_hz, model, stable=None, extra=None) -> Metrics:
    """:class:`Metrics` of :func:`six_metrics`'s values with the one status rule: ``no-peak``
    where f4 is NaN, ``unstable`` (and NaN metrics) where ``stable`` is False.

    Parameters
    ----------
    values : dict
        The six metrics (arrays of the batch shape).
    frequency_hz : float
        Metric frequency [Hz].
    model : str
        The fidelity, recorded in the result.
    stable : array_like of bool, optional
        Per-design stability (None: all stable).
    extra : dict, optional
        Further per-design arrays to carry.
    """
    out = dict(values)
    f4 = np.asarray(out["yaw_resonance_hz"], dtype=float)
    status = np.where(np.isnan(f4), "no-peak", "ok")
    if stable is not None:
        st = np.broadcast_to(stable, f4.shape)
        status = np.where(st, status, "unstable")
        for k in out:
            out[k] = np.where(st, out[k], np.nan)
    return Metrics(**out, status=status, model=model, frequency_hz=float(frequency_hz),
                   extra=extra or {})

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


def metrics_from_tf(tf, frequency_hz=FREQUENCY_HZ, f_max=4.0, model="linear", stable=None, extra=None,
                    yaw_resonance_hz=None):
    """The six metrics of :data:`METRIC_KEYS` from batched transfer functions.

    Parameters
    ----------
    tf : rollmatch.models.linear.TransferFunctions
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
    yaw_resonance_hz : ndarray, optional
        f4 [Hz] found otherwise (the quasi-linear per-frequency peak); None: the exact peak of
        ``tf`` (:func:`yaw_resonance`).
    """
    n_steps = 8  # phase followed in 8 steps to f (refined where a step exceeds π/2)
    out = _compiled_metrics(tf, frequency_hz, f_max, n_steps, yaw_resonance_hz)
    if out is not None:
        return metrics_result(out, frequency_hz, model, stable, extra)
    sg = 1j * _TWO_PI * np.linspace(0.0, frequency_hz, n_steps + 1)
    d = polyval(tf.den, sg)
    h_r = polyval(tf.yaw_rate, sg) / d
    h_ay = polyval(tf.lateral_acceleration, sg) / d
    s = sg[-1]
    d1 = d[..., -1]
    yaw = np.abs(h_r[..., -1])  # (rad/s)/rad == (deg/s)/deg
    roll = np.abs(polyval(tf.roll, s) / d1)
    beta = np.abs(polyval(tf.sideslip, s) / d1)
    ph_ay = _follow_phase(h_ay, tf.lateral_acceleration, tf.den, frequency_hz, n_steps)
    ph_r = _follow_phase(h_r, tf.yaw_rate, tf.den, frequency_hz, n_steps)
    if yaw_resonance_hz is None:
        f4 = yaw_resonance(tf.yaw_rate, tf.den, f_max=f_max)
    else:
        f4 = np.broadcast_to(np.asarray(yaw_resonance_hz, dtype=float), yaw.shape)
    out = six_metrics(frequency_hz, {"yaw_rate": yaw, "roll": roll, "sideslip": beta}, ph_ay,
                      ph_r, f4)
    return metrics_result(out, frequency_hz, model, stable, extra)




def _compiled_metrics(tf, frequency_hz, f_max, n_steps, yaw_resonance_hz):
    """The six metrics through :mod:`rollmatch._kernels.metrics` for a large batch of real
    transfer functions, or None (then the numpy path runs)."""
    polys = (tf.den, tf.yaw_rate, tf.lateral_acceleration, tf.roll, tf.sideslip)
    batch = np.broadcast_shapes(*(np.shape(p)[:-1] for p in polys))
    n = int(np.prod(batch)) if batch else 1
    if len(batch) != 1 or n < NUMBA_MIN["metrics.metrics"] or any(np.iscomplexobj(p) for p in polys):
        return None
    kernel = compiled("metrics", "metrics")
    if kernel is None:
        return None
    rows = [np.array(np.broadcast_to(p, batch + np.shape(p)[-1:]), dtype=float, order="C")
            for p in polys]  # writeable copies: one compiled specialisation
    width = max(rows[0].shape[-1], rows[1].shape[-1])
    scale = _TWO_PI ** np.arange(width)
    x = np.geomspace(0.02, f_max, 24) ** 2  # yaw_resonance's bracketing grid
    res = kernel(rows[0], rows[1], rows[2], rows[3], rows[4], float(frequency_hz), x, scale,
                 n_steps, 40, yaw_resonance_hz is None)
    f4 = res[3] if yaw_resonance_hz is None else np.broadcast_to(
        np.asarray(yaw_resonance_hz, dtype=float), batch)
    return {"yaw_rate_gain": res[0], "roll_gain": res[1], "sideslip_gain": res[2],
            "yaw_resonance_hz": f4, "ay_delay_s": res[4], "yaw_ay_delay_s": res[5]}


#: the companion metrics of every fidelity (beside the six), with their units
COMPANION_UNITS = {k: metric(k).unit for k in metric_keys(objective=False, added=False,
                                                          procedure="sine")}


def _yaw_mode_from_poles(den, w_roll, zeta_roll):
    """Yaw-mode frequency [rad/s] and damping of a denominator of degree > 4 (tyre lag): the
    roots by the companion matrix's eigenvalues; the two fastest are the tyres' lag, the two
    nearest the uncoupled roll mode the roll mode, the other two the yaw mode."""
    n = den.shape[-1] - 1
    a = den[..., :-1] / den[..., -1:]
    comp = np.zeros(den.shape[:-1] + (n, n))
    comp[..., np.arange(1, n), np.arange(n - 1)] = 1.0
    comp[..., :, -1] = -a
    ok = np.all(np.isfinite(comp), axis=(-1, -2))
    poles = np.linalg.eigvals(np.where(ok[..., None, None], comp, 0.0))
    order = np.argsort(-np.abs(poles.real), axis=-1)  # fastest first
    rest = np.take_along_axis(poles, order[..., n - 4:], axis=-1)  # drop the n − 4 fastest
    w = np.broadcast_to(w_roll, den.shape[:-1])[..., None]
    z = np.broadcast_to(zeta_roll, den.shape[:-1])[..., None]
    roll = -z * w + 1j * w * np.sqrt(np.maximum(1.0 - z * z, 0.0))
    dist = np.minimum(np.abs(rest - roll), np.abs(rest - np.conj(roll)))
    yaw = np.take_along_axis(rest, np.argsort(dist, axis=-1)[..., 2:], axis=-1)
    with np.errstate(invalid="ignore"):
        wn = np.sqrt(np.real(yaw[..., 0] * yaw[..., 1]))
        zeta = -np.real(yaw[..., 0] + yaw[..., 1]) / (2.0 * wn)
    return np.where(ok, wn, np.nan), np.where(ok, zeta, np.nan)


def companion_metrics(tf, f4, wheelbase, steering_ratio, roll_mode_hz, roll_mode_damping,
                      gravity=GRAVITY):
    """What makes the six metrics readable: ISO 7401's resonance peak ratio, the steady-state
    gradients and the yaw mode from the poles (linear and quasi-linear models).

    * ``yaw_peak_ratio`` = \\|r/δ\\|(f4) / \\|r/δ\\|(0); near 1 the peak is flat and f4 is
      ill-conditioned (NaN without a peak);
    * ``understeer_gradient_deg_per_g`` K from the steady state δ = l·r/u + K·a_y of the road
      wheels (δ = δ_sw/i_s);
    * ``roll_gradient_deg_per_g`` = φ/a_y in the steady state;
    * ``yaw_mode_hz``, ``yaw_mode_damping``: undamped natural frequency √(p₁p₂)/2π and damping
      ratio −(p₁+p₂)/(2√(p₁p₂)) of the pole pair that is not the roll mode: the quartic is
      split into two quadratic factors by Bairstow's iteration started from the body's
      uncoupled roll mode s² + 2ζωs + ω², whose factor it converges to; the other factor is the
      yaw mode (NaN where the split does not converge). A damping ratio ≥ 1 means two real
      poles.

    Parameters
    ----------
    tf : TransferFunctions
        Batched transfer functions per rad of steering-wheel angle (quartic denominator).
    f4 : ndarray
        Yaw-rate resonance [Hz] (NaN: none).
    wheelbase : array_like
        l [m].
    steering_ratio : array_like
        i_s [-].
    roll_mode_hz : array_like
        Uncoupled roll frequency ω = √((K_φ − m_s g h_s)/I_xo)/2π [Hz], to tell the roll mode.
    roll_mode_damping : array_like
        Uncoupled roll damping ratio ζ = C_φ/(2√((K_φ − m_s g h_s)·I_xo)) [-].
    gravity : float
        g [m/s²].

    Returns
    -------
    dict
        Arrays of the batch shape, keys of :data:`COMPANION_UNITS`.
    """
    den0 = tf.den[..., 0]
    g_r = tf.yaw_rate[..., 0] / den0
    g_phi = tf.roll[..., 0] / den0
    g_ay = tf.lateral_acceleration[..., 0] / den0
    u = np.asarray(tf.speed, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = (1.0 / (np.asarray(steering_ratio) * g_r) - np.asarray(wheelbase) / u) / u
        roll_grad = g_phi / g_ay
        s4 = np.asarray(1j * _TWO_PI * np.nan_to_num(f4))[..., None]
        peak = np.abs(polyval(tf.yaw_rate, s4)[..., 0] / polyval(tf.den, s4)[..., 0]) / np.abs(g_r)
    peak = np.where(np.isnan(f4), np.nan, peak)
    d = np.asarray(tf.den, dtype=float)
    w_roll = _TWO_PI * np.asarray(roll_mode_hz, dtype=float)
    if d.shape[-1] != 5:  # tyre lag states: the poles by eigenvalues
        wn, zeta = _yaw_mode_from_poles(d, w_roll, np.asarray(roll_mode_damping, dtype=float))
    else:
        wn, zeta = _yaw_mode_bairstow(d, w_roll, np.asarray(roll_mode_damping, dtype=float))
    return {
        "yaw_peak_ratio": peak,
        "understeer_gradient_deg_per_g": np.rad2deg(k) * gravity,
        "roll_gradient_deg_per_g": np.rad2deg(roll_grad) * gravity,
        "yaw_mode_hz": wn / _TWO_PI,
        "yaw_mode_damping": zeta,
    }


def _yaw_mode_bairstow(d, w_roll, zeta_roll):
    """Yaw-mode frequency [rad/s] and damping of a quartic denominator: split it into the
    roll-mode quadratic s² + p s + q (Bairstow's Newton iteration from the uncoupled roll
    mode) and the other factor, the yaw mode (compiled from ``NUMBA_MIN["metrics.metrics"]`` designs,
    :func:`rollmatch._kernels.metrics.yaw_mode`)."""
    if d.ndim == 2 and d.shape[0] >= NUMBA_MIN["metrics.metrics"]:
        kernel = compiled("metrics", "yaw_mode")
        if kernel is not None:
            n = d.shape[0]
            wn, zeta = kernel(np.ascontiguousarray(d, dtype=float),
                              np.ascontiguousarray(np.broadcast_to(w_roll, (n,)), dtype=float),
                              np.ascontiguousarray(np.broadcast_to(zeta_roll, (n,)),
                                                   dtype=float))
            return wn, zeta
    a3, a2, a1, a0 = (d[..., k] / d[..., 4] for k in (3, 2, 1, 0))
    p = np.broadcast_to(2.0 * zeta_roll * w_roll, a0.shape).copy()
    q = np.broadcast_to(w_roll**2, a0.shape).copy()
    with np.errstate(all="ignore"):
        for _ in range(40):
            b1 = a3 - p
            b0 = a2 - p * b1 - q
            r1 = a1 - p * b0 - q * b1
            r0 = a0 - q * b0
            j11, j12 = -b0 - p * (p - b1) + q, p - b1
            j21, j22 = -q * (p - b1), q - b0
            det = j11 * j22 - j12 * j21
            dp = (-r1 * j22 + r0 * j12) / det
            dq = (-r0 * j11 + r1 * j21) / det
            ok = np.isfinite(dp) & np.isfinite(dq)
            p = np.where(ok, p + dp, p)
            q = np.where(ok, q + dq, q)
            if np.all(~ok | ((np.abs(dp) <= 1e-13 * np.abs(p) + 1e-300)
                             & (np.abs(dq) <= 1e-13 * np.abs(q) + 1e-300))):
                break
        b1 = a3 - p
        b0 = a2 - p * b1 - q
        resid = (np.abs(a1 - p * b0 - q * b1) + np.abs(a0 - q * b0)) / (
            np.abs(a1) + np.abs(a0) + 1e-300)
    yaw_s, yaw_p = -b1, np.where(resid < 1e-8, b0, np.nan)  # s² + b1 s + b0: the yaw mode
    with np.errstate(invalid="ignore"):
        wn = np.sqrt(yaw_p)
        return wn, -yaw_s / (2.0 * wn)
