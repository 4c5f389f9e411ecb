"""The TNO ``.tir`` tyre property file reader (MF 5.2, 6.1, 6.2; lateral and aligning)."""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

from rollmatch.core.errors import InputError, Range, check_number
from rollmatch.physics.tires.magic_formula import (
    _KNOWN_KEYS,
    _OPTIONAL_COEFFICIENTS,
    FITTYP_VERSIONS,
    LIMIT_KEYS,
    REQUIRED_COEFFICIENTS,
    TIR_RANGES,
    MagicFormulaTire,
)

__all__ = ["read_tir", "read_tire_table", "dump_tire_table", "read_linear_table",
           "dump_linear_table", "static_validity", "scaling_range", "TIRE_PRESSURE_RANGE"]

# ---------------------------------------------------------------------------------------------
# .tir reader
# ---------------------------------------------------------------------------------------------
_FORTRAN_EXPONENT = re.compile(r"(?<=[0-9.])[dD](?=[+-]?[0-9])")
_SI_UNITS = {
    "LENGTH": ("meter", "metre", "m"),
    "FORCE": ("newton", "n"),
    "ANGLE": ("radian", "radians", "rad"),
    "PRESSURE": ("pascal", "pa"),
}


def _strip_comment(text: str) -> str:
    """Remove a ``$`` end-of-line comment that is not inside a quoted string."""
    quote = None
    for i, ch in enumerate(text):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "'\"":
            quote = ch
        elif ch == "$":
            return text[:i]
    return text


def _unquote(text: str) -> str | None:
    """The content of a quoted string value, or None if ``text`` is not quoted."""
    if len(text) >= 2 and text[0] == text[-1] and text[0] in "'\"":
        return text[1:-1]
    return None


def read_tir(path) -> MagicFormulaTire:
    """Read the lateral pure-slip coefficients from a TNO ``.tir`` tyre property file.

    Format: ``[SECTION]`` headers, ``KEY = value $ comment`` lines, whole-line comments
    starting with ``$`` or ``!``, quoted string values and ``{...}`` table blocks (skipped).
    Keys are case-insensitive; keys that are not needed are ignored. If a ``[UNITS]`` section
    is present it must say SI (meter, newton, radian). The coefficients are taken with the
    signs of the file, which must be those of Pacejka (2006) (see the module docstring).

    Parameters
    ----------
    path : str or os.PathLike or importlib.resources.abc.Traversable
        The ``.tir`` file.

    Returns
    -------
    MagicFormulaTire
        With ``source`` = the file name.

    Raises
    ------
    InputError
        ``field = "<file name>: <KEY>"``: a missing file, a value of a needed key that is not
        a number, a missing required coefficient (FNOMIN, PCY1, PDY1, PKY1, PKY2), a needed key
        given twice, a non-finite value, ``FNOMIN <= 0`` or non-SI units.
    """
    name = getattr(path, "name", None) or os.path.basename(os.fspath(path))
    try:
        if hasattr(path, "read_text"):
            text = path.read_text(encoding="utf-8", errors="replace")
        else:
            text = Path(os.fspath(path)).read_text(encoding="utf-8", errors="replace")
    except (OSError, TypeError) as exc:
        raise InputError(name, str(path), f"tyre file not found or unreadable ({exc})") from None

    values: dict[str, float] = {}
    lines_of: dict[str, int] = {}
    units: dict[str, str] = {}
    section = ""
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line[0] in "$!{":
            continue  # comments and the headers of {...} tables
        if line.startswith("["):
            section = line.strip("[] \t").upper()
            continue
        body = _strip_comment(line)
        if "=" not in body:
            continue  # table rows and other non-assignments are not needed
        key, _, value = body.partition("=")
        key = key.strip().upper()
        value = value.strip()
        if section == "UNITS" and key in _SI_UNITS:
            units[key] = (_unquote(value) or value).strip().lower()
            continue
        if key not in _KNOWN_KEYS:
            continue
        field = f"{name}: {key}"
        if key in values:
            raise InputError(field, value, f"given twice (lines {lines_of[key]} and {lineno})")
        try:
            number = float(_FORTRAN_EXPONENT.sub("e", value))
        except ValueError:
            raise InputError(field, value, f"is not a number (line {lineno})") from None
        if not math.isfinite(number):
            raise InputError(field, value, f"must be finite (line {lineno})")
        if not TIR_RANGES[key].contains(number):
            raise InputError(field, value, f"{TIR_RANGES[key].text} (line {lineno})")
        values[key] = number
        lines_of[key] = lineno

    for key, allowed in _SI_UNITS.items():
        if key in units and units[key] not in allowed:
            raise InputError(f"{name}: {key}", units[key], f"only SI units are read ({allowed[0]})")
    for key in REQUIRED_COEFFICIENTS:
        if key not in values:
            raise InputError(f"{name}: {key}", None, "required coefficient missing")
    if not values["FNOMIN"] > 0:
        raise InputError(f"{name}: FNOMIN", values["FNOMIN"], "nominal load must be > 0 [N]")
    fittyp = values.pop("FITTYP", None)
    if fittyp is None:
        version = "5.2"  # no FITTYP: read as the 2006 book's MF 5.2 (rollmatch's first format)
    else:
        version = FITTYP_VERSIONS.get(int(fittyp)) if float(fittyp).is_integer() else None
        if version is None:
            raise InputError(f"{name}: FITTYP", fittyp,
                             "unknown Magic Formula version (rollmatch reads FITTYP 6, 21, 52 = "
                             "MF 5.2; 61 = MF 6.1; 62 = MF 6.2)")
    limits = tuple((k, values.pop(k)) for k in LIMIT_KEYS if k in values)
    pressure_keys = ("PPY1", "PPY2", "PPY3", "PPY4", "PPY5", "PPZ1", "PPZ2", "PKY6", "PKY7",
                     "PEY5")
    if version == "5.2":
        given = [k for k in pressure_keys[:7] if values.get(k)]
        if given:  # pressure terms that the MF 5.2 equations would silently ignore
            raise InputError(f"{name}: {given[0]}", values[given[0]],
                             "is an MF 6.x pressure term, but FITTYP says MF 5.2 (no pressure "
                             "terms); set FITTYP = 61 or 62 if the file is an MF 6.1/6.2 fit")
        for k in pressure_keys:  # PKY6, PKY7, PEY5: MF 6.x camber terms, not in the 5.2 form
            values.pop(k, None)
    elif any(values.get(k) for k in ("PPY1", "PPY2", "PPY3", "PPY4", "PPY5", "PPZ1", "PPZ2")) \
            and not values.get("NOMPRES"):
        raise InputError(f"{name}: NOMPRES", None, "an MF 6.x file with pressure terms (PPY*, "
                         "PPZ*) must give the nominal pressure NOMPRES [Pa]")
    mz_given = all(k in values for k in ("QBZ1", "QCZ1", "QDZ1"))
    kwargs = {key.lower(): val for key, val in _OPTIONAL_COEFFICIENTS.items()}
    kwargs.update({key.lower(): val for key, val in values.items()})
    return MagicFormulaTire(**kwargs, mf_version=version, limits=limits, mz_given=mz_given,
                            source=name)


