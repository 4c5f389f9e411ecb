"""Load cases: the conditions a design must hold in (speed, steer amplitude, payload, tyre
pressure), from a study file's ``[[cases]]``.

A payload is point masses added to the sprung mass at their positions: the mass, the centre of
mass (ahead/behind and height), the yaw and roll inertias about the new centre and the static
axle loads follow. With ``x`` the distance behind the front axle, ``z`` the height above the
ground and ``y`` the lateral offset of each added mass ``mᵢ``::

    m' = m + Σmᵢ,   a' = (m·a + Σmᵢ·xᵢ)/m',   h' = (m·h + Σmᵢ·zᵢ)/m'
    h_sg' = (m_s·h_sg + Σmᵢ·zᵢ)/m_s'          (the sprung mass's centre above the ground)
    I_z' = I_z + m·(a − a')² + Σmᵢ·((xᵢ − a')² + yᵢ²)
    I_x' = I_x + m_s·(h_sg − h_sg')² + Σmᵢ·((zᵢ − h_sg')² + yᵢ²)

(parallel-axis theorem; the sprung mass's height above the roll axis follows from h_sg' and
the roll axis at a'). The product of inertia I_xz is kept: a payload near the centreline
changes it little against I_x and I_z.

Study file::

    aggregate = "worst"                 # or "mean", "weighted" (by each case's weight)
    [[cases]]
    name = "driver, 100 km/h"
    [[cases]]
    name = "laden, 60 km/h"
    speed_kmh = 60
    payload = [{mass_kg = 300, x_mm = 2100, z_mm = 550}]
"""

from __future__ import annotations

import dataclasses

import numpy as np

from rollmatch.core.errors import InputError, Range, check_number

__all__ = ["AGGREGATES", "Case", "Mass", "aggregate", "apply_case", "check_aggregate",
           "read_cases", "with_payload"]

#: how an objective combines over the cases: the worst (by the objective's sense), the mean,
#: or the mean weighted by each case's ``weight``
AGGREGATES = ("worst", "mean", "weighted")

#: the keys of a [[cases]] table, file units (payload: a list of masses)
CASE_KEYS = {
    "speed_kmh": Range(5, 300, "the manoeuvre's speed"),
    "amplitude_deg": Range(0.1, 360, "the steering-wheel amplitude"),
    "tire_pressure_kpa": Range(50, 1000, "both axles' tyres (an MF 6.x file)"),
    "weight": Range(0, 1e6, "the case's weight in aggregate = \"weighted\""),
}
MASS_KEYS = {
    "mass_kg": Range(0, 5000, "an added mass", open_low=True),
    "x_mm": Range(-3000, 10000, "behind the front axle"),
    "z_mm": Range(0, 4000, "above the ground"),
    "y_mm": Range(-3000, 3000, "to the left of the centreline"),
}


@dataclasses.dataclass(frozen=True)
class Mass:
    """A point mass added to the sprung mass.

    Attributes
    ----------
    mass : float
        [kg].
    x : float
        Behind the front axle [m].
    z : float
        Above the ground [m].
    y : float
        To the left of the centreline [m].
    """

    mass: float
    x: float
    z: float
    y: float = 0.0


@dataclasses.dataclass(frozen=True)
class Case:
    """One load case.

    Attributes
    ----------
    name : str
        Its name in the outputs.
    speed_kmh, amplitude_deg : float or None
        The manoeuvre [km/h], [deg]; None: the study's.
    payload : tuple of Mass
        Added masses.
    tire_pressure_kpa : float or None
        Both axles' tyre pressure [kPa]; None: the vehicle file's.
    weight : float
        Weight in a weighted aggregate [-].
    """

    name: str
    speed_kmh: float | None = None
    amplitude_deg: float | None = None
    payload: tuple = ()
    tire_pressure_kpa: float | None = None
    weight: float = 1.0


def read_cases(items, where: str = "cases") -> tuple:
    """The ``[[cases]]`` of a study file, checked (one :class:`~rollmatch.InputError` naming
    the key: an unknown field, a negative payload, a name given twice...)."""
    if not isinstance(items, list) or not items:
        raise InputError(where, items, "must be a list of tables ([[cases]]), at least one")
    out = []
    for i, t in enumerate(items):
        at = f"{where}[{i}]"
        if not isinstance(t, dict):
            raise InputError(at, t, "must be a table")
        for k in t:
            if k not in {"name", "payload", *CASE_KEYS}:
                raise InputError(f"{at}.{k}", t[k], "unknown field (allowed: name, payload, "
                                 + ", ".join(CASE_KEYS) + ")")
        name = t.get("name", f"case {i + 1}")
        if not isinstance(name, str) or not name.strip():
            raise InputError(f"{at}.name", name, "must be a non-empty string")
        vals = {k: check_number(f"{at}.{k}", t[k], rng) for k, rng in CASE_KEYS.items()
                if k in t}
        masses = []
        payload = t.get("payload", [])
        if not isinstance(payload, list):
            raise InputError(f"{at}.payload", payload, "must be a list of {mass_kg, x_mm, "
                             "z_mm} tables")
        for j, m in enumerate(payload):
            mat = f"{at}.payload[{j}]"
            if not isinstance(m, dict):
                raise InputError(mat, m, "must be a table {mass_kg, x_mm, z_mm}")
            for k in m:
                if k not in MASS_KEYS:
                    raise InputError(f"{mat}.{k}", m[k], "unknown field (allowed: "
                                     + ", ".join(MASS_KEYS) + ")")
            for k in ("mass_kg", "x_mm", "z_mm"):
                if k not in m:
                    raise InputError(f"{mat}.{k}", None, f"is required ({MASS_KEYS[k].text})")
            v = {k: check_number(f"{mat}.{k}", m[k], MASS_KEYS[k]) for k in m}
            masses.append(Mass(v["mass_kg"], v["x_mm"] * 1e-3, v["z_mm"] * 1e-3,
                               v.get("y_mm", 0.0) * 1e-3))
        out.append(Case(name=name.strip(), payload=tuple(masses), **vals))
    names = [c.name for c in out]
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup is not None:
        raise InputError(f"{where}.name", dup, "each case needs its own name")
    return tuple(out)


