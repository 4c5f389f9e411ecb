"""The compiled ISO 7401 step values of the linear model (numba), one design per iteration,
designs in parallel: the closed-form ramp response on the grid, the 90 % crossing and the peak
refined by Newton's method — step for step the numpy path of
:mod:`rollmatch.manoeuvres.step_steer` (``_Ramp``, ``step_values``), its reference."""

from __future__ import annotations

import cmath
import math

import numba as nb
import numpy as np

__all__ = ["linear_step", "DK_ITER"]

#: Durand–Kerner iterations at most (quadratic for simple poles: about 10 are used)
DK_ITER = 100


@nb.njit(cache=True)
def _poles(den, z):
    """The roots z (n,) of the polynomial ``den`` (n + 1,) in increasing powers by the
    Durand–Kerner iteration; returns whether they converged."""
    n = den.shape[0] - 1
    lead = den[n]
    r = abs(den[0] / lead) ** (1.0 / n)  # the roots' geometric mean modulus
    if not (r > 0 and math.isfinite(r)):
        r = 1.0
    w = 0.4 + 0.9j  # the classic start: r·w^j, distinct and off the real axis
    z[0] = r * w
    for j in range(1, n):
        z[j] = z[j - 1] * w
    size = np.inf
    for it in range(DK_ITER):
        size = 0.0
        for j in range(n):
            pz = 1.0 + 0.0j
            for k in range(n - 1, -1, -1):
                pz = pz * z[j] + den[k] / lead
            q = 1.0 + 0.0j
            for k in range(n):
                if k != j:
                    q *= z[j] - z[k]
            step = pz / q
            z[j] -= step
            size = max(size, abs(step) / max(abs(z[j]), 1e-300))
        if size < 1e-15 and it >= 2:
            break
    return size < 1e-10


@nb.njit(cache=True, inline="always")
def _response(p, c, cs, cg, back, h0, kk, ramp, t):
    """(y, y', y'') of one output (poles p, residues c, c/p = cs, c/p² = cg, H(0) = h0) at
    time t of a ramp of ``ramp`` s and slope kk; ``back`` = e^{−p·ramp}."""
    y = 0.0
    dy = 0.0
    d2y = 0.0
    t1 = t if t > 0 else 0.0
    on2 = t > ramp
    t2 = t - ramp if on2 else 0.0
    for j in range(p.shape[0]):
        e1 = cmath.exp(p[j] * t1)
        e2 = e1 * back[j] if on2 else 1.0 + 0.0j
        y += (cg[j] * (e1 - e2)).real
        if t > 0:
            dy += (cs[j] * (e1 - 1.0)).real
            d2y += (c[j] * e1).real
        if on2:
            dy -= (cs[j] * (e2 - 1.0)).real
            d2y -= (c[j] * e2).real
    y += h0 * (t1 - t2)
    if t > 0:
        dy += h0
    if on2:
        dy -= h0
    return kk * y, kk * dy, kk * d2y


