"""Design spaces: which vehicle-file keys a study varies, and within which bounds.

A design is a row of values of the space's variables, each a numeric key of the vehicle file
named by its path (``front.spring_rate_n_per_mm``, ``rear.damper_rate_ns_per_m``,
``vehicle.roll_inertia_kgm2``) in the file's units. :meth:`DesignSpace.apply` sets them on the
vehicle through :meth:`~rollmatch.inputs.vehicle.Vehicle.with_params`, the same range checks and
the same validation as the file's keys, as arrays over the designs: every model then sees a
batch of vehicles, and no parameter has a second path into the physics. The paper's four
stiffnesses (:func:`paper_space`) are the default space.

A study file's ``[variables]`` table (:func:`design_space`)::

    [variables]
    "front.spring_rate_n_per_mm" = [20, 90]                  # absolute bounds, file units
    "rear.damper_rate_ns_per_m" = {relative = [0.5, 2.0]}   # times the file's value
    "front.lateral_force_steer_deg_per_kn" = {min = 0.0, max = 0.3}
    "front.hardpoints.upper_ball.z" = [470, 520]            # a hardpoint coordinate [mm]
    "tire.scaling.LKY" = {relative = [0.9, 1.1]}            # a tyre scaling factor [-]
"""

from __future__ import annotations

import dataclasses

import numpy as np

from rollmatch.core.errors import InputError
from rollmatch.core.results import DESIGN_KEYS

__all__ = ["DesignSpace", "Variable", "design_space", "paper_space", "unit_of"]


@dataclasses.dataclass(frozen=True)
class Variable:
    """One design variable.

    Attributes
    ----------
    key : str
        Its vehicle-file path (``section.key``; a part's geometry ``front.antiroll_bar.
        diameter_mm``; a part from a catalogue ``front.spring``).
    lower, upper : float
        Bounds in the key's file unit (a catalogue: its first and last index).
    baseline : float
        The vehicle file's own value [file unit] (a catalogue: the index of the file's part
        in it, NaN when it is not listed).
    choices : tuple of float
        The only values it takes (the nearest is used), e.g. the bar diameters on offer.
    catalogue : tuple of dict
        Whole parts to choose from (the design's column is the index in this list).
    """

    key: str
    lower: float
    upper: float
    baseline: float
    choices: tuple = ()
    catalogue: tuple = ()

    def snap(self, x):
        """``x`` on the variable's grid: the nearest of its ``choices``, the nearest index of
        its ``catalogue``, or as it is."""
        x = np.asarray(x, dtype=float)
        if self.choices:
            c = np.asarray(self.choices)
            return c[np.abs(x[..., None] - c).argmin(axis=-1)]
        if self.catalogue:
            return np.clip(np.rint(x), 0, len(self.catalogue) - 1)
        return x

    @property
    def unit(self) -> str:
        """The file unit, from the key's name (``_n_per_mm`` -> ``N/mm``; a catalogue's
        index ``-``)."""
        return "-" if self.catalogue else unit_of(self.key)


