"""The compiled quasi-linear analysis of :mod:`rollmatch.quasilinear` (numba), one design per
iteration, designs in parallel: the describing-function map (the 3 × 3 response, the slips
through the compliance steer, the load transfer, the first harmonic of both wheels' Magic
Formula force), its Anderson-accelerated fixed point, the per-frequency yaw-peak search and
the quasi-static end — the numpy path's algorithm step for step (the same iterations, the
same stopping rules), without its temporaries and its Python loop. The numpy path
(:class:`rollmatch.quasilinear._Problem`) is the reference it is tested against."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ._linear_numba import response1
from ._tires_numba import harmonic1, nodes

__all__ = ["AXLE_FIELDS", "metric_point", "peak_and_steady"]

#: per-axle coefficients, rows of the (N, 2, len) array (front, rear)
AXLE_FIELDS = ("sd", "st", "trail", "camber_stiffness", "aligning_camber_stiffness",
               "static_load", "roll_stiffness", "roll_damping", "ms_hrc", "mu_hu", "track",
               "roll_steer", "roll_camber", "c0")  # fmt: skip

H_PEAK = 1e-3  # the numpy path's quasilinear.H_PEAK (checked by the tests)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _through_compliance(A, i, ax, c):
    """One tyre of axle ``ax`` seen through its compliance steer (suspension.
    compliance_stiffness): the axle's (cornering, camber) stiffness, two tyres."""
    sd, st, trail = A[i, ax, 0], A[i, ax, 1], A[i, ax, 2]
    g, mg = A[i, ax, 3], A[i, ax, 4]
    if sd != 0.0 or st != 0.0:
        c_m = trail * c
        den = 1.0 - (sd * c + st * c_m)
        return 2.0 * (c / den), 2.0 * ((g + st * (c * mg - g * c_m)) / den)
    return 2.0 * c, 2.0 * (g + 0.0j)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _axle_pass(A, i, ax, P, var, amp, c, theta, Ph, ay, s, lag, nn, co, si, gb):
    """Axle ``ax``'s new stiffness from the first harmonic of its force at the slip (through
    the compliance steer), inclination and load transfer of the response; and the slip's and
    load transfer's amplitudes."""
    sd, st, trail = A[i, ax, 0], A[i, ax, 1], A[i, ax, 2]
    g, mg = A[i, ax, 3], A[i, ax, 4]
    gam = -A[i, ax, 12] * Ph
    den = 1.0 - (sd * c + st * trail * c)
    alpha = (theta + (sd * g + st * mg) * gam) / den * lag
    moment = A[i, ax, 7] * (s * Ph) + A[i, ax, 6] * Ph + A[i, ax, 8] * ay + A[i, ax, 9] * ay
    dfz = moment / A[i, ax, 10]
    va = ((len(var) - 1) >> (2 * ax)) & 3  # the axle's tyre variant: a constant
    f1 = harmonic1(P[ax], va, A[i, ax, 5], dfz * amp, alpha * amp, gam * amp, nn, co,
                   si, gb)  # fmt: skip
    return (f1 / amp - 2.0 * g * gam) / alpha, abs(alpha) * amp, abs(dfz) * amp


@nb.njit(cache=True, error_model="numpy")
def _evaluate(real, A, i, P, var, amp, tau, freq, cf, cr, nn, co, si, gb, gravity):
    """One pass of the map at ``freq``: new (C_F, C_R) and the response at the given ones,
    with the slip and load-transfer amplitudes (front slip, rear slip, front, rear load
    transfer). Scalars only: no allocation in the pass."""
    s = 2j * math.pi * freq
    lag = 1.0 / (1.0 + s * tau) if tau != 0.0 else 1.0 + 0.0j
    cf = cf * lag
    cr = cr * lag
    c_f, g_f = _through_compliance(A, i, 0, 0.5 * cf)
    c_r, g_r = _through_compliance(A, i, 1, 0.5 * cr)
    V, R, Ph = response1(real, i, c_f, c_r, g_f, g_r, freq, gravity)
    u = real[15, i]
    a, b = real[3, i], real[4, i]
    ay = s * V + u * R
    theta_f = 1.0 / real[14, i] - (V + a * R) / u - A[i, 0, 11] * Ph
    theta_r = A[i, 1, 11] * Ph - (V - b * R) / u
    nf, af, df = _axle_pass(A, i, 0, P, var, amp, 0.5 * cf, theta_f, Ph, ay, s, lag, nn, co, si,
                            gb)
    nr, ar, dr = _axle_pass(A, i, 1, P, var, amp, 0.5 * cr, theta_r, Ph, ay, s, lag, nn, co, si,
                            gb)
    return nf, nr, V, R, Ph, ay, (af, ar, df, dr)


