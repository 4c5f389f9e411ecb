"""ISO 7401 step steer: the transient response to a steering-wheel ramp, batched over designs.

The steering wheel is held at zero, turned in a linear ramp of ``ramp_s`` to the amplitude and
held there. Times count from the instant the steering-wheel angle reaches 50 % of its final
value (ISO 7401, time zero). For each of yaw rate, lateral acceleration and roll:

* steady-state value and gain (per steering-wheel angle);
* response time: time zero to the first instant the response reaches 90 % of its steady-state
  value;
* peak response time: time zero to the response's maximum (NaN, with a note, when the
  response has no overshoot: its maximum is its steady state);
* overshoot: (maximum − steady state) / steady state [%];

and the TB factor, the yaw rate's peak response time × the steady-state sideslip angle at the
centre of mass [s·deg] (smaller is better; passenger cars 0.3–1.0 s·deg).

Linear model: the exact response of the transfer functions to the ramp, in closed form from
their poles and residues (y(t) = (A/T)(g(t) − g(t − T)), g the integral of the step response
H(0) + Σ c_i/p_i e^{p_i t}); the times are then found on a grid and refined on the closed
form (regula falsi for the 90 % crossing, golden section for the peak). Nonlinear model: the
time-domain model (:func:`rollmatch.models.nonlinear.time_response`), the same refinement on
a cubic interpolant of its samples, the steady state that of the steady turn the amplitude
gives (:func:`rollmatch.models.nonlinear.steady_turns`). When ``amplitude_deg`` is not given,
it is the steering-wheel angle of the steady turn at ``lateral_acceleration_g`` (per design:
linear, from the steady-state gain; nonlinear, from the steady turn).

References
----------
.. [1] ISO 7401:2011, Road vehicles — Lateral transient response test methods — Open-loop
   test methods, §8 (step input) and annex (TB factor).
"""

from __future__ import annotations

import numpy as np

from rollmatch.core.errors import InputError, Range, check_settings, setting_defaults
from rollmatch.core.registry import MetricSpec, ProcedureSpec, register_metric, register_procedure
from rollmatch.core.results import TestResult
from rollmatch.manoeuvres.inputs import ScaledInput, StepSteer, as_batch
from rollmatch.physics.suspension import GRAVITY

__all__ = ["step_steer", "STEP_SETTINGS", "step_values", "steady_turns_at", "blank"]

#: the procedure's settings, their defaults and ranges (file units)
STEP_SETTINGS = {
    "amplitude_deg": (None, Range(0.0, 720.0, "steering-wheel amplitude [deg]",
                                  open_low=True)),
    "lateral_acceleration_g": (0.4, Range(0.0, 1.5, "steady-state lateral acceleration "
                                                    "[g] (ISO 7401: 4 m/s²)", open_low=True)),
    "speed_kmh": (80.0, Range(5.0, 400.0, "forward speed [km/h] (ISO 7401: 80)")),
    "ramp_s": (0.15, Range(0.0, 2.0, "steering ramp duration [s] (ISO 7401: <= 0.15 s "
                                     "from 10 to 90 %)", open_low=True)),
    "duration_s": (4.0, Range(0.5, 60.0, "record length after time zero [s]")),
}
#: time before the ramp starts [s]
LEAD_S = 0.2
#: sample interval of the nonlinear record [s] and of the linear model's search grid [s]
SAMPLE_S = 0.005
GRID_S = 0.025
#: the response-time level (ISO 7401: 90 % of the steady state)
RESPONSE_LEVEL = 0.9
#: Newton steps refining the crossing and the peak from the grid (quadratic from a start
#: within 1e-4 s of the root: 1e-12 s after three)
NEWTON_STEPS = 3
#: the linear model's search grid: fine up to this time after time zero, then FAR_S [s]
NEAR_S = 1.5
FAR_S = 0.1

#: the record's last second must stay within this fraction of the steady state ("settled")
SETTLED = 0.01
#: designs above which the time histories are not kept in the result (memory)
SERIES_MAX = 2000

OUTPUTS = ("yaw_rate", "lateral_acceleration", "roll")
_SHORT = {"yaw_rate": "yaw_rate", "lateral_acceleration": "lateral_acceleration",
          "roll": "roll"}


