"""The model against a measurement: metric differences in units of the measured intervals,
and the model's FRFs at every fidelity on the measured one's grid."""

from __future__ import annotations

import numpy as np

from rollmatch.core.results import METRIC_KEYS

__all__ = ["conditions", "correlate", "model_frfs"]


def conditions(measurement) -> dict:
    """The operating conditions of a measured sweep: mean speed [km/h] and the steer's
    amplitude [deg] (the 99th percentile of |δ_sw| over the runs)."""
    segs = [s for lg in measurement.logs for s in lg.segments]
    speed = float(np.mean([s.speed_kmh for s in segs]))
    amp = float(np.rad2deg(np.percentile(np.abs(np.concatenate(
        [s.channels["steering_wheel_angle"] for s in segs])), 99)))
    return {"speed_kmh": speed, "amplitude_deg": amp}


def correlate(measurement, vehicle, models=("linear", "quasi-linear", "nonlinear")):
    """Each metric measured (with its 95 % interval) beside the model's at each fidelity, at
    the measurement's speed and amplitude, and their difference in units of the interval's
    half-width (|z| ≤ 1: inside the interval).

    Parameters
    ----------
    measurement : Measurement
        A sweep's (:func:`rollmatch.measured.estimate.measure`).
    vehicle : Vehicle
        The model.
    models : tuple of str
        Fidelities.

    Returns
    -------
    pandas.DataFrame
        ``key``, ``measured``, ``low``, ``high``, then per fidelity ``<model>`` and
        ``<model>_z``.
    """
    import pandas as pd

    from rollmatch.analysis import handling_metrics

    cond = conditions(measurement)
    rows = {"key": list(METRIC_KEYS),
            "measured": [measurement.values[k] for k in METRIC_KEYS],
            "low": [measurement.intervals[k][0] for k in METRIC_KEYS],
            "high": [measurement.intervals[k][1] for k in METRIC_KEYS]}
    for m in models:
        # the nonlinear model by the measurement's own method (a stepped log: its stepped sine)
        how = {"method": "stepped"} if m == "nonlinear" and measurement.test == "stepped" else {}
        got = handling_metrics(vehicle, model=m, speed_kmh=cond["speed_kmh"],
                               frequency_hz=measurement.frequency_hz,
                               amplitude_deg=cond["amplitude_deg"], **how).to_dict()
        vals = np.array([np.nan if got[k] is None else got[k] for k in METRIC_KEYS])
        meas = np.array(rows["measured"], dtype=float)
        half = 0.5 * (np.array(rows["high"], float) - np.array(rows["low"], float))
        with np.errstate(invalid="ignore", divide="ignore"):
            rows[m] = vals
            rows[f"{m}_z"] = (vals - meas) / half
    return pd.DataFrame(rows)


def model_frfs(measurement, vehicle):
    """{label: FRF frame} of the linear, quasi-linear and nonlinear models at the
    measurement's conditions, on its frequency grid (the nonlinear model by the measurement's
    method: swept or stepped sine)."""
    from rollmatch.analysis import frequency_response
    from rollmatch.manoeuvres.sweep import sine_sweep

    cond = conditions(measurement)
    f = measurement.frf.frequency_hz
    out = {}
    for m in ("linear", "quasi-linear"):
        out[m] = frequency_response(vehicle, f, model=m, speed_kmh=cond["speed_kmh"],
                                    frequency_hz=measurement.frequency_hz,
                                    amplitude_deg=cond["amplitude_deg"]).to_frame()
    if measurement.test == "stepped":
        out["nonlinear (stepped sine)"] = frequency_response(
            vehicle, f, model="nonlinear", speed_kmh=cond["speed_kmh"],
            amplitude_deg=cond["amplitude_deg"]).to_frame()
        return out
    nl = sine_sweep(vehicle, speed_kmh=cond["speed_kmh"], amplitude_deg=cond["amplitude_deg"],
                    frequency_hz=measurement.frequency_hz).frf.to_frame()
    out["nonlinear (swept sine)"] = nl[(nl["frequency_hz"] >= f[0]) & (nl["frequency_hz"] <= f[-1])]
    return out
