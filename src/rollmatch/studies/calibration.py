"""Calibration: bounded least squares of named vehicle parameters to target metrics or a
measured FRF, with priors and limits on derived vehicle quantities (scipy.optimize.least_squares,
trust-region reflective): a maximum a-posteriori fit.

The residual vector has three parts:

* targets: (metric − target)/σ_t per target metric, times its weight; σ_t is the target's
  standard deviation (``target_sd``, default 5 % of the target); for a measured FRF, the gain
  error relative to the measured gain's mean magnitude and the phase error in units of 90°, per
  frequency line. A design without a yaw-rate peak gets (0 − target)/σ_t for
  ``yaw_resonance_hz`` so the fit is pushed back to designs that have one;
* priors: (θ − typical)/spread per parameter with a prior (a Gaussian prior);
* limits: 100·(distance outside [low, high])/(high − low) for each limited derived quantity of
  :func:`vehicle_checks` (ride frequencies and damping, understeer gradient, dynamic index, roll
  radius of gyration, tyre friction): zero inside, a steep wall outside.

The posterior covariance is the Laplace approximation at the solution, (JᵀJ)⁻¹ with J the
Jacobian of the residuals in parameter units; its diagonal gives the posterior standard
deviations, its normalised form the correlation.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from rollmatch.analysis import frequency_response, handling_metrics
from rollmatch.core.conditions import AMPLITUDE_DEG, FREQUENCY_HZ, SPEED_KMH
from rollmatch.core.errors import InputError
from rollmatch.core.results import METRIC_KEYS, CalibrationResult

__all__ = ["calibrate", "load_targets", "vehicle_checks", "AT_BOUND", "CHECK_UNITS",
           "LIMIT_WEIGHT"]

#: a fitted parameter within this fraction of its range from a bound is reported as on it
AT_BOUND = 1e-3
#: weight of a limit's violation (per unit of the limit's width)
LIMIT_WEIGHT = 100.0
#: the derived quantities of :func:`vehicle_checks` and their units
CHECK_UNITS = {
    "dynamic_index": "-",
    "roll_radius_of_gyration_m": "m",
    "ride_frequency_front_hz": "Hz",
    "ride_frequency_rear_hz": "Hz",
    "ride_damping_front": "-",
    "ride_damping_rear": "-",
    "understeer_gradient_deg_per_g": "deg/g",
    "friction_front": "-",
    "friction_rear": "-",
}


def vehicle_checks(vehicle, *, speed_kmh=SPEED_KMH) -> dict:
    """Derived quantities that say whether a (calibrated) vehicle is a plausible car.

    ``dynamic_index`` I_z/(m·a·b); ``roll_radius_of_gyration_m`` √(I_x/m_s); ride frequency and
    ride damping ratio of a corner per axle; the understeer gradient of the road-wheel angle in
    the small-amplitude limit (the linear model) [deg/g]; the peak lateral friction coefficient
    μ_y of each axle's tyre at its static load (:func:`rollmatch.studies.characteristics.
    vehicle_characteristics`, which defines them).

    Parameters
    ----------
    vehicle : Vehicle
        A single vehicle.
    speed_kmh : float
        Speed of the understeer gradient [km/h] (it does not depend on it in the linear model).

    Returns
    -------
    dict
        ``{name: float}``, names and units in :data:`CHECK_UNITS`.
    """
    from rollmatch.studies.characteristics import vehicle_characteristics

    c = vehicle_characteristics(vehicle, speed_kmh=speed_kmh, quasi_linear=False).values
    # the calibration's understeer gradient is the small-amplitude one (a chassis property)
    source = {"understeer_gradient_deg_per_g": "understeer_gradient_linear_deg_per_g"}
    out = {k: c[source.get(k, k)] for k in CHECK_UNITS}
    return {k: float(np.asarray(x).ravel()[0]) for k, x in out.items()}


def _metric_residuals(vehicle, targets, weights, opts, target_sd=None):
    m = handling_metrics(vehicle, **opts).to_dict()
    res = []
    for k, t in targets.items():
        v = m[k]
        sd = (target_sd or {}).get(k, 0.05 * abs(t))
        r = (0.0 - t) / sd if v is None else (v - t) / sd
        res.append(weights.get(k, 1.0) * r)
    return np.array(res), m


def _limit_residuals(vehicle, limits, speed_kmh):
    if not limits:
        return np.zeros(0), {}
    c = vehicle_checks(vehicle, speed_kmh=speed_kmh)
    res = []
    for k, (lo, hi) in limits.items():
        v = c[k]
        out = max(lo - v, v - hi, 0.0) if np.isfinite(v) else (hi - lo)
        res.append(LIMIT_WEIGHT * out / (hi - lo))
    return np.array(res), c


def _model_frame(vehicle, f, opts):
    """The model's FRF table on the frequencies ``f``: the linear or quasi-linear transfer
    functions, or for ``"nonlinear"`` the model's own swept sine (what a swept-sine
    measurement is compared with), interpolated onto ``f``."""
    if opts["model"] != "nonlinear":
        return frequency_response(vehicle, f, **opts).to_frame()
    from rollmatch.core.results import OUTPUTS, _frf_frame
    from rollmatch.manoeuvres.sweep import sine_sweep

    est = sine_sweep(vehicle, speed_kmh=opts["speed_kmh"], frequency_hz=opts["frequency_hz"],
                     amplitude_deg=opts["amplitude_deg"], coherence=False).frf
    fe = est.frequency_hz
    h = {k: np.interp(f, fe, getattr(est, k).real) + 1j * np.interp(f, fe, getattr(est, k).imag)
         for k in OUTPUTS}
    return _frf_frame(f, h)


def _frf_residuals(vehicle, frf, opts):
    """Per frequency line: with the measured standard deviations (``<column>_sd``, a measured
    FRF's :meth:`~rollmatch.measured.estimate.MeasuredFRF.to_frame`) (model − measured)/σ,
    scaled by √(grid step / bandwidth) so that the lines of one local window count once;
    without them the gain error relative to the measured gain's mean magnitude and the phase
    error in units of 90°, over √(lines)."""
    f = frf["frequency_hz"].to_numpy()
    model_df = _model_frame(vehicle, f, opts)
    weighted = any(c.endswith("_sd") for c in frf.columns)
    share = np.ones(f.size)
    if weighted and "bandwidth_hz" in frf and "grid_step_hz" in frf:
        with np.errstate(invalid="ignore", divide="ignore"):
            s_ = np.sqrt(frf["grid_step_hz"].to_numpy() / frf["bandwidth_hz"].to_numpy())
        share = np.where(np.isfinite(s_), s_, 1.0)  # no bandwidth (stepped lines): each counts
    res = []
    for col in frf.columns:
        if col == "frequency_hz" or col not in model_df:
            continue
        meas = frf[col].to_numpy()
        diff = model_df[col].to_numpy() - meas
        if col.endswith("_phase_deg"):  # two unwrappings may sit on branches 360° apart
            diff = (diff + 180.0) % 360.0 - 180.0
        if weighted:
            if f"{col}_sd" not in frf:
                continue
            sd = frf[f"{col}_sd"].to_numpy()
            with np.errstate(invalid="ignore", divide="ignore"):
                res.append(np.where(sd > 0, diff / sd, np.nan) * share)
        elif col.endswith("_phase_deg"):
            res.append(diff / 90.0 / np.sqrt(len(f)))
        else:
            res.append(diff / np.mean(np.abs(meas)) / np.sqrt(len(f)))
    out = np.concatenate(res) if res else np.zeros(0)
    good = np.isfinite(out)
    if not good.any():
        raise InputError("frf", f"{len(f)} lines", "no finite line to fit: every measured or "
                         "model value (or its standard deviation) is NaN there")
    return np.where(good, out, 0.0)


#: step of the central differences of the calibration's Jacobian, in the parameters scaled to
#: their bounds (0-1): truncation ~1e-10, the metrics' noise over it ~1e-5
JAC_STEP = 1e-5


def calibrate(
    vehicle,
    *,
    parameters: dict,
    targets: dict | None = None,
    frf=None,
    weights: dict | None = None,
    model: str = "quasi-linear",
    speed_kmh: float = SPEED_KMH,
    frequency_hz: float = FREQUENCY_HZ,
    amplitude_deg: float = AMPLITUDE_DEG,
    max_nfev: int = 400,
    priors: dict | None = None,
    target_sd: dict | None = None,
    limits: dict | None = None,
    holdout: list | None = None,
) -> CalibrationResult:
    """Fit named parameters of ``vehicle`` to target metrics and/or a measured FRF.

    Parameters
    ----------
    vehicle : Vehicle
        Starting vehicle; its current values are the initial guesses (clipped into the bounds).
    parameters : dict
        ``{name: (lower, upper)}`` in file units; names are file keys such as
        ``"vehicle.yaw_inertia_kgm2"``, ``"rear.roll_steer"`` or ``"tire.scaling.LKY"``.
    targets : dict, optional
        ``{metric key: value}`` (keys of :data:`rollmatch.METRIC_KEYS`).
    frf : pandas.DataFrame, optional
        Measured FRF with ``frequency_hz`` and any gain/phase columns of
        :meth:`rollmatch.FrequencyResponse.to_frame`; with ``_sd`` columns (a measured
        FRF's, :func:`rollmatch.measure`) the fit weights each line by its uncertainty.
    weights : dict, optional
        Per-metric weights (default 1).
    model : {"quasi-linear", "linear", "nonlinear"}
        Fidelity used in the fit (``"nonlinear"``: its swept sine for an FRF, its swept-sine
        metrics for targets; each evaluation a simulation).
    speed_kmh, frequency_hz, amplitude_deg : float
        Manoeuvre [km/h], metric frequency [Hz], steering-wheel amplitude [deg].
    max_nfev : int
        Limit of function evaluations [-].
    priors : dict, optional
        ``{parameter name: (typical, spread)}`` in file units: a Gaussian prior per parameter.
    target_sd : dict, optional
        ``{metric key: standard deviation}`` of each target (metric units); default 5 % of it.
    limits : dict, optional
        ``{derived quantity: (low, high)}`` of :func:`vehicle_checks` the fit must respect.
    holdout : list, optional
        Designs held out of the fit, each ``{"name", "design": [4 stiffnesses, file units],
        "targets": {metric: value}}``: reported, model against target, with the sign agreement
        of each metric's change from the baseline targets.
    """
    targets = dict(targets or {})
    weights = dict(weights or {})
    priors = dict(priors or {})
    target_sd = dict(target_sd or {})
    limits = {k: tuple(v) for k, v in (limits or {}).items()}
    for k, v in limits.items():
        if k not in CHECK_UNITS:
            raise InputError(f"limits.{k}", v, f"unknown quantity (allowed: {', '.join(CHECK_UNITS)})")
        if not (len(v) == 2 and all(isinstance(x, int | float) and np.isfinite(x) for x in v)
                and v[0] < v[1]):
            raise InputError(f"limits.{k}", list(v), "must be [low, high] with low < high")
    for k, v in priors.items():
        if k not in parameters:
            raise InputError(f"priors.{k}", v, "names no fitted parameter (list it in [parameters])")
        if not (isinstance(v, list | tuple) and len(v) == 2
                and all(isinstance(x, int | float) and np.isfinite(x) for x in v) and v[1] > 0):
            raise InputError(f"priors.{k}", v, "must be [typical, spread] with spread > 0")
    for k, v in target_sd.items():
        if k not in targets:
            raise InputError(f"target_sd.{k}", v, "names no target")
        if not (isinstance(v, int | float) and np.isfinite(v) and v > 0):
            raise InputError(f"target_sd.{k}", v, "must be a positive number")
    if not parameters:
        raise InputError("parameters", parameters, "name at least one parameter to fit")
    if not targets and frf is None:
        raise InputError("targets", targets, "give target metrics or a measured FRF")
    for k, t in targets.items():
        if k not in METRIC_KEYS:
            raise InputError(
                f"targets.{k}", t, f"unknown metric (allowed: {', '.join(METRIC_KEYS)})"
            )
        if not isinstance(t, int | float) or not np.isfinite(t) or t == 0:
            raise InputError(f"targets.{k}", t, "must be a finite, non-zero number")
    names = list(parameters)
    lo, hi = [], []
    for n in names:
        b = parameters[n]
        if not (isinstance(b, list | tuple) and len(b) == 2):
            raise InputError(f"parameters.{n}", b, "must be [lower, upper]")
        if not all(isinstance(x, int | float) and np.isfinite(x) for x in b) or not b[0] < b[1]:
            raise InputError(f"parameters.{n}", b, "bounds must be finite numbers, lower < upper")
        lo.append(float(b[0]))
        hi.append(float(b[1]))
    lo, hi = np.array(lo), np.array(hi)
    x0 = []
    for n in names:
        try:
            x0.append(float(vehicle.get_param(n)))
        except InputError as exc:
            raise InputError(f"parameters.{n}", list(parameters[n]), exc.rule) from None
    x0 = np.array(x0)
    x0 = np.clip(x0, lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))
    opts = dict(
        model=model, speed_kmh=speed_kmh, frequency_hz=frequency_hz, amplitude_deg=amplitude_deg
    )

    def build(z):
        return vehicle.with_params(dict(zip(names, lo + z * (hi - lo), strict=True)))

    prior_mu = np.array([priors[n][0] if n in priors else 0.0 for n in names])
    prior_sd = np.array([priors[n][1] if n in priors else np.inf for n in names])
    has_prior = np.isfinite(prior_sd)

    def fun(z):
        v = build(z)
        parts = []
        if targets:
            parts.append(_metric_residuals(v, targets, weights, opts, target_sd)[0])
        if frf is not None:
            parts.append(_frf_residuals(v, frf, opts))
        x = lo + z * (hi - lo)
        parts.append(((x - prior_mu) / np.where(has_prior, prior_sd, 1.0))[has_prior])
        parts.append(_limit_residuals(v, limits, speed_kmh)[0])
        return np.concatenate(parts)

    def jac(z):
        # central differences with an absolute step in the scaled parameters (one-sided at a
        # bound): the metrics carry the fixed points' iteration noise (about 1e-10), which a
        # step relative to a parameter near its lower bound (z ~ 0.01) turned into Jacobian
        # errors large enough to move the solution with the rounding of the model
        f0 = fun(z)
        out = np.empty((f0.size, z.size))
        for i in range(z.size):
            up, dn = z.copy(), z.copy()
            up[i] = min(z[i] + JAC_STEP, 1.0)
            dn[i] = max(z[i] - JAC_STEP, 0.0)
            out[:, i] = (fun(up) - fun(dn)) / (up[i] - dn[i])
        return out

    z0 = (x0 - lo) / (hi - lo)
    sol = least_squares(fun, z0, jac=jac, bounds=(0.0, 1.0), x_scale=1.0, max_nfev=max_nfev)
    best = build(sol.x)
    x = lo + sol.x * (hi - lo)
    achieved = handling_metrics(best, **opts).to_dict()
    residuals = {
        k: (np.nan if achieved[k] is None else (achieved[k] - t) / abs(t))
        for k, t in targets.items()
    }
    at_bound = {
        n: ("lower" if z < AT_BOUND else "upper" if z > 1 - AT_BOUND else "")
        for n, z in zip(names, sol.x, strict=True)
    }
    # Laplace posterior over the free parameters (one on a bound has none: NaN)
    free = np.array([not at_bound[n] for n in names])
    J = (sol.jac / (hi - lo))[:, free]  # d residual / d parameter (file units)
    sd = np.full(len(names), np.nan)
    corr = np.full((len(names), len(names)), np.nan)
    if free.any():
        cov = np.linalg.pinv(J.T @ J)
        sdf = np.sqrt(np.clip(np.diag(cov), 0, None))
        with np.errstate(invalid="ignore", divide="ignore"):
            cf = cov / np.outer(sdf, sdf)
        cf[~np.isfinite(cf)] = np.nan
        sd[free] = sdf
        corr[np.ix_(free, free)] = cf
    checks = vehicle_checks(best, speed_kmh=speed_kmh)
    limit_report = {k: {"value": checks[k], "low": lo_, "high": hi_,
                        "ok": bool(lo_ - 1e-9 <= checks[k] <= hi_ + 1e-9)}
                    for k, (lo_, hi_) in limits.items()}
    held = []
    for h in holdout or []:
        m = handling_metrics(best.with_designs(np.asarray(h["design"], float)), **opts).to_dict()
        rows = {}
        for k, t in h["targets"].items():
            got = m[k]
            base_t, base_m = targets.get(k), achieved.get(k)
            agree = None
            if base_t is not None and base_m is not None and got is not None:
                agree = bool(np.sign(t - base_t) == np.sign(got - base_m))
            rows[k] = {"target": t, "model": got,
                       "relative_error": None if got is None else (got - t) / abs(t),
                       "sign_agrees": agree}
        held.append({"name": h["name"], "design": list(map(float, h["design"])), "metrics": rows})
    return CalibrationResult(
        vehicle=best,
        parameters=dict(zip(names, x.tolist(), strict=True)),
        initial=dict(zip(names, x0.tolist(), strict=True)),
        bounds={n: (float(a), float(b)) for n, a, b in zip(names, lo, hi, strict=True)},
        targets=targets,
        achieved=achieved,
        residuals=residuals,
        correlation=corr,
        at_bound=at_bound,
        cost=float(sol.cost),
        success=bool(sol.success),
        message=str(sol.message),
        priors={k: tuple(map(float, v)) for k, v in priors.items()},
        posterior_sd=dict(zip(names, sd.tolist(), strict=True)),
        checks=checks,
        limits=limit_report,
        holdout=held,
    )


def load_targets(path) -> dict:
    """Read a TARGETS.toml: ``[targets]``, ``[parameters]`` (bounds), optional ``[weights]``,
    ``model``, ``speed_kmh``, ``frequency_hz``, ``amplitude_deg`` and ``frf_file`` (a measured FRF
    CSV, path relative to the TOML).

    Also ``[priors]`` (``name = [typical, spread]``), ``[target_sd]``, ``[limits]`` (derived
    quantities of :func:`vehicle_checks`, ``name = [low, high]``) and ``[[holdout]]`` designs.

    Parameters
    ----------
    path : str or Path
        The TOML file.

    Returns
    -------
    dict
        Keyword arguments for :func:`calibrate` (without the vehicle).
    """
    from rollmatch.core.io import read_toml

    path = Path(path)
    data = read_toml(path, "--targets")
    allowed = {
        "targets", "parameters", "weights", "model", "speed_kmh", "frequency_hz",
        "amplitude_deg", "frf_file", "priors", "target_sd", "limits", "holdout",
    }
    for k in data:
        if k not in allowed:
            raise InputError(
                f"{path.name}: {k}", data[k], f"unknown key (allowed: {sorted(allowed)})"
            )
    if "parameters" not in data or not isinstance(data["parameters"], dict):
        raise InputError(f"{path.name}: [parameters]", None, "section is missing")
    out = {
        "parameters": {
            k: tuple(v) if isinstance(v, list) else v for k, v in data["parameters"].items()
        },
        "targets": data.get("targets", {}),
        "weights": data.get("weights", {}),
        "priors": {k: tuple(v) if isinstance(v, list) else v
                   for k, v in data.get("priors", {}).items()},
        "target_sd": data.get("target_sd", {}),
        "limits": {k: tuple(v) if isinstance(v, list) else v
                   for k, v in data.get("limits", {}).items()},
    }
    held = data.get("holdout", [])
    if not isinstance(held, list) or not all(
            isinstance(h, dict) and set(h) == {"name", "design", "targets"} for h in held):
        raise InputError(f"{path.name}: holdout", held,
                         "must be [[holdout]] tables with name, design (4 numbers) and targets")
    for h in held:
        d = h["design"]
        if not (isinstance(d, list) and len(d) == 4 and all(isinstance(x, int | float) and x > 0
                                                            for x in d)):
            raise InputError(f"{path.name}: holdout.{h['name']}.design", d,
                             "must be 4 positive numbers (springs N/mm, bars N·m/rad)")
    if held:
        out["holdout"] = held
    for k in ("model", "speed_kmh", "frequency_hz", "amplitude_deg"):
        if k in data:
            out[k] = data[k]
    if "frf_file" in data:
        import pandas as pd

        f = path.parent / data["frf_file"]
        if not f.is_file():
            raise InputError(f"{path.name}: frf_file", data["frf_file"], "file not found")
        frf = pd.read_csv(f)
        if "frequency_hz" not in frf:
            raise InputError(
                f"{path.name}: frf_file", data["frf_file"], "needs a frequency_hz column"
            )
        out["frf"] = frf
    return out
