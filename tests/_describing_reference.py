"""An independent describing function of an axle, for the tests: the first harmonic of two
tyres' force over one cycle of in-phase slip and load transfer, by its own quadrature.

It was the package's first describing function (paper eq. 19-24 read with in-phase slip and
load transfer); the package now uses :func:`rollmatch.physics.tires.axle_force_harmonic`
(any phases), which the tests check against this one.
"""

from __future__ import annotations

import functools

import numpy as np

from rollmatch.core.errors import InputError
from rollmatch.physics.tires.base import param_ndim as _tire_param_ndim


def _as_float_array(x):
    return np.asarray(x, dtype=float)


def _out(x):
    return x[()] if isinstance(x, np.ndarray) and x.ndim == 0 else x


@functools.lru_cache(maxsize=32)
def _gauss_unit(n: int):
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w


def _quadrature(n: int, fz_static, delta_fz, ndim: int):
    """Nodes theta and weights on (0, pi/2), quadrature axis first (composite where the
    unloaded wheel lifts off)."""
    t, w = _gauss_unit(n)
    t = t.reshape((-1,) + (1,) * ndim)
    w = w.reshape((-1,) + (1,) * ndim)
    fz = np.maximum(fz_static, 0.0)
    dfz = np.abs(delta_fz)
    lifts = dfz > fz
    if not np.any(lifts):
        return 0.5 * np.pi * t, 0.5 * np.pi * w
    ratio = np.where(lifts, fz / np.where(lifts, dfz, 1.0), 1.0)
    theta_star = np.arcsin(np.clip(ratio, 0.0, 1.0))
    rest = 0.5 * np.pi - theta_star
    theta = np.concatenate(np.broadcast_arrays(theta_star * t, theta_star + rest * t))
    weights = np.concatenate(np.broadcast_arrays(theta_star * w, rest * w))
    return theta, weights


def effective_axle_cornering_stiffness(
    tire, fz_static, delta_fz, alpha_amplitude, camber_stiffness=None, n: int = 8
):
    """Describing-function (first-harmonic) cornering stiffness of one axle (two tyres).

    Physics (paper eqs. 19-24). In a swept-sine or steady manoeuvre the lateral load transfer
    of an axle is in phase with its slip angle: over one cycle ``theta`` the outer wheel
    carries ``Fz + dFz sin(theta)``, the inner ``Fz - dFz sin(theta)``, and both run at the
    slip ``A sin(theta)``. The axle force ::

        G(s) = F(Fz + dFz s, A s) + F(Fz - dFz s, A s),   s = sin(theta),

    is evaluated with the symmetric tyre (``offsets=False``, gamma = 0), so ``G`` is odd in
    ``s``. Its first Fourier sine coefficient divided by the amplitude is the effective axle
    cornering stiffness ::

        b1 = (1/pi) int_0^{2 pi} G(sin t) sin t dt = (4/pi) int_0^{pi/2} G(sin t) sin t dt,
        C_eff = b1 / A.

    Two effects lower ``C_eff`` below ``2 K_ya(Fz)``:

    * load transfer: ``K_ya(Fz)`` is concave (4.E25), so ``K_ya(Fz + d) + K_ya(Fz - d) <
      2 K_ya(Fz)``; in the small-amplitude limit ``C_eff = (4/pi) int_0^{pi/2}
      [K_ya(Fz + dFz s) + K_ya(Fz - dFz s)] sin^2 t dt``, the load-transfer weighted mean;
    * saturation: ``F(alpha)/alpha`` falls with ``alpha``, so ``C_eff`` falls with ``A``.

    A lifted wheel (``Fz - dFz s < 0``) carries no load (loads are clipped at 0). For a
    :class:`LinearTire` ``C_eff = 2 C`` for any amplitude and load transfer.

    The integral is an ``n``-point Gauss-Legendre rule on (0, pi/2), accurate to about 1e-9
    at 0.05 rad and 1e-5 at 0.5 rad with ``n = 8``. Where the unloaded wheel lifts off
    (``|dFz| > Fz``) the integrand has a kink at ``theta* = asin(Fz/|dFz|)``, and the rule is
    made composite there (``n`` points on each side), which keeps that accuracy.

    Parameters
    ----------
    tire : MagicFormulaTire or LinearTire
        The tyre of both wheels (anything with ``lateral_force(fz, alpha, gamma, offsets)`` and
        ``cornering_stiffness(fz)``).
    fz_static : array_like
        Static load of one wheel of the axle [N].
    delta_fz : array_like
        Amplitude of the lateral load transfer per wheel [N], in phase with the slip.
    alpha_amplitude : array_like
        Amplitude A of the slip angle of the axle [rad]; 0 gives the small-amplitude limit.
    camber_stiffness : None, optional
        Not used: this describing function is for slip only (gamma = 0). A camber force
        linear in gamma passes through a describing function unchanged, so the camber part of
        the axle force is handled by the caller. Accepted for interface compatibility.
    n : int, optional
        Number of Gauss-Legendre nodes on (0, pi/2), >= 1. Default 8.

    Returns
    -------
    numpy.ndarray or numpy.float64
        Effective cornering stiffness of the axle [N/rad], broadcast shape of the arguments
        (and of array parameters of ``tire``).

    Raises
    ------
    InputError
        If ``n`` is not an integer >= 1.
    """
    del camber_stiffness  # see the docstring: gamma = 0 here
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise InputError("n", n, "must be an integer >= 1 (Gauss-Legendre nodes)")
    fz_static = _as_float_array(fz_static)
    delta_fz = _as_float_array(delta_fz)
    amp = _as_float_array(alpha_amplitude)
    k = max(fz_static.ndim, delta_fz.ndim, amp.ndim, _tire_param_ndim(tire))
    theta, w = _quadrature(int(n), fz_static, delta_fz, k)  # quadrature axis first
    s = np.sin(theta)
    fz_up = np.maximum(fz_static + delta_fz * s, 0.0)
    fz_down = np.maximum(fz_static - delta_fz * s, 0.0)
    slip = amp * s
    g = tire.lateral_force(fz_up, slip, 0.0, offsets=False) + tire.lateral_force(
        fz_down, slip, 0.0, offsets=False
    )
    b1 = (4.0 / np.pi) * np.sum(w * g * s, axis=0)
    zero = amp == 0
    result = b1 / np.where(zero, 1.0, amp)
    if np.any(zero):  # the small-amplitude limit (a third pass over the loads, only if asked)
        k_sum = tire.cornering_stiffness(fz_up) + tire.cornering_stiffness(fz_down)
        limit = (4.0 / np.pi) * np.sum(w * k_sum * s**2, axis=0)
        result = np.where(zero, limit, result)
    return _out(np.asarray(result, dtype=float))
