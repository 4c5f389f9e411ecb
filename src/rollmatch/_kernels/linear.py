"""Compiled kernels of the linear model (numba), designs in parallel, the numpy paths their
references (tested): :func:`response`, the single-frequency response of
:func:`rollmatch.models.quasilinear.single_frequency_response` (the 3 × 3 system of
:meth:`rollmatch.models.linear.LinearModel.matrix` without tyre lag at s = j2πf, Cramer's rule), and
:func:`coefficients`, the polynomial coefficients of :func:`rollmatch.models.linear.transfer_functions`
(Cramer's rule on the polynomial matrix) — the numpy paths' equations without their
temporaries."""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["FIELDS", "coefficients", "response", "response1"]

#: LinearModel fields in the kernel's order (each broadcast to (N,); cf, cr, gf, gr complex)
FIELDS = ("mass", "sprung_mass", "h_s", "a", "b", "yaw_inertia", "roll_inertia_axis",
          "roll_yaw_product", "roll_stiffness", "roll_damping", "roll_steer_f", "roll_steer_r",
          "roll_camber_f", "roll_camber_r", "steering_ratio", "speed")


@nb.njit(cache=True, inline="always")
def _det3(a00, a01, a02, a10, a11, a12, a20, a21, a22):
    return (a00 * (a11 * a22 - a12 * a21) - a01 * (a10 * a22 - a12 * a20)
            + a02 * (a10 * a21 - a11 * a20))


@nb.njit(cache=True, inline="always")
def response1(real, i, f, r, g_f, g_r, freq, gravity):
    """(V, R, Φ) of design ``i`` (column of ``real``) at ``freq`` [Hz] with axle stiffnesses
    f, r, g_f, g_r (complex allowed)."""
    m, ms, hs, a, b = real[0, i], real[1, i], real[2, i], real[3, i], real[4, i]
    iz, ixo, ixz, kphi, cphi = real[5, i], real[6, i], real[7, i], real[8, i], real[9, i]
    ef, er, kf, kr, i_s, u = (real[10, i], real[11, i], real[12, i], real[13, i],
                              real[14, i], real[15, i])
    s = 2j * np.pi * freq
    y_phi = f * ef - r * er + g_f * kf + g_r * kr
    n_phi = a * f * ef + b * r * er + a * g_f * kf - b * g_r * kr
    y_r = m * u + (a * f - b * r) / u
    n_r = (a * a * f + b * b * r) / u
    k_eff = kphi - ms * gravity * hs
    a00 = (f + r) / u + m * s
    a01 = y_r + 0.0 * s
    a02 = y_phi - ms * hs * s * s
    a10 = (a * f - b * r) / u + 0.0 * s
    a11 = n_r + iz * s
    a12 = n_phi - ixz * s * s
    a20 = -ms * hs * s
    a21 = -ms * hs * u - ixz * s
    a22 = k_eff + cphi * s + ixo * s * s
    b0, b1 = f / i_s, a * f / i_s
    d = _det3(a00, a01, a02, a10, a11, a12, a20, a21, a22)
    # 1/d by one real division (numba's complex division scales and branches on the parts;
    # |d| is far from under- and overflow: products of three of the matrix's entries)
    q = 1.0 / (d.real * d.real + d.imag * d.imag)
    rd = complex(d.real * q, -d.imag * q)
    return (_det3(b0, a01, a02, b1, a11, a12, 0.0, a21, a22) * rd,
            _det3(a00, b0, a02, a10, b1, a12, a20, 0.0, a22) * rd,
            _det3(a00, a01, b0, a10, a11, b1, a20, a21, 0.0) * rd)