@dataclasses.dataclass(frozen=True)
class DesignSpace:
    """The variables of a study, in the order of a design's columns.

    Attributes
    ----------
    variables : tuple of Variable
        The variables.
    """

    variables: tuple

    @property
    def keys(self) -> tuple:
        """The variables' vehicle-file paths."""
        return tuple(v.key for v in self.variables)

    @property
    def lower(self) -> np.ndarray:
        """Lower bounds [file units]."""
        return np.array([v.lower for v in self.variables])

    @property
    def upper(self) -> np.ndarray:
        """Upper bounds [file units]."""
        return np.array([v.upper for v in self.variables])

    @property
    def baseline(self) -> np.ndarray:
        """The vehicle file's values [file units]."""
        return np.array([v.baseline for v in self.variables])

    @property
    def is_paper(self) -> bool:
        """Whether this is the paper's four stiffnesses in their order."""
        return self.keys == PAPER_KEYS

    def __len__(self) -> int:
        return len(self.variables)

    def apply(self, vehicle, designs):
        """The vehicle with every variable set from ``designs`` (arrays over the designs).

        Parameters
        ----------
        vehicle : Vehicle
            The study's vehicle.
        designs : array_like, shape (N, n) or (n,)
            Rows of the variables' values [file units].

        Returns
        -------
        Vehicle
            A batch of N vehicles (or one for a single row), validated as a file is.
        """
        X = np.asarray(designs, dtype=float)
        if X.ndim not in (1, 2) or X.shape[-1] != len(self):
            raise InputError("designs", f"array of shape {X.shape}",
                             f"must have shape (N, {len(self)}): one column per variable "
                             f"({', '.join(self.keys)})")
        bad = ~np.isfinite(X)
        if bad.any():
            i = tuple(np.argwhere(bad)[0])
            raise InputError(f"designs[{i}] ({self.keys[i[-1]]})", X[i], "must be finite")
        X = self.snap(X)
        values = {}
        for j, v in enumerate(self.variables):
            if v.catalogue:  # each of the part's keys from the chosen entry
                idx = X[..., j].astype(int)
                for k in v.catalogue[0]:
                    values[f"{v.key}.{k}"] = np.asarray([c[k] for c in v.catalogue])[idx]
            else:
                values[v.key] = X[..., j]
        return vehicle.with_params(values)

    def snap(self, designs):
        """The designs on every variable's grid (:meth:`Variable.snap`): what the optimiser's
        continuous values stand for."""
        X = np.array(designs, dtype=float)
        for j, v in enumerate(self.variables):
            X[..., j] = v.snap(X[..., j])
        return X

    def to_spec(self) -> list:
        """The variables as JSON-ready dicts (``run.json``'s ``settings.variables_spec``);
        :meth:`from_spec` reads them back."""
        return [{**dataclasses.asdict(v), "choices": list(v.choices),
                 "catalogue": [dict(c) for c in v.catalogue]} for v in self.variables]

    @classmethod
    def from_spec(cls, spec) -> DesignSpace:
        """The space :meth:`to_spec` wrote."""
        return cls(tuple(Variable(d["key"], d["lower"], d["upper"], d["baseline"],
                                  tuple(d.get("choices", ())),
                                  tuple(dict(c) for c in d.get("catalogue", ())))
                         for d in spec))

    def to_frame(self):
        """One row per variable: key, unit, lower, upper, baseline."""
        import pandas as pd

        return pd.DataFrame([{"key": v.key, "unit": v.unit, "lower": v.lower,
                              "upper": v.upper, "baseline": v.baseline}
                             for v in self.variables])


#: the paper's four stiffnesses as vehicle-file paths, in DESIGN_KEYS order
PAPER_KEYS = ("front.spring_rate_n_per_mm", "rear.spring_rate_n_per_mm",
              "front.antiroll_bar_nm_per_rad", "rear.antiroll_bar_nm_per_rad")

_UNITS = (("_n_per_mm", "N/mm"), ("_nm_per_rad", "N·m/rad"), ("_ns_per_m", "N·s/m"),
          ("_deg_per_knm", "deg/(kN·m)"), ("_deg_per_kn", "deg/kN"), ("_n_per_rad", "N/rad"),
          ("_kgm2", "kg·m²"), ("_kg", "kg"), ("_mm", "mm"), ("_kpa", "kPa"), ("_kmh", "km/h"))


def unit_of(key: str) -> str:
    """A vehicle-file key's unit from its name (``front.damper_rate_ns_per_m`` -> ``N·s/m``;
    a hardpoint coordinate ``mm``; ``-`` for a ratio)."""
    if ".hardpoints." in key:
        return "mm"
    for suffix, unit in _UNITS:
        if key.endswith(suffix):
            return unit
    return "-"


def paper_space(vehicle, bounds=None) -> DesignSpace:
    """The paper's four stiffnesses with the study's ``[bounds]`` (default 0.5×–2× of the
    vehicle's own values).

    Parameters
    ----------
    vehicle : Vehicle
        The study's vehicle.
    bounds : dict, optional
        ``{design key: [low, high]}`` (:func:`rollmatch.inputs.vehicle.design_bounds`).
    """
    from rollmatch.inputs.vehicle import design_bounds

    lo, hi = design_bounds(vehicle, bounds)
    base = vehicle.design()
    return DesignSpace(tuple(Variable(k, float(a), float(b), float(c))
                             for k, a, b, c in zip(PAPER_KEYS, lo, hi, base, strict=True)))


def _number(x) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and bool(np.isfinite(x))


def _pair(where, v, what):
    if not (isinstance(v, list | tuple) and len(v) == 2 and all(_number(x) for x in v)):
        raise InputError(where, v, f"must be {what} = [low, high], two finite numbers")
    if not v[0] < v[1]:
        raise InputError(where, v, "the low bound must be below the high one")
    return float(v[0]), float(v[1])


