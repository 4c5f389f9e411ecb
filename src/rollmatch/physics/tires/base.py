"""What a tyre model is to rollmatch: the :class:`Tire` protocol and the registry of models.

Every part of rollmatch that needs a tyre reads it through these two: the vehicle file's
``[tire]`` table (``model = "<name>"``) is read and written back by the registered model's
``read`` / ``dump``, the linear model takes :meth:`Tire.cornering_stiffness` at the static
load, the quasi-linear describing function and the nonlinear time-domain model take
:meth:`Tire.lateral_force`, and the compiled kernels run only for the models whose record
names the kernel family they implement (:attr:`TireModel.kernel`); every other model runs on
the numpy reference paths, at every fidelity, with no change elsewhere.

To add a tyre model: write a frozen dataclass with the protocol's methods (rollmatch's signs,
SI, broadcasting over arrays), and register it::

    import rollmatch as rm
    rm.register_tire_model(rm.TireModel(name="my-tyre", cls=MyTire, read=read, dump=dump))

``tests/test_registries.py`` registers one (a saturating linear tyre) through this public
interface only and runs it through every fidelity, the study and the report.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from rollmatch.core.errors import InputError

__all__ = [
    "Tire",
    "TireModel",
    "register_tire_model",
    "tire_model",
    "tire_model_names",
    "model_of",
    "kernel_family",
    "param_ndim",
]


@runtime_checkable
class Tire(Protocol):
    """A tyre's steady lateral behaviour, one tyre, rollmatch's signs (positive slip and
    positive inclination give a positive force), SI, broadcasting over array arguments and
    array parameters (a batch of designs).

    Attributes
    ----------
    source : str
        Where the tyre came from (a file path, or a description) [-].
    mz_given : bool
        Whether the model gives an aligning moment (else an axle's ``pneumatic_trail_mm``
        does) [-].
    unloaded_radius : float
        Free radius [m]: the unsprung masses' height where the file does not give it.
    """

    source: str
    mz_given: bool
    unloaded_radius: float

    def lateral_force(self, fz, alpha, gamma=0.0, offsets: bool = True):
        """Fy [N] at load ``fz`` [N], slip ``alpha`` [rad], inclination ``gamma`` [rad];
        ``offsets=False``: the symmetric tyre of the linearised models (Fy(-a) = -Fy(a))."""

    def lateral_force_from_tangent(self, fz, tan_alpha, gamma=0.0, offsets: bool = True):
        """Fy [N] from ``tan(alpha)`` [-] (what the time-domain model has)."""

    def cornering_stiffness(self, fz, gamma=0.0):
        """dFy/dalpha at alpha = 0 [N/rad], load ``fz`` [N], inclination ``gamma`` [rad]."""

    def camber_stiffness(self, fz, offsets: bool = True):
        """dFy/dgamma at zero slip and inclination [N/rad], load ``fz`` [N]."""

    def friction_coefficient(self, fz, gamma=0.0):
        """Peak |Fy| / Fz [-] at load ``fz`` [N] (``inf`` for a tyre that never saturates)."""


@dataclass(frozen=True)
class TireModel:
    """A registered tyre model: how a vehicle file names it, reads it and writes it back.

    Attributes
    ----------
    name : str
        The vehicle file's ``[tire] model = "<name>"`` [-].
    cls : type
        The tyre class (instances satisfy :class:`Tire`).
    read : callable
        ``read(table, where, folder) -> Tire or None``: the ``[tire]`` table (``model``
        removed) of the file ``where`` in ``folder`` (None for a packaged preset) to a tyre;
        bad keys raise :class:`~rollmatch.InputError` naming ``f"{where}.<key>"``. None:
        the axles' own ``tire_cornering_stiffness_n_per_rad`` / ``camber_stiffness_n_per_rad``
        give a linear tyre per axle (the ``linear`` model).
    dump : callable
        ``dump(tire, tire_file) -> list of str``: the ``[tire]`` table's lines after
        ``model = ...`` (``tire_file``: the name to write for a file the tyre came from).
    kernel : str or None
        The compiled kernels' tyre family this model is an instance of (``"magic-formula"``),
        or None: numpy reference paths only.
    validity : callable or None
        ``validity(tire, fz, axle) -> [(key, value, message)]``: where a static wheel load
        ``fz`` [N] of ``axle`` leaves the model's validity range (warnings, or errors without
        ``allow_extrapolation``); None: no range.
    slip_range : callable or None
        ``slip_range(tire) -> (low, high)`` [rad, None for an open end]: the slip angles the
        model is valid for (the nonlinear model reports the time spent outside); None:
        unlimited.
    description : str
        One line for ``docs/`` and error messages.
    """

    name: str
    cls: type
    read: Callable
    dump: Callable
    kernel: str | None = None
    validity: Callable | None = None
    slip_range: Callable | None = None
    description: str = ""

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise InputError("TireModel.name", self.name, "must be a non-empty string")
        missing = [m for m in ("lateral_force", "lateral_force_from_tangent",
                               "cornering_stiffness", "camber_stiffness",
                               "friction_coefficient") if not hasattr(self.cls, m)]
        if missing:
            raise InputError(f"TireModel({self.name!r}).cls", self.cls,
                             f"lacks the Tire protocol's methods {missing}")


_MODELS: dict[str, TireModel] = {}


def register_tire_model(model: TireModel, replace: bool = False) -> TireModel:
    """Register a tyre model under ``model.name``; a vehicle file then names it as
    ``[tire] model = "<name>"``.

    Parameters
    ----------
    model : TireModel
        The model's record.
    replace : bool
        Redefine a model registered under the same name (else that is an error) [-].

    Returns
    -------
    TireModel
        ``model``.
    """
    if not isinstance(model, TireModel):
        raise InputError("model", model, "must be a rollmatch.TireModel")
    if model.name in _MODELS and not replace:
        raise InputError("TireModel.name", model.name, "is registered already (replace=True)")
    _MODELS[model.name] = model
    return model


def tire_model_names() -> tuple[str, ...]:
    """The registered tyre models' names, in registration order."""
    return tuple(_MODELS)


def tire_model(name: str, where: str = "tire.model") -> TireModel:
    """The registered model ``name``; an unknown name raises naming ``where`` and the known
    ones."""
    try:
        return _MODELS[name]
    except (KeyError, TypeError):
        known = ", ".join(f"'{n}'" for n in _MODELS)
        raise InputError(where, name, f"must be one of {known}") from None


def model_of(tire) -> TireModel | None:
    """The registered model of a tyre object (by its exact class), or None."""
    for m in _MODELS.values():
        if type(tire) is m.cls:
            return m
    return None


def param_ndim(tire) -> int:
    """Largest ndim of the tyre's array parameters (0: one tyre for every design)."""
    if not dataclasses.is_dataclass(tire):
        return 0
    values = (getattr(tire, f.name) for f in dataclasses.fields(tire))
    return max((v.ndim for v in values if isinstance(v, np.ndarray)), default=0)


def kernel_family(tire) -> str | None:
    """The compiled tyre family that can run this tyre (its model's ``kernel`` for a tyre
    with scalar parameters), or None (numpy paths)."""
    m = model_of(tire)
    if m is None or m.kernel is None or param_ndim(tire) != 0:
        return None
    return m.kernel


def _folder(folder) -> Path | None:  # pragma: no cover - typing helper
    return None if folder is None else Path(folder)
