"""Nonlinear time-domain model, swept-sine steer and FRF estimation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import rollmatch as rm
from rollmatch._kernels.policy import NUMBA_MIN
from rollmatch.manoeuvres.inputs import ConstantSteer, SineSweep
from rollmatch.manoeuvres.sweep import sine_sweep
from rollmatch.models.linear import linear_model, transfer_functions
from rollmatch.models.nonlinear import steady_state
from rollmatch.models.nonlinear import time_response as simulate

U = 100 / 3.6
KEYS = ("yaw_rate", "roll", "sideslip", "lateral_acceleration")


@pytest.fixture(scope="module")
def lin_veh(veh):
    front = dataclasses.replace(veh.front, tire_cornering_stiffness=60000.0,
                                camber_stiffness=3000.0)
    rear = dataclasses.replace(veh.rear, tire_cornering_stiffness=55000.0, camber_stiffness=2500.0)
    return dataclasses.replace(veh, tire=None, front=front, rear=rear)


def _frf_errors(v, amplitude):
    res = sine_sweep(v, amplitude_deg=amplitude)
    est = res.frf
    f = est.frequency_hz
    band = (f >= 0.3) & (f <= 2.0)
    h = rm.frequency_response(v, f[band], model="linear")
    out = {}
    for k in KEYS:
        ok = est.coherence[k][band] > 0.95
        assert ok.sum() > 0.5 * band.sum()  # the sweep excites the band (Welch γ² is conservative)
        ratio = getattr(est, k)[band][ok] / getattr(h, k)[ok]
        out[k] = (np.max(np.abs(np.abs(ratio) - 1)), np.max(np.abs(np.rad2deg(np.angle(ratio)))))
    return out


@pytest.mark.parametrize("which,tol_gain,tol_deg", [("mf", 0.02, 2.0), ("linear", 0.005, 0.5)])
def test_small_amplitude_sweep_matches_linear_frf(veh, lin_veh, which, tol_gain, tol_deg):
    v = veh if which == "mf" else lin_veh
    for k, (eg, ep) in _frf_errors(v, 1.0).items():
        assert eg < tol_gain, (k, eg)
        assert ep < tol_deg, (k, ep)


def test_single_sine_harmonic_equals_linear(veh):
    """Model check without the estimator: the steady harmonic at 0.5 Hz, 1 deg."""

    @dataclasses.dataclass(frozen=True)
    class Sine:
        def time(self):
            return np.linspace(0.0, 40.0, 4001)

        def __call__(self, t):
            return np.deg2rad(1.0) * np.sin(np.pi * np.asarray(t))

    s = Sine()
    res = simulate(veh, s, U, step_s=0.01)
    t = res.time
    m = t >= 20.0
    e = np.exp(1j * np.pi * t[m])
    x = 2 * np.mean(s(t[m]) * np.conj(e))
    h = rm.frequency_response(veh, [0.5], model="linear")
    for k in KEYS:
        y = 2 * np.mean(getattr(res, k)[m] * np.conj(e))
        assert abs(y / x / getattr(h, k)[0] - 1) < 1e-3, k


def test_step_convergence(veh):
    a = rm.handling_metrics(veh, model="nonlinear", step_s=0.02).as_array()
    b = rm.handling_metrics(veh, model="nonlinear", step_s=0.01).as_array()
    assert np.all(np.abs(a / b - 1) < 1e-3), a / b - 1


@pytest.mark.parametrize("steer_deg", [2.0, 30.0])
def test_constant_steer_reaches_own_steady_state(veh, steer_deg):
    st = ConstantSteer(amplitude_deg=steer_deg, duration_s=12.0, samples=1201)
    res = simulate(veh, st, U, step_s=0.01)
    ss = steady_state(veh, np.deg2rad(steer_deg), U)
    assert res.yaw_rate[-1] == pytest.approx(ss["yaw_rate"], rel=1e-5)
    assert res.roll[-1] == pytest.approx(ss["roll"], rel=1e-5)
    assert res.lateral_acceleration[-1] == pytest.approx(ss["lateral_acceleration"], rel=1e-5)


def test_small_steady_state_equals_linear_static_gain(veh):
    d = np.deg2rad(0.5)
    ss = steady_state(veh, d, U)
    dc = transfer_functions(linear_model(veh, U)).steady_state()
    assert ss["yaw_rate"] / d == pytest.approx(dc["yaw_rate"], rel=1e-3)
    assert ss["roll"] / d == pytest.approx(dc["roll"], rel=1e-3)


def test_large_steer_saturates(veh):
    """Understeer grows with lateral acceleration: the yaw gain falls with the steer angle, and
    by more than 5 % at 40 deg (0.6 g)."""
    g = [steady_state(veh, np.deg2rad(d), U)["yaw_rate"] / np.deg2rad(d) for d in (2, 25, 40)]
    assert g[2] < g[1] < g[0]
    assert g[2] < 0.95 * g[0]


def test_batched_equals_single(veh):
    X = veh.design() * np.array([[1.0] * 4, [1.2] * 4, [0.8, 1.5, 0.6, 1.3]])
    sw = SineSweep(duration_s=8.0, samples=820)
    batch = sine_sweep(veh, X, sweep=sw)
    for i in range(3):
        one = sine_sweep(veh, X[i : i + 1], sweep=sw)
        assert np.allclose(batch.simulation.yaw_rate[i], one.simulation.yaw_rate[0], rtol=1e-12)
        assert np.allclose(batch.metrics.as_array()[i], one.metrics.as_array()[0], equal_nan=True)


def test_quasi_linear_closer_to_nonlinear_than_linear(veh):
    """At the paper's 24.5 deg, over f1, f2, f3, f5, f6 (docs/nonlinear.md)."""
    nl = rm.handling_metrics(veh, model="nonlinear").as_array()
    ql = rm.handling_metrics(veh, model="quasi-linear").as_array()
    li = rm.handling_metrics(veh, model="linear").as_array()
    idx = [0, 1, 2, 4, 5]
    d_ql = np.mean(np.abs(ql[idx] / nl[idx] - 1))
    d_li = np.mean(np.abs(li[idx] / nl[idx] - 1))
    assert d_ql < 0.6 * d_li


