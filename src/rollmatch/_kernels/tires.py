"""The compiled describing-function harmonic of :func:`rollmatch.physics.tires.axle_force_harmonic`
(numba): the symmetric Magic Formula lateral force (``offsets=False``, MF 5.2 and 6.x) of both
wheels at every midpoint node of the half cycle, summed into the first harmonic, one design per
iteration, designs in parallel — the numpy path's equations without its temporaries. The numpy
path is the reference it is tested against (1e-12)."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .vmath import vatan, vatan2, vsin, vtan

__all__ = ["PARAMS", "harmonic", "harmonic1", "harmonic_pair", "lane_constants", "nodes", "pack",
           "pair_constants", "pair_nodes", "variant"]

#: the tyre's coefficients in the kernel's order
PARAMS = ("fz0", "c", "pdy1", "pdy2", "pdy3", "lmuy", "dpi", "ppy2", "ppy3", "ppy4", "k1",
          "pky2", "pky3", "pky4", "pky5", "pey1", "pey2", "ley", "phy3", "lgay", "pvy3", "pvy4",
          "lkyc", "pky6", "pky7", "ppy5", "pey5", "eps_k", "inv_fz0")


def pack(tire, eps_k):
    """(coefficients, version flag 0 = MF 5.2 / 1 = MF 6.x) of a scalar MagicFormulaTire."""
    dpi = tire.dpi
    fz0 = tire.fnomin * tire.lfzo
    k1 = tire.pky1 * fz0 * tire.lky * ((1.0 + tire.ppy1 * dpi) if dpi else 1.0)
    vals = dict(fz0=fz0, c=tire.pcy1 * tire.lcy, dpi=dpi, k1=k1, eps_k=eps_k, inv_fz0=1.0 / fz0)
    arr = np.array([float(vals[k]) if k in vals else float(getattr(tire, k)) for k in PARAMS])
    return arr, 0 if tire.mf_version == "5.2" else 1


def variant(*packed):
    """The formula variant of :func:`pack`'s tyres, two bits per tyre (MF 6.x; p_Ky4 = 2), tyre
    k at bit 2k, as the length of a tuple less one: the kernels read it with ``len``, a
    compile-time constant of the tuple's type, so that they are compiled once per variant
    used, each without the branches of the others (LLVM then runs the nodes' loop in SIMD
    lanes), and called through numba's ordinary type dispatch."""
    var = sum((int(v61) | (int(arr[13] == 2.0) << 1)) << (2 * k)
              for k, (arr, v61) in enumerate(packed))
    return (0,) * (var + 1)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _fy(P, v61, fz, ta, gs, pk2):
    """rollmatch-signed lateral force of the symmetric tyre at load fz [N], tan α, sin γ (in
    SIMD lanes: the describing function's nodes)."""
    d, c, b, e, shy, svy = _load_terms(P, v61, fz, gs, pk2)
    return _fy_at_lanes(ta, d, c, b, e, shy, svy)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _fy_at(ta, d, c, b, e, shy, svy):
    """The force at tan α of a tyre whose load terms :func:`_load_terms` gave (libm's atan and
    sin: the faster ones for a scalar caller)."""
    x = b * (ta + shy)
    fy = d * math.sin(c * math.atan(x - e * (x - math.atan(x)))) + svy
    return 0.0 - fy


@nb.njit(cache=True, inline="always", error_model="numpy")
def _fy_at_lanes(ta, d, c, b, e, shy, svy):
    """:func:`_fy_at` with :mod:`rollmatch._kernels.vmath`'s atan and sin, for a loop in SIMD lanes."""
    x = b * (ta + shy)
    fy = d * vsin(c * vatan(x - e * (x - vatan(x)))) + svy
    return 0.0 - fy


