"""The compiled rational fit of :func:`rollmatch.manoeuvres.spectral.yaw_peak_fit` (numba), one design
per iteration, designs in parallel: Levy's linear least squares and the Sanathanan–Koerner
re-weightings by normal equations (the same regularised system the numpy path solves), the
exact peak of the fit (:mod:`rollmatch._kernels.metrics`), its band and peak ratio — without the
(designs, 2F, 8) design matrices. The numpy path is the reference it is tested against."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .metrics import _yaw_peak

__all__ = ["peak_fit"]


@nb.njit(cache=True, inline="always")
def _cpoly(c, n, s):
    """Coefficients ``c[:n]`` (increasing powers) at complex ``s`` (Horner)."""
    out = complex(c[n - 1], 0.0)
    for k in range(n - 2, -1, -1):
        out = out * s + c[k]
    return out


@nb.njit(cache=True, inline="always")
def _jabs2(c, n, w):
    """|c(jω)|² of the coefficients ``c[:n]``: the even and odd powers by real Horner sums
    in y = −ω²."""
    y = -w * w
    top_e = n - 1 if (n - 1) % 2 == 0 else n - 2
    re = c[top_e]
    for k in range(top_e - 2, -1, -2):
        re = re * y + c[k]
    im = 0.0
    if n > 1:
        top_o = n - 1 if (n - 1) % 2 == 1 else n - 2
        im = c[top_o]
        for k in range(top_o - 2, 0, -2):
            im = im * y + c[k]
        im *= w
    return re * re + im * im


@nb.njit(parallel=True, nogil=True, cache=True)
def peak_fit(hh, fs, n_num, n_den, iterations, x_grid, w0, grid, grid_s, scale):
    """f4, low, high, ripple, peak ratio (5, N) of the fits to the rows of ``hh`` (N, F) at
    s = j·fs (s/w0); ``grid`` [Hz] and ``grid_s`` (its s/w0) the band's search grid,
    ``x_grid`` and ``scale`` those of the exact peak (metrics.yaw_resonance)."""
    N, F = hh.shape
    nb_, na = n_num + 1, n_den
    m = nb_ + na
    out = np.empty((5, N))
    for i in nb.prange(N):
        weight = np.ones(F, dtype=np.complex128)
        G = np.empty((m, m))
        rhs = np.empty(m)
        row = np.empty(m, dtype=np.complex128)
        bc = np.zeros(nb_)
        ac = np.zeros(n_den + 1)
        for _ in range(iterations + 1):
            G[:, :] = 0.0
            rhs[:] = 0.0
            for k in range(F):
                s = complex(0.0, fs[k])
                h = hh[i, k]
                winv = 1.0 / weight[k]  # one complex division per bin
                p = winv
                for q in range(nb_):
                    row[q] = p
                    p = p * s
                p = -h * s * winv
                for q in range(na):
                    row[nb_ + q] = p
                    p = p * s
                r = h * winv
                for a in range(m):
                    ra, ia = row[a].real, row[a].imag
                    rhs[a] += ra * r.real + ia * r.imag
                    for b in range(a, m):
                        G[a, b] += ra * row[b].real + ia * row[b].imag
            tr = 0.0
            for a in range(m):
                for b in range(a):
                    G[a, b] = G[b, a]
                tr += G[a, a]
            for a in range(m):
                G[a, a] += 1e-14 * tr
            c = np.linalg.solve(G, rhs)
            for q in range(nb_):
                bc[q] = c[q]
            ac[0] = 1.0
            for q in range(na):
                ac[q + 1] = c[nb_ + q]
            for k in range(F):
                weight[k] = _cpoly(ac, n_den + 1, complex(0.0, fs[k]))
        # the fit's relative RMS residual
        acc = 0.0
        for k in range(F):
            s = complex(0.0, fs[k])
            fit = _cpoly(bc, nb_, s) / _cpoly(ac, n_den + 1, s)
            d = hh[i, k] - fit
            acc += (d.real * d.real + d.imag * d.imag) / (hh[i, k].real ** 2 + hh[i, k].imag ** 2)
        ripple = math.sqrt(acc / F)
        # the exact peak, in s [rad/s]: coefficient k scaled by w0^-k
        num = np.empty((1, nb_))
        den = np.empty((1, n_den + 1))
        for q in range(nb_):
            num[0, q] = bc[q] * w0 ** (-q)
        for q in range(n_den + 1):
            den[0, q] = ac[q] * w0 ** (-q)
        work = np.empty((8, max(4 * max(nb_, n_den + 1), x_grid.size)))
        f4 = _yaw_peak(num, den, 0, x_grid, scale, 40, work)
        # the band where the fitted gain is within the ripple of its peak (on the grid)
        peak = -math.inf
        g = np.empty(grid.size)
        for k in range(grid.size):
            g[k] = math.sqrt(_jabs2(bc, nb_, grid_s[k]) / _jabs2(ac, n_den + 1, grid_s[k]))
            peak = max(peak, g[k])
        low = math.inf
        high = -math.inf
        for k in range(grid.size):
            if g[k] >= peak * (1.0 - ripple):
                low = min(low, grid[k])
                high = max(high, grid[k])
        if math.isnan(f4):
            out[0, i], out[1, i], out[2, i], out[4, i] = math.nan, math.nan, math.nan, math.nan
        else:
            out[0, i] = f4
            out[1, i] = min(low, f4)
            out[2, i] = max(high, f4)
            s4 = complex(0.0, f4 * 2 * math.pi / w0)
            out[4, i] = abs(_cpoly(bc, nb_, s4) / _cpoly(ac, n_den + 1, s4)) / abs(bc[0] / ac[0])
        out[3, i] = ripple
    return out
