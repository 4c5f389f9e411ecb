"""The vehicle facts, defined once: ride, roll and steady-state handling numbers of a vehicle or
of a batch of designs, each labelled with the model it comes from, and the typical range a
production car keeps it in.

The report, the decision page, the study's constraints and the calibration's plausibility
checks all read :func:`vehicle_characteristics`; nothing else computes these numbers.

Two understeer gradients, both of the road-wheel angle in the steady state, both labelled:

* ``understeer_gradient_deg_per_g``: the quasi-linear model (the default study's) at the
  manoeuvre's amplitude, i.e. at its lateral acceleration (0.44 g for the paper's 24.5° at
  100 km/h): load transfer and the tyres' load sensitivity included;
* ``understeer_gradient_linear_deg_per_g``: the small-amplitude limit (the linear model, the
  tyres at their static loads), which the ``understeer_gradient_min_deg_per_g`` constraint
  bounds (a property of the chassis, independent of the manoeuvre).

The typical ranges: where the default study (``presets/study-default.toml``) constrains a
quantity, its limits are that file's (:func:`typical_ranges` reads them); the others are
given here with their source.

References
----------
.. [1] T. D. Gillespie, *Fundamentals of Vehicle Dynamics*. Warrendale: SAE, 1992, ch. 6.
.. [2] W. F. Milliken and D. L. Milliken, *Race Car Vehicle Dynamics*. Warrendale: SAE, 1995,
   §16.2 and §18.4.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rollmatch.core.conditions import AMPLITUDE_DEG, FREQUENCY_HZ, SPEED_KMH

__all__ = ["VehicleCharacteristics", "vehicle_characteristics", "CHARACTERISTICS",
           "typical_ranges", "plausibility", "plausibility_line", "part_summary", "part_line"]

#: key -> (label, unit, model it comes from)
CHARACTERISTICS = {
    "ride_frequency_front_hz": ("front ride frequency", "Hz", "suspension (corner, springs in series with the tyre)"),
    "ride_frequency_rear_hz": ("rear ride frequency", "Hz", "suspension (corner, springs in series with the tyre)"),
    "ride_frequency_ratio": ("rear/front ride-frequency ratio", "-", "suspension"),
    "ride_damping_front": ("front ride damping ratio", "-", "suspension (corner)"),
    "ride_damping_rear": ("rear ride damping ratio", "-", "suspension (corner)"),
    "roll_stiffness_front_nm_per_rad": ("front roll stiffness", "N·m/rad", "suspension (springs, bar, tyres in series)"),
    "roll_stiffness_rear_nm_per_rad": ("rear roll stiffness", "N·m/rad", "suspension (springs, bar, tyres in series)"),
    "front_roll_share": ("front share of roll stiffness", "-", "suspension"),
    "roll_gradient_deg_per_g": ("roll gradient", "deg/g", "steady state of the roll chain, m_s·h_s/(K_φ − m_s·g·h_s)"),
    "understeer_gradient_deg_per_g": ("understeer gradient at the manoeuvre's a_y", "deg/g", "quasi-linear steady state at the manoeuvre's amplitude"),
    "understeer_gradient_linear_deg_per_g": ("understeer gradient, small amplitude", "deg/g", "linear model (tyres at their static loads)"),
    "lateral_acceleration_g": ("the manoeuvre's lateral acceleration", "g", "quasi-linear, amplitude at the metric frequency"),
    "dynamic_index": ("dynamic index I_z/(m·a·b)", "-", "mass properties"),
    "roll_radius_of_gyration_m": ("roll radius of gyration", "m", "mass properties"),
    "friction_front": ("front tyre friction μ_y", "-", "tyre model at the static load"),
    "friction_rear": ("rear tyre friction μ_y", "-", "tyre model at the static load"),
}

#: typical ranges of the quantities the default study does not constrain: (low, high, source)
_TYPICAL = {
    "understeer_gradient_deg_per_g": (1.0, 4.0, "production sedans 1.5–4 deg/g, never oversteer "
                                      "(Gillespie 1992, ch. 6)"),
    "roll_gradient_deg_per_g": (2.0, None, "sedans 3–7 deg/g, sporty cars 2–4 (Milliken & "
                                "Milliken 1995, §18.4)"),
    "front_roll_share": (0.5, 0.75, "front-biased for understeer (Milliken & Milliken 1995, "
                         "§18.4)"),
}
#: the default study's constraint that bounds a quantity: key -> (constraint, source)
_FROM_STUDY = {
    "ride_frequency_front_hz": ("ride_frequency_front_hz", "passenger cars 1.0–1.5 Hz, sports "
                                "cars to 2 Hz (Milliken & Milliken 1995, §16.2)"),
    "ride_frequency_rear_hz": ("ride_frequency_rear_hz", "as the front"),
    "ride_frequency_ratio": ("ride_frequency_ratio", "flat ride: rear 10–30 % above the front "
                             "(Olley; Gillespie 1992, ch. 6)"),
    "roll_gradient_deg_per_g": ("roll_gradient_max_deg_per_g", None),
    "understeer_gradient_linear_deg_per_g": ("understeer_gradient_min_deg_per_g",
                                             "never near neutral steer (Gillespie 1992, ch. 6)"),
}


def typical_ranges() -> dict:
    """{key: (low, high, source)} of the quantities a production car keeps in a range: the
    default study's constraint limits where it has one (one place for both), else this
    module's table."""
    import tomllib
    from importlib import resources

    from rollmatch.presets import PACKAGE

    text = (resources.files(PACKAGE) / "study-default.toml").read_text(encoding="utf-8")
    limits = tomllib.loads(text).get("constraints", {})  # validated by the study's own tests
    out = {k: v for k, v in _TYPICAL.items()}
    for key, (name, source) in _FROM_STUDY.items():
        v = limits.get(name)
        if v is None:
            continue
        lo, hi, src = out.get(key, (None, None, ""))
        if isinstance(v, tuple | list):
            lo, hi = float(v[0]), float(v[1])
        elif name.endswith("_max_deg_per_g"):
            hi = float(v)
        else:
            lo = float(v)
        out[key] = (lo, hi, source or src)
    return out


