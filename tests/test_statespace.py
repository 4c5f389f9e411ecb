"""Cross-checks of the batched linear 3-DOF model against an independent state-space form.

The state-space model (``tests/_statespace.py``) is written from the equations of motion
in the docstring of :mod:`rollmatch.models.linear`, not from its code. The closed forms below
(understeer gradient, steady roll gain, 2-DOF bicycle model) are written out here from the
same equations and the classic textbook results, never taken from the code under test.
"""

from __future__ import annotations

import dataclasses

import _statespace as ss  # noqa: E402  (the tests' independent reference, tests/)
import numpy as np
import pytest

import rollmatch as rm
from rollmatch._kernels.policy import NUMBA_MIN
from rollmatch.metrics.handling import METRIC_KEYS
from rollmatch.models.linear import linear_model, transfer_functions, understeer_gradient

SPEED_KMH = 100.0
U = SPEED_KMH / 3.6
G = 9.80665  # standard gravity [m/s²]
FREQS = np.linspace(0.05, 4.0, 50)


@pytest.fixture(scope="module")
def designs(veh):
    base = veh.design()
    rng = np.random.default_rng(20240611)
    rand = base * rng.uniform(0.5, 2.0, size=(20, 4))
    return np.vstack([base, 1.2 * base, 0.8 * base, rand])


@pytest.fixture(scope="module")
def batch_model(veh, designs):
    return linear_model(veh.with_designs(designs), U)


@pytest.fixture(scope="module")
def single_models(veh, designs):
    return [linear_model(veh.with_designs(x), U) for x in designs]


def _field(model, name):
    """A LinearModel field broadcast to the model's batch shape (fields may be scalars)."""
    return np.broadcast_to(np.asarray(getattr(model, name), dtype=float), model.shape)


def _pick(model, i):
    """Design ``i`` of a batched LinearModel as a single-design LinearModel."""
    return dataclasses.replace(
        model, **{f: _field(model, f)[i] for f in model.__annotations__ if f != "speed"}
    )


def _rel(a, b):
    return np.abs(np.asarray(a) - np.asarray(b)) / np.abs(np.asarray(b))


# -- the state-space model itself ----------------------------------------------------------------
def test_single_design_required(batch_model):
    with pytest.raises(ValueError, match="single design"):
        ss.matrices(batch_model)


def test_frequency_grid_contains_metric_frequency():
    g = ss.frequency_grid(400)
    assert g.size == 400 and g[0] == 0.005 and g[-1] == 4.0
    assert np.count_nonzero(g == 0.5) == 1
    assert np.all(np.diff(g) > 0)


def test_state_space_is_stable(single_models):
    for lm in single_models:
        A, *_ = ss.matrices(lm)
        assert np.all(np.linalg.eigvals(A).real < 0)


# -- batched FRF == state-space FRF -------------------------------------------------------------
@pytest.mark.parametrize("output", ss.OUTPUTS)
def test_batched_frf_matches_state_space(veh, designs, single_models, output):
    fr = rm.frequency_response(veh, FREQS, designs=designs, model="linear", speed_kmh=SPEED_KMH)
    batched = getattr(fr, output)
    assert batched.shape == (len(designs), FREQS.size)
    for i, lm in enumerate(single_models):
        h = ss.frf(lm, FREQS)[output]
        np.testing.assert_array_less(_rel(batched[i], h), 1e-9, err_msg=f"design {i}")