def _settings(**kw):
    out = check_settings(STEP_SETTINGS, **kw)
    if out["ramp_s"] >= out["duration_s"]:
        raise InputError("ramp_s", out["ramp_s"], f"must be shorter than the record "
                         f"(duration_s = {out['duration_s']:g} s)")
    return out


def step_steer(
    vehicle,
    designs=None,
    *,
    model="nonlinear",
    amplitude_deg=None,
    lateral_acceleration_g=0.4,
    speed_kmh=80.0,
    ramp_s=0.15,
    duration_s=4.0,
    path="auto",
    strict=True,
):
    """ISO 7401 step steer, batched over designs.

    Parameters
    ----------
    vehicle : Vehicle
        From :func:`rollmatch.load_vehicle`.
    designs : array_like, shape (N, 4), optional
        Design rows (front/rear spring [N/mm], front/rear bar [N·m/rad]).
    model : {"nonlinear", "linear"}
        The fidelity.
    amplitude_deg : float, optional
        Steering-wheel amplitude [deg]; default: per design, the angle of the steady turn
        at ``lateral_acceleration_g``.
    lateral_acceleration_g : float
        Target steady-state lateral acceleration [g] (without ``amplitude_deg``).
    speed_kmh : float
        Forward speed [km/h].
    ramp_s : float
        Duration of the steering ramp [s].
    duration_s : float
        Record length after time zero [s].
    path : {"auto", "numpy", "numba"}
        The nonlinear model's kernels (:func:`rollmatch.simulate`).
    strict : bool
        True: a design the test cannot run (unstable; above its steady-state limit) is an
        error; False: its values are NaN with a note (an optimiser's population).

    Returns
    -------
    TestResult
        ``values`` (N,): the metrics ``step_*`` of the metric registry; ``series`` (N, T)
        against ``axis`` = time from time zero [s]: ``steer_deg``, ``yaw_rate_deg_s``,
        ``lateral_acceleration_mps2``, ``roll_deg``, ``sideslip_deg`` (kept for up to
        :data:`SERIES_MAX` designs).
    """
    if model not in ("linear", "nonlinear"):
        raise InputError("model", model, "must be 'linear' or 'nonlinear'")
    st = _settings(amplitude_deg=amplitude_deg, lateral_acceleration_g=lateral_acceleration_g,
                   speed_kmh=speed_kmh, ramp_s=ramp_s, duration_s=duration_s)
    if path not in ("auto", "numpy", "numba"):
        raise InputError("path", path, "must be 'auto', 'numpy' or 'numba'")
    veh, scalar = as_batch(vehicle, designs)
    u = st["speed_kmh"] / 3.6
    out = (_linear(veh, u, st, strict) if model == "linear"
           else _nonlinear(veh, u, st, path, strict))
    return _squeeze(out, scalar)


def blank(values, notes, bad, why):
    """Set the values of the designs ``bad`` to NaN and say ``why`` in their notes."""
    if not np.any(bad):
        return
    for k, v in values.items():
        values[k] = np.where(bad, np.nan, v)
    for k in values:
        old = notes.get(k, np.full(bad.shape, "", dtype=object))
        notes[k] = np.where(bad, why, old)