@dataclass(frozen=True)
class VehicleCharacteristics:
    """The vehicle facts of a vehicle (scalars) or a batch of designs (arrays (N,)).

    Attributes
    ----------
    values : dict
        ``{key: value}``, keys, labels, units and models in :data:`CHARACTERISTICS`.
    conditions : dict
        ``speed_kmh``, ``frequency_hz``, ``amplitude_deg`` of the quasi-linear numbers.
    """

    values: dict
    conditions: dict

    def __getitem__(self, key):
        return self.values[key]

    def model(self, key: str) -> str:
        """Which model the value of ``key`` comes from."""
        return CHARACTERISTICS[key][2]

    def label(self, key: str) -> str:
        """Label with unit, e.g. ``"front ride frequency [Hz]"``."""
        text, unit, _ = CHARACTERISTICS[key]
        return f"{text} [{unit}]"

    def to_dict(self, index: int | None = None) -> dict:
        """``{key: float}`` of one design (``index``) or of a scalar result."""
        def pick(v):
            a = np.asarray(v, dtype=float)
            return float(a.ravel()[0 if index is None else index])

        return {k: pick(v) for k, v in self.values.items()}

    def to_frame(self):
        """pandas DataFrame, one row per design, one column per key."""
        import pandas as pd

        return pd.DataFrame({k: np.atleast_1d(v) for k, v in self.values.items()})


