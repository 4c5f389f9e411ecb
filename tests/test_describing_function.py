"""The quasi-linear model as a per-frequency describing function: checks against independent
truths (the FFT of the tyre's own force history, a golden-section search, the stepped sine of
the nonlinear model, the load-transfer formula written out)."""

from __future__ import annotations

import numpy as np
import pytest
from _describing_reference import effective_axle_cornering_stiffness

import rollmatch as rm
from rollmatch._kernels.policy import NUMBA_MIN
from rollmatch.models import quasilinear as ql
from rollmatch.physics.suspension import axle_parameters
from rollmatch.physics.tires import axle_force_harmonic

U = 100 / 3.6
AMP = np.deg2rad(24.5)


def fft_first_harmonic(tire, fz, dfz, alpha, gamma, n=4096):
    """The first harmonic of the axle force from its sampled history over one period (FFT)."""
    t = 2 * np.pi * np.arange(n) / n
    e = np.exp(1j * t)
    a, g, d = ((x * e).real for x in (alpha, gamma, dfz))
    force = sum(tire.lateral_force(np.maximum(fz + s * d, 0.0), a, g, offsets=False)
                for s in (1.0, -1.0))
    return 2.0 * np.fft.fft(force)[1] / n


@pytest.mark.parametrize(
    ("dfz", "alpha", "gamma", "nodes", "rel"),
    [
        # camber: K_ya's |sin γ| term (4.E25, PKY3) has a kink where γ changes sign
        (1200 * np.exp(-0.4j), np.deg2rad(2.1), np.deg2rad(1.4) * np.exp(-0.9j), 12, 5e-6),
        (900 * np.exp(0.3j), np.deg2rad(5.0) * np.exp(0.2j), 0.0, 12, 1e-7),
        # a lifted inner wheel: a kink in the integrand, second-order convergence
        (5000 * np.exp(-0.2j), np.deg2rad(3.0), np.deg2rad(2.0) * np.exp(-0.5j), 96, 1e-4),
    ],
)
def test_axle_force_harmonic_is_the_fft_of_the_force_history(veh, dfz, alpha, gamma, nodes,
                                                             rel):
    fz = 4400.0
    got = axle_force_harmonic(veh.tire, fz, dfz, alpha, gamma, n=nodes)
    ref = fft_first_harmonic(veh.tire, fz, dfz, alpha, gamma)
    assert abs(got - ref) <= rel * abs(ref)


def test_in_phase_harmonic_is_the_effective_stiffness(veh):
    """All inputs in phase, no camber: the force is in phase with the slip and its amplitude
    over the slip's is the in-phase describing function of tires.py."""
    fz, dfz, alpha = 4380.0, 1180.0, np.deg2rad(2.07)
    f1 = axle_force_harmonic(veh.tire, fz, dfz, alpha, 0.0, n=12)
    assert abs(f1.imag) <= 1e-12 * abs(f1)
    c = effective_axle_cornering_stiffness(veh.tire, fz, dfz, alpha, n=32)
    assert f1.real / alpha == pytest.approx(float(c), rel=1e-9)


def test_load_transfer_out_of_phase_gives_a_quadrature_force(veh):
    """A load transfer lagging the slip makes the concave load sensitivity act later in the
    cycle: the force gets a component in quadrature with the slip (a delay)."""
    fz, alpha = 4380.0, np.deg2rad(2.0)
    lag = axle_force_harmonic(veh.tire, fz, 1500 * np.exp(-0.5j), alpha, 0.0)
    lead = axle_force_harmonic(veh.tire, fz, 1500 * np.exp(0.5j), alpha, 0.0)
    assert lag.imag != 0 and lag.imag == pytest.approx(-lead.imag, rel=1e-9)
    assert lag.real == pytest.approx(lead.real, rel=1e-12)


