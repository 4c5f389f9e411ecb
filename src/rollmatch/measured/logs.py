"""Reading a test-track log: CSV or Parquet, a channel mapping, units and signs to SI, ISO 8855.

A log is a table with one row per sample. Its channels are found by a mapping (TOML) that
names each channel's column, unit and sign, or, without one, by their canonical names
(:data:`CHANNELS`, common aliases in :data:`ALIASES`) with the unit in the header, e.g.
``yaw_rate [deg/s]`` or ``speed (km/h)``. The mapping::

    convention = "ISO"            # or "SAE": y right, z down (steer, yaw rate, a_y, sideslip
                                  # and lateral velocity change sign; roll does not)
    [channels]
    time = {column = "t", unit = "s"}
    steering_wheel_angle = {column = "SWA", unit = "deg", sign = -1}
    yaw_rate = {column = "YawRate", unit = "deg/s"}
    lateral_acceleration = {column = "AccY", unit = "g"}
    speed = {column = "Vx", unit = "km/h"}
    roll_angle = {column = "Roll", unit = "deg"}      # optional
    [accelerometer]
    position_m = [0.5, 0.0, 0.0]  # from the CG: ahead, left, up [m] (ISO 8855)

Inside everything is SI (s, rad, rad/s, m/s², m/s) in ISO 8855 (x forward, y left, z up; a
left turn has positive steer, yaw rate and a_y; roll > 0 towards the outside of the turn).
Every bad log ends in one :class:`~rollmatch.core.errors.InputError` naming the file, the
column and, where one is at fault, the row (counted as in a spreadsheet: the header is row 1).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rollmatch.core.errors import InputError
from rollmatch.physics.suspension import GRAVITY

__all__ = ["CHANNELS", "REQUIRED", "ALIASES", "UNITS", "MeasuredLog", "read_log",
           "read_mapping"]

#: the canonical channels and their kind of unit
CHANNELS = {
    "time": "time",
    "steering_wheel_angle": "angle",
    "speed": "speed",
    "yaw_rate": "rate",
    "lateral_acceleration": "acceleration",
    "roll_angle": "angle",
    "roll_rate": "rate",
    "sideslip_angle": "angle",
    "lateral_velocity": "speed",
    "longitudinal_velocity": "speed",
}
#: the channels every log needs (speed may come from the longitudinal velocity)
REQUIRED = ("time", "steering_wheel_angle", "speed", "yaw_rate", "lateral_acceleration")
#: other names a header may use for a channel (compared in lower case, spaces as "_")
ALIASES = {
    "time": ("t", "time_s", "timestamp"),
    "steering_wheel_angle": ("steer", "steering", "steering_angle", "swa", "delta_sw",
                             "steering_wheel"),
    "speed": ("velocity", "vehicle_speed", "v"),
    "yaw_rate": ("yawrate", "r", "psi_dot", "yaw_velocity"),
    "lateral_acceleration": ("ay", "a_y", "acc_y", "accy", "lat_acc", "lateral_accel"),
    "roll_angle": ("roll", "phi"),
    "roll_rate": ("p", "rollrate"),
    "sideslip_angle": ("sideslip", "beta", "body_slip_angle", "slip_angle"),
    "lateral_velocity": ("vy", "v_y"),
    "longitudinal_velocity": ("vx", "v_x"),
}
#: units per kind: factor to SI
UNITS = {
    "time": {"s": 1.0, "ms": 1e-3},
    "angle": {"deg": np.pi / 180, "rad": 1.0},
    "rate": {"deg/s": np.pi / 180, "rad/s": 1.0},
    "acceleration": {"m/s²": 1.0, "m/s^2": 1.0, "m/s2": 1.0, "g": GRAVITY},
    "speed": {"km/h": 1 / 3.6, "kph": 1 / 3.6, "m/s": 1.0, "mph": 0.44704},
}
#: the channels whose sign changes from SAE (y right, z down) to ISO 8855
SAE_FLIPS = ("steering_wheel_angle", "yaw_rate", "lateral_acceleration", "sideslip_angle",
             "lateral_velocity")
_MAPPING_KEYS = ("convention", "channels", "accelerometer")


@dataclass(frozen=True)
class MeasuredLog:
    """One log as read: channels in SI and ISO 8855, and where each came from.

    Attributes
    ----------
    source : str
        The file's name.
    time : ndarray (T,)
        Sample times [s] as recorded (possibly irregular, with gaps).
    channels : dict
        {canonical name: ndarray (T,)} in SI (rad, rad/s, m/s², m/s).
    columns : dict
        {canonical name: the file's column}.
    units : dict
        {canonical name: the unit as given}.
    convention : str
        ``"ISO"`` or ``"SAE"`` (the file's; the channels are ISO 8855 either way).
    accelerometer_m : tuple
        Accelerometer position from the CG (ahead, left, up) [m].
    """

    source: str
    time: np.ndarray
    channels: dict
    columns: dict
    units: dict
    convention: str = "ISO"
    accelerometer_m: tuple = (0.0, 0.0, 0.0)

    def to_frame(self):
        """pandas DataFrame of the channels in file-independent units (s, deg, deg/s, m/s²,
        km/h)."""
        import pandas as pd

        cols = {"time_s": self.time}
        for k, v in self.channels.items():
            kind = CHANNELS[k]
            scale = {"angle": 180 / np.pi, "rate": 180 / np.pi, "speed": 3.6}.get(kind, 1.0)
            unit = {"angle": "deg", "rate": "deg_s", "speed": "kmh",
                    "acceleration": "m_s2"}[kind]
            cols[f"{k}_{unit}"] = v * scale
        return pd.DataFrame(cols)


def _norm(name: str) -> str:
    return re.sub(r"[\s\-]+", "_", name.strip().lower())


def _split_header(col: str):
    """(name, unit or None) of a header such as ``yaw_rate [deg/s]`` or ``speed (km/h)``."""
    m = re.match(r"^\s*(.*?)\s*[\[(]\s*([^\])]+?)\s*[\])]\s*$", str(col))
    if m:
        return _norm(m.group(1)), m.group(2)
    return _norm(str(col)), None


def _unit_factor(where, unit, kind):
    table = UNITS[kind]
    key = str(unit).strip().replace(" ", "")
    for name, f in table.items():
        if key.lower() == name.lower():
            return f, name
    raise InputError(where, unit, f"unknown unit for a {kind} channel (allowed: "
                     f"{', '.join(table)})")


def read_mapping(path) -> dict:
    """A channel mapping (TOML, module docstring), checked: every key known, every channel
    named with a column, a known unit and a sign of ±1.

    Parameters
    ----------
    path : str or Path
        The mapping file.
    """
    from rollmatch.core.io import read_toml

    data = read_toml(path, "--map")
    return _check_mapping(data, Path(path).name)


def _check_mapping(data: dict, name: str) -> dict:
    for k in data:
        if k not in _MAPPING_KEYS:
            raise InputError(f"{name}: {k}", data[k], f"unknown key (allowed: "
                             f"{', '.join(_MAPPING_KEYS)})")
    conv = data.get("convention", "ISO")
    if conv not in ("ISO", "SAE"):
        raise InputError(f"{name}: convention", conv, "must be 'ISO' (ISO 8855) or 'SAE'")
    chans = data.get("channels", {})
    if not isinstance(chans, dict):
        raise InputError(f"{name}: channels", chans, "must be a table of channels")
    out = {}
    for ch, spec in chans.items():
        where = f"{name}: channels.{ch}"
        if ch not in CHANNELS:
            raise InputError(where, spec, f"unknown channel (allowed: {', '.join(CHANNELS)})")
        if isinstance(spec, str):
            spec = {"column": spec}
        if not isinstance(spec, dict) or "column" not in spec:
            raise InputError(where, spec, "must be {column = ..., unit = ..., sign = ±1}")
        for k in spec:
            if k not in ("column", "unit", "sign"):
                raise InputError(f"{where}.{k}", spec[k], "unknown key (allowed: column, "
                                 "unit, sign)")
        sign = spec.get("sign", 1)
        if sign not in (1, -1):
            raise InputError(f"{where}.sign", sign, "must be 1 or -1")
        unit = spec.get("unit")
        if unit is not None:
            _unit_factor(f"{where}.unit", unit, CHANNELS[ch])
        out[ch] = {"column": str(spec["column"]), "unit": unit, "sign": int(sign)}
    acc = data.get("accelerometer", {})
    if isinstance(acc, dict):
        for k in acc:
            if k != "position_m":
                raise InputError(f"{name}: accelerometer.{k}", acc[k],
                                 "unknown key (allowed: position_m)")
    pos = acc.get("position_m", [0.0, 0.0, 0.0]) if isinstance(acc, dict) else acc
    if not (isinstance(pos, list) and len(pos) == 3
            and all(isinstance(x, int | float) and abs(x) <= 5 for x in pos)):
        raise InputError(f"{name}: accelerometer.position_m", pos,
                         "must be [ahead, left, up] from the CG, each within ±5 m")
    return {"convention": conv, "channels": out,
            "accelerometer_m": tuple(float(x) for x in pos)}


def _read_table(path: Path):
    import pandas as pd

    if not path.is_file():
        raise InputError(str(path), str(path), "log file not found")
    suffix = path.suffix.lower()
    try:
        if suffix == ".parquet":
            return pd.read_parquet(path)
        if suffix in (".csv", ".txt"):
            return pd.read_csv(path)
    except Exception as exc:  # a parser's own error, named with the file, on one line
        raise InputError(path.name, suffix,
                         "cannot be read: " + " ".join(str(exc).split())) from None
    raise InputError(path.name, suffix, "must be a .csv or .parquet log")


def read_log(path, mapping=None, convention=None) -> MeasuredLog:
    """Read a log (CSV or Parquet) into SI channels in ISO 8855.

    Parameters
    ----------
    path : str or Path
        The log.
    mapping : str, Path or dict, optional
        A channel mapping (TOML file or its parsed table, module docstring); without one the
        headers must carry canonical names (or aliases) with units, e.g. ``yaw_rate [deg/s]``.
    convention : {"ISO", "SAE"}, optional
        The log's sign convention, overriding the mapping's (default its, else ISO 8855).

    Returns
    -------
    MeasuredLog
    """
    path = Path(path)
    if mapping is None:
        mp = {"convention": "ISO", "channels": {}, "accelerometer_m": (0.0, 0.0, 0.0)}
    elif isinstance(mapping, dict):
        mp = _check_mapping(mapping, "mapping")
    else:
        mp = read_mapping(mapping)
    if convention is not None:
        if convention not in ("ISO", "SAE"):
            raise InputError("convention", convention, "must be 'ISO' (ISO 8855) or 'SAE'")
        mp = {**mp, "convention": convention}
    df = _read_table(path)
    name = path.name
    found = {}  # channel -> (column, unit, sign)
    for ch, spec in mp["channels"].items():
        if spec["column"] not in df.columns:
            raise InputError(f"{name}: {ch}", spec["column"],
                             f"the mapping's column is not in the log (columns: "
                             f"{', '.join(map(str, df.columns))})")
        unit = spec["unit"] or _split_header(spec["column"])[1]
        found[ch] = (spec["column"], unit, spec["sign"])
    taken = {spec[0] for spec in found.values()}
    for col in df.columns:
        if col in taken:
            continue
        base, unit = _split_header(col)
        for ch in CHANNELS:
            if ch in found:
                continue
            if base == ch or base in ALIASES[ch]:
                found[ch] = (col, unit, 1)
    if "speed" not in found and "longitudinal_velocity" in found:
        found["speed"] = found["longitudinal_velocity"]
    for ch in REQUIRED:
        if ch not in found:
            raise InputError(f"{name}: {ch}", list(map(str, df.columns)),
                             "missing channel: name its column in a mapping (--map) or call "
                             f"the column {ch!r} with its unit, e.g. '{ch} [unit]'")
    channels, units, columns = {}, {}, {}
    for ch, (col, unit, sign) in found.items():
        where = f"{name}: column {col!r}"
        if unit is None:
            raise InputError(where, str(col), f"no unit: give it in the header ('{ch} [unit]') "
                             f"or the mapping (allowed: {', '.join(UNITS[CHANNELS[ch]])})")
        factor, unit = _unit_factor(where, unit, CHANNELS[ch])
        try:
            v = np.asarray(df[col].to_numpy(), dtype=float)
        except (TypeError, ValueError):
            bad = next(i for i, x in enumerate(df[col]) if not _is_number(x))
            raise InputError(f"{where} row {bad + 2}", df[col].iloc[bad],
                             "must be a number") from None
        if v.size and np.all(np.isnan(v)):
            raise InputError(where, "NaN", f"the {ch} channel is all NaN")
        if mp["convention"] == "SAE" and ch in SAE_FLIPS:
            sign = -sign
        channels[ch] = sign * factor * v
        units[ch] = unit
        columns[ch] = str(col)
    t = channels.pop("time")
    tcol = columns["time"]
    if t.size < 16:
        raise InputError(f"{name}: column {tcol!r}", t.size, "a log needs at least 16 rows")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise InputError(f"{name}: column {tcol!r} row {bad[0] + 2}", float(t[bad[0]]),
                         "time must be a finite number on every row")
    back = np.flatnonzero(np.diff(t) <= 0)
    if back.size:
        i = back[0] + 1
        raise InputError(f"{name}: column {tcol!r} row {i + 2}", float(t[i] / _tf(units)),
                         f"time must increase (row {i + 1}: {t[i - 1] / _tf(units):g})")
    dt = float(np.median(np.diff(t)))
    if not 1e-4 <= dt <= 1.0:
        raise InputError(f"{name}: column {tcol!r}", f"{dt:g} s",
                         "the median sample interval must lie in 0.1 ms–1 s (a data logger's):"
                         " is the time in another unit than the one given?")
    u = channels["speed"]
    if not np.any(np.abs(u[np.isfinite(u)]) > 1.0):
        raise InputError(f"{name}: column {columns['speed']!r}", "0",
                         "the speed never exceeds 1 m/s: the log is not of a moving car (or "
                         "its unit is wrong)")
    _check_ay_unit(name, channels, columns, units)
    return MeasuredLog(source=name, time=t, channels=channels, columns=columns, units=units,
                       convention=mp["convention"], accelerometer_m=mp["accelerometer_m"])


def _tf(units):
    return UNITS["time"][units["time"]]


def _is_number(x) -> bool:
    try:
        float(x)
    except (TypeError, ValueError):
        return False
    return True


def _check_ay_unit(name, ch, columns, units):
    """A lateral acceleration whose magnitude contradicts its unit: against u·r, the two
    differ by g (9.81) when g is read as m/s² or the reverse."""
    ay, r, u = ch["lateral_acceleration"], ch["yaw_rate"], ch["speed"]
    ok = np.isfinite(ay) & np.isfinite(r) & np.isfinite(u)
    ur = np.abs(u[ok] * r[ok])
    if ur.size < 16 or np.percentile(ur, 95) < 0.5:  # too little turning to tell
        return
    ratio = np.sqrt(np.mean(ay[ok] ** 2) / np.mean(ur**2))
    col = columns["lateral_acceleration"]
    if ratio < 0.3:
        raise InputError(f"{name}: column {col!r}", units["lateral_acceleration"],
                         f"its magnitude says g, not m/s²: RMS a_y is {ratio:.3f} of the RMS "
                         "of speed × yaw rate (give the unit as 'g')")
    if ratio > 3.0:
        raise InputError(f"{name}: column {col!r}", units["lateral_acceleration"],
                         f"its magnitude says m/s², not g: RMS a_y is {ratio:.2f} times the "
                         "RMS of speed × yaw rate (give the unit as 'm/s²')")