def vehicle_characteristics(vehicle, designs=None, *, speed_kmh=SPEED_KMH,
                            frequency_hz=FREQUENCY_HZ, amplitude_deg=AMPLITUDE_DEG, metrics=None,
                            quasi_linear=True) -> VehicleCharacteristics:
    """The vehicle facts of ``vehicle`` or of ``designs`` on it.

    Parameters
    ----------
    vehicle : Vehicle
        From :func:`rollmatch.load_vehicle`.
    designs : array_like, shape (N, 4), optional
        Design rows in file units (N/mm, N·m/rad); None: the vehicle as it is.
    speed_kmh, frequency_hz, amplitude_deg : float
        Manoeuvre: speed [km/h], metric frequency [Hz], steering-wheel amplitude [deg].
    metrics : Metrics, optional
        The quasi-linear metrics of the same designs and conditions, if already computed.
    quasi_linear : bool
        False: leave out the two quasi-linear numbers (``understeer_gradient_deg_per_g``,
        ``lateral_acceleration_g``) and their cost (the calibration's limits) [-].
    """
    from rollmatch.analysis import handling_metrics
    from rollmatch.models.linear import linear_model, understeer_gradient
    from rollmatch.physics.suspension import (
        GRAVITY,
        ride_damping_ratios,
        ride_frequencies,
        roll_gradient,
        roll_stiffness,
        static_wheel_loads,
    )

    v = vehicle if designs is None else vehicle.with_designs(np.asarray(designs, dtype=float))
    if metrics is None and quasi_linear:
        metrics = handling_metrics(vehicle, designs, speed_kmh=speed_kmh,
                                   frequency_hz=frequency_hz, amplitude_deg=amplitude_deg)
    ff, fr = ride_frequencies(v)
    zf, zr = ride_damping_ratios(v)
    k = roll_stiffness(v)
    grad = roll_gradient(v.sprung_mass, v.sprung_cg_above_roll_axis, k.total)
    ku_lin = np.rad2deg(understeer_gradient(linear_model(v, speed_kmh / 3.6))) * GRAVITY
    mu = []
    for tire, fz in zip(v.axle_tires(), static_wheel_loads(v), strict=True):
        value = np.asarray(tire.friction_coefficient(fz), dtype=float)
        mu.append(np.where(np.isfinite(value), value, np.nan))  # inf: never saturates
    shape = np.broadcast_shapes(np.shape(ff), np.shape(k.total))

    def b(x):
        return np.broadcast_to(np.asarray(x, dtype=float), shape)[()]

    values = {
        "ride_frequency_front_hz": ff, "ride_frequency_rear_hz": fr,
        "ride_frequency_ratio": fr / ff, "ride_damping_front": zf, "ride_damping_rear": zr,
        "roll_stiffness_front_nm_per_rad": k.front, "roll_stiffness_rear_nm_per_rad": k.rear,
        "front_roll_share": k.front_share,
        "roll_gradient_deg_per_g": np.where(grad > 0, np.rad2deg(grad) * GRAVITY, np.inf),
        "understeer_gradient_linear_deg_per_g": ku_lin,
        "dynamic_index": v.yaw_inertia / (v.mass * v.cg_to_front_axle * v.cg_to_rear_axle),
        "roll_radius_of_gyration_m": np.sqrt(v.roll_inertia / v.sprung_mass),
        "friction_front": mu[0], "friction_rear": mu[1],
    }
    if quasi_linear:
        values["understeer_gradient_deg_per_g"] = metrics.extra["understeer_gradient_deg_per_g"]
        values["lateral_acceleration_g"] = np.asarray(metrics.extra["ay_amplitude_m_s2"]) / GRAVITY
    values = {key: b(x) for key, x in values.items()}
    return VehicleCharacteristics(values=values, conditions={
        "speed_kmh": float(speed_kmh), "frequency_hz": float(frequency_hz),
        "amplitude_deg": float(amplitude_deg)})



#: the plausibility checks beyond the typical ranges: key -> (label, unit, low, high, source)
_PLAUSIBLE = {
    "ride_damping_front": ("front ride damping ratio", "-", 0.15, 0.7,
                           "passenger cars 0.2–0.4, sports cars to 0.7 (Gillespie 1992, ch. 5;"
                           " Milliken & Milliken 1995, §16.2)"),
    "ride_damping_rear": ("rear ride damping ratio", "-", 0.15, 0.7, "as the front"),
    "wheel_hop_front_hz": ("front wheel-hop frequency", "Hz", 8.0, 20.0,
                           "passenger cars 10–15 Hz (Gillespie 1992, ch. 5)"),
    "wheel_hop_rear_hz": ("rear wheel-hop frequency", "Hz", 8.0, 20.0, "as the front"),
    "unsprung_share": ("unsprung share of the mass", "-", 0.07, 0.25,
                       "passenger cars 10–15 % (Gillespie 1992, ch. 5)"),
}
#: the vehicle-file keys that set each checked quantity (what a warning names first)
_DRIVERS = {
    "ride_frequency_front_hz": ("front.spring_rate_n_per_mm", "front.spring_motion_ratio"),
    "ride_frequency_rear_hz": ("rear.spring_rate_n_per_mm", "rear.spring_motion_ratio"),
    "ride_frequency_ratio": ("rear.spring_rate_n_per_mm", "front.spring_rate_n_per_mm"),
    "ride_damping_front": ("front.damper_rate_ns_per_m", "front.damper_motion_ratio"),
    "ride_damping_rear": ("rear.damper_rate_ns_per_m", "rear.damper_motion_ratio"),
    "wheel_hop_front_hz": ("front.unsprung_mass_kg", "front.tire_vertical_stiffness_n_per_mm"),
    "wheel_hop_rear_hz": ("rear.unsprung_mass_kg", "rear.tire_vertical_stiffness_n_per_mm"),
    "unsprung_share": ("vehicle.sprung_mass_kg", "vehicle.mass_kg"),
    "front_roll_share": ("front.antiroll_bar_nm_per_rad", "rear.antiroll_bar_nm_per_rad"),
    "roll_gradient_deg_per_g": ("front.antiroll_bar_nm_per_rad", "front.spring_rate_n_per_mm"),
    "understeer_gradient_linear_deg_per_g": ("rear.roll_steer", "tire.scaling.LKY"),
    "understeer_gradient_deg_per_g": ("rear.roll_steer", "tire.scaling.LKY"),
}


