"""Tyres: the :class:`Tire` protocol and its registry, the Magic Formula (Pacejka 2006) and
linear tyres, the ``.tir`` reader, and the axle's describing function.

:mod:`~rollmatch.physics.tires.base` (protocol, registry), :mod:`~.magic_formula`
(:class:`MagicFormulaTire`, its coefficient tables and sign convention), :mod:`~.tir` (the
``.tir`` reader and the vehicle file's ``[tire]`` table), :mod:`~.linear` (:class:`LinearTire`),
:mod:`~.describing` (:func:`axle_force_harmonic`), :mod:`~.curves` (``rollmatch tire``).
The protocol and the registry's functions are in :mod:`~rollmatch.physics.tires.base`; the
two built-in models are registered here: ``linear`` (the axles' own stiffness keys) and
``magic-formula`` (a ``.tir`` file; the compiled kernels' family).
"""

from rollmatch.physics.tires.base import Tire, TireModel, register_tire_model
from rollmatch.physics.tires.curves import tire_curves
from rollmatch.physics.tires.describing import axle_force_harmonic
from rollmatch.physics.tires.linear import LinearTire
from rollmatch.physics.tires.magic_formula import (
    _EPS_K,
    FITTYP_VERSIONS,
    LIMIT_KEYS,
    REQUIRED_COEFFICIENTS,
    SCALING_FACTORS,
    TIR_RANGES,
    MagicFormulaTire,
)
from rollmatch.physics.tires.tir import (
    dump_linear_table,
    dump_tire_table,
    read_linear_table,
    read_tir,
    read_tire_table,
    static_validity,
)

__all__ = [
    "Tire",
    "TireModel",
    "register_tire_model",
    "MagicFormulaTire",
    "LinearTire",
    "read_tir",
    "axle_force_harmonic",
    "tire_curves",
    "REQUIRED_COEFFICIENTS",
    "SCALING_FACTORS",
    "TIR_RANGES",
    "FITTYP_VERSIONS",
    "LIMIT_KEYS",
    "_EPS_K",
]

register_tire_model(TireModel(
    name="linear", cls=LinearTire, read=read_linear_table, dump=dump_linear_table,
    kernel="linear",
    description="Fy = C·α + C_γ·γ per tyre, from each axle's tire_cornering_stiffness_n_per_rad "
                "and camber_stiffness_n_per_rad"))
register_tire_model(TireModel(
    name="magic-formula", cls=MagicFormulaTire, read=read_tire_table, dump=dump_tire_table,
    kernel="magic-formula", validity=static_validity,
    slip_range=lambda tire: (tire.limit("ALPMIN"), tire.limit("ALPMAX")),
    description="Magic Formula 5.2 / 6.1 / 6.2 lateral force and aligning moment from a .tir "
                "file (tire.file), with its scaling factors and inflation pressure"))