@nb.njit(parallel=True, nogil=True, cache=True)
def linear_step(den, num, h0, yss, kk, ramp, t0, times, level, steps, out, ok):
    """``out[i, o]`` = (response time, peak time, overshoot [%]) of output o of design i,
    from the transfer functions' coefficients (increasing powers): ``den`` (N, n + 1),
    ``num`` (N, M, n + 1); ``ok[i]`` False where the poles did not converge (the caller
    takes the numpy path there)."""
    N = den.shape[0]
    T = times.shape[0]
    n = den.shape[1] - 1
    M = num.shape[1]
    for i in nb.prange(N):
        pi = np.empty(n, dtype=np.complex128)
        ok[i] = _poles(den[i], pi)
        if not ok[i]:
            continue
        # residues num(p)/den'(p), and c/p, c/p²
        c = np.empty((M, n), dtype=np.complex128)
        cs = np.empty((M, n), dtype=np.complex128)
        cg = np.empty((M, n), dtype=np.complex128)
        for j in range(n):
            dd = 0.0 + 0.0j
            for k in range(n, 0, -1):
                dd = dd * pi[j] + k * den[i, k]
            for o in range(M):
                nv = 0.0 + 0.0j
                for k in range(n, -1, -1):
                    nv = nv * pi[j] + num[i, o, k]
                c[o, j] = nv / dd
                cs[o, j] = c[o, j] / pi[j]
                cg[o, j] = cs[o, j] / pi[j]
        back = np.empty(n, dtype=np.complex128)
        for j in range(n):
            back[j] = cmath.exp(-pi[j] * ramp)
        # the grid: e^{pτ} once per time for every output, e^{p(τ−T)} = e^{pτ}·e^{−pT}
        X = np.zeros((M, T))
        E = np.empty(n, dtype=np.complex128)
        R = np.empty(n, dtype=np.complex128)
        step_dt = -1.0
        t_prev = 0.0
        for k in range(T):
            t = times[k]
            t1 = t if t > 0 else 0.0
            # e^{p t} by one multiplication per time along a uniform stretch of the grid
            if k == 0:
                for j in range(n):
                    E[j] = cmath.exp(pi[j] * t1)
            else:
                dt = t1 - t_prev
                if abs(dt - step_dt) > 1e-12:
                    step_dt = dt
                    for j in range(n):
                        R[j] = cmath.exp(pi[j] * dt)
                for j in range(n):
                    E[j] = E[j] * R[j]
            t_prev = t1
            for j in range(n):
                e1 = E[j]
                e2 = e1 * back[j] if t > ramp else 1.0 + 0.0j
                for o in range(M):
                    X[o, k] += (cg[o, j] * (e1 - e2)).real
            for o in range(M):
                t2 = t - ramp if t > ramp else 0.0
                X[o, k] = kk[i] * (h0[i, o] * (t1 - t2) + X[o, k]) / yss[i, o]
        for o in range(M):
            ys = yss[i, o]
            x = X[o]
            # the 90 % crossing
            i1 = -1
            for k in range(T):
                if times[k] >= t0 and x[k] >= level:
                    i1 = k
                    break
            t_resp = np.nan
            if i1 >= 0:
                i0 = max(i1 - 1, 0)
                a, b = times[i0], times[i1]
                xa, xb = x[i0], x[i1]
                tc = a + (level - xa) * (b - a) / (xb - xa) if xb != xa else b
                for _ in range(steps):
                    v, dv, _ = _response(pi, c[o], cs[o], cg[o], back, h0[i, o], kk[i], ramp, tc)
                    step = (v / ys - level) / (dv / ys)
                    if math.isfinite(step):
                        tc = tc - step
                    tc = min(max(tc, a), b)
                t_resp = tc - t0
            # the peak
            ip = -1
            best = -np.inf
            for k in range(T):
                if times[k] >= t0 and x[k] > best:
                    best = x[k]
                    ip = k
            j0 = max(ip - 1, 0)
            j2 = min(ip + 1, T - 1)
            lo, hi = times[j0], times[j2]
            y0, y1, y2 = x[j0], x[ip], x[j2]
            h1 = times[ip] - lo
            h2 = hi - times[ip]
            pnum = h1 * h1 * (y1 - y2) - h2 * h2 * (y1 - y0)
            pden = h1 * (y1 - y2) + h2 * (y1 - y0)
            tp = times[ip] - 0.5 * pnum / pden if pden != 0 else times[ip]
            tp = min(max(tp, lo), hi)
            for _ in range(steps):
                _, dv, d2v = _response(pi, c[o], cs[o], cg[o], back, h0[i, o], kk[i], ramp, tp)
                step = dv / d2v if d2v < 0 else 0.0
                if math.isfinite(step):
                    tp = tp - step
                tp = min(max(tp, lo), hi)
            v = _response(pi, c[o], cs[o], cg[o], back, h0[i, o], kk[i], ramp, tp)[0]
            peak = max(v / ys, y1)
            over = ip > 0 and ip < T - 1 and peak > 1.0
            out[i, o, 0] = t_resp
            out[i, o, 1] = tp - t0 if over else np.nan
            out[i, o, 2] = 100.0 * (peak - 1.0) if over else 0.0
    return out
