"""The study of the paper (§9) as one library function, and its study file.

:func:`run_study` runs it — baseline, optimisation, compromise, the paper's ±20 % reference
designs, the nonlinear re-simulation, Table 3/4 — and returns a frozen
:class:`~rollmatch.core.results.StudyResult`. ``rollmatch optimize`` and ``rollmatch run``, the
report (:func:`rollmatch.output.report.write_study`), the app and the tests all call it.

Study file (TOML) for ``rollmatch optimize`` / ``run``: bounds, constraints, band, weights.

```toml
band_hz = [0.2, 1.0]                      # optional band objectives
weights = [1, 1, 1, 1, 1, 1]              # optional compromise weights (f1..f6)
reference = [0.45, 0.07, 0.06, 0.7, 0.2, 0.13]  # optional minmax aspiration levels f1..f6
speed_kmh = 100.0
frequency_hz = 0.5
amplitude_deg = 24.5

[bounds]                                  # file units, default 0.5x-2x the baseline
front_spring_n_per_mm = [30.0, 90.0]

[constraints]
ride_frequency_front_hz = [1.0, 1.6]
ride_frequency_rear_hz = [1.1, 1.8]
ride_frequency_ratio = [1.0, 1.3]        # rear / front
roll_gradient_max_deg_per_g = 5.0
understeer_gradient_min_deg_per_g = 0.5
front_roll_share = [0.5, 0.75]
```
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from rollmatch.core.conditions import AMPLITUDE_DEG, FREQUENCY_HZ, SPEED_KMH
from rollmatch.core.errors import InputError, Range
from rollmatch.core.registry import metric
from rollmatch.core.results import (
    DESIGN_KEYS,
    METRIC_KEYS,
    METRIC_SENSE,
    StudyResult,
    added_metric_keys,
    design_keys,
)
from rollmatch.studies.optimization import Constraints, evaluate_objectives, optimize

#: objective = metric × sense (f4 is maximised: its objective is −f4)
METRIC_SENSE_ARRAY = np.array([METRIC_SENSE[k] for k in METRIC_KEYS])

__all__ = ["load_study", "run_study", "standard_tests", "study_schema_markdown", "percent_change",
           "PAPER", "PAPER_TABLE4", "DESIGN_NAMES"]

#: The paper's Table 3 rows (rear spring of the original car 32 N/mm, paper-notes item 2) and
#: Table 4 (Solution 1 springs from Table 4's percentages, paper-notes item 3; f2 −25 %, item 4).
PAPER = {
    "baseline": ([43.0, 32.0, 29400.0, 12800.0], [0.48, 0.09, 0.06, 0.61, 0.20, 0.14]),
    "solution 1 (compromise)": (
        [64.5, 44.0, 26487.0, 9195.0],
        [0.43, 0.12, 0.05, 0.59, 0.18, 0.11],
    ),
    "solution 2 (x1.2)": ([51.6, 38.4, 35280.0, 15360.0], [0.45, 0.08, 0.08, 0.64, 0.22, 0.16]),
    "solution 3 (x0.8)": ([34.4, 25.6, 23520.0, 10240.0], [0.49, 0.10, 0.09, 0.69, 0.21, 0.13]),
}
PAPER_TABLE4 = [50.0, 37.5, -10.0, -28.0, -10.4, -25.0, -17.0, -3.3, -10.0, -21.4]
#: physical ranges of the study file's scalar keys (those of the manoeuvre)
STUDY_RANGES = {
    "speed_kmh": Range(1, 400, "forward speed [km/h]"),
    "frequency_hz": Range(0.001, 4, "metric frequency [Hz], inside the yaw-peak search band"),
    "amplitude_deg": Range(0, 720, "steering-wheel amplitude [deg]", open_low=True),
}
#: the designs that Table 3/4 compare, in order
DESIGN_NAMES = ("baseline", "compromise", "solution 2 (x1.2)", "solution 3 (x0.8)")
#: frequencies of the baseline FRF table and of the design FRF figure [Hz]
BASELINE_FRF_HZ = np.linspace(0.05, 4.0, 400)
DESIGN_FRF_HZ = np.linspace(0.02, 4.0, 400)
#: frequencies of the stepped-sine points on the design FRF figure [Hz]
STEPPED_FRF_HZ = np.array([0.2, 0.35, 0.5, 0.65, 0.8, 1.0, 1.3, 1.7, 2.2, 3.0])

_KEYS = {"band_hz", "weights", "bounds", "constraints", "speed_kmh", "frequency_hz",
         "amplitude_deg", "reference", "objectives", "procedures", "variables", "cases",
         "aggregate"}


#: the packaged studies: name -> file in rollmatch/presets
STUDIES = {"default": "study-default.toml", "paper": "study-paper.toml"}


def load_study(path) -> dict:
    """Read a study file into keyword arguments of :func:`run_study`.

    Parameters
    ----------
    path : str or Path
        The study TOML file (keys in the module docstring), or the name of a packaged study:
        ``"default"`` (the paper's objectives under engineering constraints: ride frequencies,
        flat ride, roll and understeer gradients) or ``"paper"`` (the paper's unconstrained
        formulation).

    Returns
    -------
    dict
        Keyword arguments of :func:`run_study`, with ``study`` naming the file.
    """
    from importlib import resources

    from rollmatch.core.io import read_toml

    name = str(path)
    if name in STUDIES and not Path(name).exists():
        p = Path(str(resources.files("rollmatch.presets") / STUDIES[name]))
    else:
        p = Path(path)
    data = read_toml(p, "--study")
    for k in data:
        if k not in _KEYS:
            raise InputError(f"{p.name}: {k}", data[k], f"unknown key (allowed: {sorted(_KEYS)})")
    out = {}
    n_extra = 0
    if "objectives" in data:
        obj = data["objectives"]
        if not (isinstance(obj, list) and all(isinstance(k, str) for k in obj)):
            raise InputError(f"{p.name}: objectives", obj,
                             "must be a list of metric keys (docs/interfaces.md)")
        for k in obj:
            metric(k, f"{p.name}: objectives: {k}")
            if k in METRIC_KEYS:
                raise InputError(f"{p.name}: objectives: {k}", k,
                                 "is one of the paper's six, an objective already")
        if len(set(obj)) != len(obj):
            raise InputError(f"{p.name}: objectives", obj, "names a metric twice")
        out["objectives"] = tuple(obj)
        n_extra = len(obj)
    if "procedures" in data:
        out["procedures"] = _load_procedures(data["procedures"], p.name)
    if "constraints" in data:
        c = data["constraints"]
        if not isinstance(c, dict):
            raise InputError(f"{p.name}: constraints", c, "must be a table")
        allowed = set(Constraints.__dataclass_fields__) - {"metrics"}
        fixed, limits = {}, []
        for k, v in c.items():
            if k in allowed:
                fixed[k] = tuple(v) if isinstance(v, list) else v
                continue
            try:
                metric(k, f"{p.name}: constraints.{k}")
            except InputError:
                raise InputError(f"{p.name}: constraints.{k}", v,
                                 f"unknown constraint or metric (constraints: {sorted(allowed)}; "
                                 "or a registered metric with {min = ..., max = ...})") from None
            if isinstance(v, dict) and set(v) <= {"min", "max"} and v:
                limits.append((k, v.get("min"), v.get("max")))
            elif isinstance(v, list) and len(v) == 2:
                limits.append((k, v[0], v[1]))
            else:
                raise InputError(f"{p.name}: constraints.{k}", v,
                                 "a metric's limit is {min = low}, {max = high}, both, or "
                                 "[low, high]")
        try:
            out["constraints"] = Constraints(**fixed, metrics=tuple(limits))
        except InputError as exc:
            raise InputError(f"{p.name}: {exc.field}", exc.value, exc.rule) from None
    if "bounds" in data:
        if not isinstance(data["bounds"], dict):
            raise InputError(f"{p.name}: bounds", data["bounds"], "must be a table")
        out["bounds"] = data["bounds"]
    if "cases" in data:
        from rollmatch.inputs.cases import read_cases

        out["cases"] = read_cases(data["cases"], f"{p.name}: cases")
        from rollmatch.inputs.cases import check_aggregate

        out["aggregate"] = check_aggregate(
            data.get("aggregate", "worst"), out["cases"],
            list(METRIC_KEYS) + list(out.get("objectives", ())), f"{p.name}: aggregate")
    elif "aggregate" in data:
        raise InputError(f"{p.name}: aggregate", data["aggregate"], "needs [[cases]] to "
                         "aggregate over")
    if "variables" in data:  # checked against the vehicle by run_study (design_space)
        if "bounds" in data:
            raise InputError(f"{p.name}: bounds", data["bounds"], "a study with [variables] "
                             "gives its bounds there (no [bounds])")
        if not isinstance(data["variables"], dict) or not data["variables"]:
            raise InputError(f"{p.name}: variables", data["variables"], "must be a table of "
                             "vehicle-file paths and their bounds")
        out["variables"] = {"table": data["variables"], "where": f"{p.name}: variables"}
    if "band_hz" in data:
        b = data["band_hz"]
        if not (isinstance(b, list) and len(b) == 2
                and all(isinstance(x, int | float) and not isinstance(x, bool) for x in b)
                and 0 < b[0] < b[1] <= 4):
            raise InputError(
                f"{p.name}: band_hz", b, "must be [low, high] with 0 < low < high <= 4"
            )
        out["band_hz"] = tuple(b)
    n_obj = 6 + n_extra
    if "weights" in data:
        w = data["weights"]
        if not (isinstance(w, list) and len(w) in (6, n_obj)
                and all(isinstance(x, int | float) and not isinstance(x, bool) and 0 <= x <= 1e6
                        for x in w) and sum(w) > 0):
            raise InputError(f"{p.name}: weights", w,
                             f"must be {n_obj} numbers in [0, 1e6] (f1..f6, then the "
                             "objectives'; 6: the others weigh 1), not all 0")
        out["weights"] = [float(x) for x in w]
    if "reference" in data:
        z = data["reference"]
        if not (isinstance(z, list) and len(z) == n_obj
                and all(isinstance(x, int | float) and not isinstance(x, bool) and np.isfinite(x)
                        for x in z)):
            raise InputError(f"{p.name}: reference", z,
                             f"must be {n_obj} metric values f1..f6 (f4 in Hz) and the "
                             "objectives', the compromise's aspiration levels (minmax)")
        out["reference"] = [float(x) for x in z]
    for k, rng in STUDY_RANGES.items():
        if k in data:
            v = data[k]
            if not isinstance(v, int | float) or isinstance(v, bool) or not rng.contains(v):
                raise InputError(f"{p.name}: {k}", v, rng.text)
            out[k] = float(v)
    out["study"] = name if name in STUDIES and not Path(name).exists() else str(p)
    return out


def _load_procedures(table, where):
    """``{procedure: {setting: value}}`` of a study file, each setting checked."""
    from rollmatch.core.registry import procedure

    if not isinstance(table, dict):
        raise InputError(f"{where}: procedures", table, "must be a table of tables")
    out = {}
    for name, settings in table.items():
        spec = procedure(name, f"{where}: procedures.{name}")
        if spec.run is None:
            raise InputError(f"{where}: procedures.{name}", name,
                             "the sine's settings are the study's speed_kmh, frequency_hz, "
                             "amplitude_deg")
        if not isinstance(settings, dict):
            raise InputError(f"{where}: procedures.{name}", settings, "must be a table")
        allowed = set(spec.settings) | ({"model"} if len(spec.models) > 1 else set())
        for k in settings:
            if k not in allowed:
                raise InputError(f"{where}: procedures.{name}.{k}", settings[k],
                                 f"unknown setting (allowed: {sorted(allowed)})")
        if spec.check is not None:
            try:
                spec.check(**settings)
            except InputError as exc:
                raise InputError(f"{where}: procedures.{name}.{exc.field}", exc.value,
                                 exc.rule) from None
        out[name] = dict(settings)
    return out


def study_schema_markdown() -> str:
    """The study file's scalar keys and constraint limits with their ranges (Markdown)."""
    from rollmatch.studies.optimization import _BAND_RANGES, _LIMIT_RANGES

    lines = ["| key | range | why |", "|---|---|---|"]
    for key, (low, high, why, open_low) in STUDY_RANGES.items():
        lines.append(f"| `{key}` | {'(' if open_low else '['}{low:g}, {high:g}] | {why} |")
    lines.append("| `band_hz` | 0 < low < high <= 4 | band objectives [Hz] |")
    lines.append("| `weights` | 6 numbers in [0, 1e6], not all 0 | compromise weights f1..f6 |")
    lines.append("| `reference` | 6 finite numbers | minmax aspiration levels f1..f6 (f4 in Hz) |")
    lines.append("| `[bounds]` | 0 < low < high, inside the key's range above | design bounds, "
                 "file units |")
    lines.append("| `[variables]` | `\"section.key\" = [low, high]`, `{min, max}` or "
                 "`{relative = [low, high]}`, inside the key's range | any numeric vehicle-file "
                 "keys as the design variables (`docs/optimization.md`); no `[bounds]` then |")
    lines.append("| `[[cases]]` | `name`, `speed_kmh`, `amplitude_deg`, `payload = [{mass_kg, "
                 "x_mm, z_mm, y_mm}]`, `tire_pressure_kpa`, `weight` | load cases "
                 "(`rollmatch.inputs.cases`) |")
    lines.append("| `aggregate` | `\"worst\"`, `\"mean\"`, `\"weighted\"`, or a table `{objective "
                 "key = rule, default = rule}` whose rules may also be a case's name | the "
                 "objectives over the cases (per objective with a table; a case's name: that "
                 "case's value alone) |")
    for key, (low, high) in _BAND_RANGES.items():
        lines.append(f"| `constraints.{key}` | {low:g} <= low < high <= {high:g} | band |")
    for key, (low, high) in _LIMIT_RANGES.items():
        lines.append(f"| `constraints.{key}` | [{low:g}, {high:g}] | limit [deg/g] |")
    return "\n".join(lines) + "\n"


