"""The compiled six metrics of :func:`rollmatch.metrics.metrics_from_tf` (numba), one design
per iteration, designs in parallel: the gains at the metric frequency, the phases followed
from f = 0 (refined where a step turns by more than π/2) and the exact yaw-rate peak (the sign
change of d|H|²/dx bracketed on the log grid, then safeguarded Newton) — the numpy path's
algorithm without its temporaries. The numpy path is the reference it is tested against."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

__all__ = ["metrics"]


@nb.njit(cache=True, inline="always")
def _jval(p, i, w):
    """Polynomial row ``i`` of ``p`` at s = jω: the even and odd powers by two real Horner
    sums in y = −ω² (a quarter of the complex Horner's work)."""
    n = p.shape[1]
    y = -w * w
    top_e = n - 1 if (n - 1) % 2 == 0 else n - 2
    re = p[i, top_e]
    for k in range(top_e - 2, -1, -2):
        re = re * y + p[i, k]
    im = 0.0
    if n > 1:
        top_o = n - 1 if (n - 1) % 2 == 1 else n - 2
        im = p[i, top_o]
        for k in range(top_o - 2, 0, -2):
            im = im * y + p[i, k]
        im *= w
    return complex(re, im)


@nb.njit(cache=True, inline="always")
def _rval(p, n, x):
    """Polynomial ``p[:n]`` at real ``x`` (Horner)."""
    out = p[n - 1]
    for k in range(n - 2, -1, -1):
        out = out * x + p[k]
    return out


@nb.njit(cache=True)
def _phases(num_a, num_b, den, i, f, n, which):
    """Phases of num_a/den and num_b/den at j2πf followed from 0 in ``n`` steps (``which``:
    1 the first only, 2 the second only, 3 both), and whether a step of each turned by more
    than π/2. A step's turn is angle(h_k+1 conj h_k) = angle(N_k+1 conj N_k conj D_k+1 D_k):
    no division, the denominator evaluated once for both."""
    step = f / n
    d_prev = complex(den[i, 0], 0.0)
    a_prev = complex(num_a[i, 0], 0.0)
    b_prev = complex(num_b[i, 0], 0.0)
    ha = a_prev / d_prev
    hb = b_prev / d_prev
    ph_a = math.atan2(ha.imag, ha.real)
    ph_b = math.atan2(hb.imag, hb.real)
    steep_a = False
    steep_b = False
    for k in range(1, n + 1):
        t = step * k if k < n else f
        w = 2.0 * math.pi * t
        d = _jval(den, i, w)
        dd = d.conjugate() * d_prev
        if which & 1:
            a = _jval(num_a, i, w)
            z = a * a_prev.conjugate() * dd
            inc = math.atan2(z.imag, z.real)
            steep_a = steep_a or abs(inc) > 0.5 * math.pi
            ph_a += inc
            a_prev = a
        if which & 2:
            b = _jval(num_b, i, w)
            z = b * b_prev.conjugate() * dd
            inc = math.atan2(z.imag, z.real)
            steep_b = steep_b or abs(inc) > 0.5 * math.pi
            ph_b += inc
            b_prev = b
        d_prev = d
    return ph_a, ph_b, steep_a, steep_b


@nb.njit(cache=True)
def _followed_phases(num_a, num_b, den, i, f, n_steps):
    """Both phases followed from 0, each refined 8× (up to 4096 steps) while a step of it
    turns by more than π/2 (metrics._follow_phase)."""
    ph_a, ph_b, steep_a, steep_b = _phases(num_a, num_b, den, i, f, n_steps, 3)
    n = n_steps
    while steep_a and n < 1024:
        n *= 8
        ph_a, _, steep_a, _ = _phases(num_a, num_b, den, i, f, n, 1)
    n = n_steps
    while steep_b and n < 1024:
        n *= 8
        _, ph_b, _, steep_b = _phases(num_a, num_b, den, i, f, n, 2)
    return ph_a, ph_b


@nb.njit(cache=True)
def _gain_squared(c, i, scale, out, e, o, oo):
    """|C(jω)|² as a polynomial in x = ω² (row ``i`` of ``c`` scaled by ``scale``), into
    ``out`` (``e``, ``o``, ``oo`` scratch); returns its length."""
    n = c.shape[1]
    ne = (n + 1) // 2
    no = n // 2
    for k in range(n):
        sign = 1.0 if (k // 2) % 2 == 0 else -1.0
        v = c[i, k] * scale[k] * sign
        if k % 2 == 0:
            e[k // 2] = v
        else:
            o[k // 2] = v
    m = 2 * ne - 1
    if no > 0:
        m = max(m, 2 * no)
    for k in range(m):
        out[k] = 0.0
    for a in range(ne):
        for b in range(ne):
            out[a + b] += e[a] * e[b]
    if no > 0:
        for k in range(2 * no - 1):
            oo[k] = 0.0
        for a in range(no):
            for b in range(no):
                oo[a + b] += o[a] * o[b]
        for k in range(2 * no - 1):
            out[k + 1] += oo[k]
    return m


@nb.njit(cache=True)
def _yaw_peak(num, den, i, x, scale, iterations, work):
    """The exact peak of |num/den|(j2πf) on the grid's range [Hz] (metrics.yaw_resonance for
    one design), NaN without an interior maximum; ``work`` (7, 4 L) scratch, L the longest
    polynomial's length."""
    p, q, g, dg = work[0], work[1], work[2], work[3]
    n_p = _gain_squared(num, i, scale, p, work[4], work[5], work[6])
    n_q = _gain_squared(den, i, scale, q, work[4], work[5], work[6])
    mp = 0.0
    for k in range(n_p):
        mp = max(mp, abs(p[k]))
    mq = 0.0
    for k in range(n_q):
        mq = max(mq, abs(q[k]))
    for k in range(n_p):
        p[k] /= mp
    for k in range(n_q):
        q[k] /= mq
    # g = p'q − pq', dg = g'
    n_g = n_p + n_q - 2
    for k in range(max(n_g, 1)):
        g[k] = 0.0
    for a in range(1, n_p):
        for b in range(n_q):
            g[a - 1 + b] += a * p[a] * q[b]
    for a in range(n_p):
        for b in range(1, n_q):
            g[a + b - 1] -= p[a] * b * q[b]
    dg[0] = 0.0
    for k in range(1, n_g):
        dg[k - 1] = k * g[k]
    n_x = x.size
    n_cross = 0
    idx = 0
    best = -math.inf
    g_prev = _rval(g, n_g, x[0])
    for j in range(n_x - 1):
        g_next = _rval(g, n_g, x[j + 1])
        if g_prev > 0 and g_next <= 0:
            n_cross += 1
            if n_cross == 1:
                idx = j
            # among several maxima the highest (the numpy path's score); ties: the first
            r0 = _rval(p, n_p, x[j]) / _rval(q, n_q, x[j])
            r1 = _rval(p, n_p, x[j + 1]) / _rval(q, n_q, x[j + 1])
            score = max(r0, r1)
            if n_cross == 1 or score > best:
                best = score
                idx = j
        g_prev = g_next
    if n_cross == 0:
        return math.nan
    lo = x[idx]
    hi = x[min(idx + 1, n_x - 1)]
    xr = 0.5 * (lo + hi)
    for _ in range(iterations):
        gm = _rval(g, n_g, xr)
        if gm > 0:
            lo = xr
        else:
            hi = xr
        dgm = _rval(dg, n_g - 1, xr) if n_g > 1 else 0.0
        xn = xr - gm / dgm if dgm != 0.0 else math.nan
        if xn >= lo and xn <= hi:
            xnew = xn
        else:
            xnew = 0.5 * (lo + hi)
        converged = abs(xnew - xr) <= 1e-14 * abs(xr) or gm == 0
        xr = xnew
        if converged:
            break
    return math.sqrt(xr)


@nb.njit(parallel=True, cache=True)
def metrics(den, n_r, n_ay, n_phi, n_beta, frequency_hz, x_grid, scale, n_steps, iterations,
            with_peak):  # fmt: skip
    """yaw-rate, roll and sideslip gains, f4, a_y delay and yaw-a_y delay (6, N) of the
    transfer functions (rows: designs, columns: increasing powers of s in rad/s)."""
    N = den.shape[0]
    out = np.empty((6, N))
    w = 2.0 * math.pi * frequency_hz
    width = 4 * max(den.shape[1], n_r.shape[1])
    n_chunks = min(N, 64)
    for c in nb.prange(n_chunks):  # one scratch block per chunk of designs
        work = np.empty((7, width))
        for i in range(c * N // n_chunks, (c + 1) * N // n_chunks):
            _one(den, n_r, n_ay, n_phi, n_beta, frequency_hz, x_grid, scale, n_steps,
                 iterations, with_peak, i, w, work, out)
    return out


@nb.njit(cache=True, inline="always")
def _one(den, n_r, n_ay, n_phi, n_beta, frequency_hz, x_grid, scale, n_steps, iterations,
         with_peak, i, w, work, out):  # fmt: skip
    """The six metrics of design ``i`` into ``out[:, i]``."""
    d = abs(_jval(den, i, w))
    out[0, i] = abs(_jval(n_r, i, w)) / d
    out[1, i] = abs(_jval(n_phi, i, w)) / d
    out[2, i] = abs(_jval(n_beta, i, w)) / d
    out[3, i] = (_yaw_peak(n_r, den, i, x_grid, scale, iterations, work) if with_peak
                 else math.nan)
    ph_ay, ph_r = _followed_phases(n_ay, n_r, den, i, frequency_hz, n_steps)
    out[4, i] = -ph_ay / w
    out[5, i] = -(ph_ay - ph_r) / w
