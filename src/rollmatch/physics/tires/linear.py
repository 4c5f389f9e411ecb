"""The linear tyre: Fy = C alpha + C_g gamma, independent of load (rollmatch's signs)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from rollmatch.core.errors import InputError
from rollmatch.physics.tires.magic_formula import _as_float_array, _out

__all__ = ["LinearTire"]

# ---------------------------------------------------------------------------------------------
# Linear tyre
# ---------------------------------------------------------------------------------------------
def _frozen_param(value, field: str):
    arr = np.array(value, dtype=float)  # a copy, so the frozen tyre cannot change under us
    if not np.all(np.isfinite(arr)):
        raise InputError(field, value, "must be finite")
    if arr.ndim == 0:
        return float(arr)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class LinearTire:
    """Linear tyre: Fy = C alpha + C_g gamma, independent of load, rollmatch's convention.

    Parameters
    ----------
    cornering_stiffness_n_per_rad : float or array_like
        Cornering stiffness C of one tyre [N/rad]; an array is a batch of designs.
    camber_stiffness_n_per_rad : float or array_like, optional
        Camber stiffness C_g of one tyre [N/rad]. Default 0.
    """

    cornering_stiffness_n_per_rad: float | np.ndarray
    camber_stiffness_n_per_rad: float | np.ndarray = 0.0

    #: the Tire protocol: no aligning moment of its own (an axle's pneumatic trail gives it)
    mz_given = False
    unloaded_radius = 0.3  # [m], the unsprung masses' height where the axle does not give it
    source = "linear tyre (the axles' stiffness keys)"

    def __post_init__(self):
        for f in dataclasses.fields(self):
            value = _frozen_param(getattr(self, f.name), f.name)
            object.__setattr__(self, f.name, value)

    def lateral_force(self, fz, alpha, gamma=0.0, offsets: bool = True):
        """Lateral force C alpha + C_g gamma.

        Parameters
        ----------
        fz : array_like
            Vertical wheel load [N] (does not change the force; it only broadcasts).
        alpha : array_like
            Slip angle [rad].
        gamma : array_like, optional
            Inclination angle [rad]. Default 0.
        offsets : bool, optional
            Ignored (a linear tyre has no offsets); accepted for interchangeability with
            :class:`MagicFormulaTire`.

        Returns
        -------
        numpy.ndarray or numpy.float64
            Lateral force [N].
        """
        c, cg = self.cornering_stiffness_n_per_rad, self.camber_stiffness_n_per_rad
        alpha, gamma = _as_float_array(alpha), _as_float_array(gamma)
        shape = np.broadcast_shapes(
            np.shape(fz), alpha.shape, gamma.shape, np.shape(c), np.shape(cg)
        )
        return _out(np.broadcast_to(c * alpha + cg * gamma, shape).astype(float))

    def lateral_force_from_tangent(self, fz, tan_alpha, gamma=0.0, offsets: bool = True):
        """:meth:`lateral_force` with the slip given as tan α [-] (C·atan(tan α) + C_g·γ)."""
        return self.lateral_force(fz, np.arctan(_as_float_array(tan_alpha)), gamma, offsets)

    def cornering_stiffness(self, fz, gamma=0.0):
        """Cornering stiffness C, broadcast against ``fz`` and ``gamma``.

        Parameters
        ----------
        fz : array_like
            Vertical wheel load [N] (only broadcasts).
        gamma : array_like, optional
            Inclination angle [rad] (only broadcasts). Default 0.

        Returns
        -------
        numpy.ndarray or numpy.float64
            Cornering stiffness [N/rad].
        """
        c = self.cornering_stiffness_n_per_rad
        shape = np.broadcast_shapes(np.shape(fz), np.shape(gamma), np.shape(c))
        return _out(np.broadcast_to(np.asarray(c, dtype=float), shape).copy())

    def camber_stiffness(self, fz, offsets: bool = True):
        """Camber stiffness C_g, broadcast against ``fz``.

        Parameters
        ----------
        fz : array_like
            Vertical wheel load [N] (only broadcasts).

        Returns
        -------
        numpy.ndarray or numpy.float64
            Camber stiffness [N/rad].
        """
        cg = self.camber_stiffness_n_per_rad
        shape = np.broadcast_shapes(np.shape(fz), np.shape(cg))
        return _out(np.broadcast_to(np.asarray(cg, dtype=float), shape).copy())

    def friction_coefficient(self, fz, gamma=0.0):
        """Peak |Fy| / Fz [-]: a linear tyre never saturates (``inf``)."""
        shape = np.broadcast_shapes(np.shape(fz), np.shape(self.cornering_stiffness_n_per_rad))
        return _out(np.full(shape, np.inf))