def test_fixed_point_reproduces_its_own_tyre_forces(veh):
    """At the converged operating point, the tyre forces of the model's own response (slip,
    camber and load transfer histories, FFT) over the slip are the model's stiffnesses; the
    load transfer is the axle formula K·φ + C·p + (m_s h_rc + m_u h_u)·a_y over the track,
    written out here."""
    res = ql.quasi_linear_analysis(veh, U, AMP, 0.5)
    model, op = res.model, res.op
    assert np.all(op.converged)
    V, R, P = ql.single_frequency_response(model, 0.5)
    w = 2 * np.pi * 0.5
    ay = 1j * w * V + U * R
    front, rear = axle_parameters(veh)
    k = rm.roll_stiffness(veh)
    a = veh.cg_to_front_axle
    b = veh.wheelbase - a
    for ax, axle, k_axle, theta, c_model in (
        (veh.front, front, k.front, 1 / veh.steering_ratio - (V + a * R) / U
         - veh.front.roll_steer * P, op.front_cornering_stiffness),
        (veh.rear, rear, k.rear, veh.rear.roll_steer * P - (V - b * R) / U,
         op.rear_cornering_stiffness),
    ):
        c_damp = 0.5 * ax.damper_rate * ax.damper_motion_ratio**2 * ax.track**2
        m_s = axle.sprung_mass
        dfz = (k_axle * P + c_damp * 1j * w * P + (m_s * ax.roll_center_height
               + axle.unsprung_mass * axle.unsprung_cg_height) * ay) / ax.track
        gamma = -ax.roll_camber * P
        # model: per tyre F = c·α + G·γ with the tyre's own slip α = θ − D·F (front compliance)
        c_tyre = c_model / 2  # through the compliance: c_eff = c / (1 + D c)
        d = ax.lateral_force_steer or 0.0
        c = c_tyre / (1 - d * c_tyre)
        g = axle.camber_stiffness
        alpha = (theta - d * g * gamma) / (1 + d * c)
        f1 = fft_first_harmonic(veh.tire, axle.static_load, dfz * AMP, alpha * AMP, gamma * AMP)
        assert (f1 / AMP - 2 * g * gamma) / alpha == pytest.approx(2 * c, rel=4e-6)  # DF_NODES: 2-3e-6 with camber
        assert np.abs(dfz) * AMP == pytest.approx(
            float(op.front_load_transfer if ax is veh.front else op.rear_load_transfer), rel=1e-9)


def test_the_fixed_point_stops_well_within_its_tolerance(veh):
    """The stopping rule (the accelerated step after a pass converging fast below 10·tol) is
    within half of tol of the fixed point solved to 1e-13, on random designs at the metric
    frequency, near the yaw peak and at the quasi-static end (measured 3.6e-11, 5.5e-11 and
    3.4e-10 at tol 1e-9; the pass's own point, the rule before, was 1.2-1.6e-9 off); so is the
    response returned with it, the linear response there."""
    rng = np.random.default_rng(3)
    X = veh.design() * 2.0 ** rng.uniform(-1, 1, (200, 4))
    pb = ql._Problem(veh.with_designs(X), U, AMP)
    for f in (0.5, 0.6, 0.0):
        cf, cr, ph, _, conv = pb.solve(f, tol=1e-9)
        tf, tr, pt, _, conv_t = pb.solve(f, tol=1e-13)
        assert np.all(conv) and np.all(conv_t)
        for a, b in ((cf, tf), (cr, tr), (ph["R"], pt["R"]), (ph["P"], pt["P"])):
            assert np.max(np.abs(a - b) / np.abs(b)) < 5e-10, f
        assert np.array_equal(ph["R"], pb.response(f, cf, cr)["R"])


def golden_max(fun, lo, hi, n=60):
    g = (np.sqrt(5) - 1) / 2
    c, d = hi - g * (hi - lo), lo + g * (hi - lo)
    fc, fd = fun(c), fun(d)
    for _ in range(n):
        if fc > fd:
            hi, d, fd = d, c, fc
            c = hi - g * (hi - lo)
            fc = fun(c)
        else:
            lo, c, fc = c, d, fd
            d = lo + g * (hi - lo)
            fd = fun(d)
    return 0.5 * (lo + hi)


def test_f4_is_the_maximum_of_the_quasi_linear_frf(veh):
    """f4 and yaw_peak_ratio against a golden-section search on the public quasi-linear FRF."""
    b = veh.design()
    X = np.stack([b, 1.2 * b, 0.8 * b])
    m = rm.handling_metrics(veh, X)
    for i, x in enumerate(X):
        def gain(f, x=x):
            return float(np.abs(rm.frequency_response(veh, [f], designs=x[None]).yaw_rate[0, 0]))

        f4 = m.yaw_resonance_hz[i]
        ref = golden_max(gain, 0.9 * f4, 1.1 * f4)
        assert f4 == pytest.approx(ref, rel=2e-6)
        static = gain(1e-4)
        assert m.extra["yaw_peak_ratio"][i] == pytest.approx(gain(ref) / static, rel=1e-7)


