"""The compiled six metrics of :func:`rollmatch.metrics.handling.metrics_from_tf` (numba), one design
per iteration, designs in parallel: the gains at the metric frequency, the phases followed
from f = 0 (refined where a step turns by more than π/2) and the exact yaw-rate peak (the sign
change of d|H|²/dx bracketed on the log grid, then safeguarded Newton) — the numpy path's
algorithm without its temporaries. The numpy path is the reference it is tested against."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

__all__ = ["metrics", "yaw_mode"]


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


@nb.njit(cache=True, inline="always")
def _advance(h, prev, wraps, acc, explicit):
    """One step of a followed phase, from ``prev`` to ``h`` (any positive multiples of the
    response's values). While every step turns by at most π/2 (Re h·conj(prev) >= 0) the
    phase is atan2(h) + 2π·wraps, the passes through the negative real axis counted (such a
    step crosses it iff the sign of Im changes with a negative real part at an end; the sign
    of a zero as atan2 reads it): one atan2 for the path instead of one per step. From a
    steeper step on, the turns are summed one by one (``explicit``), as the numpy path does
    everywhere."""
    z = h * prev.conjugate()
    if not explicit and z.real < 0.0:
        acc = math.atan2(prev.imag, prev.real) + 2.0 * math.pi * wraps
        explicit = True
    if explicit:
        return wraps, acc + math.atan2(z.imag, z.real), explicit
    up0 = math.copysign(1.0, prev.imag) > 0.0
    up1 = math.copysign(1.0, h.imag) > 0.0
    if up0 != up1 and (prev.real < 0.0 or h.real < 0.0):
        wraps += 1 if up0 else -1
    return wraps, acc, explicit


@nb.njit(cache=True)
def _phases(num_a, num_b, den, i, f, n, which):
    """Phases of num_a/den and num_b/den at j2πf followed from 0 in ``n`` steps (``which``:
    1 the first only, 2 the second only, 3 both), and whether a step of each turned by more
    than π/2. The response N/D is followed as N·conj(D) (the same angle, no division), the
    denominator evaluated once for both; the turns accumulate by :func:`_advance`."""
    step = f / n
    d0 = complex(den[i, 0], 0.0)
    ha = complex(num_a[i, 0], 0.0) / d0  # the static end, as the numpy path has it
    hb = complex(num_b[i, 0], 0.0) / d0
    pa, pb = ha, hb
    wa = 0
    wb = 0
    acc_a = 0.0
    acc_b = 0.0
    steep_a = False
    steep_b = False
    for k in range(1, n + 1):
        t = step * k if k < n else f
        w = 2.0 * math.pi * t
        dc = _jval(den, i, w).conjugate()
        if which & 1:
            a = _jval(num_a, i, w) * dc
            wa, acc_a, steep_a = _advance(a, pa, wa, acc_a, steep_a)
            pa = a
        if which & 2:
            b = _jval(num_b, i, w) * dc
            wb, acc_b, steep_b = _advance(b, pb, wb, acc_b, steep_b)
            pb = b
    ph_a = acc_a if steep_a else math.atan2(pa.imag, pa.real) + 2.0 * math.pi * wa
    ph_b = acc_b if steep_b else math.atan2(pb.imag, pb.real) + 2.0 * math.pi * wb
    return ph_a, ph_b, steep_a, steep_b


@nb.njit(cache=True)
def _followed_phases(num_a, num_b, den, i, f, n_steps):
    """Both phases followed from 0, each refined 8× (up to 4096 steps) while a step of it
    turns by more than π/2 (metrics._follow_phase)."""
    ph_a, ph_b, steep_a, steep_b = _phases(num_a, num_b, den, i, f, n_steps, np.int64(3))
    n = n_steps
    while steep_a and n < 1024:
        n *= 8
        ph_a, _, steep_a, _ = _phases(num_a, num_b, den, i, f, n, np.int64(1))
    n = n_steps
    while steep_b and n < 1024:
        n *= 8
        _, ph_b, _, steep_b = _phases(num_a, num_b, den, i, f, n, np.int64(2))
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
    one design), NaN without an interior maximum; ``work`` (8, max(4 L, grid)) scratch, L the
    longest polynomial's length."""
    p, q, g, dg, gx = work[0], work[1], work[2], work[3], work[7]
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
    # g on the whole grid at once: Horner across the grid points (independent: vectorised)
    for j in range(n_x):
        gx[j] = g[n_g - 1]
    for k in range(n_g - 2, -1, -1):
        c = g[k]
        for j in range(n_x):
            gx[j] = gx[j] * x[j] + c
    n_cross = 0
    idx = 0
    best = -math.inf
    for j in range(n_x - 1):
        g_prev, g_next = gx[j], gx[j + 1]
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


@nb.njit(parallel=True, nogil=True, cache=True)
def metrics(den, n_r, n_ay, n_phi, n_beta, frequency_hz, x_grid, scale, n_steps, iterations,
            with_peak):
    """yaw-rate, roll and sideslip gains, f4, a_y delay and yaw-a_y delay (6, N) of the
    transfer functions (rows: designs, columns: increasing powers of s in rad/s)."""
    N = den.shape[0]
    out = np.empty((6, N))
    w = 2.0 * math.pi * frequency_hz
    width = max(4 * max(den.shape[1], n_r.shape[1]), x_grid.size)
    n_chunks = min(N, 64)
    for c in nb.prange(n_chunks):  # one scratch block per chunk of designs
        work = np.empty((8, width))
        for i in range(c * N // n_chunks, (c + 1) * N // n_chunks):
            _one(den, n_r, n_ay, n_phi, n_beta, frequency_hz, x_grid, scale, n_steps,
                 iterations, with_peak, i, w, work, out)
    return out


@nb.njit(cache=True, inline="always")
def _one(den, n_r, n_ay, n_phi, n_beta, frequency_hz, x_grid, scale, n_steps, iterations,
         with_peak, i, w, work, out):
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


@nb.njit(parallel=True, nogil=True, cache=True)
def yaw_mode(d, w_roll, zeta_roll):
    """Yaw-mode natural frequency [rad/s] and damping (2, N) of quartic denominators ``d``
    (N, 5): Bairstow's split into the roll-mode quadratic from the uncoupled roll mode, each
    design stopping at its own convergence (metrics._yaw_mode_bairstow)."""
    N = d.shape[0]
    out = np.empty((2, N))
    for i in nb.prange(N):
        a3, a2, a1, a0 = d[i, 3] / d[i, 4], d[i, 2] / d[i, 4], d[i, 1] / d[i, 4], d[i, 0] / d[i, 4]
        p = 2.0 * zeta_roll[i] * w_roll[i]
        q = w_roll[i] ** 2
        for _ in range(40):
            b1 = a3 - p
            b0 = a2 - p * b1 - q
            r1 = a1 - p * b0 - q * b1
            r0 = a0 - q * b0
            j11, j12 = -b0 - p * (p - b1) + q, p - b1
            j21, j22 = -q * (p - b1), q - b0
            det = j11 * j22 - j12 * j21
            if det == 0.0:
                break
            dp = (-r1 * j22 + r0 * j12) / det
            dq = (-r0 * j11 + r1 * j21) / det
            if not (math.isfinite(dp) and math.isfinite(dq)):
                break
            p += dp
            q += dq
            if abs(dp) <= 1e-13 * abs(p) + 1e-300 and abs(dq) <= 1e-13 * abs(q) + 1e-300:
                break
        b1 = a3 - p
        b0 = a2 - p * b1 - q
        resid = (abs(a1 - p * b0 - q * b1) + abs(a0 - q * b0)) / (abs(a1) + abs(a0) + 1e-300)
        yaw_p = b0 if resid < 1e-8 else math.nan
        wn = math.sqrt(yaw_p) if yaw_p >= 0.0 else math.nan
        out[0, i] = wn
        out[1, i] = b1 / (2.0 * wn)
    return out
