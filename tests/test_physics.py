"""Suspension chain, linear and quasi-linear model, metrics: checks against independent truths."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import rollmatch as rm
from rollmatch.metrics.handling import unwrapped_phase, yaw_resonance
from rollmatch.models.linear import (
    is_stable,
    linear_model,
    transfer_functions,
    understeer_gradient,
)
from rollmatch.physics import suspension as susp

G = 9.80665
U = 100 / 3.6


def linear_vehicle(veh, cf=55000.0, cr=50000.0, cgf=0.0, cgr=0.0):
    """The preset with linear tyres of given per-tyre stiffness (and no compliance steer:
    tests/test_compliance.py has its closed forms)."""
    front = dataclasses.replace(veh.front, tire_cornering_stiffness=cf, camber_stiffness=cgf,
                                lateral_force_steer=0.0)
    rear = dataclasses.replace(veh.rear, tire_cornering_stiffness=cr, camber_stiffness=cgr)
    return dataclasses.replace(veh, tire=None, front=front, rear=rear)


# -- roll-stiffness chain ---------------------------------------------------------------------
def test_roll_stiffness_chain_by_hand(veh):
    k = rm.roll_stiffness(veh)
    t, kspr, mr, kt = 1.5083, 43000.0, veh.front.spring_motion_ratio, 210000.0
    bar = 29400.0 * veh.front.antiroll_bar_motion_ratio**2  # the bar seen at the axle
    ks = 0.5 * kspr * mr**2 * t**2
    kti = 0.5 * kt * t**2
    assert k.front_spring == pytest.approx(ks, rel=1e-12)
    assert k.front_tire == pytest.approx(kti, rel=1e-12)
    assert k.front == pytest.approx(1 / (1 / (ks + bar) + 1 / kti), rel=1e-12)
    tr, kspr_r, mr_r = 1.4878, 32000.0, veh.rear.spring_motion_ratio
    bar_r = 12800.0 * veh.rear.antiroll_bar_motion_ratio**2
    kt_r = 240000.0  # rear tyre vertical stiffness [N/m], paper Table 1
    k_rear = 1 / (1 / (0.5 * kspr_r * mr_r**2 * tr**2 + bar_r) + 1 / (0.5 * kt_r * tr**2))
    assert veh.rear.track == pytest.approx(tr, abs=1e-9)
    assert k.total == pytest.approx(1 / (1 / (ks + bar) + 1 / kti) + k_rear, rel=1e-12)


def test_spring_contribution_linear_in_rate():
    rates = np.array([10e3, 20e3, 30e3])
    k = susp.spring_roll_stiffness(rates, 0.7, 1.5)
    assert np.allclose(np.diff(k, 2), 0.0, atol=1e-6)
    assert k[1] == pytest.approx(2 * k[0])




def test_ride_frequency_closed_form():
    # wheel rate 40e3*0.8^2 = 25600 in series with 200e3 -> 22695.0 N/m, 350 kg corner
    f = susp.ride_frequency(40e3, 0.8, 200e3, 350.0)
    k = 25600 * 200e3 / 225600
    assert f == pytest.approx(np.sqrt(k / 350) / (2 * np.pi), rel=1e-12)


def test_steady_load_transfer_moment_balance(veh):
    """Sum of the axle moments = total overturning moment of all masses about the ground.

    m_s*a_y*(h_roll_axis + h_s) + m_s*g*h_s*phi... in the linearised form the elastic part
    K_phi*phi equals m_s*h_s*a_y + m_s*g*h_s*phi; adding the roll-centre and unsprung parts
    gives the whole-vehicle moment m_s*a_y*(h_ra + h_s) + m_s*g*h_s*phi + m_u*a_y*h_u.
    """
    ay = 3.0
    front, rear = susp.axle_parameters(veh)
    phi_ss = susp.roll_gradient(veh.sprung_mass, veh.sprung_cg_above_roll_axis,
                                front.roll_stiffness + rear.roll_stiffness) * ay
    dff, dfr = front.load_transfer(phi_ss, ay), rear.load_transfer(phi_ss, ay)
    total_moment = dff * veh.front.track + dfr * veh.rear.track
    k = rm.roll_stiffness(veh)
    phi = susp.roll_gradient(veh.sprung_mass, veh.sprung_cg_above_roll_axis, k.total) * ay
    b, a, wb = veh.cg_to_rear_axle, veh.cg_to_front_axle, veh.wheelbase
    h_ra = (b * veh.front.roll_center_height + a * veh.rear.roll_center_height) / wb
    muf, mur = susp.unsprung_masses(veh)
    huf, hur = susp.unsprung_heights(veh)
    ms, hs = veh.sprung_mass, veh.sprung_cg_above_roll_axis
    expected = ms * ay * (h_ra + hs) + ms * G * hs * phi + (muf * huf + mur * hur) * ay
    assert total_moment == pytest.approx(expected, rel=1e-10)




def test_roll_steer_and_camber_signs():
    df, dr = susp.roll_steer_angles(0.1, 0.1, 0.1)
    assert df < 0 < dr  # front out of the turn, rear into it, for phi > 0 (left turn)
    assert susp.roll_camber_angles(0.1, 0.8) < 0  # wheels lean out of the turn (-y)


# -- linear model: closed forms ---------------------------------------------------------------
@pytest.mark.parametrize("eps", [(0.0, 0.0), (0.05, 0.1), (-0.05, 0.0)])
@pytest.mark.parametrize("camber", [(0.0, 0.0, 0.0, 0.0), (0.8, 0.7, 3000.0, 2500.0)])
def test_steady_state_yaw_gain_closed_form(veh, eps, camber):
    kf, kr, cgf, cgr = camber
    v = linear_vehicle(veh, cgf=cgf, cgr=cgr).with_params(
        {"front.roll_steer": eps[0], "rear.roll_steer": eps[1], "front.roll_camber": kf,
         "rear.roll_camber": kr}
    )
    lm = linear_model(v, U)
    ss = transfer_functions(lm).steady_state()
    # understeer gradient written out independently of rollmatch.models.linear.understeer_gradient
    m, a, b = v.mass, v.cg_to_front_axle, v.cg_to_rear_axle
    wb = a + b
    CF, CR = 2 * 55000.0, 2 * 50000.0
    GF, GR = 2 * cgf, 2 * cgr
    ms, hs = v.sprung_mass, v.sprung_cg_above_roll_axis
    grad = ms * hs / (rm.roll_stiffness(v).total - ms * G * hs)
    K = m / wb * (b / CF - a / CR) + grad * (eps[0] + eps[1] + GF * kf / CF - GR * kr / CR)
    yaw_gain = U / (wb + K * U**2) / v.steering_ratio
    assert ss["yaw_rate"] == pytest.approx(yaw_gain, rel=1e-10)
    assert ss["roll"] == pytest.approx(grad * U * yaw_gain, rel=1e-10)
    assert understeer_gradient(lm) == pytest.approx(K, rel=1e-12)


def test_steady_sideslip_closed_form(veh):
    v = linear_vehicle(veh)
    ss = transfer_functions(linear_model(v, U)).steady_state()
    m, a, b = v.mass, v.cg_to_front_axle, v.cg_to_rear_axle
    CR = 2 * 50000.0
    r, phi = ss["yaw_rate"], ss["roll"]
    # rear axle balance: C_R*(b*r/u - beta + eps_r*phi) = m*a/l*u*r (roll steer into the turn)
    beta = b * r / U + v.rear.roll_steer * phi - m * a / (a + b) * U * r / CR
    assert ss["sideslip"] == pytest.approx(beta, rel=1e-10)


def test_stability_routh_matches_roots(veh):
    rng = np.random.default_rng(3)
    v = linear_vehicle(veh)
    # make some designs oversteer beyond the critical speed: rear tyres very soft
    cr = rng.uniform(5e3, 80e3, 40)
    v2 = v.with_params({"rear.tire_cornering_stiffness_n_per_rad": cr})
    tf = transfer_functions(linear_model(v2, 45.0))
    st = is_stable(tf.den)
    roots_ok = np.array([np.all(np.roots(d[::-1]).real < 0) for d in tf.den])
    assert st.any() and (~st).any()
    assert np.array_equal(st, roots_ok)


# -- metrics ------------------------------------------------------------------------------
def test_peak_is_exact_stationary_point(veh):
    X = veh.design() * np.array([[1, 1, 1, 1], [1.5, 0.7, 1.2, 0.6], [0.6, 1.4, 0.8, 1.8]])
    v = veh.with_designs(X)
    tf = transfer_functions(linear_model(v, U))
    fpk = yaw_resonance(tf.yaw_rate, tf.den)
    assert np.all(np.isfinite(fpk))
    for i in range(3):
        g = lambda f, i=i: abs(tf.evaluate(2j * np.pi * np.atleast_1d(f))["yaw_rate"][i, 0])  # noqa: E731
        h = 1e-5
        # central-difference derivative of the gain vanishes; gain is a maximum there
        d = (g(fpk[i] + h) - g(fpk[i] - h)) / (2 * h)
        assert abs(d) < 1e-6 * g(fpk[i])
        assert g(fpk[i]) > g(fpk[i] + 0.01) and g(fpk[i]) > g(fpk[i] - 0.01)


def test_no_interior_peak_gives_nan():
    # first-order lag 1/(1 + s/10): monotone gain, no peak
    num = np.array([[1.0, 0.0]])
    den = np.array([[1.0, 0.1]])
    assert np.isnan(yaw_resonance(num, den))[0]
    # second-order resonance at 1 Hz, light damping: peak at w_n*sqrt(1 - 2 zeta^2)
    wn, z = 2 * np.pi, 0.1
    num2 = np.array([[wn**2, 0.0, 0.0]])
    den2 = np.array([[wn**2, 2 * z * wn, 1.0]])
    fpk = yaw_resonance(num2, den2)[0]
    assert fpk == pytest.approx(np.sqrt(1 - 2 * z**2), rel=1e-12)


def test_unwrapped_phase_beyond_180():
    # (1/(1 + s/w))^3 at f: phase -3*atan(f/fc), beyond -180 deg for f > fc*tan(60 deg)
    fc = 0.1
    w = 2 * np.pi * fc
    den1 = np.array([1.0, 1 / w])
    den = np.convolve(np.convolve(den1, den1), den1)[None, :]
    num = np.array([[1.0]])
    ph = unwrapped_phase(num, den, 0.5)[0]
    assert ph == pytest.approx(-3 * np.arctan(0.5 / fc), rel=1e-12)
    assert ph < -np.pi


def test_metrics_definitions_by_hand(veh):
    """f1..f6 recomputed by hand from the complex FRF at 0.5 Hz."""
    m = rm.handling_metrics(veh, model="linear")
    f = np.linspace(0.001, 0.5, 2001)
    h = rm.frequency_response(veh, f, model="linear")
    assert m.yaw_rate_gain == pytest.approx(abs(h.yaw_rate[-1]), rel=1e-10)
    assert m.roll_gain == pytest.approx(abs(h.roll[-1]), rel=1e-10)
    assert m.sideslip_gain == pytest.approx(abs(h.sideslip[-1]), rel=1e-10)
    ph_ay = np.unwrap(np.angle(h.lateral_acceleration))[-1]
    ph_r = np.unwrap(np.angle(h.yaw_rate))[-1]
    w = 2 * np.pi * 0.5
    assert m.ay_delay_s == pytest.approx(-ph_ay / w, rel=1e-8)
    assert m.yaw_ay_delay_s == pytest.approx((ph_r - ph_ay) / w, rel=1e-8)
    assert m.yaw_ay_delay_s > 0  # a_y after r at 0.5 Hz (paper-notes item 9)


def test_batched_equals_one_at_a_time(veh):
    rng = np.random.default_rng(1)
    X = veh.design() * rng.uniform(0.5, 2.0, (25, 4))
    for model in ("linear", "quasi-linear"):
        M = rm.handling_metrics(veh, designs=X, model=model).as_array()
        one = np.array(
            [rm.handling_metrics(veh, designs=x[None], model=model).as_array()[0] for x in X]
        )
        assert np.allclose(M, one, rtol=1e-9, equal_nan=True)


def test_chunking_is_invisible(veh, monkeypatch):
    rng = np.random.default_rng(2)
    X = veh.design() * rng.uniform(0.5, 2.0, (50, 4))
    ref = rm.handling_metrics(veh, designs=X, model="linear").as_array()
    monkeypatch.setattr(rm.analysis, "CHUNK", 7)
    got = rm.handling_metrics(veh, designs=X, model="linear").as_array()
    assert np.array_equal(ref, got, equal_nan=True)


def test_linear_model_depends_on_total_roll_stiffness_only(veh):
    """Pure linear model: moving bar stiffness front<->rear at equal total changes nothing
    (with the tyres' static stiffness); the quasi-linear model does change."""
    base = veh.design()
    k = rm.roll_stiffness(veh)
    # shift 5000 N*m/rad of *axle* roll stiffness front -> rear (tyre series effect included)
    kf_new = k.front - 5000.0
    kr_new = k.rear + 5000.0

    def bar_for(axle_k, kt, ks, ratio):  # the bar value whose axle share gives axle_k
        return (1 / (1 / axle_k - 1 / kt) - ks) / ratio**2

    X = np.array(
        [
            base,
            [base[0], base[1],
             bar_for(kf_new, k.front_tire, k.front_spring, veh.front.antiroll_bar_motion_ratio),
             bar_for(kr_new, k.rear_tire, k.rear_spring, veh.rear.antiroll_bar_motion_ratio)],
        ]
    )
    lin = rm.handling_metrics(veh, designs=X, model="linear").as_array()
    assert np.allclose(lin[0], lin[1], rtol=1e-9)
    ql = rm.handling_metrics(veh, designs=X, model="quasi-linear").as_array()
    assert abs(ql[0, 0] - ql[1, 0]) > 1e-3 * ql[0, 0]  # rear stiffer -> more rear transfer


def test_quasi_linear_tends_to_linear_at_small_amplitude(veh):
    lin = rm.handling_metrics(veh, model="linear").as_array()
    errs = []
    for amp in (2.0, 0.2, 0.02):
        ql = rm.handling_metrics(veh, model="quasi-linear", amplitude_deg=amp).as_array()
        errs.append(np.max(np.abs(ql / lin - 1)))
    assert errs[2] < 1e-5
    assert errs[0] > errs[1] > errs[2]


def test_quasi_linear_lowers_cornering_stiffness(veh):
    m = rm.handling_metrics(veh, model="quasi-linear")
    lm = linear_model(veh, U)
    assert m.extra["front_cornering_stiffness_n_per_rad"] < lm.cf
    assert m.extra["rear_cornering_stiffness_n_per_rad"] < lm.cr


def test_linear_tyre_quasi_linear_equals_linear(veh):
    v = linear_vehicle(veh)
    a = rm.handling_metrics(v, model="linear").as_array()
    b = rm.handling_metrics(v, model="quasi-linear").as_array()
    assert np.allclose(a, b, rtol=1e-12)


def test_paper_baseline_within_10_percent(veh):
    """The plausible calibrated car meets Table 3's baseline within 10 % on every metric (the
    issue's goal; docs/calibration.md)."""
    paper = np.array([0.48, 0.09, 0.06, 0.61, 0.20, 0.14])
    m = rm.handling_metrics(veh).as_array()
    err = m / paper - 1
    assert np.all(np.abs(err) < 0.10), m


def test_metrics_frame_and_dict(veh):
    X = veh.design() * np.array([[1.0] * 4, [1.2] * 4])
    M = rm.handling_metrics(veh, designs=X)
    df = M.to_frame()
    assert list(df.columns[:6]) == list(rm.METRIC_KEYS)
    assert len(df) == 2 and M.yaw_rate_gain.shape == (2,)
    assert M.as_array().shape == (2, 6)
    d = M.to_dict(1)
    assert d["status"] == "ok" and d["model"] == "quasi-linear"


def test_unstable_designs_flagged_not_raised(veh):
    v = linear_vehicle(veh).with_params({"rear.tire_cornering_stiffness_n_per_rad": 8000.0})
    # a single unstable vehicle is an input error with the explanation
    with pytest.raises(rm.InputError, match="critical speed"):
        rm.handling_metrics(v, model="linear", speed_kmh=200.0)
    # inside a batch it is flagged and the other designs are evaluated
    X = np.stack([v.design(), v.design() * 1.1])
    ok = linear_vehicle(veh)
    Xmix = np.stack([ok.design(), ok.design()])
    m = rm.handling_metrics(v, designs=X, model="linear", speed_kmh=200.0)
    assert list(m.status) == ["unstable", "unstable"]
    assert np.all(np.isnan(m.as_array()))
    m2 = rm.handling_metrics(ok, designs=Xmix, model="linear")
    assert list(m2.status) == ["ok", "ok"]


def test_roll_divergent_design_in_a_batch_is_flagged(veh):
    """Total roll stiffness below m_s*g*h_s: a single vehicle is rejected, a batch flags it."""
    X = np.array([veh.design(), [0.5, 0.5, 0.0, 0.0]])
    for model in ("linear", "quasi-linear"):
        m = rm.handling_metrics(veh, designs=X, model=model)
        assert m.status[0] == "ok" and m.status[1] == "unstable"
        assert np.all(np.isfinite(m.as_array()[0])) and np.all(np.isnan(m.as_array()[1]))
    with pytest.raises(rm.InputError, match="roll over"):
        veh.with_params({"front.antiroll_bar_nm_per_rad": 0.0, "rear.antiroll_bar_nm_per_rad": 0.0,
                         "front.spring_rate_n_per_mm": 0.5, "rear.spring_rate_n_per_mm": 0.5})


def test_calibrate_to_a_measured_frf(veh, tmp_path):
    """An FRF 'measured' on the same car with other inertia/steering ratio is fitted back."""
    from rollmatch.studies.calibration import calibrate, load_targets

    v = linear_vehicle(veh)
    truth = v.with_params({"vehicle.yaw_inertia_kgm2": 2400.0, "vehicle.steering_ratio": 15.0})
    f = np.linspace(0.1, 2.0, 40)
    frf = rm.frequency_response(truth, f, model="linear").to_frame()
    frf[
        ["frequency_hz", "yaw_rate_gain_1_per_s", "yaw_rate_phase_deg", "ay_gain_m_s2_per_deg"]
    ].to_csv(tmp_path / "measured.csv", index=False)
    (tmp_path / "t.toml").write_text(
        'model = "linear"\nfrf_file = "measured.csv"\n[parameters]\n'
        '"vehicle.yaw_inertia_kgm2" = [1500.0, 3500.0]\n"vehicle.steering_ratio" = [12.0, 20.0]\n'
    )
    opts = load_targets(tmp_path / "t.toml")
    res = calibrate(v, **opts)
    assert res.parameters["vehicle.yaw_inertia_kgm2"] == pytest.approx(2400.0, rel=1e-4)
    assert res.parameters["vehicle.steering_ratio"] == pytest.approx(15.0, rel=1e-5)
    assert res.cost < 1e-12


def test_bar_motion_ratio_scales_the_bars_roll_stiffness_by_its_square():
    """The axle gets the bar's roll stiffness times (bar-link travel / wheel travel)²; absent
    the ratio is 1 (the bar value is the axle's)."""
    import rollmatch as rm

    v = rm.load_vehicle("paper-sedan")
    one = v.with_params({"front.antiroll_bar_motion_ratio": 1.0,
                         "rear.antiroll_bar_motion_ratio": 1.0})
    half = v.with_params({"front.antiroll_bar_motion_ratio": 0.5,
                          "rear.antiroll_bar_motion_ratio": 1.0})
    r1, rh = rm.roll_stiffness(one), rm.roll_stiffness(half)
    assert float(r1.front_bar) == pytest.approx(29400.0, rel=1e-12)
    assert float(rh.front_bar) == pytest.approx(0.25 * 29400.0, rel=1e-12)
    assert float(rh.rear_bar) == float(r1.rear_bar) == pytest.approx(12800.0, rel=1e-12)
    assert float(rm.roll_stiffness(v).front_bar) == pytest.approx(
        29400.0 * v.front.antiroll_bar_motion_ratio**2, rel=1e-12)
