"""The stepped sine (ISO 7401 continuous sinusoidal input), the nonlinear reference: checked
against the linear analytic FRF at small amplitude (the nonlinear model linearises to it), a
synthetic signal of known harmonics, and its own settling rule."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import rollmatch as rm
from rollmatch.manoeuvres.sweep import _harmonics, stepped_sine_response

F = np.array([0.1, 0.3, 0.5, 0.8, 1.2, 2.0, 3.0])


@pytest.fixture(scope="module")
def small(veh):
    X = np.stack([veh.design(), 1.6 * veh.design()])
    return X, rm.stepped_sine(veh, F, designs=X, amplitude_deg=0.5, step_s=0.01)


def test_harmonic_fit_recovers_known_harmonics():
    t = np.linspace(0, 30, 6001)
    f = np.array([0.37, 1.9])
    w = 2 * np.pi * f[:, None]
    y = 0.3 + 2.0 * np.cos(w * t - 0.4) + 0.1 * np.sin(2 * w * t) + 0.05 * np.cos(3 * w * t + 1)
    H = _harmonics(t, y, f, np.full(2, t[-1]), 2)
    np.testing.assert_allclose(H[:, 0], 2.0 * np.exp(-0.4j), rtol=1e-10)
    np.testing.assert_allclose(H[:, 1], -0.1j, atol=1e-10)
    np.testing.assert_allclose(H[:, 2], 0.05 * np.exp(1j), atol=1e-10)


def test_small_amplitude_equals_the_linear_frf(veh, small):
    X, S = small
    L = rm.frequency_response(veh, F, designs=X, model="linear")
    assert S.model == "nonlinear-stepped" and S.yaw_rate.shape == (2, F.size)
    assert np.all(S.settled)
    for k in S.OUTPUTS:
        ratio = getattr(S, k) / getattr(L, k)
        assert np.max(np.abs(np.abs(ratio) - 1)) < 5e-4, k
        assert np.max(np.abs(np.rad2deg(np.angle(ratio)))) < 0.02, k
        assert np.max(S.distortion[k]) < 2e-3, k  # nearly linear: little distortion


def test_large_amplitude_distorts_and_softens(veh):
    S = rm.stepped_sine(veh, [0.5], amplitude_deg=45.0)
    L = rm.frequency_response(veh, [0.5], model="linear")
    assert S.distortion["lateral_acceleration"][0] > 0.02  # the tyres saturate
    assert abs(S.lateral_acceleration[0]) < abs(L.lateral_acceleration[0])


def test_batch_equals_single(veh, small):
    X, S = small
    one = rm.stepped_sine(veh, F, designs=X[1:], amplitude_deg=0.5, step_s=0.01)
    for k in S.OUTPUTS:
        np.testing.assert_allclose(getattr(one, k)[0], getattr(S, k)[1], rtol=1e-4)


def test_unsettled_responses_are_flagged(veh):
    f = np.array([0.4, 1.0])
    v = veh.with_designs(np.repeat(veh.design()[None], 2, 0))
    _, _, settled = stepped_sine_response(v, f, amplitude_deg=5.0, tol=1e-15, max_s=12.0)
    assert not np.any(settled)  # 1e-15 is below the integration's own noise: never "settled"
    _, _, settled = stepped_sine_response(v, f, amplitude_deg=5.0, tol=1e-4)
    assert np.all(settled)


def test_small_amplitude_metrics_equal_the_linear_metrics(veh):
    lin = rm.handling_metrics(veh, model="linear").as_array()
    st = rm.handling_metrics(veh, model="nonlinear", method="stepped", amplitude_deg=0.5,
                             step_s=0.01)
    a = st.as_array()
    np.testing.assert_allclose(np.delete(a, 3), np.delete(lin, 3), rtol=2e-3)
    assert a[3] == pytest.approx(lin[3], rel=0.02)  # the flat peak: grid + parabola
    assert st.extra["yaw_peak_ratio"] > 1 and bool(st.extra["settled"])
    lin_x = rm.handling_metrics(veh, model="linear").extra
    for k in ("yaw_peak_ratio", "understeer_gradient_deg_per_g", "roll_gradient_deg_per_g"):
        # the quasi-static point of the test is 0.05 Hz, not 0 Hz: within 1 %
        assert float(st.extra[k]) == pytest.approx(float(lin_x[k]), rel=1e-2), k


def test_method_option_rules(veh):
    with pytest.raises(rm.InputError, match="method"):
        rm.handling_metrics(veh, model="linear", method="stepped")
    with pytest.raises(rm.InputError, match="must be 'sweep' or 'stepped'"):
        rm.handling_metrics(veh, model="nonlinear", method="steppd")
    with pytest.raises(rm.InputError, match="frequencies_hz"):
        rm.stepped_sine(veh, [0.5, 20.0])


def test_cli_stepped_and_frf_nonlinear(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "rollmatch.cli", "sweep", "--method", "stepped",
                           "--json", "--out", str(tmp_path / "s")], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    m = json.loads(proc.stdout)
    assert m["model"] == "nonlinear-stepped" and 0.5 < m["yaw_resonance_hz"] < 1.0
    assert (tmp_path / "s" / "stepped_frf.csv").is_file()
    proc = subprocess.run([sys.executable, "-m", "rollmatch.cli", "frf", "--model", "nonlinear",
                           "--points", "12", "--out", str(tmp_path / "f")], capture_output=True,
                          text=True)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "f" / "frf.csv").is_file()


def test_chunks_and_frequency_groups_do_not_change_the_answer(veh):
    """More (design, frequency) pairs than one integration takes, frequencies spanning several
    factor-2 groups: each pair equals its own single run."""
    from rollmatch.analysis import STEPPED_CHUNK

    rng = np.random.default_rng(5)
    X = veh.design() * rng.uniform(0.6, 1.6, (STEPPED_CHUNK // 8 + 3, 4))
    f = np.array([0.15, 0.4, 0.45, 0.9, 1.1, 2.5, 3.1, 3.9])
    S = rm.stepped_sine(veh, f, designs=X, amplitude_deg=2.0)
    assert S.yaw_rate.shape == (X.shape[0], f.size) and np.all(S.settled)
    for i in (0, X.shape[0] - 1):
        one = rm.stepped_sine(veh, f, designs=X[i : i + 1], amplitude_deg=2.0)
        for k in S.OUTPUTS:
            np.testing.assert_allclose(getattr(S, k)[i], getattr(one, k)[0], rtol=2e-4)