def test_sweep_input_definition():
    sw = SineSweep()
    t = sw.time()
    assert t.size == 2048 and t[-1] == 20.0
    assert np.all(sw(t[t < 2.0]) == 0)
    assert sw.f_end_hz == pytest.approx(3.8)
    # zero crossings of the signal: half-periods 1/(2 f_inst) with f_inst = f0 + k*tau
    tt = np.linspace(2.0, 20.0, 2_000_001)
    y = sw(tt)
    z = tt[1:][np.signbit(y[1:]) != np.signbit(y[:-1])]
    mid = 0.5 * (z[1:] + z[:-1])
    f_inst = 0.5 / np.diff(z)
    np.testing.assert_allclose(f_inst, 0.2 + 0.2 * (mid - 2.0), rtol=2e-3)
    assert np.max(np.abs(y)) == pytest.approx(np.deg2rad(24.5), rel=1e-6)
    with pytest.raises(rm.InputError):
        SineSweep(amplitude_deg=-1.0)


def test_relaxation_length(veh):
    """Tyre lag: steady state unchanged, a_y delayed in the sweep, unstable steps refused."""
    st = ConstantSteer(amplitude_deg=10.0, duration_s=8.0, samples=801)
    a = simulate(veh, st, U, step_s=0.01)
    b = simulate(veh, st, U, step_s=0.01, relaxation_length=0.5)
    assert b.yaw_rate[-1] == pytest.approx(a.yaw_rate[-1], rel=1e-5)
    assert b.roll[-1] == pytest.approx(a.roll[-1], rel=1e-5)
    assert abs(b.yaw_rate[30] - a.yaw_rate[30]) > 1e-4 * abs(a.yaw_rate[-1])  # lags at first
    sw = SineSweep(amplitude_deg=1.0, duration_s=10.0, samples=1024)
    m0 = sine_sweep(veh, sweep=sw, step_s=0.01).metrics
    m1 = sine_sweep(veh, sweep=sw, step_s=0.01, relaxation_length_mm=500.0).metrics
    assert m1.ay_delay_s > m0.ay_delay_s + 0.005
    with pytest.raises(rm.InputError, match="step_s"):
        simulate(veh, st, U, step_s=0.02, relaxation_length=0.1)


# -- the swept-sine f4: a rational fit that follows the design ---------------------------------
def test_yaw_peak_fit_recovers_a_known_rational_peak():
    from rollmatch.manoeuvres.spectral import yaw_peak_fit
    from rollmatch.metrics.handling import yaw_resonance

    num = np.array([[20.0, 3.0, 0.2, 0.001]])
    den = np.array([[40.0, 9.0, 2.5, 0.12, 0.004]])
    f = np.linspace(0.2, 3.8, 500)
    s = 2j * np.pi * f
    h = np.polyval(num[0][::-1], s) / np.polyval(den[0][::-1], s)
    f4, lo, hi, ripple, ratio = yaw_peak_fit(f, h[None])
    assert f4[0] == pytest.approx(float(yaw_resonance(num, den)[0]), rel=1e-6)
    s4 = 2j * np.pi * f4[0]
    want = abs(np.polyval(num[0][::-1], s4) / np.polyval(den[0][::-1], s4)) / (20.0 / 40.0)
    assert ratio[0] == pytest.approx(want, rel=1e-6)
    assert ripple[0] < 1e-8 and lo[0] <= f4[0] <= hi[0]


