"""The public analysis entry points: handling metrics and frequency responses at any fidelity.

These are thin: they turn file-unit options into SI, apply designs, and call the physics of
:mod:`rollmatch.models.linear`, :mod:`rollmatch.models.quasilinear` and :mod:`rollmatch.metrics.handling`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from rollmatch.core.conditions import AMPLITUDE_DEG, FREQUENCY_HZ, SPEED_KMH
from rollmatch.core.errors import InputError
from rollmatch.core.results import OUTPUTS, FrequencyResponse, Metrics, concat_stream
from rollmatch.metrics.added import FunctionResponse, with_added_metrics
from rollmatch.metrics.handling import (
    companion_metrics,
    metrics_from_tf,
    metrics_result,
    six_metrics,
)
from rollmatch.models.linear import is_stable, linear_model, transfer_functions
from rollmatch.models.quasilinear import (
    in_phase_model,
    quasi_linear_analysis,
    quasi_linear_response,
)
from rollmatch.physics.suspension import GRAVITY, roll_stiffness

__all__ = [
    "MODELS",
    "handling_metrics",
    "frequency_response",
    "model_transfer_functions",
    "simulate",
    "stepped_sine",
    "suspension_kinematics",
]

MODELS = ("linear", "quasi-linear", "nonlinear")
CHUNK = 8192  # designs per vectorised chunk (fits the cache; bounded memory)
STEPPED_CHUNK = 256  # (design, frequency) pairs per stepped-sine integration


def _check_number(name, v, lo, hi):
    if not isinstance(v, int | float) or isinstance(v, bool) or not np.isfinite(v):
        raise InputError(name, v, "must be a finite number")
    if not lo <= v <= hi:
        raise InputError(name, v, f"must be in [{lo:g}, {hi:g}]")


def _check_options(model, speed_kmh, frequency_hz, amplitude_deg):
    if model not in MODELS:
        raise InputError("model", model, f"must be one of {', '.join(MODELS)}")
    _check_number("speed_kmh", speed_kmh, 1.0, 400.0)
    for name, v, lo, hi in (
        ("frequency_hz", frequency_hz, 1e-3, 20.0),
        ("amplitude_deg", amplitude_deg, 1e-6, 720.0),
    ):
        _check_number(name, v, lo, hi)


def _apply(vehicle, designs):
    return vehicle if designs is None else vehicle.with_designs(designs)


def model_transfer_functions(
    vehicle,
    *,
    model="quasi-linear",
    speed_kmh=SPEED_KMH,
    frequency_hz=FREQUENCY_HZ,
    amplitude_deg=AMPLITUDE_DEG,
    relaxation_length_mm=0.0,
):
    """Transfer functions of ``vehicle`` at the linear or quasi-linear fidelity (for the
    latter: with the in-phase part of the describing function at ``frequency_hz``, one
    operating point for the whole curve; the metrics and FRFs use the per-frequency one).
    ``relaxation_length_mm`` [mm]: the linear model's tyre lag states (two more poles).

    Returns
    -------
    tf : TransferFunctions
    extra : dict
        Per-design by-products (effective cornering stiffness for the quasi-linear model).
    """
    u = speed_kmh / 3.6
    if model == "linear":
        lm = linear_model(vehicle, u, relaxation_length=relaxation_length_mm * 1e-3)
        return transfer_functions(lm), {}
    lm, op = in_phase_model(vehicle, u, np.deg2rad(amplitude_deg), frequency_hz)
    return transfer_functions(lm), _operating_point_extra(op)


def _operating_point_extra(op):
    return {
        "front_cornering_stiffness_n_per_rad": np.real(op.front_cornering_stiffness),
        "rear_cornering_stiffness_n_per_rad": np.real(op.rear_cornering_stiffness),
        "ay_amplitude_m_s2": op.lateral_acceleration,
    }


def handling_metrics(
    vehicle,
    designs=None,
    *,
    model="quasi-linear",
    speed_kmh=SPEED_KMH,
    frequency_hz=FREQUENCY_HZ,
    amplitude_deg=AMPLITUDE_DEG,
    method="sweep",
    sweep=None,
    step_s=None,
    relaxation_length_mm=0.0,
    backend=None,
    chunk=None,
    progress=None,
) -> Metrics:
    """The six handling metrics (paper eq. 61) of a vehicle or of a batch of designs.

    Parameters
    ----------
    vehicle : Vehicle
        From :func:`rollmatch.load_vehicle`.
    designs : array_like, shape (N, 4), optional
        Rows of (front spring [N/mm], rear spring [N/mm], front bar [N·m/rad], rear bar
        [N·m/rad]); None evaluates the vehicle as it is.
    model : {"quasi-linear", "linear", "nonlinear"}
        Fidelity (``docs/interfaces.md``).
    speed_kmh, frequency_hz, amplitude_deg : float
        Manoeuvre: speed [km/h], metric frequency [Hz], steering-wheel amplitude [deg] (the
        linear model has none).
    method : {"sweep", "stepped"}
        Nonlinear only: the paper's swept sine (its H1 estimate) or the stepped sine
        (:func:`stepped_sine`; f4 from a 0.1 Hz grid on 0.2–2 Hz refined by a parabola through
        the three highest of five points 0.025 Hz apart; ``yaw_peak_ratio`` against the
        quasi-static (0.05 Hz) gain of the same test).
    sweep : SineSweep, optional
        Nonlinear only: the swept-sine input (default the paper's Table 2 at
        ``amplitude_deg``).
    step_s : float, optional
        Nonlinear only: internal RK4 step [s] (default 0.025 s).
    relaxation_length_mm : float
        Every fidelity: tyre relaxation length [mm] (0: none), a first-order lag
        of each tyre's force behind its slip (the linear model: two lag states, τ = σ/u; the
        quasi-linear model: 1/(1 + jω σ/u) at every frequency).
    backend : Backend, optional
        Nonlinear only: where chunks of designs are simulated (local or Dask).
    chunk : int, optional
        Nonlinear only: designs per backend task [-].
    progress : callable, optional
        Nonlinear only: called with the fraction done (0–1).

    Returns
    -------
    Metrics
        Arrays of shape (N,) (or scalars without ``designs``).
    """
    nonlinear_options = {
        k: v for k, v in dict(sweep=sweep, step_s=step_s, backend=backend, chunk=chunk,
                              progress=progress).items() if v is not None
    }
    if relaxation_length_mm and model == "nonlinear":
        nonlinear_options["relaxation_length_mm"] = relaxation_length_mm
    elif relaxation_length_mm:
        _check_number("relaxation_length_mm", relaxation_length_mm, 0.0, 5000.0)
    if model != "nonlinear" and (nonlinear_options or method != "sweep"):
        raise InputError(", ".join(sorted(nonlinear_options) or ["method"]), model,
                         "apply only with model='nonlinear'")
    if method not in ("sweep", "stepped"):
        raise InputError("method", method, "must be 'sweep' or 'stepped'")
    if model == "nonlinear" and method == "stepped":
        _check_options(model, speed_kmh, frequency_hz, amplitude_deg)
        unused = sorted(set(nonlinear_options) - {"step_s"})
        if unused:
            raise InputError(", ".join(unused), method, "apply only with method='sweep'")
        return _stepped_metrics(vehicle, designs, frequency_hz, amplitude_deg, speed_kmh,
                                nonlinear_options.get("step_s", 0.025))
    _check_options(model, speed_kmh, frequency_hz, amplitude_deg)
    if model == "nonlinear":
        from rollmatch.manoeuvres.sweep import sine_sweep

        return sine_sweep(
            vehicle, designs, amplitude_deg=amplitude_deg, speed_kmh=speed_kmh,
            frequency_hz=frequency_hz, coherence=False, metrics_only=True, **nonlinear_options,
        ).metrics
    if designs is not None:
        x = np.asarray(designs, dtype=float)
        if x.ndim == 2 and x.shape[0] > CHUNK:
            # chunk by chunk into the final arrays: memory is the result plus one chunk
            parts = (
                handling_metrics(vehicle, x[i : i + CHUNK], model=model, speed_kmh=speed_kmh,
                                 frequency_hz=frequency_hz, amplitude_deg=amplitude_deg,
                                 relaxation_length_mm=relaxation_length_mm)
                for i in range(0, x.shape[0], CHUNK)
            )
            return concat_stream(parts, x.shape[0])
    veh = _apply(vehicle, designs)
    ql = None
    if model == "linear":
        tf, extra = model_transfer_functions(
            veh, model=model, speed_kmh=speed_kmh, frequency_hz=frequency_hz,
            amplitude_deg=amplitude_deg, relaxation_length_mm=relaxation_length_mm)
    else:
        ql = quasi_linear_analysis(veh, speed_kmh / 3.6, np.deg2rad(amplitude_deg), frequency_hz,
                                   relaxation_length=relaxation_length_mm * 1e-3)
        tf = ql.transfer_functions
        if tf is None:
            tf = transfer_functions(ql.in_phase_model)
        extra = _operating_point_extra(ql.op)
    # a pole in the right half-plane, or a body that would roll over under its own weight at
    # standstill (K_phi <= m_s*g*h_s; the moving car's roll steer can mask it in the model)
    k_phi = roll_stiffness(veh).total
    stable = is_stable(tf.den) & (k_phi > veh.sprung_mass * GRAVITY * veh.sprung_cg_above_roll_axis)
    if designs is None and not np.all(stable):
        raise InputError(
            f"{vehicle.source}: vehicle", vehicle.name,
            _instability_reason(veh, speed_kmh, model, extra, amplitude_deg),
        )
    if ql is not None and ql.in_phase_metrics is not None:
        # the compiled analysis computed them on the way to f4 (the same kernel, the same
        # transfer functions and frequency: what metrics_from_tf would give)
        m = metrics_result({**ql.in_phase_metrics, "yaw_resonance_hz": ql.yaw_resonance_hz},
                           frequency_hz, model, stable, extra)
    else:
        m = metrics_from_tf(tf, frequency_hz=frequency_hz, model=model, stable=stable,
                            extra=extra,
                            yaw_resonance_hz=None if ql is None else ql.yaw_resonance_hz)
    if ql is not None:
        m = _describing_function_metrics(m, ql, tf, frequency_hz, stable)
    from rollmatch.physics.suspension import roll_damping

    ixo = veh.roll_inertia + veh.sprung_mass * veh.sprung_cg_above_roll_axis**2
    k_eff = np.maximum(k_phi - veh.sprung_mass * GRAVITY * veh.sprung_cg_above_roll_axis, 1e-9)
    c_phi = sum(roll_damping(a.damper_rate, a.damper_motion_ratio, a.track)
                for a in (veh.front, veh.rear))
    roll_hz = np.sqrt(k_eff / ixo) / (2 * np.pi)
    roll_zeta = c_phi / (2 * np.sqrt(k_eff * ixo))
    comp = companion_metrics(tf, m.yaw_resonance_hz, veh.wheelbase, veh.steering_ratio, roll_hz,
                             roll_zeta, GRAVITY)
    if ql is not None:  # the peak ratio and gradients of the same describing function
        comp.update(_steady_companions(ql, veh, speed_kmh / 3.6))
    comp = {k: np.where(stable, v, np.nan) for k, v in comp.items()}
    m = dataclasses.replace(m, extra={**m.extra, **comp})
    if ql is None:  # the added metrics (the registry's) from the same response
        def at(f):
            return {k: v[..., 0] for k, v in tf.evaluate(np.array([2j * np.pi * f])).items()}
    else:
        def at(f):
            h = quasi_linear_response(veh, speed_kmh / 3.6, np.deg2rad(amplitude_deg), [f],
                                      relaxation_length=relaxation_length_mm * 1e-3)
            return {k: v[..., 0] for k, v in h.items()}
    return with_added_metrics(m, FunctionResponse(model, float(frequency_hz), at))


def _describing_function_metrics(m, ql, tf, frequency_hz, stable):
    """The quasi-linear metrics from the describing function's own response at the metric
    frequency (complex stiffnesses: the force's phase to the slip) and its per-frequency f4.
    The phases take their branch from the in-phase model's transfer functions, followed from
    f = 0 by :func:`metrics_from_tf`; the describing function adds the (small) angle between
    the two responses."""
    h = ql.response
    h_tf = {k: v[..., 0] for k, v in tf.evaluate(np.array([2j * np.pi * frequency_hz])).items()}
    w = 2 * np.pi * frequency_hz
    ph_ay_tf = -m.ay_delay_s * w  # the in-phase model's phases, followed from f = 0
    ph_r_tf = ph_ay_tf + m.yaw_ay_delay_s * w
    # plus the angle between the describing function's response and the in-phase model's
    ph_ay = ph_ay_tf + np.angle(h["lateral_acceleration"] / h_tf["lateral_acceleration"])
    ph_r = ph_r_tf + np.angle(h["yaw_rate"] / h_tf["yaw_rate"])
    out = six_metrics(frequency_hz, {k: np.abs(h[k]) for k in ("yaw_rate", "roll", "sideslip")},
                      ph_ay, ph_r, ql.yaw_resonance_hz)
    return metrics_result(out, frequency_hz, m.model, stable, m.extra)


def _steady_companions(ql, veh, u):
    """yaw_peak_ratio and the steady-state gradients from the describing function's own
    quasi-static (f → 0) response at the manoeuvre's amplitude (as the stepped sine's)."""
    q = ql.steady
    with np.errstate(divide="ignore", invalid="ignore"):
        k_us = (1.0 / (veh.steering_ratio * np.abs(q["yaw_rate"])) - veh.wheelbase / u) / u
        roll_grad = np.abs(q["roll"]) / np.abs(q["lateral_acceleration"])
        ratio = ql.peak_gain / np.abs(q["yaw_rate"])
    return {"yaw_peak_ratio": ratio,
            "understeer_gradient_deg_per_g": np.rad2deg(k_us) * GRAVITY,
            "roll_gradient_deg_per_g": np.rad2deg(roll_grad) * GRAVITY}


def _stepped_metrics(vehicle, designs, frequency_hz, amplitude_deg, speed_kmh, step_s):
    """The six metrics (and ``yaw_peak_ratio``) from stepped sines of the nonlinear model."""
    grid = np.round(np.arange(0.2, 2.0 + 1e-9, 0.1), 10)
    f = np.unique(np.concatenate([grid, [frequency_hz], np.geomspace(0.05, frequency_hz, 4)]))
    S = stepped_sine(vehicle, f, designs, amplitude_deg=amplitude_deg, speed_kmh=speed_kmh,
                     step_s=step_s)
    single = designs is None and not vehicle.batch_shape
    r = np.atleast_2d(S.yaw_rate)
    gr = np.abs(r[:, np.isin(f, grid)])
    i = np.argmax(gr, axis=1)
    inner = (i > 0) & (i < grid.size - 1)
    fpk = grid[np.clip(i, 0, grid.size - 1)]
    n, pick = _design_rows(vehicle, designs)
    # refine: five points 0.025 Hz apart around each grid peak, parabola through the top three
    df = 0.025
    local = fpk[:, None] + df * np.arange(-2, 3)[None, :]
    f4 = np.full(n, np.nan)
    peak_gain = np.full(n, np.nan)
    j = np.flatnonzero(inner)  # every design's own local grid, all in one batch
    if j.size:
        h, _, _ = _stepped_pairs(pick, np.repeat(j, 5), local[j].ravel(), amplitude_deg,
                                 speed_kmh, step_s, 1e-4)
        g = np.abs(h["yaw_rate"]).reshape(j.size, 5)
        k = np.clip(np.argmax(g, axis=1), 1, 3)
        y0, y1, y2 = (np.take_along_axis(g, (k + o)[:, None], 1)[:, 0] for o in (-1, 0, 1))
        den = y0 - 2 * y1 + y2
        with np.errstate(divide="ignore", invalid="ignore"):
            shift = np.where(den < 0, 0.5 * (y0 - y2) / den, 0.0)
        f4[j] = local[j, k] + shift * df
        peak_gain[j] = y1 - 0.25 * (y0 - y2) * shift
    # ISO 7401's steady-state gain: the quasi-static end of the same test (0.05 Hz, whose
    # first harmonic is the describing function of the steady-state curve at this amplitude)
    static = np.abs(r[:, 0])
    k0 = int(np.flatnonzero(np.isclose(f, frequency_hz))[0])

    def at(h):
        return np.atleast_2d(h)[:, k0]

    ph = {k: np.unwrap(np.angle(np.atleast_2d(getattr(S, k))), axis=1)[:, k0]
          for k in ("yaw_rate", "lateral_acceleration")}
    settled = np.all(np.atleast_2d(S.settled), axis=1)
    out = six_metrics(frequency_hz, {"yaw_rate": np.abs(at(S.yaw_rate)),
                                     "roll": np.abs(at(S.roll)),
                                     "sideslip": np.abs(at(S.sideslip))},
                      ph["lateral_acceleration"], ph["yaw_rate"], f4)
    # steady-state gradients from the quasi-static (0.05 Hz) point: δ = l·r/u + K·a_y
    u = speed_kmh / 3.6
    q = {k: np.atleast_2d(getattr(S, k))[:, 0] for k in ("yaw_rate", "roll", "lateral_acceleration")}
    with np.errstate(divide="ignore", invalid="ignore"):
        k_us = (1.0 / (vehicle.steering_ratio * np.abs(q["yaw_rate"])) - vehicle.wheelbase / u) / u
        roll_grad = np.abs(q["roll"]) / np.abs(q["lateral_acceleration"])
    extra = {"yaw_peak_ratio": peak_gain / static, "settled": settled,
             "understeer_gradient_deg_per_g": np.rad2deg(k_us) * GRAVITY,
             "roll_gradient_deg_per_g": np.rad2deg(roll_grad) * GRAVITY,
             "distortion_yaw_rate": at(S.distortion["yaw_rate"])}
    m = metrics_result(out, frequency_hz, "nonlinear-stepped", extra=extra)
    if single:
        m = m[0]

    def at_f(f):  # the added metrics: a stepped sine at each frequency they ask for
        s = stepped_sine(vehicle, [f], designs, amplitude_deg=amplitude_deg,
                         speed_kmh=speed_kmh, step_s=step_s)
        return {k: np.asarray(getattr(s, k))[..., 0] for k in OUTPUTS}

    return with_added_metrics(m, lambda: FunctionResponse(m.model, m.frequency_hz, at_f))


def _instability_reason(vehicle, speed_kmh, model="linear", extra=None, amplitude_deg=None):
    """Explain why a single vehicle is unstable at ``speed_kmh`` in ``model``."""
    from rollmatch.models.linear import understeer_gradient

    lm = linear_model(vehicle, speed_kmh / 3.6)
    where = ""
    if model == "quasi-linear" and extra:
        cf = extra["front_cornering_stiffness_n_per_rad"]
        cr = extra["rear_cornering_stiffness_n_per_rad"]
        k_lin = float(understeer_gradient(lm))
        lm = lm.with_cornering_stiffness(cf, cr)
        where = (f" at the manoeuvre's amplitude ({amplitude_deg:g} deg: effective axle cornering "
                 f"stiffness front {float(cf) / 1e3:.0f}, rear {float(cr) / 1e3:.0f} kN/rad; "
                 f"{np.rad2deg(k_lin) * GRAVITY:+.2f} deg/g at small amplitude)")
    k = float(understeer_gradient(lm))
    wb = float(vehicle.wheelbase)
    if k < 0:
        v_crit = np.sqrt(wb / -k) * 3.6
        if speed_kmh >= v_crit:
            hint = "use a smaller steering amplitude, or" if where else ""
            return (f"oversteers{where} (understeer gradient {np.rad2deg(k) * GRAVITY:.2f} deg/g) "
                    f"and is unstable above its critical speed {v_crit:.0f} km/h (requested "
                    f"{speed_kmh:g} km/h); {hint} move the balance rearwards or stiffen the rear "
                    "tyres").replace(";  ", "; ")
    return (f"is dynamically unstable at {speed_kmh:g} km/h{where} (a pole of the "
            "lateral/yaw/roll model in the right half-plane); check roll stiffness and damping")


def frequency_response(
    vehicle,
    frequencies_hz,
    designs=None,
    *,
    model="quasi-linear",
    speed_kmh=SPEED_KMH,
    frequency_hz=FREQUENCY_HZ,
    amplitude_deg=AMPLITUDE_DEG,
    relaxation_length_mm=0.0,
) -> FrequencyResponse:
    """Complex FRFs of r, φ, β, a_y per rad of steering-wheel angle, batched.

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle.
    frequencies_hz : array_like, shape (F,)
        Frequencies [Hz], > 0.
    designs : array_like, shape (N, 4), optional
        Design rows (front/rear spring [N/mm], front/rear bar [N·m/rad]); the result then has
        shape (N, F).
    model : {"quasi-linear", "linear", "nonlinear"}
        Fidelity; the quasi-linear model is its describing function at ``amplitude_deg`` with
        every frequency's own operating point (docs/quasi-linear.md); ``"nonlinear"`` is the
        stepped sine (:func:`stepped_sine`).
    speed_kmh : float
        Forward speed [km/h].
    frequency_hz : float
        Metric frequency [Hz], checked but not used here (each frequency is its own
        operating point).
    amplitude_deg : float
        Steering-wheel amplitude of the quasi-linear operating point and of the stepped sine
        [deg].
    relaxation_length_mm : float
        Linear and quasi-linear: tyre relaxation length [mm] (0: none; see
        :func:`handling_metrics`).
    """
    _check_options(model, speed_kmh, frequency_hz, amplitude_deg)
    f = _check_frequencies(frequencies_hz)
    _check_number("relaxation_length_mm", relaxation_length_mm, 0.0, 5000.0)
    if relaxation_length_mm and model == "nonlinear":
        raise InputError("relaxation_length_mm", relaxation_length_mm,
                         "applies to frequency_response with model='linear' or 'quasi-linear' "
                         "(the stepped sine has no tyre lag)")
    if model == "nonlinear":
        return stepped_sine(vehicle, f, designs, amplitude_deg=amplitude_deg,
                            speed_kmh=speed_kmh)
    veh = _apply(vehicle, designs)
    if model == "quasi-linear":
        h = quasi_linear_response(veh, speed_kmh / 3.6, np.deg2rad(amplitude_deg), f,
                                  relaxation_length=relaxation_length_mm * 1e-3)
        return FrequencyResponse(frequency_hz=f, model=model, **h)
    tf, _ = model_transfer_functions(veh, model=model, speed_kmh=speed_kmh,
                                     frequency_hz=frequency_hz, amplitude_deg=amplitude_deg,
                                     relaxation_length_mm=relaxation_length_mm)
    h = tf.evaluate(2j * np.pi * f)
    return FrequencyResponse(frequency_hz=f, model=model, **h)


def _check_frequencies(frequencies_hz, lo=0.0, hi=np.inf):
    f = np.asarray(frequencies_hz, dtype=float)
    if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= lo) \
            or np.any(f > hi):
        raise InputError("frequencies_hz", frequencies_hz,
                         f"must be a 1-D array of values in ({lo:g}, {hi:g}] Hz")
    return f


def _design_rows(vehicle, designs):
    """``(n, rows)``: the number of designs and ``rows(index) -> Vehicle`` of those designs
    (repeats allowed), from design rows (N, 4), a batch of vehicles (``designs`` None) or one
    vehicle (n = 1)."""
    if designs is not None:
        X = np.asarray(designs, dtype=float).reshape(-1, 4)
        return X.shape[0], lambda idx: vehicle.with_designs(X[idx])
    if vehicle.batch_shape:
        return vehicle.batch_shape[0], vehicle.take
    X = vehicle.design()[None]
    return 1, lambda idx: vehicle.with_designs(X[idx])


def _stepped_pairs(rows, d, f, amplitude_deg, speed_kmh, step_s, tol):
    """Stepped sines of (design, frequency) pairs (the designs ``d``, the vehicles of
    ``rows`` of :func:`_design_rows`), in bounded memory and time: pairs in groups of
    frequencies within a factor 2 of each other (each group's record length and sampling
    follow its own lowest and highest frequency), at most STEPPED_CHUNK pairs per
    integration. Returns flat arrays in the order of the pairs."""
    from rollmatch.manoeuvres.sweep import stepped_sine_response

    e = f.size
    H = {k: np.zeros(e, complex) for k in FrequencyResponse.OUTPUTS}
    dist = {k: np.zeros(e) for k in FrequencyResponse.OUTPUTS}
    settled = np.zeros(e, bool)
    order = np.argsort(f, kind="stable")
    start = 0
    for i in range(1, e + 1):
        if i < e and f[order[i]] <= 2.0 * f[order[start]]:
            continue
        group = order[start:i]
        start = i
        for c in range(0, group.size, STEPPED_CHUNK):
            idx = group[c : c + STEPPED_CHUNK]
            h, dd, ok = stepped_sine_response(rows(d[idx]), f[idx],
                                              amplitude_deg=amplitude_deg,
                                              speed_kmh=speed_kmh, step_s=step_s, tol=tol)
            for k in H:
                H[k][idx], dist[k][idx] = h[k], dd[k]
            settled[idx] = ok
    return H, dist, settled


def stepped_sine(
    vehicle,
    frequencies_hz,
    designs=None,
    *,
    speed_kmh=SPEED_KMH,
    amplitude_deg=AMPLITUDE_DEG,
    step_s=0.025,
    tol=1e-4,
) -> FrequencyResponse:
    """The nonlinear model's FRF by stepped sine (ISO 7401 continuous sinusoidal input): a
    steady sine at each frequency, first harmonic of the response; the reference the other
    fidelities are checked against.

    All designs × frequencies run in one batched integration (:mod:`rollmatch.models.nonlinear`);
    each response is measured once it has settled — its first harmonic over the last two
    periods differs from that of the two periods before by less than ``tol`` — with the
    harmonic distortion (2nd, 3rd harmonics) reported (:func:`rollmatch.manoeuvres.sweep.stepped_sine_response`).

    Parameters
    ----------
    vehicle : Vehicle
        From :func:`rollmatch.load_vehicle`.
    frequencies_hz : array_like, shape (F,)
        Frequencies [Hz], in (0, 10].
    designs : array_like, shape (N, 4), optional
        Design rows (front/rear spring [N/mm], front/rear bar [N·m/rad]); the result then has
        shape (N, F).
    speed_kmh : float
        Forward speed [km/h].
    amplitude_deg : float
        Steering-wheel amplitude [deg].
    step_s : float
        Internal RK4 step [s] (capped at 1/20 of the shortest period).
    tol : float
        Settling tolerance on the first harmonic [-].

    Returns
    -------
    FrequencyResponse
        Per rad of steering-wheel angle, ``model="nonlinear-stepped"``, with ``distortion``
        and ``settled``.
    """
    _check_number("speed_kmh", speed_kmh, 1.0, 400.0)
    _check_number("amplitude_deg", amplitude_deg, 1e-6, 720.0)
    _check_number("tol", tol, 1e-9, 0.1)
    f = _check_frequencies(frequencies_hz, hi=10.0)
    n, pick = _design_rows(vehicle, designs)
    m = f.size
    rows, cols = np.repeat(np.arange(n), m), np.tile(np.arange(m), n)
    h, d, ok = _stepped_pairs(pick, rows, f[cols], amplitude_deg, speed_kmh, step_s, tol)
    H = {k: v.reshape(n, m) for k, v in h.items()}
    dist = {k: v.reshape(n, m) for k, v in d.items()}
    settled = ok.reshape(n, m)
    shape = (m,) if designs is None and not vehicle.batch_shape else (n, m)
    return FrequencyResponse(
        frequency_hz=f, model="nonlinear-stepped",
        **{k: v.reshape(shape) for k, v in H.items()},
        distortion={k: v.reshape(shape) for k, v in dist.items()},
        settled=settled.reshape(shape),
    )


def simulate(
    vehicle,
    steer,
    designs=None,
    *,
    speed_kmh=SPEED_KMH,
    step_s=0.025,
    relaxation_length_mm=0.0,
    progress=None,
):
    """Time response of the nonlinear vehicle to a steering input, batched over designs.

    Fixed-step RK4 with Magic Formula (or linear) tyres and per-wheel loads
    (:mod:`rollmatch.models.nonlinear`), states at the steer's output times from Hermite
    interpolation between steps.

    Parameters
    ----------
    vehicle : Vehicle
        From :func:`rollmatch.load_vehicle`.
    steer : object
        The steering input: ``steer.time()`` gives the uniform output times [s] and
        ``steer(t)`` the steering-wheel angle [rad], e.g. :class:`rollmatch.SineSweep`,
        :class:`rollmatch.StepSteer`.
    designs : array_like, shape (N, 4), optional
        Design rows (front/rear spring [N/mm], front/rear bar [N·m/rad]).
    speed_kmh : float
        Forward speed [km/h].
    step_s : float
        Internal RK4 step [s].
    relaxation_length_mm : float
        Tyre relaxation length [mm] (0: none).
    progress : callable, optional
        Called with the fraction done (0–1) now and then.

    Returns
    -------
    SimulationResult
        Time series, arrays (N, T) (or (T,) without ``designs``).
    """
    from rollmatch.models.nonlinear import time_response

    _check_number("speed_kmh", speed_kmh, 1.0, 400.0)
    _check_number("relaxation_length_mm", relaxation_length_mm, 0.0, 5000.0)
    if not (callable(steer) and callable(getattr(steer, "time", None))):
        raise InputError("steer", type(steer).__name__,
                         "must have time() [s] and be callable with t -> angle [rad]")
    return time_response(_apply(vehicle, designs), steer, speed_kmh / 3.6, step_s=step_s,
                         relaxation_length=relaxation_length_mm * 1e-3,
                         progress=progress)


def suspension_kinematics(vehicle, travel_mm=80.0, points=41, roll_deg=4.0):
    """Kinematic curves of the axles that a vehicle file gives as hardpoints.

    Parameters
    ----------
    vehicle : Vehicle
        With ``[front.hardpoints]`` and/or ``[rear.hardpoints]`` (e.g. the preset
        ``paper-sedan-hardpoints``).
    travel_mm : float
        Wheel travel each way from design height [mm] (bump and rebound).
    points : int
        Travel points (and roll angles) [-], odd so that the design height is one.
    roll_deg : float
        Body roll each way [deg] for the opposite-wheel roll curves.

    Returns
    -------
    SuspensionKinematics

    Raises
    ------
    InputError
        Without hardpoints, for options out of range, or where the linkage cannot close
        (naming the rod and the travel).
    """
    import pandas as pd

    from rollmatch.core.results import SuspensionKinematics
    from rollmatch.physics.kinematics import (
        DoubleWishbone,
        eq5_motion_ratio,
        lumped_kinematics,
        roll_kinematics,
        solve_kinematics,
    )

    if not getattr(vehicle, "hardpoints", None):
        raise InputError("vehicle", getattr(vehicle, "source", vehicle),
                         "has no [front.hardpoints] or [rear.hardpoints] table (the preset "
                         "paper-sedan-hardpoints has both)")
    if vehicle.batch_shape:
        raise InputError("vehicle", vehicle.batch_shape, "must be a single vehicle")
    _check_number("travel_mm", travel_mm, 1.0, 300.0)
    _check_number("roll_deg", roll_deg, 0.1, 15.0)
    if isinstance(points, bool) or not isinstance(points, int | np.integer) or not (
            3 <= points <= 2001 and points % 2 == 1):
        raise InputError("points", points, "must be an odd integer in [3, 2001]")
    travel = np.linspace(-travel_mm, travel_mm, points) * 1e-3
    phis = np.linspace(-roll_deg, roll_deg, points)
    curves, rolls, stiff, summary = [], [], [], {}
    mid = points // 2
    for ax, geom in vehicle.hardpoints.items():
        axle = getattr(vehicle, ax)
        k = solve_kinematics(geom, travel)
        df = k.to_frame()
        df.insert(0, "axle", ax)
        curves.append(df)
        r = roll_kinematics(geom, axle.track, phis, ax)
        rolls.append(pd.DataFrame({
            "axle": ax, "roll_deg": phis, "steer_deg": np.degrees(r.steer),
            "roll_steer": r.roll_steer, "inclination_deg": np.degrees(r.inclination),
            "roll_camber": r.roll_camber, "roll_center_y_mm": r.roll_center[:, 0] * 1e3,
            "roll_center_z_mm": r.roll_center[:, 1] * 1e3,
        }))
        lump = lumped_kinematics(geom, axle.track, ax)
        summary[ax] = {
            "type": geom.TYPE,
            "spring_motion_ratio": lump["spring_motion_ratio"],
            "damper_motion_ratio": lump["damper_motion_ratio"],
            "roll_center_height_mm": lump["roll_center_height"] * 1e3,
            "roll_steer": lump["roll_steer"],
            "roll_camber": lump["roll_camber"],
            "camber_gain_deg_per_mm": float(np.degrees(k.camber_gain[mid]) * 1e-3),
            "bump_steer_deg_per_mm": float(np.degrees(k.toe_gain[mid]) * 1e-3),
        }
        if isinstance(geom, DoubleWishbone):
            e = eq5_motion_ratio(geom)
            summary[ax]["eq5_motion_ratio"] = e.motion_ratio
            summary[ax]["eq5_levers_mm"] = {"c": e.c * 1e3, "p": e.p * 1e3, "n1": e.n1 * 1e3,
                                            "n2": e.n2 * 1e3}
            summary[ax]["eq5_gamma_deg"] = float(np.degrees(e.gamma))
    scales = np.linspace(0.5, 2.0, 31)
    base = vehicle.design()
    for ax in ("front", "rear"):
        for varied, col in (("spring", 0 if ax == "front" else 1), ("bar", 2 if ax == "front" else 3)):
            X = np.tile(base, (scales.size, 1))
            X[:, col] = base[col] * scales
            rs = roll_stiffness(vehicle.with_designs(X))
            stiff.append(pd.DataFrame({
                "axle": ax, "varied": varied, "value": X[:, col],
                "suspension_nm_per_rad": np.asarray(getattr(rs, f"{ax}_suspension")),
                "axle_nm_per_rad": np.asarray(getattr(rs, ax)),
            }))
    return SuspensionKinematics(curves=pd.concat(curves, ignore_index=True),
                                roll=pd.concat(rolls, ignore_index=True),
                                roll_stiffness=pd.concat(stiff, ignore_index=True),
                                summary=summary)