# ---------------------------------------------------------------------------------------------
# The vehicle file's [tire] table (the registered models "magic-formula" and "linear")
# ---------------------------------------------------------------------------------------------
#: a scaling factor of the tyre file (Magic Formula lambda) not listed in TIR_RANGES
SCALING_RANGE = Range(0.0, 100.0, "a Magic Formula scaling factor: 1 = as fitted")
#: [tire] inflation_pressure_kpa: all four tyres (MF 6.x files); overrides the file's INFLPRES
TIRE_PRESSURE_RANGE = Range(50, 1000, "tyre inflation pressure [kPa] (MF 6.x files)")


def scaling_range(name: str) -> Range:
    """The physical range of the scaling factor ``name`` (a ``.tir`` lambda)."""
    return TIR_RANGES.get(str(name).upper(), SCALING_RANGE)


def read_linear_table(t: dict, where: str, folder) -> None:
    """The ``linear`` model's ``[tire]`` table: no keys of its own (the axles' stiffness keys
    give a :class:`~rollmatch.physics.tires.LinearTire` per axle)."""
    if "file" in t or "scaling" in t or "inflation_pressure_kpa" in t:
        raise InputError(f"{where}.file", t.get("file"), "only with model = 'magic-formula'")
    for k in t:
        raise InputError(f"{where}.{k}", t[k], "unknown key for model = 'linear'")
    return None


def dump_linear_table(tire, tire_file=None) -> list[str]:
    """The ``linear`` model's ``[tire]`` lines after ``model``: none."""
    return []