def test_the_frf_at_the_metric_frequency_is_the_metrics(veh):
    m = rm.handling_metrics(veh)
    h = rm.frequency_response(veh, [0.5])
    assert abs(h.yaw_rate[0]) == pytest.approx(float(m.yaw_rate_gain), rel=1e-9)
    assert abs(h.roll[0]) == pytest.approx(float(m.roll_gain), rel=1e-9)
    assert abs(h.sideslip[0]) == pytest.approx(float(m.sideslip_gain), rel=1e-9)
    w = 2 * np.pi * 0.5
    delay = -np.angle(h.lateral_acceleration[0]) / w  # a small lag: no branch question
    assert delay == pytest.approx(float(m.ay_delay_s), rel=1e-9)


def test_f4_is_smooth_in_the_design(veh):
    """Fourth differences of f4 along a design variable at steps of 1e-3 in ln k are at the
    level of a smooth function's (≈ h⁴·f''''), not of a search's noise."""
    b = veh.design()
    for j in range(4):
        X = np.stack([b * np.exp(1e-3 * k * np.eye(4)[j]) for k in range(-2, 3)])
        f4 = rm.handling_metrics(veh, X).yaw_resonance_hz
        d4 = f4[0] - 4 * f4[1] + 6 * f4[2] - 4 * f4[3] + f4[4]
        assert abs(d4) < 1e-9 * f4[2], (j, d4)
        assert abs(f4[3] - f4[1]) > 1e-7 * f4[2]  # and it does move with the design


def test_quasi_linear_is_the_stepped_sine(veh):
    """The issue's accuracy: the default fidelity against the nonlinear model's stepped sine
    at 24.5° for the baseline and the ±20 % designs — f1, f2, f3, f5, f6 within 2 %, f4 within
    5 % (docs/quasi-linear.md has the table over a Sobol sample)."""
    b = veh.design()
    X = np.stack([b, 1.2 * b, 0.8 * b])
    q = rm.handling_metrics(veh, X).as_array()
    s = rm.handling_metrics(veh, X, model="nonlinear", method="stepped").as_array()
    err = np.abs(q / s - 1)
    assert np.all(np.delete(err, 3, axis=1) < 0.02), err
    assert np.all(err[:, 3] < 0.05), err
    # and the metric-frequency model alone (one operating point for the whole curve) is
    # worse on f4: the per-frequency operating point is what makes it
    from rollmatch.metrics.handling import yaw_resonance
    from rollmatch.models.linear import transfer_functions

    one = ql.quasi_linear_analysis(veh.with_designs(X), U, AMP, 0.5).in_phase_model
    tf = transfer_functions(one)
    err_one = np.abs(yaw_resonance(tf.yaw_rate, tf.den) / s[:, 3] - 1)
    assert np.all(err_one > 2 * err[:, 3]), (err_one, err[:, 3])


def test_a_linear_tyre_needs_no_search(veh):
    """With linear tyres the per-frequency describing function is the linear model."""
    import dataclasses

    front = dataclasses.replace(veh.front, tire_cornering_stiffness=60000.0, camber_stiffness=1000.0)
    rear = dataclasses.replace(veh.rear, tire_cornering_stiffness=55000.0, camber_stiffness=800.0)
    v = dataclasses.replace(veh, tire=None, front=front, rear=rear)
    a = rm.handling_metrics(v, model="linear")
    q = rm.handling_metrics(v)
    np.testing.assert_allclose(q.as_array(), a.as_array(), rtol=1e-12)
    f = np.linspace(0.1, 3, 7)
    np.testing.assert_allclose(rm.frequency_response(v, f).yaw_rate,
                               rm.frequency_response(v, f, model="linear").yaw_rate, rtol=1e-12)


