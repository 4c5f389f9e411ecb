"""Calibration: bounded least squares of named vehicle parameters to target metrics or a
measured FRF (scipy.optimize.least_squares, trust-region reflective).

Residuals are relative: (metric − target)/|target| per target metric, times its weight; for a
measured FRF, the gain error relative to the measured gain's mean magnitude and the phase error
in units of 90°, per frequency line. A design without a yaw-rate peak gets the residual
(0 − target)/target = −1 for ``yaw_resonance_hz`` so the fit is pushed back to designs that have
one. The parameter correlation comes from the Jacobian at the solution (scaled to the bounds),
cov ∝ (JᵀJ)⁻¹.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from .analysis import frequency_response, handling_metrics
from .errors import InputError
from .results import METRIC_KEYS, CalibrationResult

__all__ = ["calibrate", "load_targets", "AT_BOUND"]

#: a fitted parameter within this fraction of its range from a bound is reported as on it
AT_BOUND = 1e-3


def _metric_residuals(vehicle, targets, weights, opts):
    m = handling_metrics(vehicle, **opts).to_dict()
    res = []
    for k, t in targets.items():
        v = m[k]
        r = -1.0 if v is None else (v - t) / abs(t)
        res.append(weights.get(k, 1.0) * r)
    return np.array(res), m


def _frf_residuals(vehicle, frf, opts):
    f = frf["frequency_hz"].to_numpy()
    model_df = frequency_response(vehicle, f, **opts).to_frame()
    res = []
    for col in frf.columns:
        if col == "frequency_hz" or col not in model_df:
            continue
        meas = frf[col].to_numpy()
        if col.endswith("_phase_deg"):
            res.append((model_df[col].to_numpy() - meas) / 90.0)
        else:
            res.append((model_df[col].to_numpy() - meas) / np.mean(np.abs(meas)))
    return np.concatenate(res) / np.sqrt(len(f))


def calibrate(
    vehicle,
    parameters: dict,
    targets: dict | None = None,
    frf=None,
    weights: dict | None = None,
    model: str = "quasi-linear",
    speed_kmh: float = 100.0,
    frequency_hz: float = 0.5,
    amplitude_deg: float = 24.5,
    max_nfev: int = 400,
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
        :meth:`rollmatch.FrequencyResponse.to_frame`.
    weights : dict, optional
        Per-metric weights (default 1).
    model : {"quasi-linear", "linear"}
        Fidelity used in the fit.
    speed_kmh, frequency_hz, amplitude_deg : float
        Manoeuvre [km/h], metric frequency [Hz], steering-wheel amplitude [deg].
    max_nfev : int
        Limit of function evaluations [-].
    """
    targets = dict(targets or {})
    weights = dict(weights or {})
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

    def fun(z):
        v = build(z)
        parts = []
        if targets:
            parts.append(_metric_residuals(v, targets, weights, opts)[0])
        if frf is not None:
            parts.append(_frf_residuals(v, frf, opts))
        return np.concatenate(parts)

    z0 = (x0 - lo) / (hi - lo)
    sol = least_squares(fun, z0, bounds=(0.0, 1.0), x_scale=1.0, max_nfev=max_nfev, diff_step=1e-6)
    best = build(sol.x)
    x = lo + sol.x * (hi - lo)
    achieved = handling_metrics(best, **opts).to_dict()
    residuals = {
        k: (np.nan if achieved[k] is None else (achieved[k] - t) / abs(t))
        for k, t in targets.items()
    }
    J = sol.jac
    try:
        cov = np.linalg.pinv(J.T @ J)
        sd = np.sqrt(np.clip(np.diag(cov), 0, None))
        with np.errstate(invalid="ignore", divide="ignore"):
            corr = cov / np.outer(sd, sd)
        corr[~np.isfinite(corr)] = np.nan
    except np.linalg.LinAlgError:
        corr = np.full((len(names), len(names)), np.nan)
    at_bound = {
        n: ("lower" if z < AT_BOUND else "upper" if z > 1 - AT_BOUND else "")
        for n, z in zip(names, sol.x, strict=True)
    }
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
    )


def load_targets(path) -> dict:
    """Read a TARGETS.toml: ``[targets]``, ``[parameters]`` (bounds), optional ``[weights]``,
    ``model``, ``speed_kmh``, ``frequency_hz``, ``amplitude_deg`` and ``frf_file`` (a measured FRF
    CSV, path relative to the TOML).

    Returns
    -------
    dict
        Keyword arguments for :func:`calibrate` (without the vehicle).
    """
    from .io import read_toml

    path = Path(path)
    data = read_toml(path, "--targets")
    allowed = {
        "targets", "parameters", "weights", "model", "speed_kmh", "frequency_hz",
        "amplitude_deg", "frf_file",
    }  # fmt: skip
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
    }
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
