"""The compiled single-frequency response of :func:`rollmatch.quasilinear.single_frequency_response`
(numba): the 3 × 3 system of :meth:`rollmatch.linear.LinearModel.matrix` (without tyre lag)
evaluated at s = j2πf and solved by Cramer's rule per design, designs in parallel — the numpy
path's equations without building and evaluating coefficient arrays. The numpy path is the
reference it is tested against."""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["FIELDS", "response"]

#: LinearModel fields in the kernel's order (each broadcast to (N,); cf, cr, gf, gr complex)
FIELDS = ("mass", "sprung_mass", "h_s", "a", "b", "yaw_inertia", "roll_inertia_axis",
          "roll_yaw_product", "roll_stiffness", "roll_damping", "roll_steer_f", "roll_steer_r",
          "roll_camber_f", "roll_camber_r", "steering_ratio", "speed")  # fmt: skip


@nb.njit(cache=True, inline="always")
def _det3(a00, a01, a02, a10, a11, a12, a20, a21, a22):
    return (a00 * (a11 * a22 - a12 * a21) - a01 * (a10 * a22 - a12 * a20)
            + a02 * (a10 * a21 - a11 * a20))  # fmt: skip


@nb.njit(parallel=True, cache=True)
def response(real, cf, cr, gf, gr, freq, gravity):
    """(V, R, Φ) per rad of steering-wheel angle, complex (N,); ``real`` (16, N) holds
    :data:`FIELDS`, ``freq`` (N,) the frequencies [Hz]."""
    N = cf.size
    V = np.empty(N, dtype=np.complex128)
    R = np.empty(N, dtype=np.complex128)
    P = np.empty(N, dtype=np.complex128)
    for i in nb.prange(N):
        m, ms, hs, a, b = real[0, i], real[1, i], real[2, i], real[3, i], real[4, i]
        iz, ixo, ixz, kphi, cphi = real[5, i], real[6, i], real[7, i], real[8, i], real[9, i]
        ef, er, kf, kr, i_s, u = (real[10, i], real[11, i], real[12, i], real[13, i],
                                  real[14, i], real[15, i])  # fmt: skip
        s = 2j * np.pi * freq[i]
        f, r, g_f, g_r = cf[i], cr[i], gf[i], gr[i]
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
        V[i] = _det3(b0, a01, a02, b1, a11, a12, 0.0, a21, a22) / d
        R[i] = _det3(a00, b0, a02, a10, b1, a12, a20, 0.0, a22) / d
        P[i] = _det3(a00, a01, b0, a10, a11, b1, a20, a21, 0.0) / d
    return V, R, P
