"""Independent state-space form of the linear 3-DOF lateral / yaw / roll model.

Written from the equations of motion in the docstring of :mod:`rollmatch.models.linear` (not from its
code), as a cross-check of the batched polynomial (Cramer's rule) implementation there and as
the "one design at a time" baseline of ``bench_metrics.py``.

States x = (v, r, φ, p), input the steering-wheel angle δ_sw (road-wheel angle δ = δ_sw / i_s)::

    M x' = K x + B_road δ,        A = M⁻¹ K,   B = M⁻¹ B_road / i_s

with, term by term from the docstring (ISO axes, φ > 0 = roll out of the turn)::

    m v'            − m_s h_s p' = F_f + F_r − m u r
    I_z r'          − I_xz p'    = a F_f − b F_r
    φ'                           = p
    −m_s h_s v' − I_xz r' + I_xo p' = m_s h_s u r − C_φ p − (K_φ − m_s g h_s) φ

    F_f = C_F (δ − ε_f φ − (v + a r)/u) − G_f κ_f φ        (γ_f = −κ_f φ)
    F_r = C_R (ε_r φ − (v − b r)/u)     − G_r κ_r φ        (γ_r = −κ_r φ)

Outputs y = (β, r, φ, a_y) with β = v/u and a_y = v' + u r = (A[0] + u e_r) x + B[0] δ_sw.

With tyre relaxation (``LinearModel.relaxation_time`` > 0) two more states, each axle's lagged
force part x: F = G γ + x with τ_e x' + x = C_e θ + (G_e − G) γ (θ the kinematic slip, C_e, G_e
the stiffnesses through the compliance steer, G = ``camber_lag``/``lag`` the tyres' own camber
stiffness, τ_e = ``lag``), the state form of F = [C_e θ + (G_e + s τ_e G) γ]/(1 + s τ_e).

Metrics from frequency responses sampled on a grid (:func:`metrics_from_grid`) follow the
definitions of :mod:`rollmatch.metrics.handling`, but numerically (grid search, unwrapped phase), not
from the transfer-function polynomials.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy import signal

__all__ = [
    "GRAVITY",
    "OUTPUTS",
    "STATES",
    "frequency_grid",
    "frf",
    "matrices",
    "metrics_from_grid",
    "state_space",
]

GRAVITY = 9.80665  # standard gravity [m/s²]
STATES = ("v", "r", "phi", "p")
#: output rows of C, D and the matching keys of rollmatch.FrequencyResponse
OUTPUTS = ("sideslip", "yaw_rate", "roll", "lateral_acceleration")


def _scalar(model, name):
    v = np.asarray(getattr(model, name), dtype=float)
    if v.size != 1:
        raise ValueError(
            f"state_space needs a single design; LinearModel.{name} has shape {v.shape}"
        )
    return float(v.reshape(()))


def matrices(model):
    """(A, B, C, D) of one design: x = (v, r, φ, p), u = δ_sw, y = (β, r, φ, a_y).

    Parameters
    ----------
    model : rollmatch.models.linear.LinearModel
        Lumped parameters of a single design (every field a scalar or size-1 array).

    Returns
    -------
    A : ndarray (4, 4)
    B : ndarray (4, 1)
        Per rad of steering-wheel angle.
    C : ndarray (4, 4)
    D : ndarray (4, 1)
    """
    p = {n: _scalar(model, n) for n in model.__annotations__}
    m, ms, hs = p["mass"], p["sprung_mass"], p["h_s"]
    a, b, u = p["a"], p["b"], p["speed"]
    iz, ixo, ixz = p["yaw_inertia"], p["roll_inertia_axis"], p["roll_yaw_product"]
    k_phi, c_phi = p["roll_stiffness"], p["roll_damping"]
    c_f, c_r, g_f, g_r = p["cf"], p["cr"], p["gf"], p["gr"]
    e_f, e_r, k_f, k_r = (
        p["roll_steer_f"],
        p["roll_steer_r"],
        p["roll_camber_f"],
        p["roll_camber_r"],
    )
    i_s = p["steering_ratio"]

    tau = float(p.get("relaxation_time", 0.0))
    n = 6 if tau else 4
    # axle forces as (row over the states, coefficient of the road-wheel angle δ)
    kin_f = np.array([-1.0 / u, -a / u, -e_f, 0.0])  # the kinematic slips over (v, r, φ, p)
    kin_r = np.array([-1.0 / u, b / u, e_r, 0.0])
    ff, fr = np.zeros(n), np.zeros(n)
    if tau:  # F = G·γ + x, τ_e x' + x = C_e θ + (G_e − G) γ: the lagged parts x_f, x_r
        lag_f, lag_r = p["lag_f"], p["lag_r"]
        own_f, own_r = p["camber_lag_f"] / lag_f, p["camber_lag_r"] / lag_r
        ff[4], fr[5] = 1.0, 1.0
        ff[2], fr[2] = -own_f * k_f, -own_r * k_r
        ff_d = 0.0
    else:
        ff[:4], fr[:4] = c_f * kin_f, c_r * kin_r
        ff[2] -= g_f * k_f
        fr[2] -= g_r * k_r
        ff_d = c_f
    fr_d = 0.0

    M = np.eye(n)
    M[:4, :4] = np.array(
        [
            [m, 0.0, 0.0, -ms * hs],
            [0.0, iz, 0.0, -ixz],
            [0.0, 0.0, 1.0, 0.0],
            [-ms * hs, -ixz, 0.0, ixo],
        ]
    )
    K = np.zeros((n, n))
    K[0] = ff + fr
    K[0, 1] -= m * u
    K[1] = a * ff - b * fr
    K[2, 3] = 1.0
    K[3, :4] = [0.0, ms * hs * u, -(k_phi - ms * GRAVITY * hs), -c_phi]
    b_road = np.zeros((n, 1))
    b_road[0, 0], b_road[1, 0] = ff_d + fr_d, a * ff_d - b * fr_d
    if tau:  # τ_e x' = C_e θ + (G_e − G) γ − x
        K[4, :4] = (c_f * kin_f + np.array([0.0, 0.0, -(g_f - own_f) * k_f, 0.0])) / lag_f
        K[5, :4] = (c_r * kin_r + np.array([0.0, 0.0, -(g_r - own_r) * k_r, 0.0])) / lag_r
        K[4, 4], K[5, 5] = -1.0 / lag_f, -1.0 / lag_r
        b_road[4, 0] = c_f / lag_f

    A = np.linalg.solve(M, K)
    B = np.linalg.solve(M, b_road) / i_s
    C = np.zeros((4, n))
    C[0, 0], C[1, 1], C[2, 2] = 1.0 / u, 1.0, 1.0  # β = v/u, r, φ
    C[3] = A[0]
    C[3, 1] += u  # a_y = v' + u r
    D = np.array([[0.0], [0.0], [0.0], [B[0, 0]]])
    return A, B, C, D


def state_space(model) -> signal.StateSpace:
    """:class:`scipy.signal.StateSpace` of one design (outputs in :data:`OUTPUTS` order)."""
    return signal.StateSpace(*matrices(model))


def frf(model, freqs_hz):
    """Complex FRFs per rad of steering-wheel angle with :func:`scipy.signal.freqresp`.

    ``freqresp`` handles single-output systems only, so each output row is its own system.

    Returns
    -------
    dict
        :data:`OUTPUTS` → complex array (F,).
    """
    A, B, C, D = matrices(model)
    w = 2.0 * np.pi * np.asarray(freqs_hz, dtype=float)
    out = {}
    with warnings.catch_warnings():
        # freqresp goes through ss2tf, whose numerator has round-off-level leading
        # coefficients (degree below the state dimension); scipy trims them and warns
        warnings.simplefilter("ignore", signal.BadCoefficients)
        for i, key in enumerate(OUTPUTS):
            _, h = signal.freqresp(signal.StateSpace(A, B, C[i : i + 1], D[i : i + 1]), w)
            out[key] = h
    return out


def dc_gain(model):
    """Steady-state gains −C A⁻¹ B + D per rad of steering-wheel angle: dict over OUTPUTS."""
    A, B, C, D = matrices(model)
    g = (D - C @ np.linalg.solve(A, B))[:, 0]
    return dict(zip(OUTPUTS, g, strict=True))


def frequency_grid(n=400, f_lo=0.005, f_hi=4.0, f_metric=0.5):
    """About uniform grid of ``n`` points on [f_lo, f_hi] that contains ``f_metric`` exactly."""
    k = int(round((n - 1) * (f_metric - f_lo) / (f_hi - f_lo)))
    k = min(max(k, 1), n - 2)
    lo = np.linspace(f_lo, f_metric, k + 1)
    hi = np.linspace(f_metric, f_hi, n - k)
    return np.concatenate([lo, hi[1:]])


def _at(freqs, values, f):
    """Value of a real sampled curve at f: exact if f is a grid point, else linear interp."""
    hit = np.flatnonzero(np.isclose(freqs, f, rtol=0.0, atol=1e-12))
    if hit.size:
        return float(values[hit[0]])
    return float(np.interp(f, freqs, values))


def _peak(freqs, gain, f_max):
    """Grid argmax of |r| on (0, f_max] refined by a parabola through it and its neighbours.

    NaN when the argmax is the first or last grid point of (0, f_max] (no interior maximum).
    """
    keep = (freqs > 0) & (freqs <= f_max + 1e-12)
    f, g = freqs[keep], gain[keep]
    i = int(np.argmax(g))
    if i == 0 or i == f.size - 1:
        return np.nan
    x0, x1, x2 = f[i - 1 : i + 2]
    y0, y1, y2 = g[i - 1 : i + 2]
    # vertex of the parabola through three (possibly unevenly spaced) points
    num = (x1 - x0) ** 2 * (y1 - y2) - (x1 - x2) ** 2 * (y1 - y0)
    den = (x1 - x0) * (y1 - y2) - (x1 - x2) * (y1 - y0)
    return float(x1 - 0.5 * num / den)


def metrics_from_grid(freqs_hz, H, frequency_hz=0.5, f_max=4.0):
    """The six metrics of :mod:`rollmatch.metrics.handling` from complex FRFs sampled on a grid.

    Parameters
    ----------
    freqs_hz : array_like (F,)
        Increasing frequencies [Hz]. Start near 0 (e.g. 0.005 Hz) so that the unwrapped phase
        is anchored at its static value, and include ``frequency_hz`` (else it is interpolated).
    H : dict
        ``"yaw_rate"``, ``"sideslip"``, ``"roll"``, ``"lateral_acceleration"`` → complex (F,),
        per rad of steering-wheel angle (as from :func:`frf`).
    frequency_hz : float
        Metric frequency [Hz].
    f_max : float
        Upper end of the yaw-resonance search [Hz].

    Returns
    -------
    dict
        The six keys of :data:`rollmatch.metrics.handling.METRIC_KEYS` → float.
    """
    f = np.asarray(freqs_hz, dtype=float)
    h_r = np.asarray(H["yaw_rate"])
    h_ay = np.asarray(H["lateral_acceleration"])
    w = 2.0 * np.pi * frequency_hz
    ph_r = np.unwrap(np.angle(h_r))
    ph_ay = np.unwrap(np.angle(h_ay))
    return {
        "yaw_rate_gain": _at(f, np.abs(h_r), frequency_hz),
        "roll_gain": _at(f, np.abs(np.asarray(H["roll"])), frequency_hz),
        "sideslip_gain": _at(f, np.abs(np.asarray(H["sideslip"])), frequency_hz),
        "yaw_resonance_hz": _peak(f, np.abs(h_r), f_max),
        "ay_delay_s": -_at(f, ph_ay, frequency_hz) / w,
        "yaw_ay_delay_s": (_at(f, ph_r, frequency_hz) - _at(f, ph_ay, frequency_hz)) / w,
    }
