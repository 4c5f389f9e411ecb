"""The compiled describing-function harmonic of :func:`rollmatch.tires.axle_force_harmonic`
(numba): the symmetric Magic Formula lateral force (``offsets=False``, MF 5.2 and 6.x) of both
wheels at every midpoint node of the half cycle, summed into the first harmonic, one design per
iteration, designs in parallel — the numpy path's equations without its temporaries. The numpy
path is the reference it is tested against (1e-12)."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

__all__ = ["PARAMS", "harmonic", "harmonic1", "nodes", "pack"]

#: the tyre's coefficients in the kernel's order
PARAMS = ("fz0", "c", "pdy1", "pdy2", "pdy3", "lmuy", "dpi", "ppy2", "ppy3", "ppy4", "k1",
          "pky2", "pky3", "pky4", "pky5", "pey1", "pey2", "ley", "phy3", "lgay", "pvy3", "pvy4",
          "lkyc", "pky6", "pky7", "ppy5", "pey5", "eps_k")  # fmt: skip


def pack(tire, eps_k):
    """(coefficients, version flag 0 = MF 5.2 / 1 = MF 6.x) of a scalar MagicFormulaTire."""
    dpi = tire.dpi
    fz0 = tire.fnomin * tire.lfzo
    k1 = tire.pky1 * fz0 * tire.lky * ((1.0 + tire.ppy1 * dpi) if dpi else 1.0)
    vals = dict(fz0=fz0, c=tire.pcy1 * tire.lcy, dpi=dpi, k1=k1, eps_k=eps_k)
    arr = np.array([float(vals[k]) if k in vals else float(getattr(tire, k)) for k in PARAMS])
    return arr, 0 if tire.mf_version == "5.2" else 1


@nb.njit(cache=True, inline="always")
def _fy(P, v61, fz, ta, gs):
    """rollmatch-signed lateral force of the symmetric tyre at load fz [N], tan α, sin γ."""
    d, c, b, e, shy, svy = _load_terms(P, v61, fz, gs)
    return _fy_at(ta, d, c, b, e, shy, svy)


@nb.njit(cache=True, inline="always")
def _fy_at(ta, d, c, b, e, shy, svy):
    """The force at tan α of a tyre whose load terms :func:`_load_terms` gave."""
    x = b * (ta + shy)
    fy = d * math.sin(c * math.atan(x - e * (x - math.atan(x)))) + svy
    return 0.0 - fy


@nb.njit(cache=True, inline="always")
def _load_terms(P, v61, fz, gs):
    """D, C, B, E, S_Hy, S_Vy (file signs) at load fz [N] and sin γ: what does not depend on
    the slip."""
    if fz < 0.0:
        fz = 0.0
    fz0 = P[0]
    gs2 = gs * gs
    dfz = (fz - fz0) / fz0
    c = P[1]
    dpi = P[6]
    mu = (P[2] + P[3] * dfz) * ((1.0 - P[4] * gs2) * P[5])
    if dpi != 0.0:
        mu = mu * (1.0 + P[8] * dpi + P[9] * dpi * dpi)
    d = mu * fz
    fz0p = fz0 * (1.0 + P[7] * dpi) if dpi != 0.0 else fz0
    if P[13] == 2.0:
        q = fz / ((P[11] + P[14] * gs2) * fz0p)
        sin_term = (2.0 * q) / (1.0 + q * q)
    else:
        sin_term = math.sin(P[13] * math.atan2(fz, (P[11] + P[14] * gs2) * fz0p))
    kya = P[10] * sin_term * (1.0 - P[12] * abs(gs))
    cd = c * d
    b = kya / cd if cd != 0.0 else 0.0
    e0 = (P[15] + P[16] * dfz) * P[17]
    if v61 == 0:  # MF 5.2: the camber shifts
        shy = (P[18] * P[19]) * gs
        svy = (fz * gs) * (P[20] * P[19] * P[5] + (P[21] * P[19] * P[5]) * dfz)
        e = e0
    else:  # MF 6.x (4.E27-4.E30)
        svyg = fz * (P[20] + P[21] * dfz) * gs * (P[22] * P[5])
        kyg0 = fz * (P[23] + P[24] * dfz) * (1.0 + P[25] * dpi) * P[22]
        kya_e = kya + P[27] * (1.0 if kya >= 0 else -1.0)
        shy = (kyg0 * gs - svyg) / kya_e
        svy = svyg
        e = e0 * (1.0 + P[26] * gs * gs)
    if e > 1.0:
        e = 1.0
    return d, c, b, e, shy, svy


@nb.njit(cache=True, inline="always")
def harmonic1(P, v61, f0, dfz, alpha, gamma, co, si):
    """First harmonic of one axle's force (complex) at complex amplitudes of the load
    transfer, slip and inclination; ``co``, ``si`` the cosines and sines of the nodes."""
    n = co.size
    acc_re = 0.0
    acc_im = 0.0
    dr, di = dfz.real, dfz.imag
    ar, ai = alpha.real, alpha.imag
    gr, gi = gamma.real, gamma.imag
    for k in range(n):
        dz = dr * co[k] - di * si[k]
        ta = math.tan(ar * co[k] - ai * si[k])  # both wheels at one slip and inclination
        gs = math.sin(gr * co[k] - gi * si[k])
        g = _fy(P, v61, f0 + dz, ta, gs) + _fy(P, v61, f0 - dz, ta, gs)
        acc_re += g * co[k]
        acc_im -= g * si[k]
    return complex(2.0 / n * acc_re, 2.0 / n * acc_im)


@nb.njit(cache=True)
def nodes(n):
    """Cosines and sines of the ``n`` midpoint nodes on the half cycle."""
    co = np.empty(n)
    si = np.empty(n)
    for k in range(n):
        th = math.pi * (k + 0.5) / n
        co[k], si[k] = math.cos(th), math.sin(th)
    return co, si


@nb.njit(parallel=True, cache=True)
def harmonic(P, v61, fz_static, dfz, alpha, gamma, n):
    """First harmonic of the axle force (complex, (N,)) for complex amplitudes (N,) of the
    load transfer, slip and inclination, ``n`` midpoint nodes on the half cycle."""
    N = fz_static.size
    out = np.empty(N, dtype=np.complex128)
    co, si = nodes(n)
    for i in nb.prange(N):
        out[i] = harmonic1(P, v61, fz_static[i], dfz[i], alpha[i], gamma[i], co, si)
    return out