# -- the evaluation, one for both fidelities ---------------------------------------------------
def step_values(t, y, y_ss, fn, t0=0.0):
    """Response time, peak response time and overshoot of step responses (ISO 7401).

    The grid brackets the 90 % crossing and the maximum; Newton's method on the response (the
    crossing) and on its derivative (the peak) then refines them, with the derivatives that
    ``fn`` gives.

    Parameters
    ----------
    t : ndarray (T,)
        Increasing grid of times [s] on which ``y`` is sampled.
    y : ndarray (N, T)
        The responses on the grid.
    y_ss : ndarray (N,)
        Their steady-state values.
    fn : callable
        ``fn(tq)`` -> (y, dy/dt, d²y/dt²) at times ``tq`` (N,) [s], one per design: the closed
        form, or the cubic interpolant of the samples.
    t0 : float
        Time zero (50 % of the steering input) [s].

    Returns
    -------
    dict
        ``response_time_s``, ``peak_time_s`` (NaN without overshoot), ``overshoot_pct``
        (0 without overshoot), each (N,).
    """
    n = y.shape[0]
    rows = np.arange(n)
    with np.errstate(invalid="ignore", divide="ignore"):
        x = y / y_ss[:, None]
    after = t >= t0
    # 90 % crossing: bracketed by the first grid point at or above and the one before
    above = (x >= RESPONSE_LEVEL) & after[None, :]
    i1 = np.argmax(above, axis=1)
    found = above[rows, i1]
    i0 = np.maximum(i1 - 1, 0)
    a, b = t[i0], t[i1]
    xa, xb = x[rows, i0], x[rows, i1]
    with np.errstate(invalid="ignore", divide="ignore"):
        tc = np.where(xb != xa, a + (RESPONSE_LEVEL - xa) * (b - a) / (xb - xa), b)
        for _ in range(NEWTON_STEPS):
            v, dv, _ = fn(tc)
            step = (v / y_ss - RESPONSE_LEVEL) / (dv / y_ss)
            tc = np.clip(tc - np.where(np.isfinite(step), step, 0.0), a, b)
    t_resp = np.where(found, tc - t0, np.nan)
    # peak: the grid's maximum, from the vertex of the parabola through it and its neighbours
    xm = np.where(after[None, :], x, -np.inf)
    ip = np.argmax(xm, axis=1)
    interior = (ip > 0) & (ip < t.size - 1)
    j0, j2 = np.maximum(ip - 1, 0), np.minimum(ip + 1, t.size - 1)
    lo, hi = t[j0], t[j2]
    y0, y1, y2 = x[rows, j0], x[rows, ip], x[rows, j2]
    with np.errstate(invalid="ignore", divide="ignore"):
        h1, h2 = t[ip] - lo, hi - t[ip]
        num = h1**2 * (y1 - y2) - h2**2 * (y1 - y0)
        den = h1 * (y1 - y2) + h2 * (y1 - y0)
        tp = np.clip(np.where(den != 0, t[ip] - 0.5 * num / den, t[ip]), lo, hi)
        for _ in range(NEWTON_STEPS):
            _, dv, d2v = fn(tp)
            step = np.where(d2v < 0, dv / d2v, 0.0)  # a maximum only
            tp = np.clip(tp - np.where(np.isfinite(step), step, 0.0), lo, hi)
        v, _, _ = fn(tp)
    peak = np.maximum(v / y_ss, y1)
    over = interior & (peak > 1.0)
    return {
        "response_time_s": t_resp,
        "peak_time_s": np.where(over, tp - t0, np.nan),
        "overshoot_pct": np.where(over, 100.0 * (peak - 1.0), 0.0),
    }


def _assemble(amp, ss, ev, notes):
    """The values of either fidelity from the steady states and the per-output evaluations
    (:func:`step_values`)."""
    vals = {}
    d = np.rad2deg
    vals["step_steer_deg"] = d(amp)
    with np.errstate(invalid="ignore", divide="ignore"):
        vals["step_yaw_rate_gain"] = ss["yaw_rate"] / amp
        vals["step_lateral_acceleration_gain"] = ss["lateral_acceleration"] / d(amp)
    for k, name in (("yaw_rate", "yaw_rate"), ("lateral_acceleration", "lateral_acceleration")):
        vals[f"step_{name}_response_time_s"] = ev[k]["response_time_s"]
        vals[f"step_{name}_peak_time_s"] = ev[k]["peak_time_s"]
        vals[f"step_{name}_overshoot_pct"] = ev[k]["overshoot_pct"]
    vals["step_tb_factor_s_deg"] = ev["yaw_rate"]["peak_time_s"] * np.abs(d(ss["sideslip"]))
    vals["step_sideslip_steady_deg"] = d(ss["sideslip"])
    vals["step_roll_steady_deg"] = d(ss["roll"])
    vals["step_roll_overshoot_pct"] = ev["roll"]["overshoot_pct"]
    for k in ("yaw_rate", "lateral_acceleration"):
        miss = np.isnan(ev[k]["peak_time_s"])
        if miss.any():
            msg = np.where(miss, "no overshoot: no peak", "")
            notes[f"step_{k}_peak_time_s"] = msg
            if k == "yaw_rate":
                notes["step_tb_factor_s_deg"] = msg
    return vals