def test_relaxation_keeps_the_steady_state_and_adds_the_lag_of_the_nonlinear_model(veh):
    """Tyre relaxation σ in the quasi-linear model: the steady state is unchanged, and at 1°
    its FRF is the nonlinear model's swept sine with the same relaxation (its lag state),
    within the estimator's accuracy; without relaxation the two differ by far more."""
    from rollmatch.manoeuvres.sweep import sine_sweep

    sigma = 500.0
    a = rm.handling_metrics(veh)
    b = rm.handling_metrics(veh, relaxation_length_mm=sigma)
    for k in ("understeer_gradient_deg_per_g", "roll_gradient_deg_per_g"):
        assert float(b.extra[k]) == pytest.approx(float(a.extra[k]), rel=1e-8)
    assert b.ay_delay_s > a.ay_delay_s and b.yaw_ay_delay_s > a.yaw_ay_delay_s
    # (the nonlinear model's RK4 needs a step well below σ/u = 18 ms for its lag state: its
    # default step is then σ/(4u))
    est = sine_sweep(veh, amplitude_deg=1.0, relaxation_length_mm=sigma).frf
    f = est.frequency_hz
    band = (f >= 0.3) & (f <= 2.0)
    h = rm.frequency_response(veh, f[band], amplitude_deg=1.0, relaxation_length_mm=sigma)
    h0 = rm.frequency_response(veh, f[band], amplitude_deg=1.0)
    for k in ("yaw_rate", "roll", "lateral_acceleration"):
        ratio = getattr(est, k)[band] / getattr(h, k)
        assert np.max(np.abs(np.abs(ratio) - 1)) < 0.002, k
        assert np.max(np.abs(np.angle(ratio, deg=True))) < 0.1, k
        ratio0 = getattr(est, k)[band] / getattr(h0, k)
        assert np.max(np.abs(np.angle(ratio0, deg=True))) > 3.0, k


def test_relaxation_is_refused_by_the_stepped_sine_frf(veh):
    with pytest.raises(rm.InputError, match="relaxation_length_mm"):
        rm.frequency_response(veh, [0.5], model="nonlinear", relaxation_length_mm=300.0)


def test_the_default_step_follows_the_tyre_lag():
    from rollmatch.manoeuvres.sweep import DEFAULT_STEP_S, default_step

    assert default_step() == DEFAULT_STEP_S
    assert default_step(500.0, 100.0) == pytest.approx(0.25 * 0.5 / (100 / 3.6))
    assert default_step(5000.0, 100.0) == DEFAULT_STEP_S  # a slow lag needs no shorter step


@pytest.mark.parametrize("tir", ["pacejka2006_205_60R15.tir", "rollmatch-example-mf61.tir"])
def test_compiled_harmonic_equals_the_numpy_reference(tir):
    """The numba kernel against the numpy path: MF 5.2 and 6.1, loads that lift a wheel,
    camber, phases all round; the same kernel from a pressure-shifted MF 6.1 tyre; and the
    kernel's other variant, p_Ky4 != 2 (the sine of an arctangent, not its rational form)."""
    pytest.importorskip("numba")
    import dataclasses
    from importlib import resources

    tire = rm.read_tir(resources.files("rollmatch.presets") / tir)
    tires = [tire, dataclasses.replace(tire, pky4=1.8)]
    if tire.mf_version != "5.2":
        tires.append(tire.with_pressure(1.15 * tire.nompres))
    rng = np.random.default_rng(11)
    n = 500
    fz = rng.uniform(1500, 6000, n)
    dfz = rng.uniform(0, 1.3, n) * fz * np.exp(1j * rng.uniform(-np.pi, np.pi, n))
    alpha = np.radians(rng.uniform(0.1, 12, n)) * np.exp(1j * rng.uniform(-np.pi, np.pi, n))
    gamma = np.radians(rng.uniform(0, 4, n)) * np.exp(1j * rng.uniform(-np.pi, np.pi, n))
    for t in tires:
        a = axle_force_harmonic(t, fz, dfz, alpha, gamma, n=6, path="numpy")
        b = axle_force_harmonic(t, fz, dfz, alpha, gamma, n=6, path="numba")
        assert np.max(np.abs(a - b) / np.abs(a)) < 1e-12


def test_compiled_single_frequency_response_equals_the_numpy_reference(veh, monkeypatch):
    """The numba 3 × 3 solve at s = j2πf against the polynomial matrix, complex stiffnesses
    and per-design frequencies."""
    pytest.importorskip("numba")
    import dataclasses

    from rollmatch.models.linear import linear_model

    rng = np.random.default_rng(9)
    X = veh.design() * 2.0 ** rng.uniform(-1, 1, (300, 4))
    lm = linear_model(veh.with_designs(X), 100 / 3.6)
    lm = dataclasses.replace(lm, cf=lm.cf * (1 - 0.2j * rng.random(300)),
                             cr=lm.cr * (0.9 - 0.1j * rng.random(300)))
    f = rng.uniform(0.01, 4.0, 300)
    monkeypatch.setitem(NUMBA_MIN, "linear.response", 10**12)
    ref = ql.single_frequency_response(lm, f)
    monkeypatch.setitem(NUMBA_MIN, "linear.response", 0)
    fast = ql.single_frequency_response(lm, f)
    for a, b in zip(ref, fast, strict=True):
        assert np.max(np.abs(a - b) / np.abs(a)) < 1e-12