def test_compiled_peak_fit_equals_the_numpy_path(monkeypatch):
    """The numba rational fit against the numpy path on 100 FRFs with rippled gains and
    phases (the swept sine's estimate), peaked and monotonic: f4, its band, the ripple and the
    peak ratio to 1e-9; the same NaNs. It also recovers the known peak of a clean one."""
    pytest.importorskip("numba")
    from rollmatch.manoeuvres import spectral
    from rollmatch.metrics.handling import yaw_resonance

    rng = np.random.default_rng(6)
    f = np.linspace(0.2, 3.8, 350)
    s = 2j * np.pi * f
    n = 100
    num = np.column_stack([rng.uniform(15, 25, n), rng.uniform(2, 4, n), rng.uniform(0.1, 0.3, n),
                           np.full(n, 0.001)])
    den = np.column_stack([rng.uniform(30, 50, n), rng.uniform(6, 12, n), rng.uniform(1.5, 3.5, n),
                           rng.uniform(0.08, 0.16, n), np.full(n, 0.004)])
    den[-10:, 1] *= 6.0  # heavily damped: no interior peak for some
    h = (np.stack([np.polyval(a[::-1], s) / np.polyval(b[::-1], s)
                   for a, b in zip(num, den, strict=True)])
         * (1 + 0.01 * rng.standard_normal((n, f.size)))
         * np.exp(0.01j * rng.standard_normal((n, f.size))))
    monkeypatch.setitem(NUMBA_MIN, "spectral.peak_fit", 10**12)
    ref = spectral.yaw_peak_fit(f, h)
    monkeypatch.setitem(NUMBA_MIN, "spectral.peak_fit", 1)
    fast = spectral.yaw_peak_fit(f, h)
    for name, a, b in zip(("f4", "low", "high", "ripple", "ratio"), fast, ref, strict=True):
        assert a.shape == b.shape == (n,), name
        assert np.array_equal(np.isnan(a), np.isnan(b)), name
        assert np.allclose(a, b, rtol=1e-9, atol=0, equal_nan=True), name
    assert np.isnan(ref[0]).any() and not np.isnan(ref[0]).all()
    num1, den1 = np.array([[20.0, 3.0, 0.2, 0.001]]), np.array([[40.0, 9.0, 2.5, 0.12, 0.004]])
    clean = np.polyval(num1[0][::-1], s) / np.polyval(den1[0][::-1], s)
    f4 = spectral.yaw_peak_fit(f, np.tile(clean, (2, 1)))[0]
    assert f4 == pytest.approx(float(yaw_resonance(num1, den1)[0]), rel=1e-6)


def test_swept_f4_at_small_amplitude_is_the_linear_peak(veh):
    m = sine_sweep(veh, amplitude_deg=1.0).metrics
    lin = rm.handling_metrics(veh, model="linear").yaw_resonance_hz
    assert float(m.yaw_resonance_hz) == pytest.approx(float(lin), rel=1e-3)
    assert bool(m.extra["yaw_resonance_resolved"])


def test_swept_f4_follows_the_design_or_says_it_cannot(veh):
    b = veh.design()
    X = np.stack([b, 1.2 * b, 0.8 * b])
    sw = rm.handling_metrics(veh, designs=X, model="nonlinear")
    st = rm.handling_metrics(veh, designs=X, model="nonlinear", method="stepped")
    d_sw = np.sign(sw.yaw_resonance_hz[1:] - sw.yaw_resonance_hz[0])
    d_st = np.sign(st.yaw_resonance_hz[1:] - st.yaw_resonance_hz[0])
    np.testing.assert_array_equal(d_sw, d_st)  # same direction as the reference
    close = np.abs(sw.yaw_resonance_hz / st.yaw_resonance_hz - 1) <= 0.05
    assert np.all(close | ~sw.extra["yaw_resonance_resolved"])
    assert close[0]  # the baseline within 5 %