def _squeeze(res, scalar):
    if not scalar:
        return res
    def pick(v):
        return np.asarray(v)[0]

    return TestResult(
        procedure=res.procedure, model=res.model,
        values={k: pick(v) for k, v in res.values.items()},
        labels={k: pick(v) for k, v in res.labels.items()},
        series={k: np.asarray(v)[0] for k, v in res.series.items()},
        axis=res.axis, settings=res.settings,
        notes={k: pick(v) for k, v in res.notes.items()})


# -- linear: closed form -----------------------------------------------------------------------
def _poles(den):
    """Poles (N, n) of denominators (N, n + 1) in increasing powers (companion matrices)."""
    n = den.shape[-1] - 1
    comp = np.zeros((den.shape[0], n, n))
    comp[:, 1:, :-1] = np.eye(n - 1)
    comp[:, :, -1] = -den[:, :-1] / den[:, -1:]
    return np.linalg.eigvals(comp)


def _residues(num, den, p):
    """Residues (N, n) of num/den at its simple poles p: num(p)/den'(p)."""
    n = den.shape[-1] - 1
    powers = p[..., None] ** np.arange(n + 1)
    numv = np.einsum("nk,nik->ni", num.astype(complex), powers[..., : num.shape[-1]])
    ddv = np.einsum("nk,nik->ni", (den[:, 1:] * np.arange(1, n + 1)).astype(complex),
                    powers[..., :n])
    return numv / ddv


class _Ramp:
    """The closed-form response of transfer functions with the poles ``p`` (N, n) to a ramp
    of ``ramp`` s from 0 to ``amp`` (N,) starting at t = 0: y = (A/T)(g(t) − g(t − T)) with
    g(τ) = H(0)·τ + Σ c/p² (e^{pτ} − 1) for τ > 0 (its derivatives: the step and the impulse
    response)."""

    def __init__(self, p, amp, ramp):
        self.p, self.k = p, amp / ramp
        self.ramp = ramp

    def exps(self, tq):
        """e^{pτ} at τ = tq and tq − T (1 before the ramp's start / end), (N, K, n) each: the
        second from the first (e^{p(τ−T)} = e^{pτ}·e^{−pT})."""
        tau1 = np.maximum(tq, 0.0)
        tau2 = np.maximum(tq - self.ramp, 0.0)
        e1 = np.exp(self.p[:, None, :] * tau1[..., None])
        e2 = np.where((tq > self.ramp)[..., None],
                      e1 * np.exp(-self.p * self.ramp)[:, None, :], 1.0)
        return (e1, tau1, tq > 0), (e2, tau2, tq > self.ramp)

    def response(self, e, c, h0, orders=3):
        """(y, y', y'')[:orders] (·, N, K) of the output of residues c (N, n), H(0) = h0."""
        out = np.zeros((orders,) + e[0][1].shape)
        coef = [c / self.p**2, c / self.p, c][:orders]
        for sign, (E, tau, on) in zip((1.0, -1.0), e, strict=True):
            for j, cj in enumerate(coef):
                v = (cj[:, None, :] * (E - 1.0 if j < 2 else E)).real.sum(axis=-1)
                if j == 0:
                    v = v + h0[:, None] * tau
                elif j == 1:
                    v = np.where(on, v + h0[:, None], 0.0)
                else:
                    v = np.where(on, v, 0.0)
                out[j] += sign * v
        return out * self.k[None, :, None]


def _linear_kernel(n):
    """The compiled step values (:mod:`rollmatch._kernels.step`) from the policy's batch size
    on, else None (the numpy path)."""
    from rollmatch._kernels.loader import compiled
    from rollmatch._kernels.policy import NUMBA_MIN

    return compiled("step", "linear_step") if n >= NUMBA_MIN["step.linear_step"] else None


