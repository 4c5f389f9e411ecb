"""Vehicle file (TOML, human units) → validated, frozen parameter objects in SI units.

The schema is one table per section (``_VEHICLE_KEYS``, ``_AXLE_KEYS``): for every key of the
file its unit in the key name, its conversion factor to SI and its physical range with the
reason (:func:`schema_markdown` renders it, ``docs/vehicle-file.md`` shows it). Loading, validation, design
substitution (:meth:`Vehicle.with_designs`), parameter overrides (:meth:`Vehicle.with_params`,
used by calibration) and writing a file back (:func:`dump_vehicle`) all read this table, so a
key is defined in one place only.

Every physical parameter may be a float or a numpy array: arrays of shape ``(N,)`` are a batch
of ``N`` designs, and every physics function of rollmatch broadcasts over that leading axis.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from rollmatch.core.errors import InputError, Range, check_number
from rollmatch.core.results import DESIGN_KEYS
from rollmatch.physics.suspension import GRAVITY, total_roll_stiffness
from rollmatch.physics.tires.base import Tire, model_of, tire_model
from rollmatch.physics.tires.tir import scaling_range
from rollmatch.presets import PACKAGE as _PRESETS_PACKAGE

__all__ = [
    "Axle",
    "Vehicle",
    "as_batch",
    "load_vehicle",
    "dump_vehicle",
    "preset_names",
    "DESIGN_KEYS",
    "design_bounds",
    "schema_markdown",
    "tire_description",
    "tire_line",
    "derived_cg_height",
    "GRAVITY",
]


# key -> (attribute, factor to SI, physical range in file units and why). The ranges are wide
# enough for any road vehicle from a city car to a heavy truck, and narrow enough that a typo
# (a factor 1000, a sign, 1e-300) is caught at the boundary instead of deep in the model.
_VEHICLE_KEYS = {
    "mass_kg": ("mass", 1.0, Range(100, 60000, "road vehicles: 0.1 t quadricycle to 60 t truck")),
    "sprung_mass_kg": ("sprung_mass", 1.0, Range(50, 60000, "must also be < mass_kg")),
    "wheelbase_mm": ("wheelbase", 1e-3, Range(500, 12000, "road vehicles")),
    "cg_to_front_axle_mm": ("cg_to_front_axle", 1e-3,
                            Range(0, 12000, "must also be < wheelbase_mm", open_low=True)),
    "cg_height_mm": ("cg_height", 1e-3, Range(50, 5000, "above the ground")),
    "sprung_cg_above_roll_axis_mm": ("sprung_cg_above_roll_axis", 1e-3,
                                     Range(-1000, 3000, "negative: centre of mass below the "
                                           "roll axis")),
    "yaw_inertia_kgm2": ("yaw_inertia", 1.0, Range(10, 2e6, "whole vehicle about z")),
    "roll_inertia_kgm2": ("roll_inertia", 1.0, Range(1, 2e6, "sprung mass about its own x")),
    "roll_yaw_product_kgm2": ("roll_yaw_product", 1.0,
                              Range(-1e5, 1e5, "small against the roll and yaw inertias")),
    "steering_ratio": ("steering_ratio", 1.0, Range(1, 60, "steering-wheel / road-wheel angle")),
}
#: file unit deg/kN (or deg/(kN·m)) in rad/N (rad/(N·m))
DEG_PER_KN = np.pi / 180.0 / 1e3
_AXLE_KEYS = {
    "track_mm": ("track", 1e-3, Range(300, 4000, "road vehicles")),
    "spring_rate_n_per_mm": ("spring_rate", 1e3,
                             Range(0, 5000, "a coil or leaf spring at the spring", open_low=True)),
    "spring_motion_ratio": ("spring_motion_ratio", 1.0,
                            Range(0.1, 3, "spring travel per wheel travel; typical 0.5-1")),
    "antiroll_bar_nm_per_rad": ("antiroll_bar", 1.0,
                                Range(0, 1e7, "axle roll stiffness of the bar; 0 = no bar")),
    "antiroll_bar_motion_ratio": ("antiroll_bar_motion_ratio", 1.0,
                                  Range(0.1, 2, "bar-link travel per wheel travel: the axle "
                                        "gets the bar's roll stiffness times its square; "
                                        "absent: 1, the bar value is the axle's")),
    "damper_rate_ns_per_m": ("damper_rate", 1.0, Range(0, 1e6, "at the damper; 0 = none")),
    "damper_motion_ratio": ("damper_motion_ratio", 1.0,
                            Range(0.1, 3, "damper travel per wheel travel")),
    "tire_vertical_stiffness_n_per_mm": ("tire_vertical_stiffness", 1e3,
                                         Range(10, 20000, "one tyre")),
    "tire_cornering_stiffness_n_per_rad": ("tire_cornering_stiffness", 1.0,
                                           Range(1000, 2e7, "one tyre at its static load")),
    "roll_center_height_mm": ("roll_center_height", 1e-3,
                              Range(-1000, 3000, "above the ground; negative: below it")),
    "roll_steer": ("roll_steer", 1.0, Range(-1, 1, "axle steer per body roll [rad/rad]")),
    "roll_camber": ("roll_camber", 1.0, Range(-3, 3, "camber change per body roll [rad/rad]")),
    "camber_stiffness_n_per_rad": ("camber_stiffness", 1.0, Range(0, 1e7, "one tyre")),
    # optional keys (docs/vehicle-file.md)
    "unsprung_mass_kg": ("unsprung_mass", 1.0, Range(1, 20000, "wheels, hubs, brakes, links")),
    "unsprung_cg_height_mm": ("unsprung_cg_height", 1e-3, Range(50, 3000, "about the wheel "
                                                                "radius")),
    "tire_inflation_pressure_kpa": ("inflation_pressure", 1e3,
                                    Range(50, 1000, "this axle's tyres (MF 6.x files)")),
    # compliance (deformation) steer, paper §6.2 eq. 25-29 (optional, default 0)
    "lateral_force_steer_deg_per_kn": ("lateral_force_steer", DEG_PER_KN,
                                       Range(-2, 2, "road-wheel steer per kN of the wheel's "
                                             "lateral force; + adds understeer; typical "
                                             "front 0.05-0.3")),
    "aligning_torque_steer_deg_per_knm": ("aligning_torque_steer", DEG_PER_KN,
                                          Range(-20, 20, "road-wheel steer per kN·m of the "
                                                "wheel's aligning torque; + adds understeer; "
                                                "typical front 1-5, rear <= 0")),
    "pneumatic_trail_mm": ("pneumatic_trail", 1e-3,
                           Range(0, 200, "of the tyre at zero slip, for the aligning torque "
                                 "where the tyre file has no Mz coefficients; typical 20-50")),
}
_AXLE_OPTIONAL = {
    "antiroll_bar_motion_ratio",
    "lateral_force_steer_deg_per_kn",
    "aligning_torque_steer_deg_per_knm",
    "pneumatic_trail_mm",
    "tire_inflation_pressure_kpa",
    "tire_cornering_stiffness_n_per_rad",
    "camber_stiffness_n_per_rad",
    "unsprung_mass_kg",
    "unsprung_cg_height_mm",
}
_TIRE_ONLY_LINEAR = ("tire_cornering_stiffness_n_per_rad", "camber_stiffness_n_per_rad")

_DESIGN_TARGETS = (
    ("front", "spring_rate_n_per_mm"),
    ("rear", "spring_rate_n_per_mm"),
    ("front", "antiroll_bar_nm_per_rad"),
    ("rear", "antiroll_bar_nm_per_rad"),
)


def _fmt(x):
    """A value converted back to file units, without the round-trip noise (12 digits)."""
    a = np.asarray(x, dtype=float)
    return float(f"{float(a.flat[0]):.12g}") if a.size else x


_check = check_number


@dataclass(frozen=True)
class Axle:
    """Suspension and tyre parameters of one axle, SI units.

    Parameters
    ----------
    track : float
        Track width [m].
    spring_rate : float
        Coil spring rate at the spring [N/m].
    spring_motion_ratio : float
        Spring travel per wheel travel [-] (the paper's l2/l1, eq. 9–10).
    antiroll_bar : float
        Roll stiffness the anti-roll bar adds at the axle [N·m/rad].
    damper_rate : float
        Damper rate at the damper [N·s/m].
    damper_motion_ratio : float
        Damper travel per wheel travel [-].
    tire_vertical_stiffness : float
        Vertical stiffness of one tyre [N/m].
    roll_center_height : float
        Roll-centre height above ground [m].
    roll_steer : float
        Axle steer per body roll [rad/rad]; positive adds understeer (front wheels steer out of
        the turn, rear wheels into it).
    roll_camber : float
        Wheel camber change to the road per body roll [rad/rad]; positive: wheels lean out of the
        turn with the body.
    tire_cornering_stiffness : float or None
        Cornering stiffness of one tyre at its static load [N/rad] (linear tyre only).
    camber_stiffness : float or None
        Camber stiffness of one tyre [N/rad] (linear tyre only).
    unsprung_mass : float or None
        Unsprung mass of the axle [kg]; None: the vehicle's unsprung mass split like the static
        axle loads.
    unsprung_cg_height : float or None
        Height of the unsprung mass centre [m]; None: the tyre's unloaded radius.
    inflation_pressure : float or None
        Inflation pressure of this axle's tyres [Pa] (MF 6.x tyre files); None: the tyre's.
    lateral_force_steer : float
        Compliance steer of a road wheel per unit lateral force on it [rad/N]; positive adds
        understeer (paper §6.2, eq. 25–29).
    aligning_torque_steer : float
        Compliance steer of a road wheel per unit aligning torque on it [rad/(N·m)]; positive
        adds understeer.
    pneumatic_trail : float or None
        Pneumatic trail of the tyre at zero slip [m], for the aligning torque t·F_y where the
        tyre file has no Mz coefficients.
    antiroll_bar_motion_ratio : float
        Bar-link travel per wheel travel [-]: the axle gets ``antiroll_bar`` times its square
        (1: the bar value is already the axle's).
    """

    track: float
    spring_rate: float
    spring_motion_ratio: float
    antiroll_bar: float
    damper_rate: float
    damper_motion_ratio: float
    tire_vertical_stiffness: float
    roll_center_height: float
    roll_steer: float
    roll_camber: float
    tire_cornering_stiffness: float | None = None
    camber_stiffness: float | None = None
    unsprung_mass: float | None = None
    unsprung_cg_height: float | None = None
    inflation_pressure: float | None = None
    lateral_force_steer: float = 0.0
    aligning_torque_steer: float = 0.0
    pneumatic_trail: float | None = None
    antiroll_bar_motion_ratio: float = 1.0


@dataclass(frozen=True)
class Vehicle:
    """A whole vehicle, SI units (see :func:`schema_markdown` for the file keys).

    Parameters
    ----------
    name : str
        Name of the vehicle.
    mass : float
        Total mass, sprung + unsprung [kg].
    sprung_mass : float
        Sprung mass m_s [kg].
    wheelbase : float
        Wheelbase l [m].
    cg_to_front_axle : float
        Distance a from the centre of mass to the front axle [m].
    cg_height : float
        Height of the whole vehicle's centre of mass h [m] (longitudinal transfer, eq. 18).
    sprung_cg_above_roll_axis : float
        Distance h_s of the sprung mass centre above the roll axis [m].
    yaw_inertia : float
        Yaw moment of inertia I_z of the whole vehicle [kg·m²].
    roll_inertia : float
        Roll inertia of the sprung mass about its own centre [kg·m²] (the model adds m_s·h_s²).
    roll_yaw_product : float
        Product of inertia I_xz of the sprung mass [kg·m²].
    steering_ratio : float
        Steering-wheel angle per road-wheel angle i_s [-].
    front, rear : Axle
        The two axles.
    tire : Tire or None
        The Magic Formula tyre of all four wheels, or None for linear tyres whose stiffnesses
        are given per axle.
    source : str
        Where the vehicle was read from (file or preset name), for messages.
    warnings : tuple of str
        What the user allowed but should see in every output (e.g. a static wheel load outside
        the tyre file's FZMIN–FZMAX with ``[tire] allow_extrapolation = true``).
    accepted_implausible : tuple of str
        The plausibility checks (:func:`rollmatch.studies.characteristics.plausibility`) this
        car is known to fail on purpose (the file's ``accept_implausible``): listed in the
        outputs, not warned about.
    parts : dict or None
        ``{axle: {"antiroll_bar" | "spring": {file key: value}}}`` of the parts given by
        their geometry (``[front.antiroll_bar]``, ``[front.spring]``: :data:`PART_KEYS`), whose
        rates the axle's ``antiroll_bar_nm_per_rad`` / ``spring_rate_n_per_mm`` are; None: the
        rates typed in.
    tire_origin : str
        Where the tyre file came from: ``"packaged"`` (a preset's, or a bare file name found
        only among the packaged tyres: then also a warning), ``"beside the vehicle file"``, or
        ``""`` (no tyre file: linear tyres, or a vehicle built in code).
    hardpoints : dict or None
        ``{"front": corner, "rear": corner}`` (:class:`~rollmatch.physics.kinematics.DoubleWishbone`
        or :class:`~rollmatch.physics.kinematics.Multilink`, [m]) for the axles whose spring and damper
        motion ratios, roll-centre height, roll steer and roll camber were derived from a
        ``[front.hardpoints]`` / ``[rear.hardpoints]`` table; None: all typed in.
    """

    name: str
    mass: float
    sprung_mass: float
    wheelbase: float
    cg_to_front_axle: float
    cg_height: float
    sprung_cg_above_roll_axis: float
    yaw_inertia: float
    roll_inertia: float
    roll_yaw_product: float
    steering_ratio: float
    front: Axle
    rear: Axle
    tire: Tire | None = None
    source: str = "<memory>"
    warnings: tuple = ()
    hardpoints: dict | None = None
    accepted_implausible: tuple = ()
    tire_origin: str = ""
    parts: dict | None = None

    def __post_init__(self):
        validate_vehicle(self)

    # -- derived quantities ------------------------------------------------------------------
    @property
    def cg_to_rear_axle(self):
        """Distance b from the centre of mass to the rear axle [m]."""
        return self.wheelbase - self.cg_to_front_axle

    @property
    def unsprung_mass(self):
        """Unsprung mass m_u = m − m_s [kg]."""
        return self.mass - self.sprung_mass

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """Broadcast shape of all array-valued parameters (``()`` for a single design), the
        tyre's scaling factors among them."""
        shapes = [np.shape(v) for v in _iter_values(self)]
        if _scaled(self.tire):
            shapes += [np.shape(v) for v in self.tire.scaling().values()]
        return np.broadcast_shapes(*shapes) if shapes else ()

    def take(self, index) -> Vehicle:
        """The designs ``index`` of a batch of vehicles (repeats allowed): every array-valued
        parameter (and a part's varied geometry) broadcast to :attr:`batch_shape` and indexed.

        Parameters
        ----------
        index : array_like of int, shape (M,)
            Rows of the batch [-].

        Returns
        -------
        Vehicle
            A batch of M vehicles.
        """
        shape = self.batch_shape
        if len(shape) != 1:
            raise InputError("vehicle", f"batch of shape {shape}",
                             "take() needs a 1-D batch of designs")
        idx = np.asarray(index, dtype=np.int64)

        def pick(v):
            return np.broadcast_to(v, shape)[idx] if isinstance(v, np.ndarray) and v.ndim else v

        def axle(a):
            return dataclasses.replace(a, **{g.name: pick(getattr(a, g.name))
                                             for g in dataclasses.fields(a)})

        parts = None if self.parts is None else {
            ax: {p: {k: pick(v) for k, v in spec.items()} for p, spec in d.items()}
            for ax, d in self.parts.items()}
        top = {f.name: pick(getattr(self, f.name)) for f in dataclasses.fields(self)
               if f.name not in _NOT_PARAMETERS + ("front", "rear")}
        hardpoints = None if self.hardpoints is None else {
            ax: _take_corner(g, shape, idx) for ax, g in self.hardpoints.items()}
        tire = self.tire
        if _scaled(tire) and any(np.ndim(v) for v in tire.scaling().values()):
            tire = tire.with_scaling(**{k: pick(np.asarray(v)) for k, v in
                                        tire.scaling().items() if np.ndim(v)})
        return dataclasses.replace(self, front=axle(self.front), rear=axle(self.rear),
                                   parts=parts, hardpoints=hardpoints, tire=tire, **top)

    # -- substitution ------------------------------------------------------------------------
    def with_designs(self, designs) -> Vehicle:
        """Return the vehicle with the four design variables set from ``designs``.

        Parameters
        ----------
        designs : array_like, shape (N, 4) or (4,)
            Rows of (front spring [N/mm], rear spring [N/mm], front bar [N·m/rad],
            rear bar [N·m/rad]) — the file's units.

        Returns
        -------
        Vehicle
            Same vehicle with those four parameters as arrays of shape (N,) (or floats).
        """
        x = np.asarray(designs, dtype=float)
        if x.ndim not in (1, 2) or x.shape[-1] != 4:
            raise InputError("designs", f"array of shape {x.shape}", "must have shape (N, 4)")
        bad = ~np.isfinite(x)
        if bad.any():
            i = np.argwhere(bad)[0]
            raise InputError(f"designs[{tuple(i)}]", x[tuple(i)], "must be finite")
        return self.with_params(
            {f"{ax}.{key}": x[..., j] for j, (ax, key) in enumerate(_DESIGN_TARGETS)}
        )

    def with_params(self, params: dict) -> Vehicle:
        """Return a copy with parameters replaced, named by their file keys and in file units.

        Parameters
        ----------
        params : dict
            ``{"vehicle.yaw_inertia_kgm2": 2600.0, "front.roll_steer": array, ...}``; the
            section may be omitted for keys of ``[vehicle]``. Values in file units.
        """
        top, axles, scaling = {}, {"front": {}, "rear": {}}, {}
        part_values = {}  # (axle, part) -> {geometry key: value}
        moved = {}  # axle -> {(point, coordinate): value [mm]}
        for name, value in params.items():
            bits = name.split(".")
            if len(bits) == 4 and bits[1] == "hardpoints":
                ax, point, c = _hardpoint_path(self, name, value)
                moved.setdefault(ax, {})[(point, c)] = check_number(name, value,
                                                                    HARDPOINT_RANGE)
                continue
            if len(bits) == 3 and bits[1] in PART_KEYS:
                ax, part, key = bits
                if not (self.parts or {}).get(ax, {}).get(part):
                    raise InputError(name, value, f"the vehicle has no [{ax}.{part}] table "
                                     "(its rate is typed in): give the part by its geometry")
                if key not in PART_KEYS[part]:
                    raise InputError(name, value, f"not a numeric key of [{ax}.{part}] "
                                     f"(allowed: {', '.join(PART_KEYS[part])})")
                part_values.setdefault((ax, part), {})[key] = check_number(
                    name, value, PART_KEYS[part][key][0])
                continue
            if name.startswith("tire.scaling."):
                if not _scaled(self.tire):
                    raise InputError(name, value, "needs tire.model = 'magic-formula'")
                factor = name.rsplit(".", 1)[1]
                scaling[factor] = _check(name, value, scaling_range(factor))
                continue
            section, attr, factor, rule = _parameter(name, value)
            v = _check(name, value, rule)
            (top if section == "vehicle" else axles[section])[attr] = v * factor
        parts = self.parts
        if part_values or self.parts:  # a part's rate set by hand: no longer that part
            parts = {ax: {p: spec for p, spec in d.items()
                          if _AXLE_KEYS[PART_RATES[p][0]][0] not in axles[ax]}
                     for ax, d in (self.parts or {}).items()}
        for (ax, part), values in part_values.items():  # a part's geometry: its rate follows
            spec = {**self.parts[ax][part], **values}
            _check_part_shape(spec, part, f"{ax}.{part}")
            key, factor = PART_RATES[part]
            rate = _check(f"{ax}.{key} (of [{ax}.{part}])", part_rate(spec, part),
                          _AXLE_KEYS[key][2])
            axles[ax][_AXLE_KEYS[key][0]] = rate * factor
            parts.setdefault(ax, {})[part] = spec
        if parts is not self.parts:
            top["parts"] = {ax: d for ax, d in parts.items() if d} or None
        front = dataclasses.replace(self.front, **axles["front"])
        rear = dataclasses.replace(self.rear, **axles["rear"])
        if scaling:
            top["tire"] = self.tire.with_scaling(**scaling)
        if self.hardpoints:  # a derived value set by hand: that axle is no longer its geometry's
            derived = {a for a, _ in HARDPOINT_DERIVED.values()}
            kept = {ax: g for ax, g in self.hardpoints.items() if not derived & set(axles[ax])}
            top["hardpoints"] = kept or None
        if moved:  # moved hardpoints: the corner re-solved, its lumped values follow
            corners = dict(top.get("hardpoints", self.hardpoints) or {})
            for ax, changes in moved.items():
                if ax not in corners:
                    name = f"{ax}.hardpoints.{'.'.join(next(iter(changes)))}"
                    raise InputError(name, "set", f"{ax}'s lumped values are typed in with it: "
                                     "move the hardpoints or type the values, not both")
                axle = front if ax == "front" else rear
                corners[ax], lumped = _moved_corner(corners[ax], changes, axle.track, ax)
                axle = dataclasses.replace(axle, **lumped)
                front, rear = (axle, rear) if ax == "front" else (front, axle)
            top["hardpoints"] = corners
        return dataclasses.replace(self, front=front, rear=rear, **top)

    def get_param(self, name: str):
        """Value of a parameter named by its file key, in file units (inverse of with_params)."""
        bits = name.split(".")
        if len(bits) == 4 and bits[1] == "hardpoints":
            ax, point, c = _hardpoint_path(self, name, None)
            return self.hardpoints[ax].points[point][..., "xyz".index(c)] * 1e3
        if len(bits) == 3 and bits[1] in PART_KEYS:
            spec = (self.parts or {}).get(bits[0], {}).get(bits[1])
            if spec is None or bits[2] not in spec:
                raise InputError(name, None, "is not set for this vehicle")
            return spec[bits[2]]
        if name.startswith("tire.scaling."):
            if not _scaled(self.tire):
                raise InputError(name, None, "needs tire.model = 'magic-formula'")
            key = name.rsplit(".", 1)[1].upper()
            if key in self.tire.scaling():
                return self.tire.scaling()[key]
            raise InputError(
                name, None, f"unknown scaling factor (allowed: {', '.join(self.tire.scaling())})"
            )
        section, attr, factor, _ = _parameter(name, None)
        obj = self if section == "vehicle" else getattr(self, section)
        value = getattr(obj, attr)
        if value is None:
            raise InputError(name, None, "is not set for this vehicle")
        return value / factor

    def axle_tires(self):
        """The tyre object of each axle, (front, rear): the Magic Formula tyre of all wheels, or
        a :class:`~rollmatch.physics.tires.LinearTire` per axle built from its stiffness keys."""
        if self.tire is not None:
            return tuple(self.tire if a.inflation_pressure is None
                         else self.tire.with_pressure(float(a.inflation_pressure))
                         for a in (self.front, self.rear))
        from rollmatch.physics.tires import LinearTire

        def lin(axle):
            cg = 0.0 if axle.camber_stiffness is None else axle.camber_stiffness
            return LinearTire(axle.tire_cornering_stiffness, cg)

        return lin(self.front), lin(self.rear)

    def design(self) -> np.ndarray:
        """The vehicle's own design row (front/rear spring [N/mm], front/rear bar [N·m/rad])."""
        return np.array([self.get_param(f"{ax}.{key}") for ax, key in _DESIGN_TARGETS])


def _parameter(name: str, value):
    """(section, attribute, factor to SI, range) of a vehicle key named by its file path
    (``"front.spring_rate_n_per_mm"``; ``[vehicle]`` keys may omit the section)."""
    section, _, key = name.rpartition(".")
    section = section or "vehicle"
    table = _VEHICLE_KEYS if section == "vehicle" else _AXLE_KEYS
    if section not in ("vehicle", "front", "rear") or key not in table:
        raise InputError(name, value, "is not a vehicle parameter")
    return (section, *table[key])


def _scaled(tire) -> bool:
    """Whether the tyre has the Magic Formula's scaling factors (``tire.scaling.*`` keys)."""
    return tire is not None and model_of(tire).name == "magic-formula"


def as_batch(vehicle, designs):
    """``(vehicle with a 1-D batch of designs, whether the caller gave a single design)``: a
    single design becomes a batch of one, so that the standard tests run one code path.

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle (its own design, or a batch already: any of its parameters an array over
        the designs, :meth:`~rollmatch.inputs.vehicle.Vehicle.with_params`).
    designs : array_like, shape (N, 4) or (4,), optional
        Design rows (front/rear spring [N/mm], front/rear bar [N·m/rad]).
    """
    if designs is not None:
        x = np.asarray(designs, dtype=float)
        return vehicle.with_designs(np.atleast_2d(x)), x.ndim == 1
    if not vehicle.batch_shape:
        return vehicle.with_designs(np.asarray(vehicle.design(), dtype=float)[None, :]), True
    return vehicle, False


#: the Vehicle fields that are no physical parameter (the batch axis is never on them)
_NOT_PARAMETERS = ("name", "source", "warnings", "tire", "hardpoints", "accepted_implausible",
                   "tire_origin", "parts")


def _iter_values(veh: Vehicle):
    for f in dataclasses.fields(veh):
        if f.name in _NOT_PARAMETERS:
            continue
        v = getattr(veh, f.name)
        if isinstance(v, Axle):
            yield from (getattr(v, g.name) for g in dataclasses.fields(v))
        else:
            yield v


#: what a Magic Formula tyre must give at the car's static wheel loads
_TIRE_AT_LOAD = {
    "cornering stiffness": ("cornering_stiffness",
                            Range(1000, 2e7, "N/rad, one tyre; > 0 in rollmatch's signs")),
    "friction coefficient": ("friction_coefficient", Range(0.1, 5, "peak |Fy|/Fz")),
}


def _check_tire_at_static_loads(veh: Vehicle) -> None:
    """A tyre file whose fit gives an implausible tyre at this car's loads is refused (e.g. a
    file in another sign convention, or a coefficient with a mistyped exponent)."""
    from rollmatch.physics.suspension import static_wheel_loads

    tires = veh.axle_tires()
    for i, (axle, fz) in enumerate(zip(("front", "rear"), static_wheel_loads(veh), strict=True)):
        for what, (method, rng) in _TIRE_AT_LOAD.items():
            with np.errstate(all="ignore"):  # signed: a file in the opposite convention fails
                values = np.atleast_1d(np.asarray(getattr(tires[i], method)(fz), dtype=float))
            bad = ~(np.isfinite(values) & rng.contains(values))
            if np.any(bad):
                value = float(values[np.argmax(bad)])
                raise InputError(
                    f"{veh.source}: tire.file ({tires[i].source})", round(value, 4),
                    f"gives a {what} at the {axle} static wheel load ({fz / 1e3:.2f} kN) that "
                    f"{rng.text} (check PKY1, PKY2, PDY1 and the scaling factors; signs as in "
                    "Pacejka 2006)",
                )


#: how far a file's cg_height_mm may be from the derived height [-] (or 25 mm, the larger)
CG_TOLERANCE = 0.05


def roll_axis_height(veh: Vehicle, x):
    """Height of the roll axis (the line through the two roll centres) at ``x`` behind the
    front axle [m].

    Parameters
    ----------
    veh : Vehicle
        The vehicle.
    x : array_like
        Distance behind the front axle [m].
    """
    hf, hr = veh.front.roll_center_height, veh.rear.roll_center_height
    return hf + (hr - hf) * np.asarray(x, dtype=float) / veh.wheelbase


def derived_cg_height(veh: Vehicle):
    """Centre-of-mass height from the parts [m]: (m_s·(h_s + h_ra) + Σ m_u,axle·h_u,axle)/m,
    with h_ra the roll-axis height at the centre of mass (the line through the two roll
    centres, at a from the front axle).

    Parameters
    ----------
    veh : Vehicle
        The vehicle.
    """
    from rollmatch.physics.suspension import unsprung_heights, unsprung_masses

    h_ra = roll_axis_height(veh, veh.cg_to_front_axle)
    muf, mur = unsprung_masses(veh)
    huf, hur = unsprung_heights(veh)
    return (veh.sprung_mass * (veh.sprung_cg_above_roll_axis + h_ra) + muf * huf
            + mur * hur) / veh.mass


def tire_validity(veh: Vehicle) -> list[tuple[str, float, str]]:
    """Where the car's static operating point leaves the tyre file's validity ranges.

    Returns ``(key, value, message)`` for a static wheel load outside ``FZMIN``–``FZMAX`` and an
    inflation pressure outside ``PRESMIN``–``PRESMAX``.

    Parameters
    ----------
    veh : Vehicle
        A single vehicle (a tyre model without a validity range gives an empty list).
    """
    from rollmatch.physics.suspension import static_wheel_loads

    if veh.tire is None or np.ndim(veh.mass) != 0:
        return []
    validity = model_of(veh.tire).validity
    if validity is None:
        return []
    pairs = zip(("front", "rear"), veh.axle_tires(), static_wheel_loads(veh), strict=True)
    return [row for axle, tire, fz in pairs for row in validity(tire, fz, axle)]


def _check_compliance(veh: Vehicle) -> None:
    """Compliance steer needs an aligning torque source and must not run away (a rear wheel
    steered into the turn by its own force: the factor 1 − σ(D·C + T·C_M) must stay > 0.2)."""
    src = veh.source
    mz_file = veh.tire is not None and veh.tire.mz_given
    for ax in ("front", "rear"):
        axle = getattr(veh, ax)
        if axle.pneumatic_trail is not None and mz_file:
            raise InputError(f"{src}: {ax}.pneumatic_trail_mm", _fmt(axle.pneumatic_trail * 1e3),
                             f"must be absent: the tyre file {veh.tire.source} gives the aligning "
                             "moment (QBZ*, QDZ*)")
        if np.any(np.asarray(axle.aligning_torque_steer) != 0) and not mz_file \
                and axle.pneumatic_trail is None:
            raise InputError(f"{src}: {ax}.aligning_torque_steer_deg_per_knm",
                             _fmt(np.max(axle.aligning_torque_steer) / DEG_PER_KN),
                             "needs an aligning torque: give pneumatic_trail_mm, or a tyre file "
                             "with Mz coefficients")
    if all(np.all(np.asarray(getattr(veh, ax).lateral_force_steer) == 0)
           and np.all(np.asarray(getattr(veh, ax).aligning_torque_steer) == 0)
           for ax in ("front", "rear")):
        return
    from rollmatch.physics.suspension import axle_parameters

    for ax, axle in zip(("front", "rear"), axle_parameters(veh), strict=True):
        den = np.asarray(axle.compliance_factor)
        if np.any(den <= 0.2):
            raise InputError(f"{src}: {ax}.lateral_force_steer_deg_per_kn",
                             _fmt(np.max(getattr(veh, ax).lateral_force_steer) / DEG_PER_KN),
                             f"with the tyre's cornering stiffness it steers the wheel by "
                             f"{float(np.max(1 - den)):.0%} of its own slip: the axle force "
                             "runs away; use a smaller compliance")


def validate_vehicle(veh: Vehicle) -> None:
    """Check the physical consistency of a vehicle; raise :class:`InputError` if impossible.

    Checks every parameter against its rule and that m_s < m, 0 < a < l, and that the total
    roll stiffness exceeds m_s·g·h_s (otherwise the body rolls over under its own weight).
    """
    src = veh.source
    for key, (attr, factor, rule) in _VEHICLE_KEYS.items():
        _check(f"{src}: vehicle.{key}", getattr(veh, attr) / factor, rule)
    for ax in ("front", "rear"):
        axle = getattr(veh, ax)
        for key, (attr, factor, rule) in _AXLE_KEYS.items():
            value = getattr(axle, attr)
            if value is None:
                continue
            _check(f"{src}: {ax}.{key}", value / factor, rule)
    if np.any(np.asarray(veh.sprung_mass) >= np.asarray(veh.mass)):
        raise InputError(
            f"{src}: vehicle.sprung_mass_kg", veh.sprung_mass, f"must be < mass_kg ({veh.mass})"
        )
    a, wb = np.asarray(veh.cg_to_front_axle), np.asarray(veh.wheelbase)
    if np.any(a >= wb):
        raise InputError(
            f"{src}: vehicle.cg_to_front_axle_mm",
            _fmt(veh.cg_to_front_axle * 1e3),
            f"centre of mass must lie inside the wheelbase (0 < a < {_fmt(veh.wheelbase * 1e3)} mm)",
        )
    is_linear = veh.tire is None
    for ax in ("front", "rear"):
        axle = getattr(veh, ax)
        if axle.inflation_pressure is not None and (  # a Magic Formula 6.x feature
                is_linear or model_of(veh.tire).name != "magic-formula"
                or veh.tire.mf_version == "5.2"):
            raise InputError(f"{src}: {ax}.tire_inflation_pressure_kpa",
                             _fmt(axle.inflation_pressure / 1e3),
                             "needs an MF 6.1/6.2 tyre file (its pressure terms)")
        if is_linear and axle.tire_cornering_stiffness is None:
            raise InputError(
                f"{src}: {ax}.tire_cornering_stiffness_n_per_rad",
                None,
                "is required with tire.model = 'linear'",
            )
        if not is_linear:
            for key in _TIRE_ONLY_LINEAR:
                attr = _AXLE_KEYS[key][0]
                if getattr(axle, attr) is not None:
                    raise InputError(
                        f"{src}: {ax}.{key}",
                        getattr(axle, attr),
                        f"must be absent with tire.model = '{model_of(veh.tire).name}' (the tyre gives "
                        "it; adjust it through the file's scaling factors LKY, LMUY, ...)",
                    )
    if not is_linear and np.ndim(veh.mass) == 0:
        _check_tire_at_static_loads(veh)
    _check_compliance(veh)
    # roll divergence: K_phi <= m_s g h_s. Only a single vehicle is rejected here; inside a
    # batch of designs such a design is flagged "unstable" per design and never stops the batch.
    k_phi = np.asarray(total_roll_stiffness(veh))
    limit = np.asarray(veh.sprung_mass * GRAVITY * veh.sprung_cg_above_roll_axis)
    if k_phi.ndim == 0 and limit.ndim == 0 and k_phi <= limit:
        kp, lim = float(k_phi), float(limit)
        raise InputError(
            f"{src}: total roll stiffness",
            round(kp, 1),
            f"must exceed m_s*g*h_s = {lim:.1f} N*m/rad (the body would roll over under its "
            "own weight); stiffen springs or bars",
        )


def design_bounds(vehicle: Vehicle, bounds: dict | None = None):
    """Lower and upper bounds of the four design variables, file units.

    Parameters
    ----------
    vehicle : Vehicle
        Its own design is the baseline; the default bounds are 0.5×–2× of it.
    bounds : dict, optional
        ``{design key: [low, high]}`` in file units (N/mm, N·m/rad) overriding the default for
        those variables.

    Returns
    -------
    lo, hi : ndarray (4,)
        Bounds in :data:`DESIGN_KEYS` order.
    """
    base = vehicle.design()
    lo, hi = 0.5 * base, 2.0 * base
    if bounds is not None:
        for k, v in bounds.items():
            if k not in DESIGN_KEYS:
                raise InputError(
                    f"bounds.{k}", v, f"unknown variable (allowed: {', '.join(DESIGN_KEYS)})"
                )
            i = DESIGN_KEYS.index(k)
            ax, key = _DESIGN_TARGETS[i]
            rng = _AXLE_KEYS[key][2]
            ok = (
                isinstance(v, list | tuple)
                and len(v) == 2
                and all(isinstance(x, int | float) and not isinstance(x, bool)
                        and np.isfinite(x) for x in v)
            )
            if not ok or not 0 < v[0] < v[1] or not rng.contains(np.asarray(v, dtype=float)):
                raise InputError(f"bounds.{k}", v,
                                 f"must be [low, high] with 0 < low < high, each {rng.text[8:]}")
            lo[i], hi[i] = v
    if np.any(lo <= 0):
        raise InputError("bounds", lo.tolist(), "lower bounds must be > 0")
    return lo, hi


def _hardpoint_rows() -> list[str]:
    """Markdown rows: each suspension type and its point names."""
    from rollmatch.physics.kinematics import SUSPENSION_TYPES

    return [f"| `{k}` | " + ", ".join(f"`{p}`" for p in cls.POINTS) + " |"
            for k, cls in SUSPENSION_TYPES.items()]


def schema_markdown() -> str:
    """The keys of a vehicle file and of a ``.tir`` file with their physical ranges and reasons,
    as Markdown tables (what ``docs/vehicle-file.md`` shows; a test keeps them equal)."""
    from rollmatch.physics.tires import TIR_RANGES

    def rows(table, optional=()):
        out = []
        for key, (_, _, rng) in table.items():
            low, high, why, open_low = rng
            req = "optional" if key in optional else "required"
            bracket = "(" if open_low else "["
            out.append(f"| `{key}` | {bracket}{low:g}, {high:g}] | {why} | {req} |")
        return out

    head = ["| key | range | why | |", "|---|---|---|---|"]
    lines = ["### `[vehicle]`", "", *head, *rows(_VEHICLE_KEYS, {"cg_height_mm"}), "",
             "### `[front]` and `[rear]`", "", *head, *rows(_AXLE_KEYS, _AXLE_OPTIONAL), "",
             "### `[front.hardpoints]` and `[rear.hardpoints]` (optional)", "",
             "`type = \"double-wishbone\"` or `\"multilink\"`, then every point of that type as "
             "`name = [x, y, z]` in mm: ISO 8855 axes (x forward, y left, z up), z from the "
             "ground at design ride height, the left corner (y > 0; the right one is its mirror). "
             "They replace " + ", ".join(f"`{k}`" for k in HARDPOINT_DERIVED) + ", which are "
             "derived at design height (giving both is an error); the wheel centres' track must "
             f"agree with `track_mm` within {HARDPOINT_TRACK_TOLERANCE:.0%}. `damper_lower` and "
             "`damper_upper` are optional (absent: the damper acts along the spring).", "",
             "| type | points |", "|---|---|",
             *_hardpoint_rows(), "",
             "### `[front.antiroll_bar]`, `[front.spring]` (and `[rear.*]`): parts by their "
             "geometry", "",
             "Instead of `antiroll_bar_nm_per_rad` or `spring_rate_n_per_mm` (giving both is an "
             "error): a round bar, `type = \"solid\"` or `\"tubular\"` (with `wall_mm`), "
             "twisted over its active length between two lever arms, its roll stiffness at the "
             "links G·J·s²/(L·a²); a helical coil spring, G·d⁴/(8·D³·n). The report names the "
             "parts with their largest shear stress (at `max_roll_deg`, or `travel_mm` of bump "
             "with the static load; Wahl-corrected for the spring), and a warning says when it "
             "is above `allowed_stress_mpa` (`rollmatch.physics.parts`).", "",
             "| table | key | range | why |", "|---|---|---|---|",
             *(f"| `{part}` | `{k}` | {rng.text.removeprefix('must be in ')} | "
               + (f"default {d}" if isinstance(d, float) else
                  f"default `{d}`" if isinstance(d, str) else "required" if k not in
                  ("wall_mm", "allowed_stress_mpa") else "optional") + " |"
               for part, keys in PART_KEYS.items() for k, (rng, d) in keys.items()), "",
             "### `[tire.scaling]`", "",
             "As in the `.tir` file: the ranges of `LFZO` ... `LKZC` below.", "",
             "### `.tir` coefficients (book signs, SI)", "", "| key | range | why |", "|---|---|---|"]
    for key, (low, high, why, open_low) in TIR_RANGES.items():
        lines.append(f"| `{key}` | {'(' if open_low else '['}{low:g}, {high:g}] | {why} |")
    return "\n".join(lines) + "\n"


# -- file I/O -----------------------------------------------------------------------------------


def preset_names() -> list[str]:
    """Names of the vehicle presets shipped with the package (not its study files,
    ``study-*.toml``)."""
    files = resources.files(_PRESETS_PACKAGE).iterdir()
    return sorted(p.name[:-5] for p in files
                  if p.name.endswith(".toml") and not p.name.startswith("study-"))


def _resolve(spec) -> tuple[str, str, Path | None]:
    """Return (text, display name, directory) for a preset name or a path."""
    if isinstance(spec, Path) or (isinstance(spec, str) and spec.endswith(".toml")):
        path = Path(spec)
        if not path.is_file():
            raise InputError("vehicle", str(spec), "file not found")
        try:
            return path.read_text(encoding="utf-8"), path.name, path.parent
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError("vehicle", str(spec), f"cannot be read ({exc})") from None
    if isinstance(spec, str) and spec in preset_names():
        res = resources.files(_PRESETS_PACKAGE) / f"{spec}.toml"
        return res.read_text(encoding="utf-8"), f"{spec}.toml", None
    raise InputError(
        "vehicle",
        spec,
        f"must be a preset name ({', '.join(preset_names())}) or a path to a .toml file",
    )


def load_vehicle(spec="paper-sedan") -> Vehicle:
    """Load and validate a vehicle file.

    Parameters
    ----------
    spec : str or path
        A preset name (``"paper-sedan"``) or a path to a TOML vehicle file.

    Returns
    -------
    Vehicle
        Frozen, validated, SI units.

    Raises
    ------
    InputError
        Naming the key, the value and the rule: malformed TOML, missing or unknown keys, wrong
        types, non-positive or non-finite values, impossible vehicles.
    """
    text, name, folder = _resolve(spec)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(name, "TOML", f"is not valid TOML: {exc}") from None
    return vehicle_from_dict(data, source=name, folder=folder)


def _table(data: dict, key: str, where: str) -> dict:
    if key not in data:
        raise InputError(f"{where}: [{key}]", None, "section is missing")
    t = data[key]
    if not isinstance(t, dict):
        raise InputError(f"{where}: {key}", t, "must be a table")
    return t


def _read_section(table: dict, keys: dict, optional: set, where: str) -> dict:
    for k in table:
        if k not in keys:
            raise InputError(f"{where}.{k}", table[k], f"unknown key (allowed: {', '.join(keys)})")
    out = {}
    for key, (attr, factor, rule) in keys.items():
        if key not in table:
            if key in optional:
                continue
            raise InputError(f"{where}.{key}", None, "is missing")
        out[attr] = _check(f"{where}.{key}", table[key], rule) * factor
    return out


def vehicle_from_dict(data: dict, source: str = "<dict>", folder: Path | None = None) -> Vehicle:
    """Build a :class:`Vehicle` from the parsed TOML document (see :func:`load_vehicle`)."""
    allowed = {"schema", "name", "vehicle", "front", "rear", "tire", "accept_implausible"}
    for k in data:
        if k not in allowed:
            raise InputError(f"{source}: {k}", data[k], f"unknown key (allowed: {sorted(allowed)})")
    if data.get("schema", 1) != 1:
        raise InputError(f"{source}: schema", data.get("schema"), "must be 1")
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise InputError(f"{source}: name", name, "must be a string")
    accepted = data.get("accept_implausible", [])
    if not (isinstance(accepted, list) and all(isinstance(a, str) for a in accepted)):
        raise InputError(f"{source}: accept_implausible", accepted,
                         "must be a list of plausibility quantities, e.g. [\"unsprung_share\"]")
    top = _read_section(_table(data, "vehicle", source), _VEHICLE_KEYS, {"cg_height_mm"},
                        f"{source}: vehicle")
    given_cg = top.pop("cg_height", None)
    axles, geometry, parts = {}, {}, {}
    for ax in ("front", "rear"):
        table = dict(_table(data, ax, source))
        for part, (key, _) in PART_RATES.items():
            if part in table:
                if key in table:
                    raise InputError(f"{source}: {ax}.{key}", table[key], f"must be absent "
                                     f"with [{ax}.{part}]: the part's geometry gives it "
                                     "(remove one of them)")
                spec = read_part(table.pop(part), part, f"{source}: {ax}.{part}")
                table[key] = part_rate(spec, part)
                parts.setdefault(ax, {})[part] = spec
        corner = None
        if "hardpoints" in table:
            table, corner = _derive_from_hardpoints(table, ax, source)
        axles[ax] = _read_section(table, _AXLE_KEYS, _AXLE_OPTIONAL, f"{source}: {ax}")
        if corner is not None:
            geometry[ax] = corner
    tire_table = data.get("tire", {"model": "linear"})
    tire = _read_tire(tire_table, source, folder)
    origin, fallback = _tire_origin(tire_table, folder)
    veh = Vehicle(
        name=name,
        front=Axle(**axles["front"]),
        rear=Axle(**axles["rear"]),
        tire=tire,
        source=source,
        cg_height=1.0,  # replaced by the derived height below
        hardpoints=geometry or None,
        accepted_implausible=tuple(accepted),
        parts=parts or None,
        tire_origin=origin,
        warnings=fallback,
        **top,
    )
    derived = float(derived_cg_height(veh))
    if given_cg is not None and abs(given_cg - derived) > max(CG_TOLERANCE * derived, 0.025):
        raise InputError(
            f"{source}: vehicle.cg_height_mm", _fmt(given_cg * 1e3),
            f"contradicts the height that h_s, the roll axis and the unsprung masses give: "
            f"{derived * 1e3:.0f} mm = (m_s·(h_s + roll axis at the CG) + m_u·h_u)/m; give "
            f"{derived * 1e3:.0f} (within {CG_TOLERANCE:.0%} or 25 mm) or leave the key out",
        )
    veh = dataclasses.replace(veh, cg_height=derived if given_cg is None else given_cg)
    problems = tire_validity(veh)
    allow = isinstance(tire_table, dict) and tire_table.get("allow_extrapolation", False)
    if problems and not allow:
        key, value, msg = problems[0]
        raise InputError(f"{source}: tire.file ({tire.source}): {key}", round(value, 1),
                         f"{msg}; use a tyre file fitted for this load and pressure, or set "
                         "[tire] allow_extrapolation = true to accept the extrapolation")
    if problems:
        veh = dataclasses.replace(veh, warnings=veh.warnings + tuple(
            f"{msg}: the tyre model extrapolates (allow_extrapolation = true)"
            for _, _, msg in problems))
    return veh


def _tire_origin(t, folder):
    """Where the ``[tire]`` table's ``file`` came from (:attr:`Vehicle.tire_origin`) and the
    warning when a vehicle file's tyre was not beside it (the packaged one of that name is
    used instead)."""
    if not isinstance(t, dict) or not isinstance(t.get("file"), str):
        return "", ()
    if folder is None:
        return "packaged", ()
    if (folder / t["file"]).is_file():
        return "beside the vehicle file", ()
    return "packaged", (f"tire.file = \"{t['file']}\" is not beside the vehicle file "
                        f"({folder}): using the packaged tyre of that name; copy your own "
                        "file there to use it",)


def tire_description(veh: Vehicle) -> dict:
    """What tyre the results are for: its model, file, origin and settings.

    Parameters
    ----------
    veh : Vehicle
        The vehicle.

    Returns
    -------
    dict
        ``model`` (the registered tyre model), and for a tyre file ``file`` (its name),
        ``origin`` (:attr:`Vehicle.tire_origin`), ``mf_version``, ``inflation_pressure_kpa``
        [kPa] (MF 6.x) and ``scaling`` (the scaling factors that are not 1); for linear
        tyres ``cornering_stiffness_n_per_rad`` per axle [N/rad].
    """
    if veh.tire is None:
        return {"model": "linear", "cornering_stiffness_n_per_rad": {
            ax: getattr(veh, ax).tire_cornering_stiffness for ax in ("front", "rear")}}
    out = {"model": model_of(veh.tire).name}
    src = getattr(veh.tire, "source", None)
    if src:
        out["file"] = Path(str(src)).name
        out["origin"] = veh.tire_origin or "in memory"
    if getattr(veh.tire, "mf_version", None):
        out["mf_version"] = veh.tire.mf_version
        if veh.tire.mf_version != "5.2" and getattr(veh.tire, "inflation_pressure", None):
            out["inflation_pressure_kpa"] = veh.tire.inflation_pressure / 1e3
    if _scaled(veh.tire):
        out["scaling"] = {k: float(v) for k, v in veh.tire.scaling().items()
                          if not math.isclose(v, 1.0, rel_tol=1e-12)}
    return out


def tire_line(veh: Vehicle) -> str:
    """:func:`tire_description` as one line (``"tyre: paper-sedan.tir (MF 6.1, packaged),
    scaling factors all 1"``), for the CLI's headers and the report."""
    d = tire_description(veh)
    if d["model"] == "linear":
        c = d["cornering_stiffness_n_per_rad"]
        return (f"tyre: linear, cornering stiffness front {c['front']:.0f} N/rad, rear "
                f"{c['rear']:.0f} N/rad")
    what = [f"MF {d['mf_version']}"] if "mf_version" in d else []
    if "inflation_pressure_kpa" in d:
        what.append(f"{d['inflation_pressure_kpa']:g} kPa")
    if "origin" in d:
        what.append(d["origin"])
    head = f"tyre: {d.get('file', d['model'])} ({', '.join(what)})" if what else \
        f"tyre: {d.get('file', d['model'])}"
    if "scaling" in d:
        scal = d["scaling"]
        head += (", scaling " + ", ".join(f"{k} {v:g}" for k, v in scal.items()) if scal
                 else ", scaling factors all 1")
    return head


#: the parts an axle may give by their geometry: {table: {key: (range, default or None)}}
#: (file units; ``type`` of a bar "solid" or "tubular", ``wall_mm`` for a tube only)
PART_KEYS = {
    "antiroll_bar": {
        "diameter_mm": (Range(5, 80, "outer diameter of the bar"), None),
        "wall_mm": (Range(0.5, 20, "wall of a tubular bar, below half the diameter"), None),
        "active_length_mm": (Range(100, 3000, "the twisted length between the arms"), None),
        "lever_arm_mm": (Range(30, 600, "from the bar's axis to the link"), None),
        "link_spacing_mm": (Range(100, 3000, "lateral distance of the two links; default "
                                  "the active length"), "active_length_mm"),
        "shear_modulus_gpa": (Range(10, 200, "spring steel 79.3"), 79.3),
        "max_roll_deg": (Range(0.5, 15, "the roll at which the stress is stated"), 4.0),
        "allowed_stress_mpa": (Range(50, 3000, "the part's limit, for the report"), None),
    },
    "spring": {
        "wire_diameter_mm": (Range(2, 40, "round wire"), None),
        "coil_diameter_mm": (Range(10, 400, "mean coil diameter"), None),
        "active_coils": (Range(1, 50, "active (not the closed end) coils"), None),
        "shear_modulus_gpa": (Range(10, 200, "spring steel 79.3"), 79.3),
        "travel_mm": (Range(0, 300, "wheel travel in bump from design height at which the "
                             "stress is stated"), 80.0),
        "allowed_stress_mpa": (Range(50, 3000, "the part's limit, for the report"), None),
    },
}
#: {part: (the axle key its geometry gives, the file unit's factor to SI)}
PART_RATES = {"antiroll_bar": ("antiroll_bar_nm_per_rad", 1.0),
              "spring": ("spring_rate_n_per_mm", 1e3)}


def read_part(t, part: str, where: str) -> dict:
    """A ``[front.antiroll_bar]`` / ``[front.spring]`` table checked against
    :data:`PART_KEYS`, the defaults filled in (file units)."""
    if not isinstance(t, dict):
        raise InputError(where, t, "must be a table")
    keys = PART_KEYS[part]
    allowed = set(keys) | ({"type"} if part == "antiroll_bar" else set())
    for k in t:
        if k not in allowed:
            raise InputError(f"{where}.{k}", t[k], f"unknown key (allowed: "
                             f"{', '.join(sorted(allowed))})")
    out = {}
    if part == "antiroll_bar":
        kind = t.get("type", "solid")
        if kind not in ("solid", "tubular"):
            raise InputError(f"{where}.type", kind, "must be \"solid\" or \"tubular\"")
        out["type"] = kind
        if (kind == "tubular") != ("wall_mm" in t):
            raise InputError(f"{where}.wall_mm", t.get("wall_mm"),
                             "a tubular bar needs wall_mm; a solid one has none")
    for k, (rng, default) in keys.items():
        if k in t:
            out[k] = check_number(f"{where}.{k}", t[k], rng)
        elif isinstance(default, str):
            out[k] = out[default]
        elif default is not None:
            out[k] = float(default)
        elif k not in ("wall_mm", "allowed_stress_mpa"):
            raise InputError(f"{where}.{k}", None, f"is required ({rng.text})")
    _check_part_shape(out, part, where)
    return out


def _check_part_shape(spec: dict, part: str, where: str) -> None:
    """A tube's wall below half its diameter; a spring index above 3 (values or arrays)."""
    if "wall_mm" in spec and not np.all(np.asarray(spec["wall_mm"])
                                        < np.asarray(spec["diameter_mm"]) / 2):
        raise InputError(f"{where}.wall_mm", spec["wall_mm"], "must be below half the diameter "
                         f"({spec['diameter_mm']} mm / 2; a solid bar: type = \"solid\")")
    if part == "spring":
        index = np.asarray(spec["coil_diameter_mm"]) / np.asarray(spec["wire_diameter_mm"])
        if not np.all(index > 3):
            raise InputError(f"{where}.coil_diameter_mm", spec["coil_diameter_mm"],
                             f"the spring index D/d must be above 3 (got "
                             f"{np.round(index, 2)}; usual 4-12)")


def part_rate(spec: dict, part: str):
    """The rate a part's geometry gives, in its axle key's file unit (N·m/rad for a bar,
    N/mm for a spring; :mod:`rollmatch.physics.parts`)."""
    from rollmatch.physics import parts as P

    v = {k: np.asarray(x, dtype=float) for k, x in spec.items() if k != "type"}
    g = v["shear_modulus_gpa"] * 1e9
    if part == "antiroll_bar":
        wall = v.get("wall_mm")
        out = P.antiroll_bar_roll_stiffness(
            v["diameter_mm"] * 1e-3, v["active_length_mm"] * 1e-3, v["lever_arm_mm"] * 1e-3,
            v["link_spacing_mm"] * 1e-3, g, None if wall is None else wall * 1e-3)
    else:
        out = P.coil_spring_rate(v["wire_diameter_mm"] * 1e-3, v["coil_diameter_mm"] * 1e-3,
                                 v["active_coils"], g) / PART_RATES[part][1]
    return float(out) if np.ndim(out) == 0 else out


#: the lumped keys a [front.hardpoints] / [rear.hardpoints] table replaces (derived at design
#: height by :func:`rollmatch.physics.kinematics.lumped_kinematics`), file units per SI
HARDPOINT_DERIVED = {
    "spring_motion_ratio": ("spring_motion_ratio", 1.0),
    "damper_motion_ratio": ("damper_motion_ratio", 1.0),
    "roll_center_height_mm": ("roll_center_height", 1e3),
    "roll_steer": ("roll_steer", 1.0),
    "roll_camber": ("roll_camber", 1.0),
}
#: how far the hardpoints' wheel-centre track may differ from track_mm
HARDPOINT_TRACK_TOLERANCE = 0.02
#: the range of a hardpoint coordinate given as a number (a design variable) [mm]
HARDPOINT_RANGE = Range(-5000.0, 5000.0, "hardpoint coordinate within ±5 m of the origin [mm]")


def _hardpoint_path(veh, name: str, value):
    """(axle, point, coordinate) of a hardpoint key ``front.hardpoints.upper_ball.z``, or an
    error naming it."""
    ax, _, point, c = name.split(".")
    if ax not in ("front", "rear"):
        raise InputError(name, value, "a hardpoint key is 'front.hardpoints.POINT.x|y|z' or "
                         "'rear.hardpoints.POINT.x|y|z'")
    corner = (veh.hardpoints or {}).get(ax)
    if corner is None:
        raise InputError(name, value, f"the vehicle has no [{ax}.hardpoints] table (its "
                         "kinematics are typed in as lumped values)")
    names = [k for k in corner.points if not _aliased(corner, k)]
    if point not in names:
        raise InputError(name, value, f"not a hardpoint of this {corner.TYPE} (allowed: "
                         + ", ".join(names) + ")")
    if c not in ("x", "y", "z"):
        raise InputError(name, value, "the coordinate must be x, y or z [mm]")
    return ax, point, c


def _aliased(corner, point: str) -> bool:
    """Whether ``point`` is a damper mount the file left out (the spring's then)."""
    if not point.startswith("damper_"):
        return False
    twin = "spring_" + point.removeprefix("damper_")
    return corner.points[point] is corner.points[twin]


def _moved_corner(corner, changes: dict, track, ax: str):
    """The corner with the coordinates ``changes`` ({(point, x|y|z): value [mm]}, arrays over
    designs allowed) and the axle's lumped values it derives (SI, validated as a file's)."""
    pts = {k: v for k, v in corner.points.items() if not _aliased(corner, k)}
    for (point, c), value in changes.items():
        v = np.asarray(value, dtype=float) * 1e-3
        p = np.array(np.broadcast_to(pts[point], np.broadcast_shapes(
            np.shape(pts[point]), v.shape + (3,))), dtype=float)
        p[..., "xyz".index(c)] = v
        pts[point] = p
    where = f"{ax}.hardpoints." + ", ".join(f"{p}.{c}" for p, c in changes)
    try:
        new = type(corner)(pts)
    except InputError as exc:
        raise InputError(f"{where}: {exc.field}", exc.value, exc.rule) from None
    if 0 in new.batch_shape:  # no designs (an empty batch): nothing to solve
        return new, {attr: np.zeros(new.batch_shape) for attr, _ in HARDPOINT_DERIVED.values()}
    lumped = _corner_lumped(new, track, ax, where)  # file units, read back as a file's are
    return new, {_AXLE_KEYS[key][0]: value * _AXLE_KEYS[key][1] for key, value in lumped.items()}


def _take_corner(corner, shape, idx):
    """The corner of the designs ``idx`` of a batch (its points broadcast to ``shape``)."""
    if not any(np.ndim(p) > 1 for p in corner.points.values()):
        return corner
    pts = {k: np.broadcast_to(v, shape + (3,))[idx] for k, v in corner.points.items()
           if not _aliased(corner, k)}
    return type(corner)(pts)


def _derive_from_hardpoints(table: dict, ax: str, source: str):
    """The axle table with the lumped values derived from its hardpoints, and the corner."""
    from rollmatch.physics.kinematics import corner_from_mm

    where = f"{source}: {ax}.hardpoints"
    given = [k for k in HARDPOINT_DERIVED if k in table]
    if given:
        raise InputError(f"{source}: {ax}.{given[0]}", table[given[0]],
                         f"must be absent with [{ax}.hardpoints]: the hardpoints give "
                         + ", ".join(HARDPOINT_DERIVED) + " (remove them or the hardpoints)")
    corner = corner_from_mm(table.pop("hardpoints"), where)
    track = _check(f"{source}: {ax}.track_mm", table.get("track_mm"),
                   _AXLE_KEYS["track_mm"][2]) * 1e-3
    for key, value in _corner_lumped(corner, track, ax, where).items():
        table[key] = float(value)
    return table, corner


def _corner_lumped(corner, track, ax: str, where: str) -> dict:
    """The lumped keys (file units, ``HARDPOINT_DERIVED``) of a corner, one geometry or a
    batch, each checked as a file's: the wheel centre on the left and at half the track, the
    linkage closing at design height, every derived value inside its key's range (an error
    names ``where`` and the first design that fails)."""
    from rollmatch.physics.kinematics import lumped_kinematics

    y = np.atleast_1d(np.asarray(corner.points["wheel_center"][..., 1], dtype=float))
    for bad, rule in ((~(y > 0), "y must be > 0: give the left corner (ISO 8855, y to the "
                                 "left)"),
                      (np.abs(2 * y - track) > HARDPOINT_TRACK_TOLERANCE * track, None)):
        if np.any(bad):
            yi = float(y[np.argmax(bad)])
            raise InputError(f"{where}.wheel_center", _fmt(yi * 1e3), rule or (
                f"gives a track of {2 * yi * 1e3:.1f} mm, but track_mm = {track * 1e3:g} "
                f"(they must agree within {HARDPOINT_TRACK_TOLERANCE:.0%})"))
    try:
        lumped = lumped_kinematics(corner, track, ax)
    except InputError as exc:
        raise InputError(f"{where}: {exc.field}", exc.value, exc.rule) from None
    out = {}
    for key, (attr, factor) in HARDPOINT_DERIVED.items():
        value = np.asarray(lumped[attr]) * factor
        rule = _AXLE_KEYS[key][2]
        ok = np.atleast_1d(np.isfinite(value) & rule.contains(value))
        if not np.all(ok):
            raise InputError(f"{where} (derived {key})",
                             round(float(np.atleast_1d(value)[np.argmin(ok)]), 6),
                             f"{rule.text}; move the hardpoints")
        out[key] = value
    return out


def _read_tire(t, source: str, folder: Path | None):
    """The ``[tire]`` table: ``model`` (a registered tyre model, default ``linear``) read by
    that model's reader; ``allow_extrapolation`` for every model."""
    where = f"{source}: tire"
    if not isinstance(t, dict):
        raise InputError(where, t, "must be a table")
    if "allow_extrapolation" in t and not isinstance(t["allow_extrapolation"], bool):
        raise InputError(f"{where}.allow_extrapolation", t["allow_extrapolation"],
                         "must be true or false")
    model = tire_model(t.get("model", "linear"), f"{where}.model")
    rest = {k: v for k, v in t.items() if k not in ("model", "allow_extrapolation")}
    return model.read(rest, where, folder)


def dump_vehicle(veh: Vehicle, tire_file: str | None = None, comments: dict | None = None) -> str:
    """Write a (scalar) vehicle back as TOML text in file units.

    Parameters
    ----------
    veh : Vehicle
        A single vehicle (no array parameters).
    tire_file : str, optional
        The ``tire.file`` entry to write for a Magic Formula tyre.
    comments : dict, optional
        ``{"vehicle.yaw_inertia_kgm2": "calibrated", ...}`` appended as end-of-line comments.
    """
    comments = comments or {}
    import json

    lines = ["schema = 1", f"name = {json.dumps(veh.name)}"]
    if veh.accepted_implausible:
        lines.append(f"accept_implausible = {json.dumps(list(veh.accepted_implausible))}")
    lines += ["", "[vehicle]"]

    def fmt(section, key, value):
        c = comments.get(f"{section}.{key}")
        num = repr(float(value))  # shortest text that reads back to the same float
        return f"{key} = {num}" + (f"  # {c}" if c else "")

    for key, (attr, factor, _) in _VEHICLE_KEYS.items():
        lines.append(fmt("vehicle", key, getattr(veh, attr) / factor))
    for ax in ("front", "rear"):
        lines += ["", f"[{ax}]"]
        axle = getattr(veh, ax)
        corner = (veh.hardpoints or {}).get(ax)
        described = (veh.parts or {}).get(ax, {})
        by_parts = {PART_RATES[p][0] for p in described}
        for key, (attr, factor, _) in _AXLE_KEYS.items():
            value = getattr(axle, attr)
            if value is not None and not (corner is not None and key in HARDPOINT_DERIVED) \
                    and key not in by_parts:
                lines.append(fmt(ax, key, value / factor))
        for part, spec in described.items():  # the part, not its rate
            lines += ["", f"[{ax}.{part}]"] + [
                f'{k} = "{v}"' if isinstance(v, str) else f"{k} = {float(v)!r}"
                for k, v in spec.items()]
        if corner is not None:  # the derived keys stay derived
            lines += ["", f"[{ax}.hardpoints]", f'type = "{corner.TYPE}"']
            lines += [f"{k} = [{', '.join(repr(float(x)) for x in v)}]"
                      for k, v in corner.to_mm().items()]
    name = "linear" if veh.tire is None else model_of(veh.tire).name
    lines += ["", "[tire]", f'model = "{name}"']
    if veh.warnings:
        lines.append("allow_extrapolation = true")
    lines += tire_model(name).dump(veh.tire, tire_file)
    return "\n".join(lines) + "\n"