def with_payload(vehicle, masses):
    """The vehicle with point masses added to its sprung mass (module docstring).

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle (scalar or a batch of designs: its masses and inertias are scalars).
    masses : sequence of Mass
        The payload.
    """
    if not masses:
        return vehicle
    from rollmatch.inputs.vehicle import roll_axis_height

    m, ms, a, h = vehicle.mass, vehicle.sprung_mass, vehicle.cg_to_front_axle, vehicle.cg_height
    M = sum(p.mass for p in masses)
    mx = sum(p.mass * p.x for p in masses)
    mz = sum(p.mass * p.z for p in masses)
    m2, ms2 = m + M, ms + M
    a2 = (m * a + mx) / m2
    h2 = (m * h + mz) / m2
    hsg = vehicle.sprung_cg_above_roll_axis + roll_axis_height(vehicle, a)
    hsg2 = (ms * hsg + mz) / ms2
    iz = vehicle.yaw_inertia + m * (a - a2) ** 2 + sum(
        p.mass * ((p.x - a2) ** 2 + p.y**2) for p in masses)
    ix = vehicle.roll_inertia + ms * (hsg - hsg2) ** 2 + sum(
        p.mass * ((p.z - hsg2) ** 2 + p.y**2) for p in masses)
    shifted = dataclasses.replace(vehicle, mass=m2, sprung_mass=ms2, cg_to_front_axle=a2,
                                  cg_height=h2, yaw_inertia=iz, roll_inertia=ix)
    return dataclasses.replace(
        shifted, sprung_cg_above_roll_axis=hsg2 - roll_axis_height(shifted, a2))


def apply_case(vehicle, case: Case):
    """The vehicle in ``case``: its payload added, its tyre pressure set (the speed and the
    amplitude are the evaluation's, :attr:`Case.speed_kmh`)."""
    veh = with_payload(vehicle, case.payload)
    if case.tire_pressure_kpa is not None:
        p = float(case.tire_pressure_kpa)
        veh = veh.with_params({"front.tire_inflation_pressure_kpa": p,
                               "rear.tire_inflation_pressure_kpa": p})
    return veh


def check_aggregate(how, cases, objectives, where: str = "aggregate"):
    """A study's ``aggregate``: one rule for every objective (:data:`AGGREGATES`), or a table
    ``{objective key: rule, "default": rule}`` whose rules may also name one case (that
    case's value alone); returned as given (a table with its ``default``, "worst" unless
    set), or an error naming the key.

    Parameters
    ----------
    how : str or dict
        As the study file gives it.
    cases : sequence of Case
        The study's cases.
    objectives : sequence of str
        The study's objective keys (the six metrics and any more).
    where : str
        The field, for the messages.
    """
    names = [c.name for c in cases]
    allowed = f"one of {', '.join(AGGREGATES)} or a case's name ({', '.join(names)})"
    if isinstance(how, str):
        if how not in AGGREGATES:
            raise InputError(where, how, f"must be one of {', '.join(AGGREGATES)}, or a table "
                             "of objective keys and rules")
        return how
    if not isinstance(how, dict) or not how:
        raise InputError(where, how, f"must be one of {', '.join(AGGREGATES)}, or a table of "
                         "objective keys and rules")
    out = {"default": "worst"}
    for key, rule in how.items():
        if key != "default" and key not in objectives:
            raise InputError(f"{where}.{key}", rule, "not an objective of this study "
                             f"(objectives: {', '.join(objectives)}; or default)")
        if not isinstance(rule, str) or (rule not in AGGREGATES and rule not in names):
            raise InputError(f"{where}.{key}", rule, f"must be {allowed}")
        out[key] = rule
    return out


def aggregate(values, how, weights=None, keys=None, names=None):
    """Combine per-case objective values (C, N, k) over the cases: the worst (the largest:
    objectives are minimised), the mean or the weighted mean, or per column (``how`` a table
    of :func:`check_aggregate`: each column's rule by its key, a case's name taking that
    case's value). Returns (N, k).

    Parameters
    ----------
    values : array_like (C, N, k)
        Objective values per case [objective units].
    how : str or dict
        :data:`AGGREGATES`, or ``{key: rule, "default": rule}``.
    weights : array_like (C,), optional
        The cases' weights for ``"weighted"`` [-].
    keys : sequence of str, optional
        The k columns' keys (with a table).
    names : sequence of str, optional
        The C cases' names (with a table).
    """
    V = np.asarray(values, dtype=float)
    if isinstance(how, dict):
        out = np.empty(V.shape[1:])
        for j, key in enumerate(keys):
            rule = how.get(key, how.get("default", "worst"))
            out[:, j] = (V[list(names).index(rule), :, j] if rule in names
                         else aggregate(V[:, :, j:j + 1], rule, weights)[:, 0])
        return out
    if how == "worst":
        return V.max(axis=0)
    if how == "mean":
        return V.mean(axis=0)
    w = np.asarray(weights, dtype=float)
    if not w.sum() > 0:
        raise InputError("cases.weight", w.tolist(), "the weights must not all be 0")
    return np.tensordot(w / w.sum(), V, axes=1)
