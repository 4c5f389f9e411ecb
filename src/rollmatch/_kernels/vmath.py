"""Vectorisable transcendentals for the compiled kernels (numba): atan, atan2, sin and tan
as branch-free polynomials (Cephes' coefficients, Moshier 1984-1992, reduced by Cody–Waite), so
that LLVM can run the kernels' inner loops (the describing function's nodes, the designs of a
nonlinear block) in SIMD lanes. libm's ``math.atan``/``math.sin`` are opaque calls that keep a
loop scalar; this LLVM has no vector maths library (SVML).

Each function is within 2 ulp of libm on its range (tan: 4; tested against numpy over the
whole line, including ±0, ±inf and NaN); sin and tan reduce by π/2 in three parts, exact for
|x| < 1e5 — the kernels' arguments are angles of a few radians. They are compiled with
``error_model="numpy"`` (a division by zero gives inf, not an exception) and with fused
multiply-adds allowed (``fastmath={"contract"}``: each Horner step one FMA, half the latency of
the dependent chains the kernels are bound by; the gain: ``docs/performance.md``), but without
fast-math reassociation, which would fold the rounding constant away.
"""

from __future__ import annotations

import math

import numba as nb

__all__ = ["vatan", "vatan2", "vsin", "vtan"]

_T3P8 = 2.41421356237309504880  # tan(3π/8)
_MOREBITS = 6.123233995736765886130e-17  # π/2 - fl(π/2)
_P0, _P1, _P2, _P3, _P4 = (-8.750608600031904122785e-1, -1.615753718733365076637e1,
                           -7.500855792314704667340e1, -1.228866684490136173410e2,
                           -6.485021904942025371773e1)
_Q0, _Q1, _Q2, _Q3, _Q4 = (2.485846490142306297962e1, 1.650270098316988542046e2,
                           4.328810604912902668951e2, 4.853903996359136964868e2,
                           1.945506571482613964425e2)
_S0, _S1, _S2, _S3, _S4, _S5 = (1.58962301576546568060e-10, -2.50507477628578072866e-8,
                                2.75573136213857245213e-6, -1.98412698295895385996e-4,
                                8.33333333332211858878e-3, -1.66666666666666307295e-1)
_C0, _C1, _C2, _C3, _C4, _C5 = (-1.13585365213876817300e-11, 2.08757008419747316778e-9,
                                -2.75573141792967388112e-7, 2.48015872888517045348e-5,
                                -1.38888888888730564116e-3, 4.16666666666665929218e-2)
_PIO2_1 = 1.57079632673412561417e00  # π/2 in three parts (fdlibm)
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_3 = 2.02226624879595063154e-21
_ROUND = 6755399441055744.0  # 1.5 · 2^52: x + _ROUND - _ROUND rounds x to an integer


@nb.njit(cache=True, error_model="numpy", fastmath={"contract"})
def vatan(x):
    """atan x [rad] (Cephes atan: three ranges, a rational of degree 4/5 in x²)."""
    ax = abs(x)
    big = ax > _T3P8
    mid = ax > 0.66
    num = ax - 1.0 if mid else ax
    den = ax + 1.0 if mid else 1.0
    num = -1.0 if big else num
    den = ax if big else den
    xr = num / den
    y0 = (0.5 * math.pi + _MOREBITS) if big else ((0.25 * math.pi + 0.5 * _MOREBITS)
                                                   if mid else 0.0)
    z = xr * xr
    p = (((_P0 * z + _P1) * z + _P2) * z + _P3) * z + _P4
    q = ((((z + _Q0) * z + _Q1) * z + _Q2) * z + _Q3) * z + _Q4
    r = y0 + (xr * (z * p / q) + xr)
    return math.copysign(r, x)


@nb.njit(cache=True, error_model="numpy", fastmath={"contract"})
def vatan2(y, x):
    """atan2(y, x) [rad] in [-π, π], libm's quadrants and signed zeros."""
    neg_x = x < 0.0 or (x == 0.0 and math.copysign(1.0, x) < 0.0)
    r = vatan(y / x)
    r = math.copysign(0.0, y) if (x == 0.0 and y == 0.0) else r
    return r + math.copysign(math.pi, y) if neg_x else r


@nb.njit(cache=True, error_model="numpy", fastmath={"contract"})
def _reduce(x):
    """(odd, negative, sin r, cos r) with x = r + j π/2, |r| <= π/4, j = 4k + q: the quadrant q
    odd, q >= 2. Floating point only (no integer conversion keeps the lanes in SIMD)."""
    j = (x * (2.0 / math.pi) + _ROUND) - _ROUND
    r = ((x - j * _PIO2_1) - j * _PIO2_2) - j * _PIO2_3
    z = r * r
    s = r + r * z * (((((_S0 * z + _S1) * z + _S2) * z + _S3) * z + _S4) * z + _S5)
    c = 1.0 - 0.5 * z + z * z * (((((_C0 * z + _C1) * z + _C2) * z + _C3) * z + _C4) * z + _C5)
    q = j - 4.0 * (((0.25 * j - 0.375) + _ROUND) - _ROUND)  # j mod 4
    return q == 1.0 or q == 3.0, q >= 2.0, s, c


@nb.njit(cache=True, error_model="numpy", fastmath={"contract"})
def vsin(x):
    """sin x for |x| < 1e5 [rad]."""
    odd, neg, s, c = _reduce(x)
    v = c if odd else s
    return -v if neg else v


@nb.njit(cache=True, error_model="numpy", fastmath={"contract"})
def vtan(x):
    """tan x for |x| < 1e5 [rad]."""
    odd, neg, s, c = _reduce(x)
    return -c / s if odd else s / c
