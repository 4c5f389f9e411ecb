"""The sine with dwell of FMVSS 126 / UN R13-H (ESC): lateral stability and responsiveness of
the nonlinear model, batched over designs and amplitudes.

The steer (:class:`rollmatch.manoeuvres.inputs.SineWithDwell`): 0.7 Hz, a 500 ms dwell at the
second peak. Its amplitudes are multiples of A, the steering-wheel angle that gives 0.3 g in
the slowly increasing steer at 80 km/h — here the steady turn at 0.3 g
(:func:`rollmatch.models.nonlinear.steady_turns`), the quasi-static limit of that 13.5 deg/s
ramp. The regulation's series: 1.5 A, 2 A, … in steps of 0.5 A up to the greater of 6.5 A and
270° (300° at most). Each run is evaluated as the regulation says:

* beginning of steer (BOS): the first instant the steering-wheel angle reaches 5°;
  completion of steer (COS): the instant it returns to zero after the dwell;
* ψ̇_peak: the first peak of the yaw rate after the steering-wheel angle changes sign;
* yaw-rate ratios ψ̇(COS + 1.00 s)/ψ̇_peak ≤ 35 % and ψ̇(COS + 1.75 s)/ψ̇_peak ≤ 20 %
  (lateral stability, every run);
* lateral displacement of the centre of mass at BOS + 1.07 s, from the integrated path
  (ψ = ∫r, Y = ∫(u sin ψ + v cos ψ)), ≥ 1.83 m for a vehicle of up to 3500 kg (≥ 1.52 m
  above) in the runs of amplitude ≥ 5 A (responsiveness).

The values are the worst over the runs (the largest ratios, the smallest displacement).

The regulation's test coasts from 80 km/h with the throttle released; this model runs at
constant speed (no longitudinal dynamics), so the speed at the end of the run is the initial
one rather than a few km/h less. Its yaw-rate decay and displacement are therefore an
approximation, slightly pessimistic for the displacement's speed and optimistic for nothing
else known; say so when quoting them.

References
----------
.. [1] 49 CFR 571.126 (FMVSS No. 126), Electronic stability control systems, S5.2, S7.9.
.. [2] UN Regulation No. 13-H, Annex 9 (ESC), §3.
"""

from __future__ import annotations

import numpy as np

from rollmatch.core.errors import InputError, Range, check_settings, setting_defaults
from rollmatch.core.registry import MetricSpec, ProcedureSpec, register_metric, register_procedure
from rollmatch.core.results import TestResult
from rollmatch.manoeuvres.inputs import ScaledInput, SineWithDwell, as_batch
from rollmatch.manoeuvres.step_steer import blank, steady_turns_at
from rollmatch.physics.suspension import GRAVITY

__all__ = ["sine_with_dwell", "dwell_values", "amplitude_series", "DWELL_SETTINGS",
           "RATIO_1S_MAX_PCT", "RATIO_175_MAX_PCT", "DISPLACEMENT_MIN_M"]

#: the regulation's limits: yaw-rate ratios [%] and the lateral displacement [m]
RATIO_1S_MAX_PCT = 35.0
RATIO_175_MAX_PCT = 20.0
DISPLACEMENT_MIN_M = 1.83
DISPLACEMENT_MIN_HEAVY_M = 1.52
HEAVY_KG = 3500.0
#: BOS threshold [deg], responsiveness from this multiple of A, the displacement's time [s]
BOS_DEG = 5.0
RESPONSIVE_FROM = 5.0
DISPLACEMENT_AT_S = 1.07
SAMPLE_S = 0.005

DWELL_SETTINGS = {
    "speed_kmh": (80.0, Range(20.0, 250.0, "forward speed [km/h] (the regulation: 80)")),
    "reference_g": (0.3, Range(0.05, 1.0, "lateral acceleration that defines A [g]")),
    "amplitude_factor": (None, Range(0.1, 20.0, "one run at this multiple of A [-] "
                                                "(default: the regulation's series)")),
    "frequency_hz": (0.7, Range(0.1, 3.0, "frequency of the sine [Hz]")),
    "dwell_s": (0.5, Range(0.0, 5.0, "dwell [s]")),
}