#: a variable within this fraction of its range from a bound is "at the bound" [-]
AT_BOUND = 0.01
#: a constraint whose normalised value G is above −ACTIVE (G <= 0 feasible) is "active" [-]
ACTIVE = 0.01


def _weak_points(vehicle, res, idx, constraints, opts):
    """The compromise's variables at a bound and its active constraints (what the output must
    not hide)."""
    lo = np.asarray(res.settings["lower_bounds"])
    hi = np.asarray(res.settings["upper_bounds"])
    x = res.designs[idx]
    span = hi - lo
    at = {}
    for i, k in enumerate(design_keys(res.settings)):
        if x[i] <= lo[i] + AT_BOUND * span[i]:
            at[k] = "lower"
        elif x[i] >= hi[i] - AT_BOUND * span[i]:
            at[k] = "upper"
    _, G, _ = evaluate_objectives(vehicle, x[None], model=res.settings["model"],
                                  band_hz=res.settings["band_hz"], constraints=constraints,
                                  **opts)
    names = res.settings["constraints"]
    active = {n: float(g) for n, g in zip(names, G[0], strict=True)
              if n != "stable" and g > -ACTIVE}
    P = np.asarray(res.designs)  # the whole front against the bounds: a finding of its own
    pressed = {}
    for i, k in enumerate(design_keys(res.settings)):
        n_lo = int(np.sum(P[:, i] <= lo[i] + AT_BOUND * span[i]))
        n_hi = int(np.sum(P[:, i] >= hi[i] - AT_BOUND * span[i]))
        if n_lo or n_hi:
            pressed[k] = {"lower": n_lo, "upper": n_hi}
    return {"at_bounds": at, "active_constraints": active, "front_at_bounds": pressed,
            "front_size": len(P)}