def _mf61_vehicle(veh, aligning_steer=0.0):
    """The sedan on the MF 6.1 example tyre, the rear axle at another inflation pressure (two
    different tyres), rear compliance steer too."""
    from importlib import resources

    tire = rm.read_tir(resources.files("rollmatch.presets") / "rollmatch-example-mf61.tir")
    front = dataclasses.replace(veh.front, aligning_torque_steer=aligning_steer)
    rear = dataclasses.replace(veh.rear, inflation_pressure=1.1 * tire.nompres,
                               lateral_force_steer=np.radians(0.05) / 1e3)
    return dataclasses.replace(veh, tire=tire, front=front, rear=rear)


def _trail_vehicle(veh):
    """Aligning-torque compliance steer through a pneumatic trail (the MF 5.2 file has no Mz)."""
    front = dataclasses.replace(veh.front, aligning_torque_steer=np.radians(0.3) / 1e3,
                                pneumatic_trail=0.03)
    return dataclasses.replace(veh, front=front)


@pytest.mark.parametrize("case", ["compliance", "compliance-wheel-by-wheel", "relaxation",
                                  "no-compliance", "mf61", "trail"])
def test_compiled_integration_equals_the_numpy_reference(veh, case):
    """The numba RK4 against the numpy path, time series of random designs to 1e-11 of each
    signal's peak: the compliance steer's secant steps (the four wheels in SIMD lanes, and one
    at a time), the relaxation states, the plain tyre, MF 6.1 tyres differing front/rear, and
    aligning-torque steer through a trail."""
    pytest.importorskip("numba")
    from rollmatch.models.nonlinear import NonlinearVehicle, _compiled_integration

    v, relax = veh, 0.0
    path = "numba-wheels" if case == "compliance-wheel-by-wheel" else "numba"
    if case == "relaxation":
        relax = 0.5
    elif case == "no-compliance":
        v = dataclasses.replace(veh, front=dataclasses.replace(veh.front, lateral_force_steer=0.0))
    elif case == "mf61":
        v = _mf61_vehicle(veh)
    elif case == "trail":
        v = _trail_vehicle(veh)
    rng = np.random.default_rng(3)
    X = v.design() * 2.0 ** rng.uniform(-1, 1, (6, 4))
    batch = v.with_designs(X)
    steer = SineSweep(duration_s=10.0, samples=1024, tail_s=1.0)
    run = _compiled_integration(NonlinearVehicle.from_vehicle(batch, U, relax), steer,
                                steer.time(), lanes=path == "numba")
    assert run.lanes == (case in ("compliance", "mf61", "trail", "no-compliance"))
    ref = simulate(batch, steer, U, relaxation_length=relax, path="numpy")
    fast = simulate(batch, steer, U, relaxation_length=relax, path=path)
    for k in ("lateral_velocity", "yaw_rate", "roll", "roll_rate", "lateral_acceleration"):
        a, b = getattr(ref, k), getattr(fast, k)
        assert a.shape == b.shape == (6, steer.time().size)
        assert np.max(np.abs(a - b)) < 1e-11 * np.max(np.abs(a)), k
    one = simulate(v.with_designs(X[2]), steer, U, relaxation_length=relax, path=path)
    assert one.yaw_rate.shape == steer.time().shape
    assert np.max(np.abs(one.yaw_rate - fast.yaw_rate[2])) < 1e-14 * np.max(np.abs(one.yaw_rate))


def test_nonlinear_metrics_with_and_without_the_compiled_integration(veh, monkeypatch):
    """The six swept-sine metrics of random designs through the kernel and through numpy
    agree to 1e-9 (the issue's bar for fused paths)."""
    pytest.importorskip("numba")
    from rollmatch.models import nonlinear
    rng = np.random.default_rng(8)
    X = veh.design() * 2.0 ** rng.uniform(-1, 1, (8, 4))
    fast = rm.handling_metrics(veh, X, model="nonlinear")
    monkeypatch.setattr(nonlinear, "_compiled_integration", lambda *a, **kw: None)
    ref = rm.handling_metrics(veh, X, model="nonlinear")
    for k in ("yaw_rate_gain", "roll_gain", "sideslip_gain", "yaw_resonance_hz", "ay_delay_s",
              "yaw_ay_delay_s"):
        assert np.allclose(getattr(fast, k), getattr(ref, k), rtol=1e-9, atol=0), k