def read_tire_table(t: dict, where: str, folder) -> MagicFormulaTire:
    """The ``magic-formula`` model's ``[tire]`` table: ``file`` (beside the vehicle file, or a
    packaged tyre's name), ``scaling`` (a table of lambdas), ``inflation_pressure_kpa``.

    Parameters
    ----------
    t : dict
        The table, without ``model``.
    where : str
        ``"<vehicle file>: tire"``, for the error messages.
    folder : pathlib.Path or None
        The vehicle file's folder (None: a packaged preset).
    """
    from importlib import resources

    from rollmatch.presets import PACKAGE, packaged_tires

    for k in t:
        if k not in ("file", "scaling", "inflation_pressure_kpa"):
            raise InputError(f"{where}.{k}", t[k], "unknown key for model = 'magic-formula' "
                             "(allowed: file, scaling, inflation_pressure_kpa)")
    if "file" not in t or not isinstance(t["file"], str):
        raise InputError(f"{where}.file", t.get("file"), "a .tir file path is required")
    if folder is None:  # a preset: the file ships beside it in the package
        tir_path = resources.files(PACKAGE) / t["file"]
    else:
        tir_path = folder / t["file"]
        packaged = resources.files(PACKAGE) / t["file"]
        if not tir_path.is_file() and Path(t["file"]).name == t["file"] and packaged.is_file():
            tir_path = packaged  # a copied preset: its bare file name is a packaged tyre
    if not tir_path.is_file():
        raise InputError(f"{where}.file", t["file"],
                         f"tyre file not found (looked beside the vehicle file and among the "
                         f"packaged tyres: {', '.join(packaged_tires())})")
    tire = read_tir(tir_path)
    scaling = t.get("scaling", {})
    if not isinstance(scaling, dict):
        raise InputError(f"{where}.scaling", scaling, "must be a table of scaling factors")
    for k, v in scaling.items():
        check_number(f"{where}.scaling.{k}", v, scaling_range(k))
    try:
        tire = tire.with_scaling(**{k: float(v) for k, v in scaling.items()}) if scaling else tire
    except InputError as exc:
        raise InputError(f"{where}.scaling.{exc.field}", exc.value, exc.rule) from None
    if "inflation_pressure_kpa" in t:
        p = check_number(f"{where}.inflation_pressure_kpa", t["inflation_pressure_kpa"],
                         TIRE_PRESSURE_RANGE)
        if tire.mf_version == "5.2":
            raise InputError(f"{where}.inflation_pressure_kpa", p,
                             f"needs an MF 6.1/6.2 tyre file ({tire.source} is MF 5.2, without "
                             "pressure terms)")
        tire = tire.with_pressure(p * 1e3)
    return tire


def dump_tire_table(tire: MagicFormulaTire, tire_file=None) -> list[str]:
    """The ``magic-formula`` model's ``[tire]`` lines after ``model``: the file, the inflation
    pressure (MF 6.x) and the scaling factors that are not 1."""
    lines = [f'file = "{tire_file or "tyre.tir"}"']
    if tire.mf_version != "5.2" and tire.inflation_pressure:
        lines.append(f"inflation_pressure_kpa = {tire.inflation_pressure / 1e3!r}")
    scal = {k: v for k, v in tire.scaling().items() if not math.isclose(v, 1.0, rel_tol=1e-12)}
    if scal:
        lines += ["", "[tire.scaling]"] + [f"{k} = {float(v)!r}" for k, v in scal.items()]
    return lines


def static_validity(tire: MagicFormulaTire, fz, axle: str) -> list[tuple[str, float, str]]:
    """Where a static wheel load ``fz`` [N] of the ``axle`` and the tyre's inflation pressure
    leave the file's validity ranges: ``(key, value, message)`` rows."""
    out = []
    lo, hi = tire.limit("FZMIN"), tire.limit("FZMAX")
    if lo is not None and fz < lo:
        out.append(("FZMIN", float(fz), f"the {axle} static wheel load {fz:.0f} N is below "
                    f"the tyre file's FZMIN = {lo:g} N"))
    if hi is not None and fz > hi:
        out.append(("FZMAX", float(fz), f"the {axle} static wheel load {fz:.0f} N is above "
                    f"the tyre file's FZMAX = {hi:g} N"))
    p = tire.inflation_pressure
    plo, phi = tire.limit("PRESMIN"), tire.limit("PRESMAX")
    if p and ((plo is not None and p < plo) or (phi is not None and p > phi)):
        out.append(("PRESMIN" if plo is not None and p < plo else "PRESMAX", float(p),
                    f"the {axle} inflation pressure {p / 1e3:g} kPa is outside the tyre "
                    f"file's PRESMIN–PRESMAX = {(plo or 0) / 1e3:g}–{(phi or 0) / 1e3:g} kPa"))
    return out