def _linear(veh, u, st, strict=True):
    from rollmatch.models.linear import is_stable, linear_model, transfer_functions

    tf = transfer_functions(linear_model(veh, u))

    def flat(x):
        return np.atleast_2d(x)

    den = flat(tf.den)
    n = den.shape[0]
    stable = np.atleast_1d(is_stable(tf.den))
    if not stable.all() and strict:
        bad = np.flatnonzero(~stable)
        raise InputError("designs", f"design(s) {bad[:5].tolist()}",
                         "unstable at this speed: no steady state to step to")
    keys = ("yaw_rate", "lateral_acceleration", "roll", "sideslip")
    h0 = {k: flat(getattr(tf, k))[:, 0] / den[:, 0] for k in keys}
    if st["amplitude_deg"] is None:
        amp = st["lateral_acceleration_g"] * GRAVITY / h0["lateral_acceleration"]
    else:
        amp = np.full(n, np.deg2rad(st["amplitude_deg"]))
    ramp = st["ramp_s"]
    t0 = 0.5 * ramp  # time zero: 50 % of the ramp, from the ramp's start
    end = t0 + st["duration_s"]
    times = np.unique(np.concatenate([np.arange(0.0, min(end, t0 + NEAR_S), GRID_S),
                                      np.arange(t0 + NEAR_S, end, FAR_S), [end]]))
    ss = {k: amp * h0[k] for k in h0}
    kernel = _linear_kernel(n)
    ev = None
    todo = np.ones(n, bool)
    if kernel is not None:
        deg = den.shape[-1]
        nums = np.stack([np.pad(flat(getattr(tf, k)), ((0, 0), (0, deg - flat(getattr(
            tf, k)).shape[-1]))) for k in OUTPUTS], axis=1)
        out = np.empty((n, len(OUTPUTS), 3))
        conv = np.zeros(n, bool)
        with np.errstate(all="ignore"):
            kernel(np.ascontiguousarray(den), np.ascontiguousarray(nums),
                   np.stack([h0[k] for k in OUTPUTS], 1), np.stack([ss[k] for k in OUTPUTS], 1),
                   amp / ramp, ramp, t0, times, RESPONSE_LEVEL, NEWTON_STEPS, out, conv)
        ev = {k: dict(zip(("response_time_s", "peak_time_s", "overshoot_pct"),
                          out[:, j].T.copy(), strict=True)) for j, k in enumerate(OUTPUTS)}
        todo = ~conv
    model = None
    with np.errstate(all="ignore"):
        if todo.any():  # the numpy path (all designs below the kernel's batch, else the rest)
            sub = np.flatnonzero(todo)
            p = _poles(den[sub])
            res = {k: _residues(flat(getattr(tf, k))[sub], den[sub], p) for k in keys}
            model = _Ramp(p, amp[sub], ramp)
            e = model.exps(np.broadcast_to(times, (sub.size, times.size)))

            def fn_of(k):
                def fn(tq):
                    y = model.response(model.exps(tq[:, None]), res[k], h0[k][sub])
                    return y[0, :, 0], y[1, :, 0], y[2, :, 0]
                return fn

            part = {k: step_values(times, model.response(e, res[k], h0[k][sub], orders=1)[0],
                                   ss[k][sub], fn_of(k), t0) for k in OUTPUTS}
            if ev is None:
                ev = part
            else:
                for k in OUTPUTS:
                    for q in ev[k]:
                        ev[k][q][sub] = part[k][q]
        notes = {}
        vals = _assemble(amp, ss, ev, notes)
    blank(vals, notes, ~stable, "unstable at this speed")
    series = {}
    axis = None
    if n <= SERIES_MAX:
        ts = np.arange(0.0, end + 1e-9, SAMPLE_S)
        tt = np.broadcast_to(ts, (n, ts.size))
        with np.errstate(all="ignore"):
            p = _poles(den)
            res = {k: _residues(flat(getattr(tf, k)), den, p) for k in keys}
            model = _Ramp(p, amp, ramp)
            e = model.exps(tt)
            series["steer_deg"] = np.rad2deg(amp[:, None] * np.clip(tt / ramp, 0.0, 1.0))
            for k, name, f in (("yaw_rate", "yaw_rate_deg_s", np.rad2deg(1.0)),
                               ("lateral_acceleration", "lateral_acceleration_mps2", 1.0),
                               ("roll", "roll_deg", np.rad2deg(1.0)),
                               ("sideslip", "sideslip_deg", np.rad2deg(1.0))):
                series[name] = f * model.response(e, res[k], h0[k], orders=1)[0]
        axis = ts - t0
    return TestResult(procedure="step", model="linear", values=vals, series=series, axis=axis,
                      settings=dict(st), notes=notes)