@nb.njit(cache=True, inline="always", error_model="numpy")
def _load_terms(P, v61, fz, gs, pk2):
    """D, C, B, E, S_Hy, S_Vy (file signs) at load fz [N] and sin γ: what does not depend on
    the slip. ``P`` is :func:`pack`'s array or a tuple of it (constants hoisted out of a loop);
    the divisions of the numpy path are merged into as few as its formulas allow (the vector
    units divide slowly), equal to it within a few ulp. ``pk2`` is ``P[13] == 2`` (p_Ky4 = 2:
    the sine of twice an arctangent is rational); a loop that passes it and ``v61`` as
    constants is compiled without the branches it does not take."""
    fz = fz if fz > 0.0 else 0.0
    fz0 = P[0]
    gs2 = gs * gs
    dfz = (fz - fz0) * P[28]
    c = P[1]
    dpi = P[6]
    mu = (P[2] + P[3] * dfz) * ((1.0 - P[4] * gs2) * P[5])
    if dpi != 0.0:
        mu = mu * (1.0 + P[8] * dpi + P[9] * dpi * dpi)
    d = mu * fz
    fz0p = fz0 * (1.0 + P[7] * dpi) if dpi != 0.0 else fz0
    kf = (P[11] + P[14] * gs2) * fz0p
    if pk2:  # sin(2 atan q) = 2q / (1 + q²), q = fz / kf
        sn = 2.0 * fz * kf
        sd = kf * kf + fz * fz
    else:
        sn = vsin(P[13] * vatan2(fz, kf))
        sd = 1.0
    kn = P[10] * sn * (1.0 - P[12] * abs(gs))  # K_yα = kn / sd
    cd = c * d
    b = kn / (sd * cd) if cd != 0.0 else 0.0
    e0 = (P[15] + P[16] * dfz) * P[17]
    if v61 == 0:  # MF 5.2: the camber shifts
        shy = (P[18] * P[19]) * gs
        svy = (fz * gs) * (P[20] * P[19] * P[5] + (P[21] * P[19] * P[5]) * dfz)
        e = e0
    else:  # MF 6.x (4.E27-4.E30)
        kya = kn / sd
        svyg = fz * (P[20] + P[21] * dfz) * gs * (P[22] * P[5])
        kyg0 = fz * (P[23] + P[24] * dfz) * (1.0 + P[25] * dpi) * P[22]
        kya_e = kya + P[27] * (1.0 if kya >= 0 else -1.0)
        shy = (kyg0 * gs - svyg) / kya_e
        svy = svyg
        e = e0 * (1.0 + P[26] * gs * gs)
    e = e if e < 1.0 else 1.0
    return d, c, b, e, shy, svy


@nb.njit(cache=True, inline="always")
def _constants(P):
    """:func:`pack`'s array (all of :data:`PARAMS`, tested) as a tuple: a loop over nodes reads
    it from registers."""
    return (P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], P[8], P[9], P[10], P[11], P[12],
            P[13], P[14], P[15], P[16], P[17], P[18], P[19], P[20], P[21], P[22], P[23], P[24],
            P[25], P[26], P[27], P[28])


@nb.njit(cache=True, inline="always", error_model="numpy")
def _node_forces(Pt, v61, pk2, f0, dr, di, ar, ai, gr, gi, co, si, g):
    """Both wheels' force at every node into ``g``: one loop without a reduction or a branch
    that the constants ``v61``, ``pk2`` do not decide (LLVM runs it in SIMD lanes)."""
    for k in range(co.size):
        dz = dr * co[k] - di * si[k]
        ta = vtan(ar * co[k] - ai * si[k])  # both wheels at one slip and inclination
        gs = vsin(gr * co[k] - gi * si[k])
        g[k] = _fy(Pt, v61, f0 + dz, ta, gs, pk2) + _fy(Pt, v61, f0 - dz, ta, gs, pk2)


@nb.njit(cache=True, inline="always", error_model="numpy")
def harmonic1(P, var, f0, dfz, alpha, gamma, n, co, si, g):
    """First harmonic of one axle's force (complex) at complex amplitudes of the load
    transfer, slip and inclination; ``co``, ``si`` the cosines and sines of the ``n`` nodes
    (:func:`nodes`, padded), ``g`` a scratch array of their length; ``var`` the tyre's
    :func:`variant` bits (a constant where the caller took it from the tuple's length)."""
    dr, di = dfz.real, dfz.imag
    ar, ai = alpha.real, alpha.imag
    gr, gi = gamma.real, gamma.imag
    Pt = _constants(P)
    _node_forces(Pt, var & 1, (var >> 1) & 1, f0, dr, di, ar, ai, gr, gi, co, si, g)
    acc_re = 0.0
    acc_im = 0.0
    for k in range(n):
        acc_re += g[k] * co[k]
        acc_im -= g[k] * si[k]
    return complex(2.0 / n * acc_re, 2.0 / n * acc_im)