def design_space(vehicle, table: dict, where: str = "variables") -> DesignSpace:
    """The design space of a study file's ``[variables]`` table (module docstring).

    Parameters
    ----------
    vehicle : Vehicle
        The study's vehicle: its values are the baseline and the base of relative bounds.
    table : dict
        ``{vehicle-file path: [low, high] | {min, max} | {relative = [low, high]}}``.
    where : str
        The table's name, for the messages.

    Returns
    -------
    DesignSpace
        In the table's order.
    """
    from rollmatch.inputs.vehicle import HARDPOINT_DERIVED, PART_KEYS, PART_RATES, _parameter

    if not isinstance(table, dict) or not table:
        raise InputError(where, table, "must be a table of vehicle-file paths and their bounds "
                         "(e.g. \"front.damper_rate_ns_per_m\" = {relative = [0.5, 2.0]})")
    out = []
    for key, spec in table.items():
        at = f"{where}.{key}"
        section = key.rpartition(".")[0]
        if ".hardpoints." in key or key.startswith("hardpoints."):
            out.append(_hardpoint_variable(vehicle, key, spec, at))
            continue
        if key.startswith("tire."):
            out.append(_tire_variable(vehicle, key, spec, at))
            continue
        bits = key.split(".")
        if len(bits) in (2, 3) and bits[0] in ("front", "rear") and bits[1] in PART_KEYS:
            out.append(_part_variable(vehicle, bits, spec, at))
            continue
        if section not in ("vehicle", "front", "rear"):
            raise InputError(at, spec, "must be a path 'vehicle.KEY', 'front.KEY' or "
                             "'rear.KEY' of a numeric vehicle-file key")
        try:
            rng = _parameter(key, spec)[3]
        except InputError:
            raise InputError(at, spec, "is not a numeric vehicle-file key (see "
                             "docs/vehicle-file.md for the keys)") from None
        name = key.rpartition(".")[2]
        if section in ("front", "rear") and name in HARDPOINT_DERIVED \
                and (vehicle.hardpoints or {}).get(section) is not None:
            raise InputError(at, spec, f"{section}'s hardpoints derive this key: vary the "
                             "geometry, or type the lumped values in instead of the hardpoints")
        given_by = [part for part in ((vehicle.parts or {}).get(section) or {})
                    if PART_RATES[part][0] == name]
        if given_by:
            raise InputError(at, spec, f"[{section}.{given_by[0]}]'s geometry gives this key: "
                             "type the rate in instead of the part to vary it")
        try:
            base = float(np.asarray(vehicle.get_param(key)))
        except InputError:
            base = float("nan")  # an optional key the file leaves out
        lo, hi = _bounds(spec, at, base)
        if not rng.contains(np.asarray([lo, hi])):
            raise InputError(at, [lo, hi], f"bounds outside the key's physical range "
                             f"({rng.text})")
        out.append(Variable(key, lo, hi, base))
    keys = [v.key for v in out]
    if len(set(keys)) != len(keys):
        raise InputError(where, keys, "a key is listed twice")
    return DesignSpace(tuple(out))


def _bounds(spec, at, base):
    """(low, high) of a variable's bounds table (module docstring)."""
    if isinstance(spec, dict):
        allowed = {"min", "max", "relative"}
        if set(spec) - allowed or not spec:
            raise InputError(at, spec, "must be [low, high], {min = ..., max = ...} or "
                             "{relative = [low, high]}")
        if "relative" in spec:
            if set(spec) != {"relative"}:
                raise InputError(at, spec, "relative bounds stand alone (no min/max)")
            r = _pair(at, spec["relative"], "relative")
            if not np.isfinite(base) or base == 0.0:
                raise InputError(at, spec, f"relative bounds need a nonzero value in the "
                                 f"vehicle file (got {base:g}); give min and max")
            if r[0] <= 0:
                raise InputError(at, spec, "relative bounds must be > 0")
            lo, hi = sorted((r[0] * base, r[1] * base))
        else:
            if set(spec) != {"min", "max"}:
                raise InputError(at, spec, "needs both min and max")
            lo, hi = _pair(at, [spec["min"], spec["max"]], "{min, max}")
    else:
        lo, hi = _pair(at, spec, "bounds")
    return lo, hi


def _tire_variable(vehicle, key, spec, at) -> Variable:
    """A variable on one of the Magic Formula tyre's scaling factors (``tire.scaling.LKY``):
    the tyre of every design scaled by its own value."""
    from rollmatch.physics.tires.magic_formula import SCALING_FACTORS
    from rollmatch.physics.tires.tir import scaling_range

    bits = key.split(".")
    if len(bits) != 3 or bits[1] != "scaling":
        raise InputError(at, spec, "of the tyre, its scaling factors are design variables "
                         "('tire.scaling.LKY', ...); the file's coefficients are calibrated "
                         "with rollmatch calibrate")
    factor = bits[2].upper()
    if factor not in SCALING_FACTORS:
        raise InputError(at, spec, f"unknown scaling factor (allowed: "
                         f"{', '.join(SCALING_FACTORS)})")
    try:
        base = float(vehicle.get_param(f"tire.scaling.{factor}"))
    except InputError as exc:
        raise InputError(at, spec, exc.rule) from None
    lo, hi = _bounds(spec, at, base)
    rng = scaling_range(factor)
    if not rng.contains(np.asarray([lo, hi])):
        raise InputError(at, [lo, hi], f"bounds outside the factor's range ({rng.text})")
    return Variable(f"tire.scaling.{factor}", lo, hi, base)


