"""The describing function of an axle: the first harmonic of its two tyres' lateral force under
sinusoidal slip, inclination and load transfer (paper eq. 19-24 with phases)."""

from __future__ import annotations

import numpy as np

from rollmatch._kernels.loader import compiled
from rollmatch._kernels.policy import NUMBA_MIN
from rollmatch.core.errors import InputError
from rollmatch.physics.tires.base import kernel_family, param_ndim
from rollmatch.physics.tires.magic_formula import _EPS_K, _as_float_array

__all__ = ["axle_force_harmonic"]

# ---------------------------------------------------------------------------------------------
# Describing function of an axle
# ---------------------------------------------------------------------------------------------
def axle_force_harmonic(tire, fz_static, load_transfer, slip, inclination=0.0, n: int = 12,
                        path: str = "auto"):
    """First harmonic of an axle's lateral force (two tyres) under sinusoidal slip, inclination
    and load transfer of any phases (the describing function of paper eqs. 19-24 with phases).

    Over a cycle ``theta`` each input is ``x(theta) = Re(X e^{j theta})`` for its complex
    amplitude X; the outer wheel carries ``Fz + dFz(theta)``, the inner ``Fz - dFz(theta)``,
    both run at the slip ``alpha(theta)`` and the inclination ``gamma(theta)`` (roll camber
    leans both wheels the same way). The axle force ::

        G(theta) = F(Fz + dFz(theta), alpha(theta), gamma(theta))
                 + F(Fz - dFz(theta), alpha(theta), gamma(theta))

    (symmetric tyre, ``offsets=False``) has the half-wave symmetry G(theta + pi) = -G(theta)
    (the inputs change sign and the wheels swap loads), so its first harmonic is ::

        F1 = (1/pi) int_0^{2 pi} G e^{-j theta} dtheta = (2/pi) int_0^{pi} G e^{-j theta} dtheta,

    evaluated by the midpoint rule with ``n`` nodes on (0, pi), spectrally accurate for the
    smooth periodic integrand (a lifted wheel's kink makes it second order). With all three
    inputs in phase, ``F1 / slip`` is real and equals
    :func:`effective_axle_cornering_stiffness` (plus the camber part); a load transfer or
    camber out of phase with the slip gives ``F1`` a quadrature part, a force that leads or
    lags the slip.

    Parameters
    ----------
    tire : MagicFormulaTire or LinearTire
        The tyre of both wheels.
    fz_static : array_like
        Static load of one wheel [N].
    load_transfer : array_like
        Complex amplitude of the load transfer per wheel [N].
    slip : array_like
        Complex amplitude of the slip angle [rad].
    inclination : array_like, optional
        Complex amplitude of the inclination of both wheels [rad].
    n : int, optional
        Nodes on the half cycle, >= 2. Default 12.
    path : {"auto", "numpy", "numba"}, optional
        The compiled kernel for a scalar Magic Formula tyre and at least
        ``NUMBA_MIN["tires.harmonic"]`` values ("auto", with numba installed), or the numpy
        reference; they agree to 1e-12.

    Returns
    -------
    numpy.ndarray
        Complex amplitude of the axle's lateral force [N].
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
        raise InputError("n", n, "must be an integer >= 2 (nodes on the half cycle)")
    fz_static = _as_float_array(fz_static)
    args = [np.asarray(x, dtype=complex) for x in (load_transfer, slip, inclination)]
    if path not in ("auto", "numpy", "numba"):
        raise InputError("path", path, "must be 'auto', 'numpy' or 'numba'")
    shape = np.broadcast_shapes(fz_static.shape, *(x.shape for x in args))
    size = int(np.prod(shape))
    kernel = None
    if (path == "numba" or (path == "auto" and size >= NUMBA_MIN["tires.harmonic"])) and (
            kernel_family(tire) == "magic-formula"):
        kernel = compiled("tires", "harmonic", "pack", "variant")
    if kernel is None and path == "numba":
        raise InputError("path", path, "needs numba and a scalar Magic Formula tyre")
    if kernel is not None:
        params, v61 = kernel.pack(tire, _EPS_K)
        var = kernel.variant((params, v61))
        flat = [np.ascontiguousarray(np.broadcast_to(x, shape)).reshape(-1)
                for x in (fz_static, *args)]
        return kernel.harmonic(params, var, *flat, int(n)).reshape(shape)
    k = max(fz_static.ndim, *(x.ndim for x in args), param_ndim(tire))
    theta = (np.pi * (np.arange(n) + 0.5) / n).reshape((-1,) + (1,) * k)
    e = np.exp(1j * theta)
    dfz, alpha, gamma = ((x * e).real for x in args)
    # both wheels in one call (a leading axis of two loads): the slip and camber terms of the
    # formula are computed once for the pair
    fz = np.maximum(fz_static + np.stack([dfz, -dfz]), 0.0)
    g = tire.lateral_force(fz, alpha, gamma, offsets=False)
    return (2.0 / n) * np.sum((g[0] + g[1]) * np.conj(e), axis=0)