# -- nonlinear: the time-domain model ----------------------------------------------------------
def steady_turns_at(veh, u, ay, path):
    """The steady turns of each design at lateral accelerations ``ay`` (N,) [m/s²], continued
    from straight running in steps of at most 1 m/s², and whether each converged.

    Parameters
    ----------
    veh : Vehicle
        A batch of designs.
    u : float
        Forward speed [m/s].
    ay : ndarray (N,)
        Lateral acceleration of each design's turn [m/s²].
    path : {"auto", "numpy", "numba"}
        The steady-turn solver's path.
    """
    from rollmatch.models.nonlinear import NonlinearVehicle, steady_turns, with_speed

    nv = NonlinearVehicle.from_vehicle(veh, u)
    n = np.shape(ay)[0]
    steps = max(1, int(np.ceil(np.max(np.abs(ay)) / 1.0)))
    nvu = with_speed(nv, np.full(n, u))
    first, ref = steady_turns(nvu, np.full(n, 0.05 / u), path=path)
    z = first.unknowns
    turn = first
    ok = np.ones(n, bool)
    for k in range(1, steps + 1):
        turn, _ = steady_turns(nvu, ay * k / steps / u, z, reference_sign=ref, path=path)
        ok &= turn.converged
        z = turn.unknowns
    return turn, ok


def _nonlinear(veh, u, st, path, strict=True):
    from rollmatch.models.nonlinear import time_response

    n = veh.batch_shape[0]
    if st["amplitude_deg"] is None:
        ay = np.full(n, st["lateral_acceleration_g"] * GRAVITY)
        turn, ok = steady_turns_at(veh, u, ay, path)
        if not ok.all() and strict:
            bad = np.flatnonzero(~ok)
            raise InputError("lateral_acceleration_g", st["lateral_acceleration_g"],
                             f"above the steady-state limit of design(s) {bad[:5].tolist()} "
                             "at this speed (rollmatch test circular --speed-kmh gives it)")
        amp = np.where(ok, turn.steer_sw, 0.0)
        ss_known = {"yaw_rate": turn.yaw_rate, "lateral_acceleration": ay, "roll": turn.roll,
                    "sideslip": turn.lateral_velocity / u}
    else:
        amp = np.full(n, np.deg2rad(st["amplitude_deg"]))
        ss_known = None
        ok = np.ones(n, bool)
    ramp = st["ramp_s"]
    end = LEAD_S + 0.5 * ramp + st["duration_s"]
    samples = int(round(end / SAMPLE_S)) + 1
    unit = StepSteer(amplitude_deg=float(np.rad2deg(1.0)), start_s=LEAD_S, ramp_s=ramp,
                     duration_s=(samples - 1) * SAMPLE_S, samples=samples)
    steer = ScaledInput(unit, amp)
    sim = time_response(veh, steer, u, path="numpy" if path == "numpy" else "auto")
    t = sim.time
    t0 = LEAD_S + 0.5 * ramp
    rec = {"yaw_rate": sim.yaw_rate, "lateral_acceleration": sim.lateral_acceleration,
           "roll": sim.roll, "sideslip": sim.sideslip}
    rec = {k: np.atleast_2d(v) for k, v in rec.items()}
    last = t >= t[-1] - 1.0
    end = {k: v[:, last].mean(axis=1) for k, v in rec.items()}
    ss = ss_known if ss_known is not None else end
    notes = {}
    drift = np.zeros(n, bool)
    for k in ("yaw_rate", "lateral_acceleration"):
        with np.errstate(invalid="ignore", divide="ignore"):
            dev = np.max(np.abs(rec[k][:, last] - ss[k][:, None]), axis=1) / np.abs(ss[k])
        drift |= ~(dev <= SETTLED)
    with np.errstate(all="ignore"):
        ev = {k: step_values(t, rec[k], ss[k], _cubic(t, rec[k]), t0) for k in OUTPUTS}
        vals = _assemble(amp, ss, ev, notes)
    blank(vals, notes, ~ok, "above the steady-state limit: no steady turn at this lateral "
          "acceleration")
    if drift.any():
        notes["step_yaw_rate_gain"] = np.where(
            drift, f"not settled: the record's last second departs > {SETTLED:.0%} from the "
            "steady state (lengthen duration_s)", "")
    series = {}
    axis = None
    if n <= SERIES_MAX:
        axis = t - t0
        series = {"steer_deg": np.rad2deg(np.atleast_2d(steer(t))),
                  "yaw_rate_deg_s": np.rad2deg(rec["yaw_rate"]),
                  "lateral_acceleration_mps2": rec["lateral_acceleration"],
                  "roll_deg": np.rad2deg(rec["roll"]),
                  "sideslip_deg": np.rad2deg(rec["sideslip"])}
    return TestResult(procedure="step", model="nonlinear", values=vals, series=series,
                      axis=axis, settings=dict(st), notes=notes)