# -- steady state: closed forms ------------------------------------------------------------------
def _understeer_gradient(m):
    """K [rad/(m/s²)] of the road-wheel angle, written out from the LinearModel fields.

    Steady state: F_f = m b/l a_y, F_r = m a/l a_y, φ = m_s h_s/(K_φ − m_s g h_s) a_y; the
    difference of the two axle slip equations gives δ = l r/u + K a_y with
    K = m/l (b/C_F − a/C_R) + dφ/da_y (ε_f + ε_r + G_f κ_f/C_F − G_r κ_r/C_R).
    """
    mass, a, b = _field(m, "mass"), _field(m, "a"), _field(m, "b")
    cf, cr, gf, gr = (_field(m, k) for k in ("cf", "cr", "gf", "gr"))
    l = a + b  # noqa: E741
    roll_gradient = _roll_gradient(m)
    roll_terms = (
        _field(m, "roll_steer_f")
        + _field(m, "roll_steer_r")
        + gf * _field(m, "roll_camber_f") / cf
        - gr * _field(m, "roll_camber_r") / cr
    )
    return mass / l * (b / cf - a / cr) + roll_gradient * roll_terms


def _roll_gradient(m):
    """dφ/da_y = m_s h_s / (K_φ − m_s g h_s) [rad/(m/s²)]."""
    msh = _field(m, "sprung_mass") * _field(m, "h_s")
    return msh / (_field(m, "roll_stiffness") - msh * G)


def _yaw_gain_closed_form(m):
    """Steady r/δ_sw = u / (l + K u²) / i_s [1/s]."""
    l = _field(m, "a") + _field(m, "b")  # noqa: E741
    return U / (l + _understeer_gradient(m) * U**2) / _field(m, "steering_ratio")


def test_understeer_gradient_nonzero_roll_terms(batch_model):
    # the preset has roll steer and roll camber, so the roll terms of K are exercised
    assert np.all(_field(batch_model, "roll_steer_r") != 0)
    assert np.all(_field(batch_model, "roll_camber_f") != 0)
    assert np.all(_field(batch_model, "gf") > 0)
    np.testing.assert_allclose(
        understeer_gradient(batch_model), _understeer_gradient(batch_model), rtol=1e-12
    )


def test_steady_yaw_gain_closed_form(batch_model, single_models):
    expected = _yaw_gain_closed_form(batch_model)
    steady = transfer_functions(batch_model).steady_state()
    np.testing.assert_allclose(steady["yaw_rate"], expected, rtol=1e-10)
    dc = np.array([ss.dc_gain(lm)["yaw_rate"] for lm in single_models])
    np.testing.assert_allclose(dc, expected, rtol=1e-10)


def test_steady_lateral_acceleration_against_state_space(batch_model, single_models):
    steady = transfer_functions(batch_model).steady_state()
    ref = np.array([ss.dc_gain(m)["lateral_acceleration"] for m in single_models])
    np.testing.assert_allclose(steady["lateral_acceleration"], ref, rtol=1e-9)


def test_steady_roll_gain_closed_form(batch_model, single_models):
    steady = transfer_functions(batch_model).steady_state()
    np.testing.assert_allclose(
        steady["roll"], _roll_gradient(batch_model) * steady["lateral_acceleration"], rtol=1e-10
    )
    # and fully closed form: dφ/da_y · u · (r/δ_sw)
    expected = _roll_gradient(batch_model) * U * _yaw_gain_closed_form(batch_model)
    np.testing.assert_allclose(steady["roll"], expected, rtol=1e-10)
    dc = np.array([ss.dc_gain(lm)["roll"] for lm in single_models])
    np.testing.assert_allclose(dc, expected, rtol=1e-10)


# -- infinitely stiff roll: the 2-DOF bicycle model ---------------------------------------------
def _bicycle_yaw_frf(m, freqs_hz):
    """Classic 2-DOF bicycle r/δ_sw (mass m, yaw inertia I_z; no roll DOF).

    r/δ = C_F (m a u s + l C_R) / (m I_z u s² + (m (a² C_F + b² C_R) + I_z (C_F + C_R)) s
                                   + C_F C_R l²/u − m u (a C_F − b C_R)),   then / i_s.
    """
    s = 2j * np.pi * np.asarray(freqs_hz)
    mass, iz = _field(m, "mass")[:, None], _field(m, "yaw_inertia")[:, None]
    a, b = _field(m, "a")[:, None], _field(m, "b")[:, None]
    cf, cr = _field(m, "cf")[:, None], _field(m, "cr")[:, None]
    i_s = _field(m, "steering_ratio")[:, None]
    l = a + b  # noqa: E741
    num = cf * (mass * a * U * s + l * cr)
    den = (
        mass * iz * U * s**2
        + (mass * (a**2 * cf + b**2 * cr) + iz * (cf + cr)) * s
        + cf * cr * l**2 / U
        - mass * U * (a * cf - b * cr)
    )
    return num / den / i_s