def _sensitivity(F, method, weights, objectives=()):
    """How the pick moves: each method with the given weights, and the chosen method with each
    objective's weight doubled in turn."""
    from rollmatch.studies.decision import METHODS, select

    keys = (*METRIC_KEYS, *objectives)
    w = np.ones(len(keys)) if weights is None else np.asarray(weights, float)
    out = {"methods": {m: int(select(F, m, weights)) for m in METHODS}, "weights": {}}
    for k, key in enumerate(keys):
        wk = w.copy()
        wk[k] *= 2.0
        out["weights"][key] = int(select(F, method, wk))
    return out


def _paper_against_front(vehicle, res, constraints, opts):
    """The paper's Solution 1 and ±20 % designs in rollmatch's objective model: their
    objectives, feasibility, and whether a design of the front dominates each (none for a
    study with other variables than the paper's four)."""
    if "space" in opts:
        return {}
    base = vehicle.design()
    named = {"solution 1 (compromise)": np.asarray(PAPER["solution 1 (compromise)"][0]),
             "solution 2 (x1.2)": 1.2 * base, "solution 3 (x0.8)": 0.8 * base}
    X = np.stack(list(named.values()))
    F, G, M = evaluate_objectives(vehicle, X, model=res.settings["model"],
                                  band_hz=res.settings["band_hz"], constraints=constraints,
                                  **opts)
    P = np.asarray(res.objectives)
    out = {}
    for i, name in enumerate(named):
        dom = np.all(P <= F[i] + 1e-12, axis=1) & np.any(P < F[i] - 1e-12, axis=1)
        out[name] = {
            "design": dict(zip(DESIGN_KEYS, X[i].tolist(), strict=True)),
            "metrics": {k: float(v) for k, v in zip(METRIC_KEYS, M.as_array()[i], strict=True)},
            "feasible": bool(np.all(G[i] <= 0)),
            "dominated_by": int(dom.sum()),
        }
    return out