@nb.njit(cache=True, error_model="numpy")
def _solve(real, A, i, P, var, amp, tau, freq, sf, sr, tol, max_iter, nn, co, si, gravity):
    """The fixed point C = DF(C) at ``freq`` from (sf, sr), Anderson(1) in stiffnesses over
    the static ones (quasilinear._Problem.solve for one design)."""
    c0f, c0r = A[i, 0, 13], A[i, 1, 13]
    x = np.empty(4)
    zf, zr = sf / c0f, sr / c0r
    x[0], x[1], x[2], x[3] = zf.real, zf.imag, zr.real, zr.imag
    g = np.empty(4)
    r = np.empty(4)
    g1 = np.empty(4)
    r1 = np.empty(4)
    gb = np.empty(co.size)  # the describing function's node forces
    have_last = False
    converged = False
    it = 0
    V = R = Ph = ay = 0.0j
    amps = (0.0, 0.0, 0.0, 0.0)
    for it in range(1, max_iter + 1):  # noqa: B007
        xf = complex(x[0], x[1])
        xr = complex(x[2], x[3])
        nf, nr, V, R, Ph, ay, amps = _evaluate(real, A, i, P, var, amp, tau, freq, xf * c0f,
                                               xr * c0r, nn, co, si, gb, gravity)  # fmt: skip
        qf, qr = nf / c0f, nr / c0r
        g[0], g[1], g[2], g[3] = qf.real, qf.imag, qr.real, qr.imag
        rmax = 0.0
        for k in range(4):
            r[k] = g[k] - x[k]
            rmax = max(rmax, abs(r[k]))
        change = rmax / min(abs(xf), abs(xr))
        done = change < tol
        if done:
            converged = True
            break
        step0, step1, step2, step3 = g[0], g[1], g[2], g[3]
        if have_last:  # Anderson(1) (quasilinear._anderson)
            num = 0.0
            dd = 0.0
            for k in range(4):
                dr = r[k] - r1[k]
                num += dr * r[k]
                dd += dr * dr
            gam = num / dd if dd != 0.0 else math.nan
            if math.isfinite(gam) and abs(gam) < 10.0:
                step0 = g[0] - gam * (g[0] - g1[0])
                step1 = g[1] - gam * (g[1] - g1[1])
                step2 = g[2] - gam * (g[2] - g1[2])
                step3 = g[3] - gam * (g[3] - g1[3])
            if not (step0 > 0.05 and step2 > 0.05):
                step0, step1, step2, step3 = g[0], g[1], g[2], g[3]
        for k in range(4):
            r1[k] = r[k]
            g1[k] = g[k]
        have_last = True
        x[0], x[1], x[2], x[3] = step0, step1, step2, step3
    cf = complex(x[0], x[1]) * c0f
    cr = complex(x[2], x[3]) * c0r
    return cf, cr, V, R, Ph, ay, amps, it, converged


@nb.njit(parallel=True, cache=True, error_model="numpy")
def metric_point(real, A, P, var, amp, tau, freq, tol, max_iter, n_nodes, gravity):
    """The fixed point at the metric frequency of every design: stiffnesses (2, N) complex,
    response (4, N) complex (V, R, Φ, a_y), amplitudes (4, N) (slips, load transfers),
    iterations (N,), converged (N,). ``var`` is both tyres' :func:`rollmatch._tires_numba.
    variant` (one compilation per variant)."""
    N = real.shape[1]
    co, si = nodes(n_nodes)
    stiff = np.empty((2, N), dtype=np.complex128)
    resp = np.empty((4, N), dtype=np.complex128)
    amps = np.empty((4, N))
    iters = np.empty(N, dtype=np.int64)
    conv = np.empty(N, dtype=np.bool_)
    for i in nb.prange(N):
        cf, cr, V, R, Ph, ay, a4, it, ok = _solve(
            real, A, i, P, var, amp, tau, freq, A[i, 0, 13] + 0.0j, A[i, 1, 13] + 0.0j, tol,
            max_iter, n_nodes, co, si, gravity)  # fmt: skip
        stiff[0, i], stiff[1, i] = cf, cr
        resp[0, i], resp[1, i], resp[2, i], resp[3, i] = V, R, Ph, ay
        amps[0, i], amps[1, i], amps[2, i], amps[3, i] = a4
        iters[i] = it
        conv[i] = ok
    return stiff, resp, amps, iters, conv