@nb.njit(cache=True, inline="always", error_model="numpy")
def harmonic_pair(PW, v61, pk2, n, f0f, dfz_f, alpha_f, gamma_f, f0r, dfz_r, alpha_r, gamma_r,
                  co, si, g):
    """:func:`harmonic1` of both axles in one loop: the front's ``n`` nodes in lanes 0 … n−1,
    the rear's in n … 2n−1 (``co``, ``si`` of :func:`pair_nodes`, ``PW`` each lane's tyre
    coefficients, :func:`pair_constants`), so that 2n nodes fill whole SIMD registers (six
    nodes a side: three registers of four instead of two half-empty pairs). Both tyres of one formula variant (``v61``, ``pk2`` constants). Each lane's
    force and both sums are :func:`harmonic1`'s, term for term."""
    fr, fi = dfz_f.real, dfz_f.imag
    ar_f, ai_f = alpha_f.real, alpha_f.imag
    gr_f, gi_f = gamma_f.real, gamma_f.imag
    rr, ri = dfz_r.real, dfz_r.imag
    ar_r, ai_r = alpha_r.real, alpha_r.imag
    gr_r, gi_r = gamma_r.real, gamma_r.imag
    for k in range(co.size):
        front = k < n
        f0 = f0f if front else f0r
        dz = (fr if front else rr) * co[k] - (fi if front else ri) * si[k]
        ta = vtan((ar_f if front else ar_r) * co[k] - (ai_f if front else ai_r) * si[k])
        gs = vsin((gr_f if front else gr_r) * co[k] - (gi_f if front else gi_r) * si[k])
        Pt = lane_constants(PW, k)
        g[k] = _fy(Pt, v61, f0 + dz, ta, gs, pk2) + _fy(Pt, v61, f0 - dz, ta, gs, pk2)
    fre = 0.0
    fim = 0.0
    for k in range(n):
        fre += g[k] * co[k]
        fim -= g[k] * si[k]
    rre = 0.0
    rim = 0.0
    for k in range(n, 2 * n):
        rre += g[k] * co[k]
        rim -= g[k] * si[k]
    w = 2.0 / n
    return complex(w * fre, w * fim), complex(w * rre, w * rim)


@nb.njit(cache=True)
def pair_nodes(n):
    """:func:`nodes` twice over, for :func:`harmonic_pair`: 2n lanes padded with zeros to a
    multiple of 4."""
    m = (2 * n + 3) // 4 * 4
    co = np.zeros(m)
    si = np.zeros(m)
    for k in range(2 * n):
        th = math.pi * (k % n + 0.5) / n
        co[k], si[k] = math.cos(th), math.sin(th)
    return co, si


@nb.njit(cache=True)
def pair_constants(P, m, n):
    """Each of :func:`harmonic_pair`'s ``m`` lanes' tyre coefficients (29, m): the front's
    (row 0 of ``P``) in lanes 0 … n−1, the rear's (row 1) in the rest."""
    PW = np.empty((P.shape[1], m))
    for k in range(m):
        PW[:, k] = P[0] if k < n else P[1]
    return PW


@nb.njit(cache=True, inline="always")
def lane_constants(PW, j):
    """The tyre coefficients of lane ``j`` (column of ``PW``, all of :data:`PARAMS`, tested)
    as a tuple: one vector load each where the lanes' tyres differ (the nonlinear kernel's
    front and rear wheels)."""
    return (PW[0, j], PW[1, j], PW[2, j], PW[3, j], PW[4, j], PW[5, j], PW[6, j], PW[7, j],
            PW[8, j], PW[9, j], PW[10, j], PW[11, j], PW[12, j], PW[13, j], PW[14, j],
            PW[15, j], PW[16, j], PW[17, j], PW[18, j], PW[19, j], PW[20, j], PW[21, j],
            PW[22, j], PW[23, j], PW[24, j], PW[25, j], PW[26, j], PW[27, j],
            PW[28, j])


@nb.njit(cache=True)
def nodes(n):
    """Cosines and sines of the ``n`` midpoint nodes on the half cycle, padded with zeros to a
    multiple of 4 (the nodes' loop then runs in whole SIMD registers; a padded node's force
    is weighted by 0)."""
    m = (n + 3) // 4 * 4
    co = np.zeros(m)
    si = np.zeros(m)
    for k in range(n):
        th = math.pi * (k + 0.5) / n
        co[k], si[k] = math.cos(th), math.sin(th)
    return co, si


@nb.njit(parallel=True, nogil=True, cache=True, error_model="numpy")
def harmonic(P, var, fz_static, dfz, alpha, gamma, n):
    """First harmonic of the axle force (complex, (N,)) for complex amplitudes (N,) of the
    load transfer, slip and inclination, ``n`` midpoint nodes on the half cycle; ``var`` the
    tyre's :func:`variant` (one compilation per variant)."""
    N = fz_static.size
    out = np.empty(N, dtype=np.complex128)
    co, si = nodes(n)
    for i in nb.prange(N):
        g = np.empty(co.size)
        out[i] = harmonic1(P, len(var) - 1, fz_static[i], dfz[i], alpha[i], gamma[i], n,
                           co, si, g)
    return out