def test_infinite_roll_stiffness_is_bicycle(batch_model):
    stiff = dataclasses.replace(
        batch_model, roll_stiffness=np.full(batch_model.shape, 1e12, dtype=float)
    )
    expected = _bicycle_yaw_frf(stiff, FREQS)
    got = transfer_functions(stiff).evaluate(2j * np.pi * FREQS)["yaw_rate"]
    np.testing.assert_array_less(_rel(got, expected), 1e-6)
    # the state-space form reaches the same limit
    for i in (0, 1, 2, 10):
        h = ss.frf(_pick(stiff, i), FREQS)["yaw_rate"]
        np.testing.assert_array_less(_rel(h, expected[i]), 1e-6)
    # and the roll stiffness really matters at the preset's value (the limit is not trivial)
    soft = transfer_functions(batch_model).evaluate(2j * np.pi * FREQS)["yaw_rate"]
    assert np.max(_rel(soft, expected)) > 1e-3


# -- the six metrics: exact (polynomial) vs dense grid ----------------------------------------
def _grid_metrics(models, n=4000):
    f = ss.frequency_grid(n)
    return {
        k: np.array([v[k] for v in (ss.metrics_from_grid(f, ss.frf(lm, f)) for lm in models)])
        for k in METRIC_KEYS
    }


@pytest.fixture(scope="module")
def grid_metrics(single_models):
    return _grid_metrics(single_models)


def _assert_metrics_close(got, ref, rtol=1e-3):
    for k in METRIC_KEYS:
        g = np.asarray(getattr(got, k), dtype=float).reshape(-1)
        assert np.all(np.isfinite(ref[k])), k
        np.testing.assert_allclose(g, ref[k], rtol=rtol, atol=0.0, err_msg=k)


def test_metrics_batched_match_dense_grid(veh, designs, grid_metrics):
    m = rm.handling_metrics(veh, designs=designs, model="linear", speed_kmh=SPEED_KMH)
    assert np.all(np.asarray(m.status) == "ok")
    _assert_metrics_close(m, grid_metrics)


def test_metrics_single_design_match_dense_grid(veh, designs, grid_metrics):
    # one design at a time through the unbatched path (designs=None)
    per = [rm.handling_metrics(veh.with_designs(x), model="linear") for x in designs]
    got = {k: np.array([float(np.asarray(getattr(p, k)).reshape(())) for p in per])
           for k in METRIC_KEYS}
    for k in METRIC_KEYS:
        np.testing.assert_allclose(got[k], grid_metrics[k], rtol=1e-3, atol=0.0, err_msg=k)


def test_metrics_sanity(grid_metrics):
    # positive lags and an interior yaw peak within the 0.5–2× design box
    assert np.all(grid_metrics["ay_delay_s"] > 0)
    assert np.all(grid_metrics["yaw_ay_delay_s"] > 0)
    assert np.all((grid_metrics["yaw_resonance_hz"] > 0.3) & (grid_metrics["yaw_resonance_hz"] < 2))