@nb.njit(parallel=True, cache=True, error_model="numpy")
def peak_and_steady(real, A, P, var, amp, tau, freq, f_start, stiff, tol, f_max, n_nodes,
                    gravity, max_steps):  # fmt: skip
    """f4 and the gain there (quasilinear._yaw_peak for one design: Newton on central
    differences of the per-frequency gain), then the quasi-static end warm-started on the line
    through the stiffnesses at the metric frequency and at f4. Returns f4 (N,), g4 (N,) and
    the steady response (4, N) complex."""
    N = real.shape[1]
    co, si = nodes(n_nodes)
    f4o = np.empty(N)
    g4o = np.empty(N)
    steady = np.empty((4, N), dtype=np.complex128)
    for i in nb.prange(N):
        cf_m, cr_m = stiff[0, i], stiff[1, i]
        f = f_start[i]
        good = math.isfinite(f)
        if not good:
            f = 1.0
        cf, cr = cf_m, cr_m
        sf = 0.0j
        sr = 0.0j
        done = not good
        lost = False
        gain = math.nan
        for k in range(max_steps):
            if done:
                break
            h = H_PEAK * f
            tol_k = 1e-6 if k == 0 else 1e-12
            gs = np.empty(3)
            c3f = np.empty(3, dtype=np.complex128)
            c3r = np.empty(3, dtype=np.complex128)
            all_conv = True
            for o in range(3):
                off = o - 1.0
                cfo, cro, V, R, Ph, ay, _, it, ok = _solve(
                    real, A, i, P, var, amp, tau, f + off * h, cf + off * h * sf,
                    cr + off * h * sr, tol_k, 60, n_nodes, co, si, gravity)  # fmt: skip
                gs[o] = abs(R)
                c3f[o], c3r[o] = cfo, cro
                all_conv = all_conv and ok
            if not all_conv:  # a jump of the describing function: no smooth peak (NaN)
                lost = True
                break
            g0, g1, g2 = gs[0], gs[1], gs[2]
            den = g0 - 2 * g1 + g2
            if den < 0:
                vertex = 0.5 * (g0 - g2) / den
            else:
                sgn = 1.0 if g2 > g0 else (-1.0 if g2 < g0 else 0.0)
                vertex = sgn * 0.04 * f / h
            if not math.isfinite(vertex):
                vertex = 0.0 if math.isnan(vertex) else (1e308 if vertex > 0 else -1e308)
            step = min(max(vertex * h, -0.08 * f), 0.08 * f)
            step = max(f + step, 0.02) - f
            settled = (k > 0) and abs(step) <= 1e-5 * f and all_conv and den < 0
            gain = g1 - 0.25 * (g0 - g2) * step / h
            sf = (c3f[2] - c3f[0]) / (2 * h)
            sr = (c3r[2] - c3r[0]) / (2 * h)
            cf = c3f[1] + step * sf
            cr = c3r[1] + step * sr
            f = f + step
            done = settled
        ok4 = good and done and not lost
        f4 = f if ok4 else math.nan
        g4o[i] = gain if ok4 else math.nan
        if not f4 <= f_max:
            f4 = math.nan
        f4o[i] = f4
        # the quasi-static end (quasilinear.quasi_linear_analysis)
        gf, gr = cf_m, cr_m
        if math.isfinite(f4) and abs(f4 - freq) > 0.05:
            t = freq / (f4 - freq)
            gf = cf_m - t * (cf - cf_m)
            gr = cr_m - t * (cr - cr_m)
            if not gf.real > 0:
                gf = cf_m
            if not gr.real > 0:
                gr = cr_m
        c0f, c0r, V, R, Ph, ay, _, it, ok = _solve(
            real, A, i, P, var, amp, tau, 0.0, gf, gr, max(tol, 1e-8), 60, n_nodes, co, si,
            gravity)  # fmt: skip
        steady[0, i], steady[1, i], steady[2, i], steady[3, i] = V, R, Ph, ay
    return f4o, g4o, steady