def _hardpoint_variable(vehicle, key, spec, at) -> Variable:
    """A variable on a hardpoint coordinate (``front.hardpoints.upper_ball.z`` [mm]): the
    corner is re-solved in every design and the lumped values it derives follow."""
    from rollmatch.inputs.vehicle import HARDPOINT_RANGE, _hardpoint_path

    if len(key.split(".")) != 4:
        raise InputError(at, spec, "a hardpoint variable is 'front.hardpoints.POINT.x|y|z' "
                         "(or rear) [mm]")
    try:
        _hardpoint_path(vehicle, key, spec)
    except InputError as exc:
        raise InputError(at, spec, exc.rule) from None
    base = float(vehicle.get_param(key))
    lo, hi = _bounds(spec, at, base)
    if not HARDPOINT_RANGE.contains(np.asarray([lo, hi])):
        raise InputError(at, [lo, hi], f"bounds outside the key's range ({HARDPOINT_RANGE.text})")
    return Variable(key, lo, hi, base)


def _part_variable(vehicle, bits, spec, at) -> Variable:
    """A variable on a part's geometry (``front.antiroll_bar.diameter_mm``: bounds or
    ``{choices = [...]}``) or a whole part from a catalogue (``front.spring = {choices =
    [{wire_diameter_mm, coil_diameter_mm, active_coils}, ...]}``)."""
    from rollmatch.inputs.vehicle import PART_KEYS, read_part

    ax, part = bits[0], bits[1]
    given = (vehicle.parts or {}).get(ax, {}).get(part)
    if given is None:
        raise InputError(at, spec, f"the vehicle file has no [{ax}.{part}] table: give the "
                         "part by its geometry to vary it")
    choices = spec.get("choices") if isinstance(spec, dict) else None
    if len(bits) == 2:  # a whole part from a list
        if not (isinstance(spec, dict) and set(spec) == {"choices"} and isinstance(choices, list)
                and all(isinstance(c, dict) for c in choices)):
            raise InputError(at, spec, "a catalogue is {choices = [{...}, {...}]}: the parts on "
                             "offer, each a table of the part's keys")
        if not choices:
            raise InputError(at, spec, "the catalogue lists no parts")
        parts = []
        for i, c in enumerate(choices):
            full = read_part({**given, **c}, part, f"{at}.choices[{i}]")
            parts.append({k: full[k] for k in c})
        keys = set(parts[0])
        if any(set(q) != keys for q in parts):
            raise InputError(at, [sorted(q) for q in parts], "every part of a catalogue gives "
                             "the same keys")
        same = [i for i, q in enumerate(parts) if all(given.get(k) == q[k] for k in q)]
        return Variable(".".join(bits), 0.0, float(len(parts) - 1),
                        float(same[0]) if same else float("nan"), catalogue=tuple(parts))
    name = bits[2]
    if name not in PART_KEYS[part]:
        raise InputError(at, spec, f"not a numeric key of [{ax}.{part}] (allowed: "
                         f"{', '.join(PART_KEYS[part])})")
    rng = PART_KEYS[part][name][0]
    base = float(given.get(name, float("nan")))
    if choices is not None:
        if not (set(spec) == {"choices"} and isinstance(choices, list) and len(choices) >= 1
                and all(_number(c) for c in choices)):
            raise InputError(at, spec, "choices must be a list of numbers (the values on "
                             "offer)")
        vals = tuple(sorted({float(c) for c in choices}))
        if not rng.contains(np.asarray(vals)):
            raise InputError(at, list(vals), f"choices outside the key's range ({rng.text})")
        return Variable(".".join(bits), vals[0], vals[-1], base, choices=vals)
    lo, hi = _bounds(spec, at, base)
    if not rng.contains(np.asarray([lo, hi])):
        raise InputError(at, [lo, hi], f"bounds outside the key's physical range ({rng.text})")
    return Variable(".".join(bits), lo, hi, base)


assert len(PAPER_KEYS) == len(DESIGN_KEYS)
