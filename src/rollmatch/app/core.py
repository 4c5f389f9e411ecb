"""What the decision page shows, as plain functions of plain data (no web framework here).

The page (:mod:`rollmatch.app.page`) only wires these to its widgets, so every number it shows
is computed, and tested, here: the study it explores (:func:`load_study_dir`,
:func:`quick_study`), the checks of typed stiffnesses (:func:`parse_design`), a design's metrics
beside the baseline's with the vehicle-level checks (:func:`evaluate_design`), its FRF curves
(:func:`frf_curves`), brushing of the parallel coordinates (:func:`update_ranges`,
:func:`filter_designs`), the nonlinear verification (:func:`verify_design`) and the exports
(:func:`design_toml`, :func:`design_json`).

Every function takes the study as ``data`` (an :class:`AppData`) and a design as the row of
front spring [N/mm], rear spring [N/mm], front bar [N·m/rad], rear bar [N·m/rad] (file units,
:data:`rollmatch.DESIGN_KEYS`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rollmatch.core.conditions import AMPLITUDE_DEG, FREQUENCY_HZ, SPEED_KMH
from rollmatch.core.errors import InputError
from rollmatch.core.results import (
    DESIGN_KEYS,
    DESIGN_LABELS,
    DESIGN_UNITS,
    METRIC_KEYS,
    METRIC_LABELS,
    METRIC_UNITS,
    OUTPUTS,
    FrequencyResponse,
)

__all__ = [
    "DESIGN_LABELS",
    "METRIC_LABELS",
    "CHECKS",
    "FRF_HZ",
    "VERIFY_HZ",
    "AppData",
    "load_study_dir",
    "quick_study",
    "parse_design",
    "evaluate_design",
    "frf_curves",
    "update_ranges",
    "filter_designs",
    "verify_design",
    "warm_up",
    "design_toml",
    "design_json",
]

#: the vehicle-level checks of a design: keys of :func:`rollmatch.studies.characteristics.
#: vehicle_characteristics`, each against its typical range (the default study's limits where
#: it has them: :func:`~rollmatch.studies.characteristics.typical_ranges`)
CHECKS = ("ride_frequency_front_hz", "ride_frequency_rear_hz", "ride_frequency_ratio",
          "understeer_gradient_deg_per_g", "understeer_gradient_linear_deg_per_g",
          "roll_gradient_deg_per_g", "front_roll_share")
#: the kernels a live update runs from one design on (:func:`_live_metrics`)
LIVE_KERNELS = ("quasilinear.metric_point", "metrics.metrics")
#: frequencies of the live FRF curves [Hz]
FRF_HZ = np.linspace(0.05, 4.0, 120)
#: frequencies of the stepped-sine points of Verify [Hz]
VERIFY_HZ = np.array([0.2, 0.35, 0.5, 0.65, 0.8, 1.0, 1.3, 1.7, 2.2])


@dataclass(frozen=True)
class AppData:
    """The study the page explores (read-only, shared by all browser tabs).

    Attributes
    ----------
    vehicle : Vehicle
        The baseline vehicle.
    source : str
        Where the study came from (a folder, or ``"quick study"``).
    model : str
        Fidelity of the live metrics and FRFs (the study's objective model; quasi-linear for
        a nonlinear study, which would not be live).
    speed_kmh, frequency_hz, amplitude_deg : float
        Manoeuvre [km/h], metric frequency [Hz], steering-wheel amplitude [deg].
    pareto : pandas.DataFrame
        The front: the four design keys then the six metric keys (file units).
    lower, upper : ndarray (4,)
        Bounds of the design variables (file units).
    marked : dict
        ``{name: design (4,)}``: baseline, compromise, the paper's designs.
    marked_metrics : pandas.DataFrame
        The marked designs' design keys and metrics in the live model, one row per name.
    method : str
        The compromise's selection method.
    at_bounds : dict
        The compromise's variables at a bound (from ``selected.json``).
    notes : tuple of str
        What the user should know about this study (e.g. the live model differs).
    """

    vehicle: object
    source: str
    model: str
    speed_kmh: float
    frequency_hz: float
    amplitude_deg: float
    pareto: object
    lower: np.ndarray
    upper: np.ndarray
    marked: dict
    marked_metrics: object
    method: str = "minmax"
    at_bounds: dict = field(default_factory=dict)
    notes: tuple = ()

    @property
    def baseline(self) -> np.ndarray:
        """The baseline design (file units)."""
        return self.marked["baseline"]

    @property
    def compromise(self) -> np.ndarray | None:
        """The compromise design (file units), or None."""
        return self.marked.get("compromise")

    def options(self) -> dict:
        """Keyword arguments of the live model calls."""
        return {"model": self.model, "speed_kmh": self.speed_kmh,
                "frequency_hz": self.frequency_hz, "amplitude_deg": self.amplitude_deg}


def _paper_designs() -> dict:
    from rollmatch.studies.study import PAPER

    short = {"solution 1 (compromise)": "paper solution 1", "solution 2 (x1.2)": "paper x1.2",
             "solution 3 (x0.8)": "paper x0.8"}
    return {short.get(name, name): np.asarray(x, float) for name, (x, _) in PAPER.items()
            if name != "baseline"}


def _assemble(vehicle, source, model, speed_kmh, frequency_hz, amplitude_deg, pareto, lower,
              upper, compromise, method, at_bounds, notes):
    import pandas as pd

    from rollmatch.analysis import handling_metrics

    live = model if model in ("linear", "quasi-linear") else "quasi-linear"
    if live != model:
        notes = notes + (f"The study's objective model is {model}; the page recomputes in the "
                         "quasi-linear model (the nonlinear one is under Verify).",)
    marked = {"baseline": np.asarray(vehicle.design(), float)}
    if compromise is not None:
        marked["compromise"] = np.asarray(compromise, float)
    marked.update(_paper_designs())
    X = np.stack(list(marked.values()))
    m = handling_metrics(vehicle, X, model=live, speed_kmh=speed_kmh, frequency_hz=frequency_hz,
                         amplitude_deg=amplitude_deg).to_frame()
    mm = pd.concat([pd.DataFrame(X, columns=list(DESIGN_KEYS)), m[list(METRIC_KEYS)]], axis=1)
    mm.insert(0, "name", list(marked))
    return AppData(vehicle=vehicle, source=source, model=live, speed_kmh=float(speed_kmh),
                   frequency_hz=float(frequency_hz), amplitude_deg=float(amplitude_deg),
                   pareto=pareto, lower=np.asarray(lower, float), upper=np.asarray(upper, float),
                   marked=marked, marked_metrics=mm, method=method, at_bounds=at_bounds,
                   notes=tuple(notes))


def load_study_dir(folder, vehicle=None) -> AppData:
    """Read the output folder of ``rollmatch run`` / ``optimize``.

    Parameters
    ----------
    folder : str or Path
        The folder with ``pareto.csv``, ``selected.json`` and ``run.json``.
    vehicle : Vehicle, optional
        The baseline vehicle; default the one named in ``run.json``.

    Returns
    -------
    AppData
    """
    import pandas as pd

    from rollmatch.inputs.vehicle import load_vehicle

    d = Path(folder)
    if not d.is_dir():
        raise InputError("--study-dir", str(folder), "is not a folder (give the --out of rollmatch run)")
    missing = [f for f in ("pareto.csv", "selected.json", "run.json") if not (d / f).is_file()]
    if missing:
        raise InputError("--study-dir", str(folder),
                         f"has no {', '.join(missing)} (write it with rollmatch run or optimize)")
    try:
        run = json.loads((d / "run.json").read_text(encoding="utf-8"))
        sel = json.loads((d / "selected.json").read_text(encoding="utf-8"))
        pareto = pd.read_csv(d / "pareto.csv")
        s = run["settings"]
        lower, upper = s["lower_bounds"], s["upper_bounds"]
        compromise = [sel["design"][k] for k in DESIGN_KEYS]
    except (ValueError, KeyError, TypeError) as exc:
        raise InputError("--study-dir", str(folder), f"has an unreadable study file ({exc})") from None
    cols = list(DESIGN_KEYS) + list(METRIC_KEYS)
    if list(pareto.columns[: len(cols)]) != cols:
        raise InputError(f"{d / 'pareto.csv'}", list(pareto.columns),
                         f"must have the columns {cols}")
    if vehicle is None:
        spec = run.get("vehicle", {})
        for cand in (spec.get("path"), spec.get("source"), spec.get("name")):
            if not cand:
                continue
            try:
                vehicle = load_vehicle(cand)
                break
            except InputError:
                continue
        if vehicle is None:
            raise InputError("VEHICLE", spec, "the study's vehicle was not found: give it as VEHICLE")
    return _assemble(vehicle, str(d), s.get("model", "quasi-linear"),
                     s.get("speed_kmh", SPEED_KMH), s.get("frequency_hz", FREQUENCY_HZ),
                     s.get("amplitude_deg", AMPLITUDE_DEG),
                     pareto[cols].reset_index(drop=True), lower, upper, compromise,
                     sel.get("method", "minmax"), sel.get("at_bounds", {}), ())


def quick_study(vehicle, pop=40, gen=25, seed=1, progress=None) -> AppData:
    """A small optimisation of ``vehicle`` (the default study, fewer evaluations) to explore.

    Parameters
    ----------
    vehicle : Vehicle
        The baseline vehicle.
    pop : int
        Population size [-].
    gen : int
        Generations [-].
    seed : int
        Random seed [-].
    progress : callable, optional
        ``progress(generation, n_generations, hypervolume)``.
    """
    import pandas as pd

    from rollmatch.studies.study import run_study

    res = run_study(vehicle, pop=pop, gen=gen, seed=seed, full=False, progress=progress)
    opt = res.optimization
    pareto = pd.concat([pd.DataFrame(opt.designs, columns=list(DESIGN_KEYS)),
                        opt.metrics.to_frame()[list(METRIC_KEYS)]], axis=1)
    s = opt.settings
    return _assemble(vehicle, f"quick study (pop {pop}, gen {gen}, seed {seed})", s["model"],
                     s["speed_kmh"], s["frequency_hz"], s["amplitude_deg"], pareto,
                     s["lower_bounds"], s["upper_bounds"], res.compromise,
                     res.selection["method"], res.selection.get("at_bounds", {}),
                     ("A quick study: run `rollmatch run` and pass --study-dir for the full one.",))


def parse_design(values, lower=None, upper=None):
    """Check the four typed stiffnesses.

    Parameters
    ----------
    values : sequence of 4
        What the four inputs hold (numbers or text), in :data:`DESIGN_KEYS` order (file units).
    lower, upper : array_like (4,), optional
        Allowed range of each [N/mm, N/mm, N·m/rad, N·m/rad]; default: positive and finite.

    Returns
    -------
    design : ndarray (4,) or None
        The design when every value is valid.
    errors : dict
        ``{design key: message}`` for each invalid value (empty when valid).
    """
    errors, out = {}, []
    for j, (key, raw) in enumerate(zip(DESIGN_KEYS, values, strict=True)):
        unit = DESIGN_UNITS[key]
        if raw is None or (isinstance(raw, str) and not raw.strip()):
            errors[key] = f"enter a number [{unit}]"
            continue
        try:
            x = float(raw)
        except (TypeError, ValueError):
            errors[key] = f"'{raw}' is not a number [{unit}]"
            continue
        if not np.isfinite(x):
            errors[key] = f"{raw!s:.20} {unit}: must be a finite number"
            continue
        if x <= 0:
            errors[key] = f"{x:g} {unit}: must be positive"
            continue
        if lower is not None and not (lower[j] <= x <= upper[j]):
            errors[key] = f"{x:g} {unit}: allowed {lower[j]:g} to {upper[j]:g}"
            continue
        out.append(x)
    return (np.array(out) if not errors else None), errors


def _checks(data, x, metrics) -> list[dict]:
    """The :data:`CHECKS` rows of design ``x`` (its quasi-linear ``metrics`` if the page runs
    that model, else None)."""
    from rollmatch.studies.characteristics import (
        CHARACTERISTICS,
        typical_ranges,
        vehicle_characteristics,
    )

    opts = {k: v for k, v in data.options().items() if k != "model"}
    c = vehicle_characteristics(data.vehicle, x[None], metrics=metrics, **opts).to_dict(0)
    ranges = typical_ranges()
    out = []
    for key in CHECKS:
        label, unit, model = CHARACTERISTICS[key]
        lo, hi, src = ranges[key]
        v = c[key] if np.isfinite(c[key]) else None
        ok = v is not None and (lo is None or lo <= v) and (hi is None or v <= hi)
        out.append({"key": key, "label": label, "unit": unit, "value": v, "low": lo, "high": hi,
                    "ok": ok, "source": f"{src}; from the {model}"})
    return out


#: {id(AppData): (the data, its baseline's metrics)}: the baseline is evaluated once per page
_BASELINES: dict = {}


def _live_metrics(data: AppData, x):
    """One design's metrics in the page's live model, on the compiled path from one design on
    (:func:`rollmatch._kernels.policy.compiled_from`, this thread only): about 3 ms where the
    numpy path takes some 30 ms and 64 copies of the row on the kernels 10 ms (the same values
    to 1e-12); a page under load spends its time here."""
    from rollmatch._kernels.policy import compiled_from
    from rollmatch.analysis import handling_metrics

    with compiled_from(1, LIVE_KERNELS):
        return handling_metrics(data.vehicle, np.asarray(x, float).reshape(1, 4),
                                **data.options())


def _baseline_metrics(data: AppData) -> dict:
    """The baseline's metrics in the page's live model (computed once per study)."""

    hit = _BASELINES.get(id(data))
    if hit is None or hit[0] is not data:
        m = _live_metrics(data, data.baseline)
        hit = _BASELINES[id(data)] = (data, m.to_dict(0))
        while len(_BASELINES) > 8:  # a few studies at most (tests build several)
            _BASELINES.pop(next(iter(_BASELINES)))
    return dict(hit[1])


def evaluate_design(data: AppData, design) -> dict:
    """A design's metrics beside the baseline's, in the page's live model.

    Parameters
    ----------
    data : AppData
        The study the page explores.
    design : array_like (4,)
        A design row [file units].

    Returns
    -------
    dict
        ``metrics`` and ``baseline`` (``{key: value}``: six metrics, ``status`` and the
        companions), ``change_pct`` (``{metric: % vs baseline}``), ``checks`` (one dict per
        :data:`CHECKS` row, with ``value`` and ``ok``), ``roll_stiffness`` (front, rear, total
        [N·m/rad], front share [-]) and ``stable``.
    """
    from rollmatch.physics.suspension import roll_stiffness

    x = np.asarray(design, float).reshape(4)
    m = _live_metrics(data, x)
    d, b = m.to_dict(0), _baseline_metrics(data)
    change = {}
    for k in METRIC_KEYS:
        change[k] = (None if d[k] is None or b[k] is None or b[k] == 0
                     else 100.0 * (d[k] - b[k]) / abs(b[k]))
    veh = data.vehicle.with_designs(x)
    k = roll_stiffness(veh)
    return {
        "metrics": d,
        "baseline": b,
        "change_pct": change,
        "checks": _checks(data, x, m[:1] if data.model == "quasi-linear" else None),
        "roll_stiffness": {"front_nm_per_rad": float(k.front), "rear_nm_per_rad": float(k.rear),
                           "total_nm_per_rad": float(k.total),
                           "front_share": float(k.front_share)},
        "stable": d["status"] != "unstable",
    }


def _curves(fr, frequency_hz) -> dict:
    """{output: {"gain": (N, F), "delay_s": (N, F)}} per steering-wheel degree."""
    out = {}
    f = np.asarray(frequency_hz, float)
    for key in OUTPUTS:
        h = np.atleast_2d(getattr(fr, key))
        scale = np.pi / 180 if key == "lateral_acceleration" else 1.0
        phase = np.unwrap(np.angle(h), axis=-1)
        # the delay is the lag against the low-frequency phase (0, or 180° for a sign change)
        ref = np.pi * np.round(phase[..., :1] / np.pi)
        out[key] = {"gain": np.abs(h) * scale, "delay_s": -(phase - ref) / (2 * np.pi * f)}
    return out


def frf_curves(data: AppData, designs) -> dict:
    """Gain and delay of r, φ, β, a_y per steering-wheel degree, in the live model.

    Parameters
    ----------
    data : AppData
        The study (its vehicle and live model).
    designs : array_like (N, 4)
        Design rows [file units].

    Returns
    -------
    dict
        ``{"frequency_hz": (F,), output: {"gain": (N, F), "delay_s": (N, F)}}``; gains in
        (deg/s)/deg, deg/deg, deg/deg, (m/s²)/deg, delays [s].
    """
    from rollmatch.analysis import frequency_response

    X = np.asarray(designs, float).reshape(-1, 4)
    fr = frequency_response(data.vehicle, FRF_HZ, X, **data.options())
    return {"frequency_hz": FRF_HZ, **_curves(fr, FRF_HZ)}


def update_ranges(ranges: dict, restyle, dimensions) -> dict:
    """Apply a parallel-coordinates brush event to the brushed ranges.

    Parameters
    ----------
    ranges : dict
        ``{column: [[low, high], ...]}`` brushed so far.
    restyle : list or None
        Plotly's ``restyleData`` event, ``[{"dimensions[i].constraintrange": r}, [trace]]``.
    dimensions : sequence of str
        The column of each axis.

    Returns
    -------
    dict
        The new ranges (a copy).
    """
    out = {k: [list(r) for r in v] for k, v in (ranges or {}).items()}
    if not restyle:
        return out
    for key, val in restyle[0].items():
        if not key.startswith("dimensions[") or "constraintrange" not in key:
            continue
        i = int(key[len("dimensions["): key.index("]")])
        if not 0 <= i < len(dimensions):
            continue
        col = dimensions[i]
        val = val[0] if isinstance(val, list) and len(val) == 1 and isinstance(val[0], list) \
            and val[0] and isinstance(val[0][0], list) else val
        if val is None or val == [] or val == [None]:
            out.pop(col, None)
            continue
        rs = val if isinstance(val[0], list) else [val]
        out[col] = [sorted(float(x) for x in r) for r in rs]
    return out


def filter_designs(frame, ranges: dict):
    """Rows of ``frame`` inside every brushed range (a row passes an axis if it lies in any
    of that axis's ranges).

    Parameters
    ----------
    frame : pandas.DataFrame
        The designs.
    ranges : dict
        ``{column: [[low, high], ...]}``.
    """
    keep = np.ones(len(frame), dtype=bool)
    for col, rs in (ranges or {}).items():
        if col not in frame:
            continue
        x = frame[col].to_numpy(float)
        inside = np.zeros(len(frame), dtype=bool)
        for lo, hi in rs:
            inside |= (x >= lo) & (x <= hi)
        keep &= inside
    return frame[keep]


def verify_design(data: AppData, design, progress=None) -> dict:
    """The design in the nonlinear model: the paper's swept sine and the stepped sine.

    Parameters
    ----------
    data : AppData
        The study (its vehicle, speed and amplitude).
    design : array_like (4,)
        The design to verify [file units].
    progress : callable, optional
        ``progress(fraction, message)``, fraction 0–1.

    Returns
    -------
    dict
        ``sweep`` and ``stepped``: the six metrics (``{key: value}``); ``stepped_frf`` and
        ``sweep_frf``: curves as :func:`frf_curves` (stepped at :data:`VERIFY_HZ`, the sweep
        estimate at its own frequencies in 0.1–3 Hz).
    """
    from rollmatch.analysis import handling_metrics, stepped_sine
    from rollmatch.manoeuvres.sweep import sine_sweep

    X = np.asarray(design, float).reshape(1, 4)
    opts = {"speed_kmh": data.speed_kmh, "amplitude_deg": data.amplitude_deg}
    say = progress or (lambda f, msg: None)
    say(0.02, "nonlinear swept sine")
    sw = sine_sweep(data.vehicle, X, frequency_hz=data.frequency_hz, **opts)
    say(0.25, "stepped sine: metrics")
    st = handling_metrics(data.vehicle, X, model="nonlinear", method="stepped",
                          frequency_hz=data.frequency_hz, **opts)
    say(0.7, "stepped sine: FRF points")
    fr = stepped_sine(data.vehicle, VERIFY_HZ, X, **opts)
    est = sw.frf
    band = (est.frequency_hz >= 0.1) & (est.frequency_hz <= 3.0)
    sel = FrequencyResponse(est.frequency_hz[band],
                            *(np.atleast_2d(getattr(est, k))[..., band] for k in OUTPUTS))
    say(1.0, "done")
    return {
        "sweep": sw.metrics.to_dict(0),
        "stepped": st.to_dict(0),
        "stepped_frf": {"frequency_hz": VERIFY_HZ, **_curves(fr, VERIFY_HZ)},
        "sweep_frf": {"frequency_hz": est.frequency_hz[band],
                      **_curves(sel, est.frequency_hz[band])},
    }


def warm_up(data: AppData) -> None:
    """Every kernel a session calls, loaded once before the page serves (from numba's disk
    cache; compiled on the first use after an install): the baseline's update, its FRF and
    its verification. Without it the first verification of a fresh server loads them (about
    a second from the cache) while every session's update waits for the kernels' lock
    (measured: a p95 of 6.9 s over 20 sessions against 1.1 s once loaded).

    Parameters
    ----------
    data : AppData
        The study the page explores.
    """
    evaluate_design(data, data.baseline)
    frf_curves(data, data.baseline[None])
    verify_design(data, data.baseline)


def design_toml(data: AppData, design) -> str:
    """The vehicle with ``design`` as TOML text (loads with ``rollmatch metrics``).

    Parameters
    ----------
    data : AppData
        The study (its vehicle file and tyre).
    design : array_like (4,)
        The design to write [file units].
    """
    from rollmatch.inputs.vehicle import _DESIGN_TARGETS, dump_vehicle

    veh = data.vehicle
    tire_file = Path(veh.tire.source).name if veh.tire is not None else None
    name = f"{veh.name} (rollmatch app design)"
    import dataclasses

    out = dataclasses.replace(veh.with_designs(np.asarray(design, float)), name=name)
    keys = {f"{ax}.{key}" for ax, key in _DESIGN_TARGETS}
    return dump_vehicle(out, tire_file=tire_file, comments={k: "from rollmatch app" for k in keys})


def design_json(data: AppData, design) -> str:
    """The design, its metrics, the baseline's and the checks, as JSON text.

    Parameters
    ----------
    data : AppData
        The study (its model and conditions).
    design : array_like (4,)
        The design to export [file units].
    """
    from rollmatch.core.io import json_ready, provenance

    ev = evaluate_design(data, design)
    x = np.asarray(design, float)
    doc = {
        "design": dict(zip(DESIGN_KEYS, x.tolist(), strict=True)),
        "model": data.model,
        "speed_kmh": data.speed_kmh,
        "frequency_hz": data.frequency_hz,
        "amplitude_deg": data.amplitude_deg,
        "metrics": ev["metrics"],
        "baseline_metrics": ev["baseline"],
        "percent_change": ev["change_pct"],
        "checks": ev["checks"],
        "roll_stiffness": ev["roll_stiffness"],
        "units": {**DESIGN_UNITS, **METRIC_UNITS},
        "study": data.source,
        **provenance(),
    }
    return json.dumps(json_ready(doc), indent=2)