def _cubic(t, y):
    """``fn(tq)``: each row of ``y`` (N, T) at its own time tq (N,), with its first two
    derivatives, by the cubic through the four samples around it (Catmull-Rom), t uniform."""
    dt = t[1] - t[0]
    rows = np.arange(y.shape[0])
    T = t.size

    def fn(tq):
        s_ = (tq - t[0]) / dt
        i = np.clip(np.floor(s_).astype(int), 1, T - 3)
        x = s_ - i
        p0, p1, p2, p3 = (y[rows, i + k] for k in (-1, 0, 1, 2))
        a1 = 0.5 * (p2 - p0)
        a2 = 0.5 * (2 * p0 - 5 * p1 + 4 * p2 - p3)
        a3 = 0.5 * (3 * (p1 - p2) + p3 - p0)
        v = p1 + x * (a1 + x * (a2 + x * a3))
        dv = (a1 + x * (2 * a2 + 3 * x * a3)) / dt
        d2v = (2 * a2 + 6 * x * a3) / dt**2
        return v, dv, d2v

    return fn


# -- the procedure and its metrics in the registries -------------------------------------------
def _run(vehicle, designs=None, model="nonlinear", strict=True, **settings):
    return step_steer(vehicle, designs, model=model, strict=strict, **settings)


def _check(model="nonlinear", **settings):
    if model not in ("linear", "nonlinear"):
        raise InputError("model", model, "must be 'linear' or 'nonlinear'")
    _settings(**(setting_defaults(STEP_SETTINGS) | settings))


register_procedure(ProcedureSpec(
    "step", "ISO 7401 step steer", _run,
    settings=setting_defaults(STEP_SETTINGS), models=("linear", "nonlinear"),
    description="the transient response to a steering-wheel ramp", check=_check))
for _key, _unit, _label, _desc in (
    ("step_steer_deg", "deg", "step: steering-wheel angle [deg]",
     "the steering-wheel amplitude of the step (the steady turn's at the target a_y)"),
    ("step_yaw_rate_gain", "1/s", "step: yaw-rate gain [1/s]",
     "steady-state yaw rate per steering-wheel angle, (deg/s)/deg"),
    ("step_lateral_acceleration_gain", "(m/s²)/deg", "step: a_y gain [(m/s²)/deg]",
     "steady-state lateral acceleration per degree of steering-wheel angle"),
    ("step_yaw_rate_response_time_s", "s", "step: yaw-rate response time [s]",
     "time zero (50 % steer) to 90 % of the steady-state yaw rate"),
    ("step_yaw_rate_peak_time_s", "s", "step: yaw-rate peak time [s]",
     "time zero to the yaw rate's maximum (NaN without overshoot)"),
    ("step_yaw_rate_overshoot_pct", "%", "step: yaw-rate overshoot [%]",
     "(maximum − steady state)/steady state of the yaw rate"),
    ("step_lateral_acceleration_response_time_s", "s", "step: a_y response time [s]",
     "time zero to 90 % of the steady-state lateral acceleration"),
    ("step_lateral_acceleration_peak_time_s", "s", "step: a_y peak time [s]",
     "time zero to the lateral acceleration's maximum (NaN without overshoot)"),
    ("step_lateral_acceleration_overshoot_pct", "%", "step: a_y overshoot [%]",
     "(maximum − steady state)/steady state of the lateral acceleration"),
    ("step_tb_factor_s_deg", "s·deg", "step: TB factor [s·deg]",
     "yaw-rate peak time × abs(steady-state sideslip at the CG)"),
    ("step_sideslip_steady_deg", "deg", "step: steady sideslip [deg]",
     "steady-state sideslip angle at the CG"),
    ("step_roll_steady_deg", "deg", "step: steady roll [deg]",
     "steady-state roll angle (> 0 out of the turn)"),
    ("step_roll_overshoot_pct", "%", "step: roll overshoot [%]",
     "(maximum − steady state)/steady state of the roll angle"),
):
    register_metric(MetricSpec(_key, _unit, _label, 1.0, "step", None, _desc))
