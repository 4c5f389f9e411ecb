"""Tyre relaxation in the linear model (issue 10 item 4): two lag states, checked against an
independent state-space form with explicit lag states, the complex-stiffness form of the
quasi-linear model, the steady state and the limit σ → 0."""

from __future__ import annotations

import numpy as np
import pytest
from _statespace import OUTPUTS, matrices

import rollmatch as rm
from rollmatch.models.linear import _routh_stable, linear_model, transfer_functions

U = 100 / 3.6
SIGMA = 0.45  # relaxation length [m]
F = np.array([0.05, 0.3, 0.5, 0.8, 1.2, 2.0, 3.5])


def test_the_lag_states_equal_an_independent_state_space(veh):
    lm = linear_model(veh, U, relaxation_length=SIGMA)
    assert lm.relaxation_time == pytest.approx(SIGMA / U)
    h = transfer_functions(lm).evaluate(2j * np.pi * F)
    A, B, C, D = matrices(lm)
    assert A.shape == (6, 6)
    for i, f in enumerate(F):  # C (jωI − A)⁻¹ B + D, directly
        y = C @ np.linalg.solve(2j * np.pi * f * np.eye(6) - A, B) + D
        for j, k in enumerate(OUTPUTS):
            assert h[k][i] == pytest.approx(complex(y[j, 0]), rel=1e-10), (k, f)


def test_the_lag_is_the_quasi_linear_models_complex_stiffness(veh):
    """The same response from the unlagged model whose tyres' own stiffness is C/(1 + jωσ/u),
    seen through the compliance steer, at each frequency (how the quasi-linear model applies
    the lag): the tyre lags inside the compliance-steer loop."""
    from rollmatch.models.quasilinear import _with_tires, single_frequency_response
    from rollmatch.physics.suspension import axle_parameters

    front, rear = axle_parameters(veh)
    assert front.has_compliance  # the paper-sedan's front compliance steer is in the loop
    lm0 = linear_model(veh, U)
    h = rm.frequency_response(veh, F, model="linear", relaxation_length_mm=SIGMA * 1e3)
    for i, f in enumerate(F):
        lag = 1.0 / (1.0 + 2j * np.pi * f * SIGMA / U)
        m = _with_tires(lm0, front, rear, 2 * front.cornering_stiffness * lag,
                        2 * rear.cornering_stiffness * lag)
        v, r, p = single_frequency_response(m, f)
        assert h.yaw_rate[i] == pytest.approx(complex(r), rel=1e-10)
        assert h.roll[i] == pytest.approx(complex(p), rel=1e-10)


def test_relaxation_leaves_the_steady_state_and_adds_lag(veh):
    a = rm.handling_metrics(veh, model="linear")
    b = rm.handling_metrics(veh, model="linear", relaxation_length_mm=SIGMA * 1e3)
    for k in ("understeer_gradient_deg_per_g", "roll_gradient_deg_per_g"):
        assert float(b.extra[k]) == pytest.approx(float(a.extra[k]), rel=1e-12)
    ta = transfer_functions(linear_model(veh, U)).steady_state()
    tb = transfer_functions(linear_model(veh, U, relaxation_length=SIGMA)).steady_state()
    for k in ta:
        assert tb[k] == pytest.approx(ta[k], rel=1e-12)
    assert float(b.ay_delay_s) > float(a.ay_delay_s)  # the tyres lag: a_y later
    assert np.isfinite(b.extra["yaw_mode_hz"]) and np.isfinite(b.extra["yaw_mode_damping"])


def test_a_vanishing_relaxation_length_tends_to_the_model_without(veh):
    a = rm.handling_metrics(veh, model="linear")
    b = rm.handling_metrics(veh, model="linear", relaxation_length_mm=1e-4)
    for k in ("yaw_rate_gain", "roll_gain", "yaw_resonance_hz", "ay_delay_s", "yaw_ay_delay_s"):
        assert float(getattr(b, k)) == pytest.approx(float(getattr(a, k)), rel=1e-6), k
    for k in ("yaw_mode_hz", "yaw_mode_damping", "yaw_peak_ratio"):
        assert float(b.extra[k]) == pytest.approx(float(a.extra[k]), rel=1e-6), k


def test_linear_and_small_amplitude_quasi_linear_agree_with_relaxation(veh):
    """At a small steering amplitude the describing function tends to the tyres' slopes: the
    quasi-linear model with relaxation tends to the linear one with its lag states."""
    lin = rm.handling_metrics(veh, model="linear", relaxation_length_mm=SIGMA * 1e3)
    ql = rm.handling_metrics(veh, model="quasi-linear", amplitude_deg=0.01,
                             relaxation_length_mm=SIGMA * 1e3)
    for k in ("yaw_rate_gain", "roll_gain", "yaw_resonance_hz", "ay_delay_s"):
        assert float(getattr(ql, k)) == pytest.approx(float(getattr(lin, k)), rel=2e-4), k


def test_routh_array_agrees_with_the_roots():
    rng = np.random.default_rng(7)
    # sextics from three pole pairs (some in the right half-plane), leading coefficient ±
    re = rng.uniform(-3.0, 0.4, (400, 3))
    im = rng.uniform(0.0, 10.0, (400, 3)) * (rng.random((400, 3)) < 0.7)
    roots = np.concatenate([re + 1j * im, re - 1j * im], axis=1)
    polys = np.array([np.real(np.poly(r))[::-1] for r in roots])  # increasing powers
    polys *= rng.choice([-1.0, 1.0], (400, 1)) * rng.uniform(0.5, 5.0, (400, 1))
    roots_stable = np.all(roots.real < 0, axis=1)
    assert 50 < roots_stable.sum() < 350
    assert np.array_equal(_routh_stable(polys * np.sign(polys[:, -1:])), roots_stable)


def test_the_six_metrics_with_lag_are_those_of_the_state_space_on_a_dense_grid(veh):
    """The exact peak and phase of the sextic transfer functions against the independent
    state-space FRF, sampled densely and read numerically."""
    from _statespace import metrics_from_grid

    lm = linear_model(veh, U, relaxation_length=SIGMA)
    A, B, C, D = matrices(lm)
    f = np.concatenate([np.linspace(0.005, 0.5, 400), np.linspace(0.5, 4.0, 8001)[1:]])
    s = 2j * np.pi * f
    y = np.einsum("ij,fjk->fik", C, np.linalg.solve(s[:, None, None] * np.eye(6) - A, B)) + D
    H = {k: y[:, j, 0] for j, k in enumerate(OUTPUTS)}
    ref = metrics_from_grid(f, H)
    m = rm.handling_metrics(veh, model="linear", relaxation_length_mm=SIGMA * 1e3)
    for k in ("yaw_rate_gain", "roll_gain", "sideslip_gain", "ay_delay_s", "yaw_ay_delay_s"):
        assert float(getattr(m, k)) == pytest.approx(ref[k], rel=1e-9), k
    assert float(m.yaw_resonance_hz) == pytest.approx(ref["yaw_resonance_hz"], abs=5e-4)
    # the poles of the state space: the yaw mode is the pair that is neither lag nor roll
    ev = np.linalg.eigvals(A)
    yaw = ev[np.argsort(np.abs(np.abs(ev) / (2 * np.pi) - float(m.extra["yaw_mode_hz"])))[:2]]
    assert np.sqrt(np.real(yaw[0] * yaw[1])) / (2 * np.pi) == pytest.approx(
        float(m.extra["yaw_mode_hz"]), rel=1e-8)