def test_quasi_linear_metrics_with_and_without_the_compiled_kernels(veh, monkeypatch):
    """The default fidelity's six metrics through the kernels and through numpy: 1e-9."""
    pytest.importorskip("numba")
    rng = np.random.default_rng(5)
    X = veh.design() * 2.0 ** rng.uniform(-1, 1, (24, 4))
    monkeypatch.setitem(NUMBA_MIN, "quasilinear.metric_point", 10**12)  # the per-pass kernels only
    monkeypatch.setitem(NUMBA_MIN, "tires.harmonic", 10**12)
    monkeypatch.setitem(NUMBA_MIN, "linear.response", 10**12)
    ref = rm.handling_metrics(veh, X)
    monkeypatch.setitem(NUMBA_MIN, "tires.harmonic", 0)
    monkeypatch.setitem(NUMBA_MIN, "linear.response", 0)
    fast = rm.handling_metrics(veh, X)
    for k in ("yaw_rate_gain", "roll_gain", "sideslip_gain", "yaw_resonance_hz", "ay_delay_s",
              "yaw_ay_delay_s"):
        assert np.allclose(getattr(fast, k), getattr(ref, k), rtol=1e-9, atol=0), k


def _mf61_sedan(veh):
    """The sedan on the MF 6.1 example tyre (aligning moment from the file), the rear at
    another inflation pressure (a different tyre per axle), aligning-torque steer in front and
    lateral-force steer behind."""
    import dataclasses
    from importlib import resources

    tire = rm.read_tir(resources.files("rollmatch.presets") / "rollmatch-example-mf61.tir")
    front = dataclasses.replace(veh.front, aligning_torque_steer=np.radians(0.3) / 1e3)
    rear = dataclasses.replace(veh.rear, inflation_pressure=1.1 * tire.nompres,
                               lateral_force_steer=np.radians(0.05) / 1e3)
    return dataclasses.replace(veh, tire=tire, front=front, rear=rear)


@pytest.mark.parametrize("case", ["sedan", "relaxation", "mf61"])
def test_compiled_analysis_equals_the_numpy_reference(veh, case, monkeypatch):
    """The fused quasi-linear kernel (fixed point, per-frequency peak, quasi-static end, one
    design per iteration) against the numpy path on random designs: the six metrics and the
    companions from the steady state to 1e-9, the operating point to 1e-12; MF 5.2 and 6.1
    tyres (two per car), compliance steer of both kinds, tyre relaxation."""
    pytest.importorskip("numba")
    v = _mf61_sedan(veh) if case == "mf61" else veh
    relax = 400.0 if case == "relaxation" else 0.0
    rng = np.random.default_rng(21)
    X = v.design() * 2.0 ** rng.uniform(-1, 1, (40, 4))
    monkeypatch.setitem(NUMBA_MIN, "quasilinear.metric_point", 10**12)
    monkeypatch.setitem(NUMBA_MIN, "tires.harmonic", 10**12)
    monkeypatch.setitem(NUMBA_MIN, "linear.response", 10**12)
    ref = rm.handling_metrics(v, X, relaxation_length_mm=relax)
    ref_ql = ql.quasi_linear_analysis(v.with_designs(X), 100 / 3.6, np.radians(24.5),
                                      relaxation_length=relax * 1e-3)
    monkeypatch.setitem(NUMBA_MIN, "quasilinear.metric_point", 1)
    fast = rm.handling_metrics(v, X, relaxation_length_mm=relax)
    fast_ql = ql.quasi_linear_analysis(v.with_designs(X), 100 / 3.6, np.radians(24.5),
                                       relaxation_length=relax * 1e-3, path="numba")
    for k in ("yaw_rate_gain", "roll_gain", "sideslip_gain", "yaw_resonance_hz", "ay_delay_s",
              "yaw_ay_delay_s"):
        assert np.allclose(getattr(fast, k), getattr(ref, k), rtol=1e-9, atol=0), k
        assert np.array_equal(np.isnan(getattr(fast, k)), np.isnan(getattr(ref, k)))
    for k in ("yaw_peak_ratio", "understeer_gradient_deg_per_g", "roll_gradient_deg_per_g"):
        assert np.allclose(fast.extra[k], ref.extra[k], rtol=1e-9, atol=0), k
    for k in ("front_cornering_stiffness", "rear_cornering_stiffness", "front_slip_amplitude",
              "rear_load_transfer", "lateral_acceleration"):
        a, b = getattr(fast_ql.op, k), getattr(ref_ql.op, k)
        assert np.max(np.abs(a - b) / np.abs(b)) < 1e-12, k
    assert np.array_equal(fast_ql.op.converged, ref_ql.op.converged)