def plausibility(vehicle) -> list:
    """The vehicle's derived quantities outside the range a production car keeps them in
    (:func:`typical_ranges` and the ride, wheel-hop and mass checks of this module): each a
    dict ``key`` (the vehicle-file key that sets it first), ``keys`` (all of them),
    ``quantity``, ``label``, ``unit``, ``value``, ``low``, ``high``, ``source``, ``hint``
    (where the value is more than 20 times out — a unit slip?) and ``accepted`` (named in the
    file's ``accept_implausible``). An accepted name that is no checked quantity is an
    :class:`~rollmatch.core.errors.InputError`.

    Parameters
    ----------
    vehicle : Vehicle
        From :func:`rollmatch.load_vehicle` (one design).
    """
    from rollmatch.physics.suspension import unsprung_masses

    c = vehicle_characteristics(vehicle, quasi_linear=False).to_dict()
    mu_f, mu_r = unsprung_masses(vehicle)
    for ax, mu in (("front", mu_f), ("rear", mu_r)):
        a = getattr(vehicle, ax)
        k = a.spring_rate * a.spring_motion_ratio**2 + a.tire_vertical_stiffness
        c[f"wheel_hop_{ax}_hz"] = float(np.sqrt(k / (mu / 2)) / (2 * np.pi)) if mu > 0 else np.nan
    c["unsprung_share"] = float((vehicle.mass - vehicle.sprung_mass) / vehicle.mass)
    ranges = {k: (lo, hi, src, CHARACTERISTICS[k][0], CHARACTERISTICS[k][1])
              for k, (lo, hi, src) in typical_ranges().items() if k in c}
    ranges.update({k: (lo, hi, src, label, unit)
                   for k, (label, unit, lo, hi, src) in _PLAUSIBLE.items()})
    accepted = tuple(getattr(vehicle, "accepted_implausible", ()))
    for a in accepted:
        if a not in ranges:
            from rollmatch.core.errors import InputError

            raise InputError(f"{vehicle.source}: accept_implausible", a,
                             f"no such check (allowed: {', '.join(sorted(ranges))})")
    out = []
    for k, (lo, hi, src, label, unit) in ranges.items():
        v = c.get(k)
        if v is None or not np.isfinite(v):
            continue
        tol = 1e-3 * max(abs(lo or 0.0), abs(hi or 0.0))  # a limit met to its printed digits
        if (lo is None or v >= lo - tol) and (hi is None or v <= hi + tol):
            continue
        ref = lo if (lo is not None and v < lo) else hi
        hint = ""
        if ref and v > 0:
            ratio = ref / v if v < ref else v / ref
            # a frequency goes with the square root of a stiffness: 10³ there is 31.6 here
            if ratio > 20:
                hint = "a unit slip? (e.g. kN/mm typed for N/mm)"
        keys = _DRIVERS.get(k, ())
        out.append({"key": keys[0] if keys else k, "keys": list(keys), "quantity": k,
                    "label": label, "unit": unit, "value": float(v), "low": lo, "high": hi,
                    "source": src, "hint": hint, "accepted": k in accepted,
                    "_far": (ref / v if v < ref else v / ref) if ref and v > 0 else np.inf})
    found = {f["quantity"] for f in out}
    if found & {"ride_frequency_front_hz", "ride_frequency_rear_hz"}:  # the ratio follows them
        out = [f for f in out if f["quantity"] != "ride_frequency_ratio"]
    out.sort(key=lambda f: -f["_far"])  # the farthest out (a unit slip) first
    for f in out:
        del f["_far"]
    return out


def plausibility_line(finding) -> str:
    """One warning line of a :func:`plausibility` finding: the key, the derived value, the
    range and its source."""
    lo, hi = finding["low"], finding["high"]
    rng = (f"{lo:g}–{hi:g}" if lo is not None and hi is not None
           else f"≥ {lo:g}" if lo is not None else f"≤ {hi:g}")
    unit = "" if finding["unit"] == "-" else f" {finding['unit']}"
    text = (f"{finding['key']}: {finding['label']} {finding['value']:.3g}{unit} is outside "
            f"the typical {rng}{unit} ({finding['source']})")
    return text + (f"; {finding['hint']}" if finding["hint"] else "")