def test_compiled_coefficients_equal_the_polynomial_algebra(veh, monkeypatch):
    """The numba kernel of the transfer functions' coefficients against the numpy Cramer's
    rule on the polynomial matrix, and the six linear metrics through both (1e-12)."""
    pytest.importorskip("numba")
    rng = np.random.default_rng(21)
    X = veh.design() * 2.0 ** rng.uniform(-1, 1, (500, 4))
    lm = linear_model(veh.with_designs(X), 100 / 3.6)
    monkeypatch.setitem(NUMBA_MIN, "linear.coefficients", 10**12)
    ref = transfer_functions(lm)
    m_ref = rm.handling_metrics(veh, X, model="linear")
    monkeypatch.setitem(NUMBA_MIN, "linear.coefficients", 0)
    fast = transfer_functions(lm)
    m_fast = rm.handling_metrics(veh, X, model="linear")
    for k in ("den", *ref.OUTPUTS):
        a, b = getattr(ref, k), getattr(fast, k)
        assert a.shape == b.shape, k
        assert np.max(np.abs(a - b) / np.max(np.abs(a), axis=-1, keepdims=True)) < 1e-12, k
    for k in METRIC_KEYS:
        assert np.allclose(getattr(m_fast, k), getattr(m_ref, k), rtol=1e-12, atol=0), k


def test_compiled_metrics_equal_the_numpy_path(veh, monkeypatch):
    """The numba six metrics (gains, phases followed from 0, the exact yaw peak) against
    metrics_from_tf's numpy path to 1e-12 on random designs over a wide box: designs with and
    without an interior peak (NaN where numpy has NaN), the lagged sextic denominators of tyre
    relaxation, and a given f4 carried through unchanged; the yaw mode's Bairstow split too."""
    pytest.importorskip("numba")
    from rollmatch.metrics import handling as metrics
    rng = np.random.default_rng(4)
    X = veh.design() * 4.0 ** rng.uniform(-1, 1, (3000, 4))
    for kw in ({}, {"relaxation_length_mm": 500.0}):
        monkeypatch.setitem(NUMBA_MIN, "metrics.metrics", 10**12)
        ref = rm.handling_metrics(veh, X, model="linear", **kw)
        monkeypatch.setitem(NUMBA_MIN, "metrics.metrics", 1)
        fast = rm.handling_metrics(veh, X, model="linear", **kw)
        for k in METRIC_KEYS:
            a, b = getattr(fast, k), getattr(ref, k)
            assert np.array_equal(np.isnan(a), np.isnan(b)), k
            assert np.allclose(a, b, rtol=1e-12, atol=0, equal_nan=True), k
        for k in ("yaw_mode_hz", "yaw_mode_damping", "yaw_peak_ratio"):  # the yaw mode's split
            a, b = fast.extra[k], ref.extra[k]
            assert np.array_equal(np.isnan(a), np.isnan(b)), k
            assert np.allclose(a, b, rtol=1e-11, atol=0, equal_nan=True), k
    lm = linear_model(veh.with_designs(X[:50]), 100 / 3.6)
    tf = transfer_functions(lm)
    # two interior maxima of |r/δ| (4 and 20 rad/s, the first higher): the higher one is taken
    two = dataclasses.replace(tf, yaw_rate=np.tile([1.0, 0.0, 0.0, 0.0], (50, 1)),
                              den=np.tile(np.polymul(np.polymul([1, 0.2, 16.0], [1, 0.1, 400.0]),
                                                     [1.0])[::-1], (50, 1)))
    monkeypatch.setitem(NUMBA_MIN, "metrics.metrics", 10**12)
    a = metrics.metrics_from_tf(two)
    monkeypatch.setitem(NUMBA_MIN, "metrics.metrics", 1)
    b = metrics.metrics_from_tf(two)
    assert np.allclose(b.yaw_resonance_hz, a.yaw_resonance_hz, rtol=1e-12)
    assert np.allclose(a.yaw_resonance_hz, np.sqrt(16.0 - 0.5 * 0.2**2) / (2 * np.pi), rtol=1e-3)
    given = metrics.metrics_from_tf(tf, yaw_resonance_hz=np.full(50, 0.7))
    assert np.all(given.yaw_resonance_hz == 0.7)