def test_compiled_analysis_is_refused_where_it_does_not_apply(veh):
    """path="numba" on a single design (not a 1-D batch) or a linear tyre names the
    path; "auto" runs numpy there."""
    pytest.importorskip("numba")
    import dataclasses

    from rollmatch.core.errors import InputError

    with pytest.raises(InputError, match="path"):
        ql.quasi_linear_analysis(veh, 100 / 3.6, 0.4, path="numba")
    lin = dataclasses.replace(veh, tire=None,
                              front=dataclasses.replace(veh.front, tire_cornering_stiffness=6e4),
                              rear=dataclasses.replace(veh.rear, tire_cornering_stiffness=5e4))
    X = np.tile(veh.design(), (80, 1))
    with pytest.raises(InputError, match="path"):
        ql.quasi_linear_analysis(lin.with_designs(X), 100 / 3.6, 0.4, path="numba")
    with pytest.raises(InputError, match="path"):
        ql.quasi_linear_analysis(veh, 100 / 3.6, 0.4, path="gpu")
    # the kernel runs both axles' nodes in one loop: tyres of two formula variants go to numpy
    pb = ql._Problem(veh.with_designs(X), 100 / 3.6, 0.4)
    assert ql._analysis_kernel(pb, 0.5) is not None
    pb.rear = dataclasses.replace(pb.rear, tire=dataclasses.replace(pb.rear.tire, pky4=1.8))
    assert ql._analysis_kernel(pb, 0.5) is None


def test_a_jump_of_the_describing_function_gives_no_f4_alone_and_in_a_batch():
    """A car (found by hypothesis) whose describing function jumps just below its yaw peak:
    the fixed point does not converge at a frequency of the search (two fixed points), so the
    gain has no smooth maximum and f4 is NaN with status "no-peak" — alone, inside a batch and
    through the compiled kernels alike. The search used to step on from the non-converged
    point: where it went depended on the batch's rounding (f4 NaN in a batch, 0.2446 Hz alone,
    for a design like the second), and the third ended on 0.2534 Hz past the jump. The first
    design, clear of the jump, keeps its f4."""
    veh = rm.load_vehicle("paper-sedan").with_params({
        "vehicle.mass_kg": 1723.8030792599266, "vehicle.sprung_mass_kg": 1385.1029721407424,
        "vehicle.wheelbase_mm": 2414.213562373095, "vehicle.cg_to_front_axle_mm":
        1207.1067811865476, "vehicle.sprung_cg_above_roll_axis_mm": 300.0,
        "vehicle.yaw_inertia_kgm2": 2007.8892967398924, "vehicle.roll_inertia_kgm2": 217.0,
        "vehicle.roll_yaw_product_kgm2": 0.0, "vehicle.steering_ratio": 12.0,
        "front.track_mm": 1424.0, "front.spring_motion_ratio": 0.5,
        "front.damper_rate_ns_per_m": 1000.0, "front.roll_center_height_mm": 0.0,
        "front.roll_camber": 0.625, "rear.track_mm": 1318.0, "rear.spring_motion_ratio": 0.5,
        "rear.damper_rate_ns_per_m": 3238.0, "rear.roll_center_height_mm": 118.0,
        "rear.roll_steer": 0.0625, "rear.roll_camber": 0.0})
    X = np.array([[95.0, 79.0, 19158.0, 55771.0], [154.375, 79.0, 19158.0, 104570.625],
                  [100.0, 79.0, 19158.0, 92000.0]])
    batch = rm.handling_metrics(veh, X)
    for i in (1, 2):
        alone = rm.handling_metrics(veh, X[i : i + 1])
        assert np.isnan(alone.yaw_resonance_hz[0]) and np.isnan(batch.yaw_resonance_hz[i])
        assert alone.status[0] == batch.status[i] == "no-peak"
    assert np.isfinite(batch.yaw_resonance_hz[0])
    compiled = rm.handling_metrics(veh, np.tile(X, (30, 1)))  # 90 designs: the kernels
    assert np.isnan(compiled.yaw_resonance_hz[1::3]).all()
    assert np.isnan(compiled.yaw_resonance_hz[2::3]).all()
    np.testing.assert_allclose(compiled.yaw_resonance_hz[0::3], batch.yaw_resonance_hz[0],
                               rtol=1e-9)