def test_compiled_integration_falls_back_where_it_does_not_cover_the_model(veh, lin_veh):
    """A linear tyre, or aligning-torque steer from the tyre file's Mz, runs the numpy path
    under "auto" and is refused under "numba"."""
    pytest.importorskip("numba")
    from rollmatch.core.errors import InputError
    from rollmatch.models.nonlinear import NonlinearVehicle, _compiled_integration

    steer = SineSweep(duration_s=4.0, samples=400)
    assert _compiled_integration(NonlinearVehicle.from_vehicle(lin_veh, U), steer,
                                 steer.time()) is None
    with pytest.raises(InputError, match="path"):
        simulate(lin_veh, steer, U, path="numba")
    a = simulate(lin_veh, steer, U)
    b = simulate(lin_veh, steer, U, path="numpy")
    assert np.array_equal(a.yaw_rate, b.yaw_rate)
    mz = _mf61_vehicle(veh, aligning_steer=np.radians(0.3) / 1e3)
    assert _compiled_integration(NonlinearVehicle.from_vehicle(mz, U), steer,
                                 steer.time()) is None
    assert _compiled_integration(NonlinearVehicle.from_vehicle(_mf61_vehicle(veh), U), steer,
                                 steer.time()) is not None
    with pytest.raises(InputError, match="path"):
        simulate(veh, steer, U, path="fortran")


def test_compiled_integration_with_a_steer_per_design(veh):
    """The stepped sine's input (one sine per batch element): the kernel takes one steering
    row per design and matches the numpy path."""
    pytest.importorskip("numba")
    from rollmatch.manoeuvres.inputs import SteppedSine

    X = np.tile(veh.design(), (3, 1)) * np.array([[1.0], [1.3], [0.7]])
    batch = veh.with_designs(X)
    steer = SteppedSine(np.array([0.3, 0.9, 1.7]), np.radians(20.0), 6.0, 0.01, 2.0)
    ref = simulate(batch, steer, U, step_s=0.02, path="numpy")
    fast = simulate(batch, steer, U, step_s=0.02, path="numba")
    for k in ("yaw_rate", "roll", "lateral_acceleration"):
        a, b = getattr(ref, k), getattr(fast, k)
        assert np.max(np.abs(a - b)) < 1e-11 * np.max(np.abs(a)), k


def test_kernels_called_from_several_threads_under_the_workqueue_layer(tmp_path):
    """Four threads computing metrics through the parallel kernels at once, with numba's
    workqueue threading layer (which aborts the process on concurrent launches): the kernels'
    lock serialises them, and every thread gets the single-threaded answer."""
    pytest.importorskip("numba")
    import os
    import subprocess
    import sys

    code = (
        "import threading, numpy as np, rollmatch as rm\n"
        "v = rm.load_vehicle()\n"
        "X = v.design() * np.random.default_rng(0).uniform(0.7, 1.4, (80, 4))\n"
        "ref = rm.handling_metrics(v, X)\n"
        "out = [None] * 4\n"
        "def work(k):\n"
        "    out[k] = rm.handling_metrics(v, X) if k % 2 else "
        "rm.handling_metrics(v, X[:3], model='nonlinear')\n"
        "ts = [threading.Thread(target=work, args=(k,)) for k in range(4)]\n"
        "[t.start() for t in ts]; [t.join() for t in ts]\n"
        "print(all(np.array_equal(o.yaw_rate_gain, ref.yaw_rate_gain) for o in out[1::2]),\n"
        "      all(o is not None for o in out))\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, "NUMBA_THREADING_LAYER": "workqueue"}, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.split() == ["True", "True"]


def test_compiled_integration_past_the_series_range_of_the_compliance_steer(veh):
    """The lanes kernel takes the compliance-steered slip's tangent by a series valid to
    0.05 rad of compliance steer and repeats a stage with the full tangent where a wheel
    exceeds it: the file's largest lateral-force steer (2 deg/kN) at 90 deg of steering
    exceeds it, and the kernel still equals the numpy path to 1e-11."""
    pytest.importorskip("numba")
    v = dataclasses.replace(veh, front=dataclasses.replace(veh.front, lateral_force_steer=3.4e-5))
    X = v.design() * 2.0 ** np.random.default_rng(3).uniform(-1, 1, (6, 4))
    steer = SineSweep(duration_s=10.0, samples=1024, tail_s=1.0, amplitude_deg=90.0)
    ref = simulate(v.with_designs(X), steer, U, path="numpy")
    fast = simulate(v.with_designs(X), steer, U, path="numba")
    for k in ("yaw_rate", "roll", "lateral_acceleration"):
        a, b = getattr(ref, k), getattr(fast, k)
        assert np.max(np.abs(a - b)) < 1e-11 * np.max(np.abs(a)), k