@nb.njit(parallel=True, nogil=True, cache=True)
def response(real, cf, cr, gf, gr, freq, gravity):
    """(V, R, Φ) per rad of steering-wheel angle, complex (N,); ``real`` (16, N) holds
    :data:`FIELDS`, ``freq`` (N,) the frequencies [Hz]."""
    N = cf.size
    V = np.empty(N, dtype=np.complex128)
    R = np.empty(N, dtype=np.complex128)
    P = np.empty(N, dtype=np.complex128)
    for i in nb.prange(N):
        V[i], R[i], P[i] = response1(real, i, cf[i], cr[i], gf[i], gr[i], freq[i], gravity)
    return V, R, P


@nb.njit(cache=True, inline="always")
def _mul(p, q, out):
    """out = p·q for coefficient arrays (increasing powers); out zeroed first."""
    out[:] = 0.0
    for i in range(p.size):
        for j in range(q.size):
            out[i + j] += p[i] * q[j]


@nb.njit(parallel=True, nogil=True, cache=True)
def coefficients(real, cf, cr, gf, gr, gravity):
    """Denominator (N, 5) and the numerators of V, R, Φ per rad of road-wheel angle (N, 4),
    (N, 4), (N, 3): Cramer's rule on the polynomial matrix of
    :meth:`rollmatch.models.linear.LinearModel.matrix` (real stiffnesses, no tyre lag)."""
    N = cf.size
    den = np.empty((N, 5))
    nv = np.empty((N, 4))
    nr = np.empty((N, 4))
    nphi = np.empty((N, 3))
    for i in nb.prange(N):
        m, ms, hs, a, b = real[0, i], real[1, i], real[2, i], real[3, i], real[4, i]
        iz, ixo, ixz, kphi, cphi = real[5, i], real[6, i], real[7, i], real[8, i], real[9, i]
        ef, er, kf, kr, u = real[10, i], real[11, i], real[12, i], real[13, i], real[15, i]
        f, r, g_f, g_r = cf[i], cr[i], gf[i], gr[i]
        A = np.zeros((3, 3, 3))
        A[0, 0, 0], A[0, 0, 1] = (f + r) / u, m
        A[0, 1, 0] = m * u + (a * f - b * r) / u
        A[0, 2, 0], A[0, 2, 2] = f * ef - r * er + g_f * kf + g_r * kr, -ms * hs
        A[1, 0, 0] = (a * f - b * r) / u
        A[1, 1, 0], A[1, 1, 1] = (a * a * f + b * b * r) / u, iz
        A[1, 2, 0], A[1, 2, 2] = a * f * ef + b * r * er + a * g_f * kf - b * g_r * kr, -ixz
        A[2, 0, 1] = -ms * hs
        A[2, 1, 0], A[2, 1, 1] = -ms * hs * u, -ixz
        A[2, 2, 0], A[2, 2, 1], A[2, 2, 2] = kphi - ms * gravity * hs, cphi, ixo
        t1 = np.empty(5)
        t2 = np.empty(5)
        cof = np.empty((2, 3, 5))  # cofactors of rows 0 and 1
        for row in range(2):
            o1, o2 = (1, 2) if row == 0 else (0, 2)
            for col in range(3):
                c1, c2 = (1, 2) if col == 0 else ((0, 2) if col == 1 else (0, 1))
                _mul(A[o1, c1], A[o2, c2], t1)
                _mul(A[o1, c2], A[o2, c1], t2)
                sign = 1.0 if (row + col) % 2 == 0 else -1.0
                for k in range(5):
                    cof[row, col, k] = sign * (t1[k] - t2[k])
        t3 = np.empty(7)
        dd = np.zeros(7)
        for col in range(3):
            _mul(A[0, col], cof[0, col], t3)
            for k in range(7):
                dd[k] += t3[k]
        for k in range(5):
            den[i, k] = dd[k]
        b0, b1 = f, a * f
        for k in range(4):
            nv[i, k] = b0 * cof[0, 0, k] + b1 * cof[1, 0, k]
            nr[i, k] = b0 * cof[0, 1, k] + b1 * cof[1, 1, k]
        for k in range(3):
            nphi[i, k] = b0 * cof[0, 2, k] + b1 * cof[1, 2, k]
    return den, nv, nr, nphi