def percent_change(a, b):
    """100·(a/b − 1) [%], NaN/inf where b is 0 (no warning).

    Parameters
    ----------
    a, b : array_like
        Value and reference (same unit).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        return 100.0 * (np.asarray(a) / np.asarray(b) - 1.0)


def _tables(names, X, metrics_by_model: dict, keys=DESIGN_KEYS):
    """Table 3 (values) and Table 4 (percent vs baseline) rows, long format; ``keys`` the
    design columns of ``X``."""
    import pandas as pd

    rows = []
    for model, M in metrics_by_model.items():
        A = M.as_array()
        ratio = np.asarray(M.extra.get("yaw_peak_ratio", np.full(len(names), np.nan)), float)
        added = {k: np.asarray(M.extra[k], float) for k in added_metric_keys(M)}
        band = {k: np.broadcast_to(np.asarray(M.extra[k]), (len(names),)) for k in
                ("yaw_resonance_resolved", "yaw_resonance_low_hz", "yaw_resonance_high_hz")
                if k in M.extra}  # an estimated f4's resolvability (the swept sine's)
        for i, name in enumerate(names):
            rows.append({"table": 3, "source": f"rollmatch {model}", "design": name,
                         **dict(zip(keys, X[i], strict=True)),
                         **dict(zip(METRIC_KEYS, A[i], strict=True)),
                         "yaw_peak_ratio": float(np.atleast_1d(ratio)[i]),
                         **{k: float(v[i]) for k, v in added.items()},
                         **{k: v[i].item() for k, v in band.items()}})
        for i, name in enumerate(names[1:], start=1):  # percent: own columns, no float noise
            change = {**dict(zip(keys, percent_change(X[i], X[0]), strict=True)),
                      **dict(zip(METRIC_KEYS, percent_change(A[i], A[0]), strict=True)),
                      **{k: float(percent_change(v[i], v[0])) for k, v in added.items()}}
            rows.append({"table": 4, "source": f"rollmatch {model}", "design": name,
                         **{f"{k}{CHANGE_SUFFIX}": _clean(v) for k, v in change.items()}})
    if tuple(keys) != tuple(DESIGN_KEYS):  # other variables: not the paper's designs
        return pd.DataFrame(rows)
    for name, (x, f) in PAPER.items():
        rows.append({"table": 3, "source": "paper", "design": name,
                     **dict(zip(DESIGN_KEYS, x, strict=True)),
                     **dict(zip(METRIC_KEYS, f, strict=True))})
    rows.append({"table": 4, "source": "paper", "design": "solution 1 (compromise)",
                 **{f"{k}{CHANGE_SUFFIX}": v for k, v in
                    zip(list(DESIGN_KEYS) + list(METRIC_KEYS), PAPER_TABLE4, strict=True)}})
    return pd.DataFrame(rows)


#: the suffix of Table 4's columns in ``tables.csv``: percent change against the baseline
CHANGE_SUFFIX = "_change_pct"


def _clean(v) -> float:
    """A percent change without the float noise of its division (19.999999999999996 -> 20),
    to 12 significant digits."""
    v = float(v)
    return float(f"{v:.12g}") if np.isfinite(v) else v


def _baseline_summary(vehicle, opts, nonlinear_metrics):
    """Roll-stiffness chain, roll gradient and metrics per fidelity of the baseline."""
    from rollmatch.analysis import handling_metrics
    from rollmatch.physics.suspension import GRAVITY, roll_gradient, roll_stiffness

    k = roll_stiffness(vehicle)
    chain = {name: float(getattr(k, name)) for name in k._fields}
    chain["front_share"] = float(k.front_share)
    grad = roll_gradient(vehicle.sprung_mass, vehicle.sprung_cg_above_roll_axis, k.total)
    metrics = {m: handling_metrics(vehicle, model=m, **opts).to_dict()
               for m in ("linear", "quasi-linear")}
    metrics["nonlinear"] = None if nonlinear_metrics is None else nonlinear_metrics.to_dict()
    return {
        "vehicle": vehicle.name,
        "roll_stiffness_nm_per_rad": chain,
        "roll_gradient_deg_per_g": float(np.rad2deg(grad) * GRAVITY),
        "metrics": metrics,
        "paper_table3_baseline": dict(zip(METRIC_KEYS, PAPER["baseline"][1], strict=True)),
    }


def run_study(
    vehicle,
    *,
    pop=100,
    gen=200,
    seed=1,
    model="quasi-linear",
    algorithm="nsga2",
    method="minmax",
    weights=None,
    bounds=None,
    constraints=None,
    band_hz=None,
    speed_kmh=SPEED_KMH,
    frequency_hz=FREQUENCY_HZ,
    amplitude_deg=AMPLITUDE_DEG,
    full=True,
    checkpoint=None,
    resume=False,
    progress=None,
    stage=None,
    backend=None,
    study="custom",
    reference=None,
    objectives=(),
    procedures=None,
    variables=None,
    cases=None,
    aggregate="worst",
) -> StudyResult:
    """The whole study of the paper on ``vehicle`` (computation only; nothing is written but
    the optimiser's checkpoint).

    Parameters
    ----------
    vehicle : Vehicle
        The baseline vehicle; its four stiffnesses are the baseline design.
    pop : int
        Population size [-].
    gen : int
        Generations [-].
    seed : int
        Random seed [-] (same seed, same result).
    model : {"quasi-linear", "linear", "nonlinear"}
        Objective model.
    algorithm : {"nsga2", "nsga3"}
        pymoo algorithm.
    method : {"minmax", "topsis", "knee"}
        Compromise selection (:mod:`rollmatch.studies.decision`).
    weights : sequence of float, optional
        Objective weights of the selection (f1..f6) [-].
    bounds : dict, optional
        ``{design key: [low, high]}`` in file units (N/mm, N·m/rad); default 0.5×–2×.
    constraints : Constraints, optional
        Design constraints (:class:`rollmatch.Constraints`).
    band_hz : tuple of float, optional
        Band objectives (low, high) [Hz]; the baseline is evaluated the same way.
    speed_kmh, frequency_hz, amplitude_deg : float
        Manoeuvre: speed [km/h], metric frequency [Hz], steering-wheel amplitude [deg].
    full : bool
        True: the whole study (``rollmatch run``); False: optimisation and compromise only
        (``rollmatch optimize``).
    checkpoint : str or Path, optional
        Optimiser checkpoint file (written atomically during the run).
    resume : bool
        Continue from ``checkpoint`` if it exists.
    progress : callable, optional
        ``progress(generation, n_gen, hypervolume)`` after every generation.
    stage : callable, optional
        ``stage(message)`` at the start of each step after the optimiser.
    backend : Backend, optional
        Where generations and re-simulations are evaluated (local or Dask).
    reference : sequence of float, optional
        Reference point of the ``minmax`` compromise: aspiration levels of f1..f6 in metric
        units (f4 in Hz) [1/s, deg/deg, deg/deg, Hz, s, s].
    study : str
        Name of the study these options came from (``"default"``, ``"paper"`` or a file), for
        the outputs.
    objectives : sequence of str
        More objectives beside the six: registered metrics of the standard tests
        (:func:`rollmatch.optimize`).
    procedures : dict, optional
        Settings of the standard tests, ``{procedure: {setting: value}}``; also those of the
        report's standard-tests section.
    variables : DesignSpace, optional
        Any vehicle-file keys as the design variables (a study file's ``[variables]``,
        :func:`rollmatch.inputs.design_space.design_space`); default the paper's four.
        ``full=False`` only for now.
    cases : sequence of Case, optional
        Load cases (a study file's ``[[cases]]``, :func:`rollmatch.optimize`); ``full=False``
        only for now.
    aggregate : str or dict
        How the objectives combine over the cases: ``"worst"``, ``"mean"``, ``"weighted"``, or
        per objective ``{key: rule, "default": rule}``, a rule also a case's name
        (:func:`rollmatch.inputs.cases.check_aggregate`).

    Returns
    -------
    StudyResult
    """
    from rollmatch.studies.decision import METHODS, select

    t0 = time.perf_counter()
    say = stage or (lambda msg: None)
    opts = dict(speed_kmh=speed_kmh, frequency_hz=frequency_hz, amplitude_deg=amplitude_deg)
    if isinstance(variables, dict):  # a study file's [variables] (load_study)
        from rollmatch.inputs.design_space import design_space

        variables = design_space(vehicle, variables["table"], variables["where"])
    general = variables is not None and not variables.is_paper
    if general and full and not np.all(np.isfinite(variables.baseline)):
        j = int(np.flatnonzero(~np.isfinite(variables.baseline))[0])
        raise InputError(f"variables: {variables.keys[j]}", "a catalogue without the file's "
                         "part", "rollmatch run compares the compromise with the file's "
                         "design: add the file's part to the catalogue (or run rollmatch "
                         "optimize)")
    res = optimize(vehicle, pop=pop, gen=gen, seed=seed, model=model, algorithm=algorithm,
                   bounds=bounds, constraints=constraints, band_hz=band_hz, checkpoint=checkpoint,
                   resume=resume, progress=progress, backend=backend, objectives=objectives,
                   procedures=procedures, variables=variables, cases=cases,
                   aggregate=aggregate, **opts)
    baseline_x = vehicle.design()
    if general:  # every later evaluation of a design through the same space
        from rollmatch.studies.optimization import with_part_stress

        opts["space"] = variables
        baseline_x = variables.baseline
        constraints = with_part_stress(vehicle, constraints or Constraints(), variables)
    if cases:  # and in the same cases
        opts.update(cases=tuple(cases), aggregate=aggregate)
    timings = {"optimize_s": res.seconds}
    if len(res.designs) == 0:
        from rollmatch.studies.optimization import violations

        bad = violations(vehicle, constraints or Constraints(), model=model, band_hz=band_hz,
                         objectives=objectives, procedures=procedures,
                         **{k: v for k, v in opts.items()
                            if k not in ("space", "cases", "aggregate")})
        said = "; ".join(f"{n}: {q} {val if isinstance(val, str) else f'{val:.4g}'} (must be "
                         f"{lim})" for n, q, val, lim in bad) or "none at the baseline"
        raise InputError("constraints", res.settings["constraints"],
                         f"no feasible design found in {res.n_evaluations} evaluations; the "
                         f"baseline design violates: {said}")
    say("choosing the compromise")
    objectives = tuple(objectives or ())
    if objectives or procedures:  # the extra objectives: evaluated wherever the six are
        opts = dict(opts, objectives=objectives, procedures=procedures or {})
    sense = np.concatenate([METRIC_SENSE_ARRAY, [metric(k).sense for k in objectives]])
    if weights is not None and len(weights) == 6 and objectives:
        weights = list(weights) + [1.0] * len(objectives)
    z = None if reference is None else np.asarray(reference, float) * sense
    idx = int(select(res.objectives, method, weights, z))
    selection = {
        "method": method,
        "weights": weights,
        "reference": None if reference is None else list(map(float, reference)),
        "index": idx,
        "alternatives": {m: int(select(res.objectives, m, weights)) for m in METHODS},
        **_weak_points(vehicle, res, idx, constraints, opts),
        "sensitivity": _sensitivity(res.objectives, method, weights, objectives),
        "paper_designs": _paper_against_front(vehicle, res, constraints, opts),
    }
    # the baseline evaluated exactly as the objectives (model, frequency, band)
    base_opts = opts
    if not np.all(np.isfinite(baseline_x)):  # the file's part is in no catalogue: as the file is
        base_opts = {k: v for k, v in opts.items() if k != "space"}
        baseline_x = vehicle.design()
    _, _, base_m = evaluate_objectives(vehicle, baseline_x[None], model=model,
                                       band_hz=res.settings["band_hz"], constraints=constraints,
                                       **base_opts)
    if not full:
        timings["total_s"] = time.perf_counter() - t0
        return StudyResult(vehicle=vehicle, command="optimize", optimization=res,
                           selection=selection, baseline_metrics=base_m[0], timings=timings,
                           study=study)
    base = vehicle.design()
    if general:  # the compromise beside the baseline (the ±20 % rows are the paper's four's)
        X = np.stack([baseline_x, res.designs[idx]])
    else:
        X = np.stack([base, res.designs[idx], 1.2 * base, 0.8 * base])
    names = DESIGN_NAMES[: len(X)]
    man = dict(speed_kmh=speed_kmh, frequency_hz=frequency_hz, amplitude_deg=amplitude_deg)
    band = res.settings["band_hz"]
    if not (general or cases):  # the paper's study: the four rows of the one car state
        v = _verify(vehicle, X, vehicle, man, model, band, backend, procedures, say, timings)
        case_results = {}
    else:  # every case's car (payload, tyre pressure) with the designs' values, batched
        from rollmatch.inputs.cases import apply_case

        runs = list(cases) if cases else [None]
        case_results, first = {}, None
        for j, case in enumerate(runs):
            def in_case(v, case=case):  # the case after the design's values (a payload
                return v if case is None else apply_case(v, case)  # adds to a varied mass)

            batch = in_case(variables.apply(vehicle, X) if general else vehicle.with_designs(X))
            m = dict(man)
            if case is not None:
                m["speed_kmh"] = speed_kmh if case.speed_kmh is None else case.speed_kmh
                m["amplitude_deg"] = (amplitude_deg if case.amplitude_deg is None
                                      else case.amplitude_deg)
                say(f"case {j + 1} of {len(runs)}: {case.name}")
            # the tables, FRFs and standard tests: the first case's; the others: the
            # objective model and the nonlinear sweep
            base_car = in_case(variables.apply(vehicle, baseline_x) if general else vehicle)
            v = _verify(batch, None, base_car, m, model, band, backend, procedures, say,
                        timings, light=j > 0)
            if case is not None:
                case_results[case.name] = dict(v["by_model"])
            first = first or v
        v = first
    timings["total_s"] = time.perf_counter() - t0
    keys = variables.keys if general else DESIGN_KEYS
    return StudyResult(
        vehicle=vehicle, command="run", optimization=res, selection=selection,
        baseline_metrics=base_m[0], design_names=names, designs=X, metrics=v["by_model"],
        tables=_tables(names, X, v["by_model"], keys), design_frf=v["design_frf"],
        baseline_frf=v["baseline_frf"], baseline=v["summary"], timings=timings, study=study,
        stepped_frf=v["stepped_frf"], standard_tests=v["tests"], case_metrics=case_results,
    )


def _verify(batch, X, base_car, man, model, band, backend, procedures, say, timings,
            light=False):
    """The compared designs re-evaluated: the objective model, the nonlinear swept sine and
    stepped sine, their FRFs, the baseline's summary and the standard tests. ``batch`` the
    vehicle with design rows ``X`` (N, 4), or a batch of N vehicles (``X`` None);
    ``base_car`` the baseline's vehicle; ``man`` speed, frequency and amplitude. With
    ``light``, the objective model and the nonlinear sweep only."""
    from rollmatch.analysis import frequency_response, handling_metrics, stepped_sine

    speed_kmh, amplitude_deg, frequency_hz = (man["speed_kmh"], man["amplitude_deg"],
                                              man["frequency_hz"])
    t1 = time.perf_counter()
    say("re-simulating the designs (nonlinear swept sine)")
    if band is None:
        by_model = {model: handling_metrics(batch, X, model=model, **man)}
    else:  # like with like: every row of the tables averaged over the same band
        from rollmatch.studies.optimization import _band_metrics

        by_model = {model: _band_metrics(batch, X, model, speed_kmh, band, amplitude_deg,
                                         frequency_hz)}
    if model != "nonlinear":
        from rollmatch.manoeuvres.sweep import sine_sweep

        if band is None:
            by_model["nonlinear"] = sine_sweep(batch, X, backend=backend, coherence=False,
                                               metrics_only=True, **man).metrics
        else:
            by_model["nonlinear"] = _band_metrics(batch, X, "nonlinear", speed_kmh, band,
                                                  amplitude_deg, frequency_hz)
    timings["reevaluate_s"] = timings.get("reevaluate_s", 0.0) + time.perf_counter() - t1
    if light:
        return {"by_model": by_model}
    t1 = time.perf_counter()
    if band is None:  # a band study has no band-averaged stepped sine: its rows are left out
        say("re-simulating the designs (nonlinear stepped sine, ISO 7401)")
        by_model["nonlinear-stepped"] = handling_metrics(batch, X, model="nonlinear",
                                                         method="stepped", **man)
    stepped_frf = stepped_sine(batch, STEPPED_FRF_HZ, X, speed_kmh=speed_kmh,
                               amplitude_deg=amplitude_deg)
    timings["stepped_s"] = time.perf_counter() - t1
    say("frequency responses and tables")
    fr_model = "quasi-linear" if model == "nonlinear" else model
    design_frf = frequency_response(batch, DESIGN_FRF_HZ, designs=X, model=fr_model, **man)
    baseline_frf = {m: frequency_response(base_car, BASELINE_FRF_HZ, model=m, **man)
                    for m in ("linear", "quasi-linear")}
    summary = _baseline_summary(base_car, man, by_model["nonlinear"][0])
    t1 = time.perf_counter()
    say("standard tests of the baseline and the compromise")
    tests = (standard_tests(batch, X[:2], procedures) if X is not None
             else standard_tests(batch.take([0, 1]), None, procedures))
    timings["standard_tests_s"] = time.perf_counter() - t1
    return {"by_model": by_model, "stepped_frf": stepped_frf, "design_frf": design_frf,
            "baseline_frf": baseline_frf, "summary": summary, "tests": tests}


def standard_tests(vehicle, designs, procedures=None) -> dict:
    """Every registered standard test (not the sine) of ``designs``, with the settings of
    ``procedures``: ``{procedure: TestResult}`` (a design the test cannot run has NaN values
    and a note).

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle.
    designs : ndarray (D, 4) or None
        Design rows (file units); None: the designs of a batch of vehicles (``vehicle``).
    procedures : dict, optional
        ``{procedure: {setting: value}}``.
    """
    from rollmatch.core.registry import procedure, procedure_names

    out = {}
    for name in procedure_names():
        spec = procedure(name)
        if spec.run is None or not spec.standard:
            continue
        out[name] = spec.run(vehicle, None if designs is None else np.asarray(designs, float),
                             strict=False, **dict((procedures or {}).get(name, {})))
    return out