def part_stress(vehicle, axle: str, part: str):
    """The largest shear stress of a part given by its geometry [Pa], at the file's stated roll
    angle (a bar) or wheel travel in bump with the static load (a spring); arrays over a batch
    of designs (:mod:`rollmatch.physics.parts`).

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle (or a batch).
    axle : {"front", "rear"}
        The axle.
    part : {"antiroll_bar", "spring"}
        The part (:data:`rollmatch.inputs.vehicle.PART_KEYS`).
    """
    from rollmatch.physics import parts as P
    from rollmatch.physics.suspension import GRAVITY, sprung_masses

    spec = {k: v if isinstance(v, str) else np.asarray(v, dtype=float)
            for k, v in vehicle.parts[axle][part].items()}
    g = spec["shear_modulus_gpa"] * 1e9
    ax = getattr(vehicle, axle)
    if part == "antiroll_bar":
        return P.antiroll_bar_stress(np.deg2rad(spec["max_roll_deg"]), spec["diameter_mm"] * 1e-3,
                                     spec["active_length_mm"] * 1e-3, spec["lever_arm_mm"] * 1e-3,
                                     spec["link_spacing_mm"] * 1e-3, g)
    corner = 0.5 * sprung_masses(vehicle)[0 if axle == "front" else 1] * GRAVITY  # wheel [N]
    mr = np.asarray(ax.spring_motion_ratio, dtype=float)
    return P.spring_stress_at_travel(ax.spring_rate, corner / mr, spec["travel_mm"] * 1e-3, mr,
                                     spec["wire_diameter_mm"] * 1e-3,
                                     spec["coil_diameter_mm"] * 1e-3)


def part_summary(vehicle) -> list[dict]:
    """The parts the vehicle file gives by their geometry (``[front.antiroll_bar]``,
    ``[rear.spring]``...): what each is, its rate and its largest shear stress at the file's
    stated roll angle or wheel travel, against its allowed stress when given.

    Parameters
    ----------
    vehicle : Vehicle
        A single vehicle (not a batch).

    Returns
    -------
    list of dict
        ``axle``, ``part``, ``text`` ("24 mm solid bar, 900 mm active, 200 mm arms"),
        ``rate`` and ``rate_unit`` (the axle key's file unit), ``stress_mpa`` [MPa],
        ``stress_at`` (where it is stated), ``allowed_mpa`` [MPa] or None, ``over`` (the
        stress above the allowed one).
    """
    def one(x):  # a design's value (a one-design batch: its only element)
        a = np.asarray(x, dtype=float).reshape(-1)
        if a.size != 1:
            from rollmatch.core.errors import InputError

            raise InputError("part_summary", f"{a.size} designs", "needs one vehicle")
        return float(a[0])

    out = []
    for ax, described in (vehicle.parts or {}).items():
        axle = getattr(vehicle, ax)
        for part, raw in described.items():
            spec = {k: v if isinstance(v, str) else one(v) for k, v in raw.items()}
            if part == "antiroll_bar":
                text = (f"{spec['diameter_mm']:g} mm {spec['type']} bar"
                        + (f" ({spec['wall_mm']:g} mm wall)" if spec["type"] == "tubular" else "")
                        + f", {spec['active_length_mm']:g} mm active, "
                        f"{spec['lever_arm_mm']:g} mm arms")
                rate, unit = one(axle.antiroll_bar), "N·m/rad"
                at = f"{spec['max_roll_deg']:g}° roll"
            else:
                text = (f"coil spring, {spec['wire_diameter_mm']:g} mm wire, "
                        f"{spec['coil_diameter_mm']:g} mm mean coil, "
                        f"{spec['active_coils']:g} active coils")
                rate, unit = one(axle.spring_rate) / 1e3, "N/mm"
                at = f"{spec['travel_mm']:g} mm bump from design height"
            allowed = spec.get("allowed_stress_mpa")
            stress = one(part_stress(vehicle, ax, part)) / 1e6
            out.append({"axle": ax, "part": part, "text": text, "rate": rate,
                        "rate_unit": unit, "stress_mpa": stress, "stress_at": at,
                        "allowed_mpa": allowed,
                        "over": allowed is not None and stress > allowed})
    return out


def part_line(p: dict) -> str:
    """One :func:`part_summary` row as a sentence for the report and the CLI."""
    rate = f"{p['rate'] / 1e3:.1f} kN·m/rad" if p["rate_unit"] == "N·m/rad" else \
        f"{p['rate']:.1f} N/mm"
    limit = "" if p["allowed_mpa"] is None else (
        f", {'ABOVE' if p['over'] else 'within'} the allowed {p['allowed_mpa']:g} MPa")
    return (f"{p['axle']} {p['text']}: {rate}; {p['stress_mpa']:.0f} MPa shear at "
            f"{p['stress_at']}{limit}")