def _settings(**kw):
    out = check_settings(DWELL_SETTINGS, **kw)
    return out


def amplitude_series(reference_deg):
    """The regulation's amplitudes [deg] for a reference angle A [deg] (N,): (N, K), each row
    1.5 A, 2 A, … up to the greater of 6.5 A and 270° (at most 300°), padded with its last.

    Parameters
    ----------
    reference_deg : array_like, shape (N,)
        A, the steering-wheel angle of 0.3 g [deg].
    """
    a = np.atleast_1d(np.asarray(reference_deg, dtype=float))
    rows = []
    for ai in a:
        final = min(max(6.5 * ai, 270.0), 300.0)
        amps = []
        k = 1.5
        while True:
            x = k * ai
            if x >= final - 1e-9 or x > 300.0:
                amps.append(final)
                break
            amps.append(x)
            k += 0.5
        rows.append(amps)
    width = max(len(r) for r in rows)
    return np.array([r + [r[-1]] * (width - len(r)) for r in rows])


def dwell_values(t, steer, yaw_rate, lateral_velocity, speed):
    """The regulation's values of sine-with-dwell runs from their time series.

    Parameters
    ----------
    t : ndarray (T,)
        Uniform sample times [s].
    steer : ndarray (M, T)
        Steering-wheel angle [rad] (first lobe positive).
    yaw_rate : ndarray (M, T)
        Yaw rate [rad/s].
    lateral_velocity : ndarray (M, T)
        Lateral velocity at the centre of mass, body axes [m/s].
    speed : float
        Forward speed [m/s].

    Returns
    -------
    dict of ndarray (M,)
        ``bos_s``, ``cos_s`` [s], ``peak_yaw_rate`` [rad/s], ``ratio_1s_pct``,
        ``ratio_175_pct`` [%], ``lateral_displacement_m`` [m].
    """
    steer, r, v = (np.atleast_2d(x) for x in (steer, yaw_rate, lateral_velocity))
    m = steer.shape[0]
    rows = np.arange(m)
    thr = np.deg2rad(BOS_DEG)
    # BOS: first crossing of +5°, linear interpolation
    i = np.argmax(steer >= thr, axis=1)
    bos = _cross(t, steer, i, thr)
    # the sign change after the first lobe, and COS: back to zero after the dwell's minimum
    imin = np.argmin(steer, axis=1)
    i_neg = np.argmax((steer < 0) & (np.arange(t.size) > i[:, None]), axis=1)
    after_min = (steer >= 0) & (np.arange(t.size) > imin[:, None])
    i_cos = np.argmax(after_min, axis=1)
    # the return to zero from the last two samples before it (the record may hold the steer
    # at exactly zero after it: no interpolation across that kink)
    k1 = np.clip(i_cos - 1, 1, t.size - 1)
    y1, y0 = steer[rows, k1], steer[rows, k1 - 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        cos_ = t[k1] - y1 * (t[1] - t[0]) / (y1 - y0)
    # ψ̇_peak: the first local extremum of the yaw rate of the second lobe's sign after the
    # steer's sign change (a minimum: the second lobe is negative), parabolic refinement
    idx = np.arange(t.size)
    d0 = r[:, 1:-1] - r[:, :-2]
    d1 = r[:, 2:] - r[:, 1:-1]
    is_min = (d0 <= 0) & (d1 > 0) & (r[:, 1:-1] < 0) & (idx[None, 1:-1] > i_neg[:, None])
    has = is_min.any(axis=1)
    j = np.argmax(is_min, axis=1) + 1
    j = np.clip(j, 1, t.size - 2)
    y0, y1, y2 = r[rows, j - 1], r[rows, j], r[rows, j + 1]
    den = y0 - 2 * y1 + y2
    with np.errstate(invalid="ignore", divide="ignore"):
        off = np.where(den != 0, 0.5 * (y0 - y2) / den, 0.0)
    peak = np.where(has, y1 - 0.25 * (y0 - y2) * off, np.nan)
    ratio1 = 100.0 * _at(t, r, cos_ + 1.0) / peak
    ratio2 = 100.0 * _at(t, r, cos_ + 1.75) / peak
    # lateral displacement: the path of the centre of mass in the initial axes
    from scipy.integrate import cumulative_trapezoid

    psi = cumulative_trapezoid(r, t, axis=1, initial=0.0)
    ydot = speed * np.sin(psi) + v * np.cos(psi)
    y = cumulative_trapezoid(ydot, t, axis=1, initial=0.0)
    disp = _at(t, y, bos + DISPLACEMENT_AT_S)
    return {"bos_s": bos, "cos_s": cos_, "peak_yaw_rate": peak, "ratio_1s_pct": ratio1,
            "ratio_175_pct": ratio2, "lateral_displacement_m": disp}


def _cross(t, y, i, level):
    """The time at which each row of ``y`` reaches ``level`` between samples i−1 and i."""
    rows = np.arange(y.shape[0])
    i = np.clip(i, 1, t.size - 1)
    y0, y1 = y[rows, i - 1], y[rows, i]
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.where(y1 != y0, (level - y0) / (y1 - y0), 0.0)
    return t[i - 1] + np.clip(frac, 0.0, 1.0) * (t[1] - t[0])


def _at(t, y, tq):
    """Each row of ``y`` at its own time ``tq`` (linear interpolation; NaN outside)."""
    rows = np.arange(y.shape[0])
    s = (tq - t[0]) / (t[1] - t[0])
    inside = (s >= 0) & (s <= t.size - 1)
    s = np.clip(np.nan_to_num(s), 0, t.size - 1 - 1e-9)
    i = np.floor(s).astype(int)
    x = s - i
    val = y[rows, i] * (1 - x) + y[rows, np.minimum(i + 1, t.size - 1)] * x
    return np.where(inside, val, np.nan)


def sine_with_dwell(
    vehicle,
    designs=None,
    *,
    speed_kmh=80.0,
    reference_g=0.3,
    amplitude_factor=None,
    frequency_hz=0.7,
    dwell_s=0.5,
    path="auto",
    strict=True,
):
    """Sine with dwell (FMVSS 126 / UN R13-H) of the nonlinear model, batched over designs.

    Parameters
    ----------
    vehicle : Vehicle
        From :func:`rollmatch.load_vehicle`.
    designs : array_like, shape (N, 4), optional
        Design rows (front/rear spring [N/mm], front/rear bar [N·m/rad]).
    speed_kmh : float
        Forward speed [km/h] (constant: the model has no longitudinal dynamics).
    reference_g : float
        Lateral acceleration of the steady turn that defines A [g].
    amplitude_factor : float, optional
        One run at this multiple of A [-]; default: the regulation's series.
    frequency_hz, dwell_s : float
        The steer's frequency [Hz] and dwell [s].
    path : {"auto", "numpy", "numba"}
        The nonlinear model's kernels.
    strict : bool
        True: a design without a steady turn at ``reference_g`` is an error; False: its
        values are NaN with a note and it fails.

    Returns
    -------
    TestResult
        ``values`` (N,): ``dwell_reference_angle_deg``, ``dwell_yaw_rate_ratio_1s_pct``,
        ``dwell_yaw_rate_ratio_175_pct`` (the worst run), ``dwell_lateral_displacement_m``
        (the smallest of the runs ≥ 5 A; NaN without such a run), ``dwell_max_amplitude_deg``;
        ``labels``: ``passed`` (bool); ``series`` (N, T) of the largest run against ``axis``
        = time [s].
    """
    from rollmatch.models.nonlinear import time_response

    st = _settings(speed_kmh=speed_kmh, reference_g=reference_g,
                   amplitude_factor=amplitude_factor, frequency_hz=frequency_hz,
                   dwell_s=dwell_s)
    if path not in ("auto", "numpy", "numba"):
        raise InputError("path", path, "must be 'auto', 'numpy' or 'numba'")
    veh, scalar = as_batch(vehicle, designs)
    u = st["speed_kmh"] / 3.6
    n = veh.batch_shape[0]
    turn, ok = steady_turns_at(veh, u, np.full(n, st["reference_g"] * GRAVITY), path)
    if not ok.all() and strict:
        bad = np.flatnonzero(~ok)
        raise InputError("reference_g", st["reference_g"],
                         f"above the steady-state limit of design(s) {bad[:5].tolist()}")
    a_deg = np.rad2deg(np.where(ok, turn.steer_sw, np.deg2rad(10.0)))
    if st["amplitude_factor"] is None:
        amps = amplitude_series(a_deg)
    else:
        amps = (st["amplitude_factor"] * a_deg)[:, None]
    k = amps.shape[1]
    unit = SineWithDwell(amplitude_deg=float(np.rad2deg(1.0)), frequency_hz=st["frequency_hz"],
                         dwell_s=st["dwell_s"], start_s=0.2, after_s=1.75 + 0.1, dt=SAMPLE_S)
    rep = np.repeat(np.arange(n), k)
    runs = veh.take(rep)
    steer = ScaledInput(unit, np.deg2rad(amps.reshape(-1)))
    sim = time_response(runs, steer, u, path="numpy" if path == "numpy" else "auto")
    t = sim.time
    ev = dwell_values(t, steer(t), sim.yaw_rate, sim.lateral_velocity, u)
    ev = {key: val.reshape(n, k) for key, val in ev.items()}
    responsive = amps >= RESPONSIVE_FROM * a_deg[:, None] - 1e-9
    with np.errstate(invalid="ignore"):
        disp = np.where(responsive, ev["lateral_displacement_m"], np.inf).min(axis=1)
    disp = np.where(np.isfinite(disp), disp, np.nan)
    ratio1 = np.nanmax(np.where(np.isnan(ev["ratio_1s_pct"]), -np.inf, ev["ratio_1s_pct"]),
                       axis=1)
    ratio2 = np.nanmax(np.where(np.isnan(ev["ratio_175_pct"]), -np.inf, ev["ratio_175_pct"]),
                       axis=1)
    nopeak = np.isnan(ev["peak_yaw_rate"]).any(axis=1)
    ratio1 = np.where(nopeak | ~np.isfinite(ratio1), np.nan, ratio1)
    ratio2 = np.where(nopeak | ~np.isfinite(ratio2), np.nan, ratio2)
    mass = np.broadcast_to(np.asarray(_mass(veh), dtype=float), (n,))
    need = np.where(mass <= HEAVY_KG, DISPLACEMENT_MIN_M, DISPLACEMENT_MIN_HEAVY_M)
    stable = (ratio1 <= RATIO_1S_MAX_PCT) & (ratio2 <= RATIO_175_MAX_PCT)
    responsive_ok = np.where(np.isnan(disp), True, disp >= need)
    values = {
        "dwell_reference_angle_deg": a_deg,
        "dwell_max_amplitude_deg": amps.max(axis=1),
        "dwell_yaw_rate_ratio_1s_pct": ratio1,
        "dwell_yaw_rate_ratio_175_pct": ratio2,
        "dwell_lateral_displacement_m": disp,
    }
    notes = {}
    if nopeak.any():
        notes["dwell_yaw_rate_ratio_1s_pct"] = np.where(
            nopeak, "no yaw-rate peak after the steer reversal (the car spins or does not "
            "turn back): ratios undefined, the run fails", "")
    if np.isnan(disp).any():
        notes["dwell_lateral_displacement_m"] = np.where(
            np.isnan(disp), f"no run at >= {RESPONSIVE_FROM:g} A: responsiveness not "
            "assessed", "")
    blank(values, notes, ~ok, f"no steady turn at {st['reference_g']:g} g: A undefined")
    labels = {"passed": stable & responsive_ok & ~nopeak & ok}
    big = np.argmax(amps, axis=1) + np.arange(n) * k
    series = {}
    if n <= 2000:
        series = {"steer_deg": np.rad2deg(steer(t)[big]),
                  "yaw_rate_deg_s": np.rad2deg(np.atleast_2d(sim.yaw_rate)[big]),
                  "lateral_acceleration_mps2": np.atleast_2d(sim.lateral_acceleration)[big],
                  "roll_deg": np.rad2deg(np.atleast_2d(sim.roll)[big])}
    res = TestResult(
        procedure="dwell", model="nonlinear", values=values, labels=labels, series=series,
        axis=t, settings=dict(st, runs=int(k), bos_s=float(np.nanmean(ev["bos_s"])),
                              cos_s=float(np.nanmean(ev["cos_s"]))),
        notes=notes)
    if not scalar:
        return res
    return TestResult(
        procedure=res.procedure, model=res.model,
        values={key: val[0] for key, val in res.values.items()},
        labels={key: val[0] for key, val in res.labels.items()},
        series={key: val[0] for key, val in res.series.items()}, axis=res.axis,
        settings=res.settings, notes={key: val[0] for key, val in res.notes.items()})


def _mass(veh):
    from rollmatch.models.linear import linear_model

    return linear_model(veh, 20.0).mass


# -- the procedure and its metrics in the registries -------------------------------------------
def _run(vehicle, designs=None, model="nonlinear", strict=True, **settings):
    if model != "nonlinear":
        raise InputError("model", model, "the sine with dwell is 'nonlinear' only")
    return sine_with_dwell(vehicle, designs, strict=strict, **settings)


register_procedure(ProcedureSpec(
    "dwell", "sine with dwell (FMVSS 126 / UN R13-H)", _run,
    settings=setting_defaults(DWELL_SETTINGS), models=("nonlinear",),
    description="lateral stability and responsiveness after a 0.7 Hz sine with a dwell",
    check=lambda **kw: _settings(**(setting_defaults(DWELL_SETTINGS) | kw))))
for _key, _unit, _label, _sense, _desc in (
    ("dwell_reference_angle_deg", "deg", "dwell: A [deg]", 1.0,
     "steering-wheel angle of the steady turn at 0.3 g (the series' unit)"),
    ("dwell_max_amplitude_deg", "deg", "dwell: largest amplitude [deg]", 1.0,
     "the largest steering-wheel amplitude of the series"),
    ("dwell_yaw_rate_ratio_1s_pct", "%", "dwell: yaw-rate ratio at COS+1 s [%]", 1.0,
     f"ψ̇(COS + 1 s)/ψ̇_peak, the worst run (limit {RATIO_1S_MAX_PCT:g} %)"),
    ("dwell_yaw_rate_ratio_175_pct", "%", "dwell: yaw-rate ratio at COS+1.75 s [%]", 1.0,
     f"ψ̇(COS + 1.75 s)/ψ̇_peak, the worst run (limit {RATIO_175_MAX_PCT:g} %)"),
    ("dwell_lateral_displacement_m", "m", "dwell: lateral displacement [m]", -1.0,
     f"CG displacement at BOS + 1.07 s, the smallest of the runs >= 5 A (limit "
     f"{DISPLACEMENT_MIN_M:g} m)"),
):
    register_metric(MetricSpec(_key, _unit, _label, _sense, "dwell", None, _desc))
