"""The compiled quasi-linear analysis of :mod:`rollmatch.models.quasilinear` (numba), one design per
iteration, designs in parallel: the describing-function map (the 3 × 3 response, the slips
through the compliance steer, the load transfer, the first harmonic of both wheels' Magic
Formula force), its Anderson-accelerated fixed point, the per-frequency yaw-peak search and
the quasi-static end — the numpy path's algorithm step for step (the same iterations, the
same stopping rules), without its temporaries and its Python loop. The numpy path
(:class:`rollmatch.models.quasilinear._Problem`) is the reference it is tested against.

A pass is a chain of dependent steps: both axles' six describing-function nodes run in one
loop of twelve SIMD lanes, the complex divisions on the chain (the compliance steer, the
3 × 3 solve, the slips, the stiffnesses) are multiplications by a reciprocal taken with one
real division, and the fixed point's state lives in scalars (what each of these gained:
``docs/performance.md``)."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .constants import H_PEAK, PEAK_TOL, PEAK_TOL_FIRST, STOP_FACTOR, STOP_RATE
from .linear import FIELDS, response1
from .tires import harmonic_pair, pack, pair_constants, pair_nodes, variant

__all__ = ["AXLE_FIELDS", "metric_point", "peak_and_steady", "pack_inputs"]

#: per-axle coefficients, rows of the (N, 2, len) array (front, rear)
AXLE_FIELDS = ("sd", "st", "trail", "camber_stiffness", "aligning_camber_stiffness",
               "static_load", "roll_stiffness", "roll_damping", "ms_hrc", "mu_hu", "track",
               "roll_steer", "roll_camber", "c0")




def pack_inputs(lm, front, rear, eps_k):
    """The kernels' inputs from the numpy path's objects (plain Python, beside the kernels it
    feeds): ``real`` (len(FIELDS), N) of the linear model ``lm``, ``A`` (N, 2, AXLE_FIELDS) of
    the two axles' parameters, ``P`` both tyres' coefficients and their formula variant."""
    n = lm.shape[0]
    real = np.empty((len(FIELDS), n))  # filled in place (stacking copies twice)
    for j, k in enumerate(FIELDS):
        real[j] = getattr(lm, k)
    A = np.empty((n, 2, len(AXLE_FIELDS)))  # (N, 2, fields)
    for a, ax in enumerate((front, rear)):
        vals = {
            "sd": ax.steer_sign * ax.lateral_force_steer,
            "st": ax.steer_sign * ax.aligning_torque_steer,
            "trail": ax.aligning_stiffness / np.maximum(ax.cornering_stiffness, 1e-300),
            "ms_hrc": ax.sprung_mass * ax.roll_center_height,
            "mu_hu": ax.unsprung_mass * ax.unsprung_cg_height,
            "c0": 2.0 * ax.cornering_stiffness,
        }
        for j, k in enumerate(AXLE_FIELDS):
            A[:, a, j] = vals[k] if k in vals else getattr(ax, k)
    packed = [pack(ax.tire, eps_k) for ax in (front, rear)]
    P = np.stack([p[0] for p in packed])
    return real, A, P, variant(*packed)

@nb.njit(cache=True, inline="always", error_model="numpy")
def _recip(z):
    """1/z by one real division (z's magnitude is far from under- and overflow here: a
    stiffness ratio, a slip, a determinant of the 3 × 3 response); numba's complex division
    scales and branches on the parts (CPython's algorithm), on the pass's critical path."""
    zr, zi = z.real, z.imag
    q = 1.0 / (zr * zr + zi * zi)
    return complex(zr * q, -zi * q)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _cabs(z):
    """|z| without hypot's scaling (see :func:`_recip`)."""
    return math.sqrt(z.real * z.real + z.imag * z.imag)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _through_compliance(A, i, ax, c):
    """One tyre of axle ``ax`` seen through its compliance steer (suspension.
    compliance_stiffness): the axle's (cornering, camber) stiffness, two tyres, and the
    compliance steer's factor 1/(1 − (s_d + s_t t) C) that also turns the slip into the
    tyre's own (:func:`_axle_inputs`)."""
    sd, st, trail = A[i, ax, 0], A[i, ax, 1], A[i, ax, 2]
    g, mg = A[i, ax, 3], A[i, ax, 4]
    if sd != 0.0 or st != 0.0:
        c_m = trail * c
        rden = _recip(1.0 - (sd * c + st * c_m))
        return 2.0 * (c * rden), 2.0 * ((g + st * (c * mg - g * c_m)) * rden), rden
    return 2.0 * c, 2.0 * (g + 0.0j), 1.0 + 0.0j


@nb.njit(cache=True, inline="always", error_model="numpy")
def _axle_inputs(A, i, ax, rden, theta, Ph, ay, s, lag, tau):
    """Axle ``ax``'s slip (through the compliance steer, ``rden`` of
    :func:`_through_compliance`), inclination and load transfer phasors per rad of
    steering-wheel angle from the response."""
    sd, st = A[i, ax, 0], A[i, ax, 1]
    g, mg = A[i, ax, 3], A[i, ax, 4]
    gam = -A[i, ax, 12] * Ph
    alpha = (theta + (sd * g + st * mg) * gam) * rden
    if tau != 0.0:
        alpha = alpha * lag
    moment = A[i, ax, 7] * (s * Ph) + A[i, ax, 6] * Ph + A[i, ax, 8] * ay + A[i, ax, 9] * ay
    dfz = moment * (1.0 / A[i, ax, 10])
    return alpha, gam, dfz


@nb.njit(cache=True, inline="always", error_model="numpy")
def _axle_stiffness(A, i, ax, f1, amp, alpha, gam):
    """The axle's new stiffness from the first harmonic ``f1`` of its force: the part beyond
    the static camber stiffness's, over the slip."""
    return (f1 * (1.0 / amp) - 2.0 * A[i, ax, 3] * gam) * _recip(alpha)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _response_at(real, A, i, tau, freq, cf, cr, gravity):
    """(V, R, Φ, a_y) at stiffnesses (cf, cr), the linear part of :func:`_evaluate`'s pass
    (alone: the response at a fixed point's last step), and what the pass goes on with: the
    tyre lag, the lagged stiffnesses and the axles' compliance-steer factors."""
    s = 2j * math.pi * freq
    lag = 1.0 + 0.0j
    if tau != 0.0:  # tyre relaxation (no multiplications by 1 on the chain without)
        lag = _recip(1.0 + s * tau)
        cf = cf * lag
        cr = cr * lag
    c_f, g_f, rd_f = _through_compliance(A, i, 0, 0.5 * cf)
    c_r, g_r, rd_r = _through_compliance(A, i, 1, 0.5 * cr)
    V, R, Ph = response1(real, i, c_f, c_r, g_f, g_r, freq, gravity)
    return V, R, Ph, s * V + real[15, i] * R, lag, cf, cr, rd_f, rd_r


@nb.njit(cache=True, error_model="numpy")
def _evaluate(real, A, i, PW, var, amp, tau, freq, cf, cr, nn, co2, si2, gb, gravity):
    """One pass of the map at ``freq``: new (C_F, C_R) and the response at the given ones,
    with the slip and load-transfer amplitudes (front slip, rear slip, front, rear load
    transfer). Scalars only: no allocation in the pass. Both axles' nodes run in one loop
    (:func:`rollmatch._kernels.tires.harmonic_pair`; their tyres of one formula variant, a
    constant of ``var``)."""
    V, R, Ph, ay, lag, cf, cr, rd_f, rd_r = _response_at(real, A, i, tau, freq, cf, cr, gravity)
    s = 2j * math.pi * freq
    u = real[15, i]
    a, b = real[3, i], real[4, i]
    ru = 1.0 / u
    theta_f = 1.0 / real[14, i] - (V + a * R) * ru - A[i, 0, 11] * Ph
    theta_r = A[i, 1, 11] * Ph - (V - b * R) * ru
    al_f, gam_f, dfz_f = _axle_inputs(A, i, 0, rd_f, theta_f, Ph, ay, s, lag, tau)
    al_r, gam_r, dfz_r = _axle_inputs(A, i, 1, rd_r, theta_r, Ph, ay, s, lag, tau)
    va = (len(var) - 1) & 3  # both axles' tyre variant (one: quasilinear._analysis_kernel)
    h_f, h_r = harmonic_pair(PW, va & 1, (va >> 1) & 1, nn, A[i, 0, 5], dfz_f * amp, al_f * amp,
                             gam_f * amp, A[i, 1, 5], dfz_r * amp, al_r * amp, gam_r * amp, co2,
                             si2, gb)
    nf = _axle_stiffness(A, i, 0, h_f, amp, al_f, gam_f)
    nr = _axle_stiffness(A, i, 1, h_r, amp, al_r, gam_r)
    amps = (_cabs(al_f) * amp, _cabs(al_r) * amp, _cabs(dfz_f) * amp, _cabs(dfz_r) * amp)
    return nf, nr, V, R, Ph, ay, amps


@nb.njit(cache=True, error_model="numpy")
def _solve(real, A, i, PW, var, amp, tau, freq, sf, sr, tol, max_iter, nn, co2, si2, gb,
           gravity):
    """The fixed point C = DF(C) at ``freq`` from (sf, sr), Anderson(1) in stiffnesses over
    the static ones, stopped by quasilinear._Problem.solve's rule (for one design: the
    accelerated step taken after the stopping pass, the response there); ``gb`` the node
    forces' scratch (the caller's: no allocation here)."""
    c0f, c0r = A[i, 0, 13], A[i, 1, 13]
    rf, rr = 1.0 / c0f, 1.0 / c0r
    zf, zr = sf * rf, sr * rr
    x0, x1, x2, x3 = zf.real, zf.imag, zr.real, zr.imag
    r10 = r11 = r12 = r13 = 0.0  # the last pass's residual and map value
    g10 = g11 = g12 = g13 = 0.0
    have_last = False
    converged = False
    last_change = math.inf
    it = 0
    V = R = Ph = ay = 0.0j
    amps = (0.0, 0.0, 0.0, 0.0)
    for it in range(1, max_iter + 1):  # noqa: B007
        xf = complex(x0, x1)
        xr = complex(x2, x3)
        nf, nr, V, R, Ph, ay, amps = _evaluate(real, A, i, PW, var, amp, tau, freq, xf * c0f,
                                               xr * c0r, nn, co2, si2, gb, gravity)
        qf, qr = nf * rf, nr * rr
        g0, g1, g2, g3 = qf.real, qf.imag, qr.real, qr.imag
        r0, r1, r2, r3 = g0 - x0, g1 - x1, g2 - x2, g3 - x3
        rmax = max(max(abs(r0), abs(r1)), max(abs(r2), abs(r3)))
        change = rmax / min(_cabs(xf), _cabs(xr))
        stop = change < tol or (change < STOP_FACTOR * tol and change < STOP_RATE * last_change)
        last_change = change
        step0, step1, step2, step3 = g0, g1, g2, g3
        if have_last:  # Anderson(1) (quasilinear._anderson)
            d0, d1, d2, d3 = r0 - r10, r1 - r11, r2 - r12, r3 - r13
            num = d0 * r0 + d1 * r1 + d2 * r2 + d3 * r3
            dd = d0 * d0 + d1 * d1 + d2 * d2 + d3 * d3
            gam = num / dd if dd != 0.0 else math.nan
            if math.isfinite(gam) and abs(gam) < 10.0:
                step0 = g0 - gam * (g0 - g10)
                step1 = g1 - gam * (g1 - g11)
                step2 = g2 - gam * (g2 - g12)
                step3 = g3 - gam * (g3 - g13)
            if not (step0 > 0.05 and step2 > 0.05):
                step0, step1, step2, step3 = g0, g1, g2, g3
        r10, r11, r12, r13 = r0, r1, r2, r3
        g10, g11, g12, g13 = g0, g1, g2, g3
        have_last = True
        x0, x1, x2, x3 = step0, step1, step2, step3
        if stop:
            V, R, Ph, ay, _, _, _, _, _ = _response_at(real, A, i, tau, freq,
                                                       complex(x0, x1) * c0f,
                                                       complex(x2, x3) * c0r, gravity)
            converged = True
            break
    cf = complex(x0, x1) * c0f
    cr = complex(x2, x3) * c0r
    return cf, cr, V, R, Ph, ay, amps, it, converged


@nb.njit(cache=True, error_model="numpy")
def _gain_at(real, A, i, PW, var, amp, tau, freq, sf, sr, tol, max_iter, nn, co2, si2, gb,
             gravity):
    """|R| of the fixed point at ``freq`` from (sf, sr), its stiffnesses and whether it
    converged (a point of the yaw-peak search's stencil)."""
    cf, cr, V, R, Ph, ay, _, it, ok = _solve(real, A, i, PW, var, amp, tau, freq, sf, sr, tol,
                                             max_iter, nn, co2, si2, gb, gravity)
    return abs(R), cf, cr, ok


@nb.njit(parallel=True, nogil=True, cache=True, error_model="numpy")
def metric_point(real, A, P, var, amp, tau, freq, tol, max_iter, n_nodes, gravity):
    """The fixed point of every row (a design at its frequency ``freq`` (N,) [Hz]: the metric
    frequency, or a design repeated over the frequencies of an FRF): stiffnesses (2, N) complex,
    response (4, N) complex (V, R, Φ, a_y), amplitudes (4, N) (slips, load transfers),
    iterations (N,), converged (N,). ``var`` is both tyres' :func:`rollmatch._kernels.tires.
    variant` (one compilation per variant; the two tyres' formula variants equal), ``P``
    their coefficients (2, 29)."""
    N = real.shape[1]
    co2, si2 = pair_nodes(n_nodes)
    PW = pair_constants(P, co2.size, n_nodes)
    stiff = np.empty((2, N), dtype=np.complex128)
    resp = np.empty((4, N), dtype=np.complex128)
    amps = np.empty((4, N))
    iters = np.empty(N, dtype=np.int64)
    conv = np.empty(N, dtype=np.bool_)
    for j in nb.prange(N):
        i = np.int64(j)  # one type of index for every caller: one compilation of the callees
        gb = np.empty(co2.size)
        cf, cr, V, R, Ph, ay, a4, it, ok = _solve(
            real, A, i, PW, var, amp, tau, freq[i], A[i, 0, 13] + 0.0j, A[i, 1, 13] + 0.0j,
            tol, max_iter, n_nodes, co2, si2, gb, gravity)
        stiff[0, i], stiff[1, i] = cf, cr
        resp[0, i], resp[1, i], resp[2, i], resp[3, i] = V, R, Ph, ay
        amps[0, i], amps[1, i], amps[2, i], amps[3, i] = a4
        iters[i] = it
        conv[i] = ok
    return stiff, resp, amps, iters, conv


@nb.njit(parallel=True, nogil=True, cache=True, error_model="numpy")
def peak_and_steady(real, A, P, var, amp, tau, freq, f_start, stiff, tol, f_max, n_nodes,
                    gravity, max_steps, max_iter):
    """f4 and the gain there (quasilinear._yaw_peak for one design: Newton on central
    differences of the per-frequency gain), then the quasi-static end warm-started on the line
    through the stiffnesses at the metric frequency and at f4. Returns f4 (N,), g4 (N,) and
    the steady response (4, N) complex."""
    N = real.shape[1]
    co2, si2 = pair_nodes(n_nodes)
    PW = pair_constants(P, co2.size, n_nodes)
    f4o = np.empty(N)
    g4o = np.empty(N)
    steady = np.empty((4, N), dtype=np.complex128)
    for j in nb.prange(N):
        i = np.int64(j)  # one type of index for every caller: one compilation of the callees
        gb = np.empty(co2.size)
        cf_m, cr_m = stiff[0, i], stiff[1, i]
        f = f_start[i]
        good = math.isfinite(f)
        if not good:
            f = 1.0
        cf, cr = cf_m, cr_m
        sf = 0.0j
        sr = 0.0j
        qf = 0.0j  # the stiffnesses' curvature from the last step's three fixed points
        qr = 0.0j
        last = 0.0  # the last step [Hz]
        done = not good
        lost = False
        gain = math.nan
        for k in range(max_steps):
            if done:
                break
            h = H_PEAK * f
            tol_k = PEAK_TOL_FIRST if k == 0 else PEAK_TOL
            e0 = 0.5 * (last - h) ** 2  # Taylor's second-order term from the last centre
            e1 = 0.5 * last**2
            e2 = 0.5 * (last + h) ** 2
            g0, cf0, cr0, ok0 = _gain_at(real, A, i, PW, var, amp, tau, f - h,
                                         cf - h * sf + e0 * qf, cr - h * sr + e0 * qr, tol_k,
                                         max_iter, n_nodes, co2, si2, gb, gravity)
            g1, cf1, cr1, ok1 = _gain_at(real, A, i, PW, var, amp, tau, f, cf + e1 * qf,
                                         cr + e1 * qr, tol_k, max_iter, n_nodes, co2, si2,
                                         gb, gravity)
            g2, cf2, cr2, ok2 = _gain_at(real, A, i, PW, var, amp, tau, f + h,
                                         cf + h * sf + e2 * qf, cr + h * sr + e2 * qr, tol_k,
                                         max_iter, n_nodes, co2, si2, gb, gravity)
            all_conv = ok0 and ok1 and ok2
            if not all_conv:  # a jump of the describing function: no smooth peak (NaN)
                lost = True
                break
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
            sf = (cf2 - cf0) / (2 * h)
            sr = (cr2 - cr0) / (2 * h)
            qf = (cf0 - 2 * cf1 + cf2) / (h * h)
            qr = (cr0 - 2 * cr1 + cr2) / (h * h)
            cf = cf1 + step * sf
            cr = cr1 + step * sr
            last = step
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
            real, A, i, PW, var, amp, tau, 0.0, gf, gr, max(tol, 1e-8), max_iter, n_nodes, co2, si2,
            gb, gravity)
        steady[0, i], steady[1, i], steady[2, i], steady[3, i] = V, R, Ph, ay
    return f4o, g4o, steady
