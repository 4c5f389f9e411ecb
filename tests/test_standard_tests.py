"""The standard handling tests (ISO 7401 step steer, ISO 4138 steady-state circular, the sine
with dwell of FMVSS 126 / UN R13-H) against what is independently known: scipy's simulation of
the same transfer functions, the linear model's closed-form understeer gradient, a slow-ramp
time simulation, the closed-form limit of a car on saturating tyres, and a separate
evaluation of a synthetic record with known values.
"""

from __future__ import annotations

import dataclasses
import json
import tomllib
from importlib import resources

import numpy as np
import pytest
from _toml import to_toml

import rollmatch as rm
from rollmatch.core import registry
from rollmatch.physics.tires import base as tire_base

G = 9.80665


# -- ISO 7401 step steer -----------------------------------------------------------------------
def _iso7401_reference(t, y, y_ss, t0):
    """Response time, peak time and overshoot from a finely sampled record (the test's own
    evaluation: first sample at 90 %, the largest sample)."""
    x = y / y_ss
    after = t >= t0
    i = np.flatnonzero(after & (x >= 0.9))[0]
    t90 = np.interp(0.9, x[i - 1:i + 1], t[i - 1:i + 1])
    j = np.argmax(np.where(after, x, -np.inf))
    return t90 - t0, t[j] - t0, 100 * (x[j] - 1)


@pytest.mark.parametrize("designs", [None, "batch"])
def test_linear_step_equals_scipy_simulation_of_the_transfer_functions(veh, designs):
    from scipy import signal

    from rollmatch.models.linear import linear_model, transfer_functions

    X = None if designs is None else veh.design() * np.array([[1, 1, 1, 1], [0.6, 1.5, 0.5, 2],
                                                               [1.8, 0.7, 1.6, 0.4]])
    res = rm.step_steer(veh, X, model="linear", speed_kmh=80.0, ramp_s=0.15)
    batch = veh if X is None else veh.with_designs(X)
    tf = transfer_functions(linear_model(batch, 80 / 3.6))
    n = 1 if X is None else 3
    dt = 1e-4
    t = np.arange(0.0, 4.2, dt)
    for i in range(n):
        amp = np.deg2rad(np.atleast_1d(res.values["step_steer_deg"])[i])
        steer = amp * np.clip(t / 0.15, 0, 1)
        den = np.atleast_2d(tf.den)[i][::-1]
        for key, out in (("yaw_rate", "yaw_rate"), ("lateral_acceleration",
                                                    "lateral_acceleration")):
            num = np.atleast_2d(getattr(tf, key))[i][::-1]
            _, y, _ = signal.lsim((num, den), steer, t)
            y_ss = amp * num[-1] / den[-1]
            t90, tp, over = _iso7401_reference(t, y, y_ss, 0.075)
            got = {k: np.atleast_1d(res.values[f"step_{out}_{k}"])[i]
                   for k in ("response_time_s", "peak_time_s", "overshoot_pct")}
            assert got["response_time_s"] == pytest.approx(t90, rel=5e-3), (i, key)
            if over > 0.05:  # a peak the record shows
                assert got["peak_time_s"] == pytest.approx(tp, rel=5e-3), (i, key)
                assert got["overshoot_pct"] == pytest.approx(over, rel=5e-3, abs=1e-3), (i, key)
        # the amplitude gives the target lateral acceleration (0.4 g)
        num = np.atleast_2d(tf.lateral_acceleration)[i][::-1]
        assert amp * num[-1] / den[-1] == pytest.approx(0.4 * G, rel=1e-9)


def test_nonlinear_step_at_small_amplitude_equals_the_linear_one(veh):
    lin = rm.step_steer(veh, model="linear", lateral_acceleration_g=0.02)
    nl = rm.step_steer(veh, model="nonlinear", lateral_acceleration_g=0.02)
    for key in ("step_yaw_rate_response_time_s", "step_yaw_rate_peak_time_s",
                "step_yaw_rate_overshoot_pct", "step_lateral_acceleration_response_time_s",
                "step_yaw_rate_gain", "step_roll_steady_deg", "step_tb_factor_s_deg",
                "step_steer_deg"):
        assert float(nl.values[key]) == pytest.approx(float(lin.values[key]), rel=0.01), key


def test_nonlinear_step_reaches_the_target_lateral_acceleration_in_the_time_domain(veh):
    """The amplitude comes from the algebraic steady turn; the simulated record ends there."""
    res = rm.step_steer(veh, model="nonlinear", lateral_acceleration_g=0.6, duration_s=6.0)
    ay = np.asarray(res.series["lateral_acceleration_mps2"])
    assert ay[-50:].mean() == pytest.approx(0.6 * G, rel=2e-3)
    lin = rm.step_steer(veh, model="linear", lateral_acceleration_g=0.6)
    # the tyres' saturation: more steer than the linear model needs
    assert float(res.values["step_steer_deg"]) > float(lin.values["step_steer_deg"])


def test_step_response_has_no_peak_note_when_it_does_not_overshoot(veh):
    # very stiff, heavily damped yaw: force a design whose a_y does not overshoot and check
    # that a missing peak is NaN with a note, never a number
    res = rm.step_steer(veh, model="linear")
    for key in ("step_yaw_rate_peak_time_s", "step_lateral_acceleration_peak_time_s"):
        v = float(res.values[key])
        if np.isnan(v):
            assert res.notes[key]
        else:
            assert v > 0


# -- ISO 4138 steady-state circular ------------------------------------------------------------
def test_circular_understeer_gradient_equals_linear_closed_form_at_small_ay(veh):
    from rollmatch.models.linear import linear_model, understeer_gradient

    res = rm.steady_state_circular(veh, gradient_at_mps2=0.1)
    k_lin = np.rad2deg(float(understeer_gradient(linear_model(veh, 10.0)))) * G
    assert float(res.values["circular_understeer_gradient_deg_per_g"]) == pytest.approx(
        k_lin, rel=0.01)
    lm = linear_model(veh, 10.0)
    v_char = np.sqrt(float(lm.a + lm.b) / (np.deg2rad(k_lin) / G)) * 3.6  # √(l/K)
    assert float(res.values["characteristic_speed_kmh"]) == pytest.approx(v_char, rel=0.02)


def test_slow_ramp_simulation_follows_the_algebraic_curve(veh):
    res = rm.steady_state_circular(veh, speed_kmh=80.0, points=20)
    ay = np.asarray(res.axis) * G
    steer = np.asarray(res.series["steer_sw_deg"])
    lim = float(res.values["max_lateral_acceleration_g"]) * G
    top = np.interp(0.9 * lim, ay, steer)
    rate = 0.5  # deg/s: quasi-static
    duration = top / rate + 2.0
    ramp = rm.StepSteer(amplitude_deg=top * duration / (duration - 1.0), start_s=1.0,
                        ramp_s=duration - 1.0, duration_s=duration,
                        samples=int(duration / 0.05) + 1)
    sim = rm.simulate(veh, ramp, speed_kmh=80.0)
    a_sim = sim.lateral_acceleration
    keep = (sim.time > 3.0) & (np.rad2deg(sim.steer) <= top)
    d_sim = np.rad2deg(sim.steer)[keep]
    a_sim = a_sim[keep]
    assert np.all(np.diff(a_sim) > 0)
    for a, d in zip(ay, steer, strict=True):
        if 0.15 * lim < a <= 0.9 * lim:
            assert np.interp(a, a_sim, d_sim) == pytest.approx(d, rel=0.01), a / G


def test_circular_constant_radius_geometry(veh):
    res = rm.steady_state_circular(veh, radius_m=80.0, points=8)
    assert np.allclose(res.series["radius_m"], 80.0)
    u = np.asarray(res.series["speed_kmh"]) / 3.6
    assert np.allclose(u**2 / 80.0, np.asarray(res.axis) * G, rtol=1e-12)
    assert res.labels["limit_axle"] in ("front", "rear")
    assert 0.5 < float(res.values["max_lateral_acceleration_g"]) < 1.3


def _scipy_limit(nv, radius, steer0, z0):
    """The test's own maximum lateral acceleration of one design on a circle: a_y(δ_sw) of the
    model's steady turn at a given steer by ``scipy.optimize.root`` (unknowns v, φ, a_y),
    maximised over the steer by ``minimize_scalar`` around ``steer0`` [rad]."""
    from scipy.optimize import minimize_scalar, root

    from rollmatch.models.nonlinear import with_speed

    state = {"z": np.array(z0, dtype=float)}

    def a_of(steer):
        def f(z):
            u = np.sqrt(max(z[2], 1e-9) * radius)
            d, _ = with_speed(nv, u).derivatives(np.array([z[0], u / radius, z[1], 0.0]),
                                                 steer, z[2])
            return [d[0], d[1], d[3]]

        sol = root(f, state["z"], tol=1e-12)
        assert np.max(np.abs(f(sol.x))) < 1e-9  # (converged: "no good progress" at 1e-12)
        state["z"] = sol.x
        return -sol.x[2]

    half = max(0.3 * abs(steer0), 0.05)
    opt = minimize_scalar(a_of, bounds=(steer0 - half, steer0 + half), method="bounded",
                          options={"xatol": 1e-7})
    return -opt.fun


def test_circular_limit_is_the_maximum_over_the_steer_of_a_separate_solver(veh):
    """Random designs (0.5–2× the stiffnesses, both limit axles among them): the package's
    limit equals the maximum over the steer of scipy's steady turns (1e-4 m/s² asked, 5e-4
    allowed), where the march-and-bisect of a_y it replaced stopped up to 0.37 m/s² short
    (a Newton solve that fails near the fold, where a turn still exists). The numpy path (the
    compiled one equals it: test_steady_turn_solver_numba_equals_numpy)."""
    from rollmatch.models.nonlinear import NonlinearVehicle

    X = veh.design() * 2.0 ** np.random.default_rng(11).uniform(-1, 1, (40, 4))
    res = rm.steady_state_circular(veh, X, points=4, path="numpy")
    lim = np.asarray(res.values["max_lateral_acceleration_g"]) * G
    steer = np.deg2rad(np.asarray(res.series["steer_sw_deg"])[:, -1])
    rear = np.flatnonzero(res.labels["limit_axle"] == "rear")
    pick = np.r_[np.arange(4), rear[:2]]
    assert rear.size  # (the seed gives both kinds)
    for i in pick:
        nv = NonlinearVehicle.from_vehicle(veh.with_designs(X[i]), 20.0)
        u = np.asarray(res.series["speed_kmh"])[i, -1] / 3.6
        z0 = [np.deg2rad(res.series["sideslip_deg"][i, -1]) * u,
              np.deg2rad(res.series["roll_deg"][i, -1]), lim[i]]
        assert lim[i] == pytest.approx(_scipy_limit(nv, 100.0, steer[i], z0), abs=5e-4), i


def test_steady_turn_at_steer_inverts_the_turn_at_lateral_acceleration(veh):
    """A turn solved for its steer at a given a_y, then for its a_y at that steer, returns
    the a_y (constant radius and constant speed), on every path."""
    from rollmatch.models.nonlinear import (
        NonlinearVehicle,
        steady_turns,
        steady_turns_at_steer,
        with_speed,
    )

    X = veh.design() * 2.0 ** np.random.default_rng(5).uniform(-1, 1, (70, 4))
    nv = NonlinearVehicle.from_vehicle(veh.with_designs(X), 20.0)
    ay = np.linspace(2.0, 7.0, 70)
    paths = ["numpy"] + (["numba", "numba-scalar"] if _has_numba() else [])
    for path in paths:
        for radius, u in ((100.0, np.sqrt(ay * 100.0)), (None, np.full(70, 25.0))):
            nvu = with_speed(nv, u)
            turn, _ = steady_turns(nvu, ay / u, path=path)
            assert turn.converged.all()
            start = np.stack([turn.lateral_velocity * 0.98, turn.roll * 1.02, ay + 0.3])
            back = steady_turns_at_steer(nvu if radius is None else nv, turn.steer_sw, start,
                                         radius=radius, path=path)
            assert back.converged.all(), (path, radius)
            assert np.allclose(back.lateral_acceleration, ay, rtol=0, atol=1e-9), (path, radius)
            assert np.allclose(back.roll, turn.roll, rtol=0, atol=1e-11)


def _has_numba():
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


@dataclasses.dataclass(frozen=True)
class ClippedTire:
    """Fy = c·Fz·α up to μ·Fz, then μ·Fz: linear, then saturated (no camber thrust)."""

    stiffness_per_load: float
    friction: float
    mz_given = False
    source = "tests: linear-then-saturating tyre"
    unloaded_radius = 0.31

    def lateral_force(self, fz, alpha, gamma=0.0, offsets=True):
        fz = np.maximum(np.asarray(fz, dtype=float), 0.0)
        return np.clip(self.stiffness_per_load * fz * np.asarray(alpha),
                       -self.friction * fz, self.friction * fz)

    def lateral_force_from_tangent(self, fz, tan_alpha, gamma=0.0, offsets=True):
        return self.lateral_force(fz, np.arctan(tan_alpha), gamma, offsets)

    def cornering_stiffness(self, fz, gamma=0.0):
        return self.stiffness_per_load * np.maximum(np.asarray(fz, dtype=float), 0.0)

    def camber_stiffness(self, fz, offsets=True):
        return np.zeros(np.shape(fz))

    def friction_coefficient(self, fz, gamma=0.0):
        return np.full(np.shape(fz), self.friction)


def _read_clipped(t, where, folder):
    return ClippedTire(float(t["stiffness_per_load_per_rad"]), float(t["friction"]))


def _dump_clipped(tire, tire_file=None):
    return [f"stiffness_per_load_per_rad = {tire.stiffness_per_load!r}",
            f"friction = {tire.friction!r}"]


@pytest.fixture
def clipped_car(monkeypatch, tmp_path):
    monkeypatch.setattr(tire_base, "_MODELS", dict(tire_base._MODELS))
    rm.register_tire_model(rm.TireModel(name="clipped", cls=ClippedTire, read=_read_clipped,
                                        dump=_dump_clipped, description="tests"))
    text = (resources.files("rollmatch.presets") / "paper-sedan.toml").read_text("utf-8")
    table = tomllib.loads(text)
    table["tire"] = {"model": "clipped", "stiffness_per_load_per_rad": 12.0, "friction": 0.8}
    # no roll or compliance steer: the wheels' steer stays the Ackermann angle l/R, so the
    # outer wheels' larger forces turn no yaw moment of their own (y·F·sin δ)
    for ax in ("front", "rear"):
        table[ax]["roll_steer"] = 0.0
        table[ax].pop("lateral_force_steer_deg_per_kn", None)
    path = tmp_path / "clipped.toml"
    path.write_text(to_toml(table), encoding="utf-8")
    return rm.load_vehicle(path)


def test_max_lateral_acceleration_on_saturating_tyres_equals_closed_form(clipped_car):
    """Identical load-proportional tyres F = min(c·F_z·α, μ·F_z): an axle's force is
    c·α·ΣF_z whatever the load transfer, so both axles reach μ·ΣF_z together and the limit is
    a_y = μ·g (to the terms in the Ackermann angle of a 2 km turn, 1e-3 rad: 4e-4)."""
    res = rm.steady_state_circular(clipped_car, radius_m=2000.0, points=5)
    assert float(res.values["max_lateral_acceleration_g"]) == pytest.approx(0.8, rel=1e-3)


# -- sine with dwell ---------------------------------------------------------------------------
def _synthetic_run():
    """A record with known values: the regulation's steer of 100 deg, a yaw rate of a positive
    lobe then a negative Gaussian of −12 deg/s at 1.6 s, no lateral velocity."""
    steer = rm.SineWithDwell(amplitude_deg=100.0, start_s=0.3, after_s=2.0, dt=0.005)
    t = steer.time()

    def r_fn(x):
        return np.deg2rad(8.0 * np.exp(-((x - 0.6) / 0.15) ** 2)
                          - 12.0 * np.exp(-((x - 1.6) / 0.45) ** 2))

    return steer, t, r_fn


def test_dwell_values_equal_a_separate_evaluation_of_a_known_record():
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq, minimize_scalar

    from rollmatch.manoeuvres.dwell import dwell_values

    steer, t, r_fn = _synthetic_run()
    u = 80 / 3.6
    got = dwell_values(t, steer(t)[None], r_fn(t)[None], np.zeros((1, t.size)), u)
    # the test's own evaluation, on the analytic signals
    bos = brentq(lambda x: steer(x) - np.deg2rad(5.0), 0.3, 0.4)
    cos_ = 0.3 + 1 / 0.7 + 0.5
    assert bos == pytest.approx(0.3 + np.arcsin(0.05) / (2 * np.pi * 0.7), abs=1e-9)
    opt = minimize_scalar(r_fn, bounds=(1.2, 2.0), method="bounded",
                          options={"xatol": 1e-10})
    peak = opt.fun
    ratio1 = 100 * r_fn(cos_ + 1.0) / peak
    ratio2 = 100 * r_fn(cos_ + 1.75) / peak
    sol = solve_ivp(lambda x, s: [r_fn(x), u * np.sin(s[0])], (0.0, bos + 1.07), [0.0, 0.0],
                    rtol=1e-11, atol=1e-12)
    disp = sol.y[1, -1]
    assert float(got["bos_s"][0]) == pytest.approx(bos, abs=2e-4)
    assert float(got["cos_s"][0]) == pytest.approx(cos_, abs=1e-5)
    assert float(got["peak_yaw_rate"][0]) == pytest.approx(peak, rel=1e-4)
    assert float(got["ratio_1s_pct"][0]) == pytest.approx(ratio1, rel=1e-3)
    assert float(got["ratio_175_pct"][0]) == pytest.approx(ratio2, rel=1e-3)
    assert float(got["lateral_displacement_m"][0]) == pytest.approx(disp, rel=1e-3)
    assert 0 < ratio2 < ratio1 < 100  # the record decays: a known, non-trivial case


def test_dwell_amplitude_series_is_the_regulations():
    from rollmatch.manoeuvres.dwell import amplitude_series

    a = amplitude_series([20.0, 50.0])
    row0 = a[0][np.r_[True, np.diff(a[0]) > 0]]
    assert row0[0] == 30.0 and row0[-1] == 270.0  # 1.5 A ... up to 270 deg (> 6.5 A = 130)
    assert np.allclose(np.diff(row0[:-1]), 10.0)
    row1 = a[1][np.r_[True, np.diff(a[1]) > 0]]
    assert row1[-1] == 300.0  # 6.5 A = 325 deg > 300: the final run is 300 deg


def test_sine_with_dwell_of_the_preset_runs_and_says_pass_or_fail(veh):
    res = rm.sine_with_dwell(veh, amplitude_factor=3.0)
    v = res.values
    assert float(v["dwell_reference_angle_deg"]) == pytest.approx(
        float(rm.step_steer(veh, lateral_acceleration_g=0.3, speed_kmh=80.0)
              .values["step_steer_deg"]), rel=1e-6)
    # below 5 A no responsiveness is assessed: said, not hidden
    assert np.isnan(float(v["dwell_lateral_displacement_m"]))
    assert res.notes["dwell_lateral_displacement_m"]
    assert bool(res.labels["passed"]) == (float(v["dwell_yaw_rate_ratio_1s_pct"]) <= 35
                                          and float(v["dwell_yaw_rate_ratio_175_pct"]) <= 20)


# -- the registries and the result objects -----------------------------------------------------
@pytest.mark.parametrize("name", [n for n in registry.procedure_names()
                                  if registry.procedure(n).run is not None])
def test_every_procedure_produces_its_registered_metrics(name, veh):
    spec = registry.procedure(name)
    settings = {"step": {"model": "linear"}, "circular": {"points": 4},
                "dwell": {"amplitude_factor": 2.0}}.get(name, {})
    X = np.array([veh.design(), 1.1 * veh.design()])
    res = spec.run(veh, X, **settings)
    assert isinstance(res, rm.TestResult)
    assert set(res.values) == set(rm.metric_keys(procedure=name))
    df = res.to_frame()
    assert len(df) == 2 and set(rm.metric_keys(procedure=name)) <= set(df.columns)
    for key in res.values:
        assert rm.metric(key).procedure == name
    json.dumps(res.to_dict(1), allow_nan=False)


def test_bad_settings_name_the_field(veh):
    cases = [
        (rm.steady_state_circular, {"radius_m": -5.0}, "radius_m"),
        (rm.step_steer, {"ramp_s": 5.0}, "ramp_s"),
        (rm.step_steer, {"lateral_acceleration_g": 1.2}, "lateral_acceleration_g"),
        (rm.step_steer, {"model": "quasi-linear"}, "model"),
        (rm.sine_with_dwell, {"amplitude_factor": 0.0}, "amplitude_factor"),
    ]
    for func, kw, field in cases:
        with pytest.raises(rm.InputError) as exc:
            func(veh, **kw)
        assert exc.value.field == field, (func.__name__, kw)


@pytest.mark.parametrize("path", ["numba", "numba-scalar"])
def test_steady_turn_solver_numba_equals_numpy(veh, path):
    pytest.importorskip("numba")
    X = veh.design() * 2.0 ** np.random.default_rng(3).uniform(-1, 1, (40, 4))
    a = rm.steady_state_circular(veh, X, points=6, path="numpy")
    b = rm.steady_state_circular(veh, X, points=6, path=path)
    for k in a.values:
        x, y = np.asarray(a.values[k]), np.asarray(b.values[k])
        assert np.array_equal(np.isnan(x), np.isnan(y)), k
        ok = ~np.isnan(x)
        assert np.allclose(x[ok], y[ok], rtol=1e-9, atol=1e-12), k
    assert np.array_equal(a.labels["limit_axle"], b.labels["limit_axle"])


# -- the command line and the study ------------------------------------------------------------
def _cli(*args, cwd=None):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "rollmatch.cli", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=600)


def test_cli_test_step_writes_its_outputs_for_a_designs_file(tmp_path, veh):
    import pandas as pd

    from rollmatch.core.results import DESIGN_KEYS

    X = np.array([veh.design(), 1.3 * veh.design()])
    pd.DataFrame(X, columns=list(DESIGN_KEYS)).to_csv(tmp_path / "d.csv", index=False)
    proc = _cli("test", "step", "--model", "linear", "--designs", tmp_path / "d.csv", "--json",
                "--out", tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert len(doc["designs"]) == 2
    api = rm.step_steer(veh, X, model="linear")
    got = doc["designs"][1]["values"]["step_yaw_rate_response_time_s"]
    assert got == pytest.approx(float(api.values["step_yaw_rate_response_time_s"][1]), rel=1e-12)
    values = pd.read_csv(tmp_path / "out" / "values.csv")
    assert len(values) == 2 and set(DESIGN_KEYS) <= set(values.columns)
    series = pd.read_csv(tmp_path / "out" / "series.csv")
    assert set(series["design"]) == {0, 1}
    assert (tmp_path / "out" / "step.png").stat().st_size > 10000


def test_study_with_a_step_objective_and_a_dwell_constraint_runs_end_to_end(tmp_path):
    import pandas as pd

    study = tmp_path / "study.toml"
    study.write_text(
        'objectives = ["step_yaw_rate_response_time_s"]\n'
        "[procedures.step]\nmodel = \"linear\"\n"
        "[procedures.dwell]\namplitude_factor = 6.5\n"
        "[constraints]\nride_frequency_front_hz = [0.9, 2.0]\n"
        "dwell_yaw_rate_ratio_1s_pct = {max = 100.0}\n", encoding="utf-8")
    out = tmp_path / "out"
    proc = _cli("run", "--study", study, "--pop", "12", "--gen", "3", "--quiet", "--out", out)
    assert proc.returncode == 0, proc.stderr
    pareto = pd.read_csv(out / "pareto.csv")
    # the extra objective and the limited metric are columns of the front; the limit holds
    assert "step_yaw_rate_response_time_s" in pareto
    assert (pareto["dwell_yaw_rate_ratio_1s_pct"] <= 100.0).all()
    run = json.loads((out / "run.json").read_text())
    assert run["settings"]["objectives"] == ["step_yaw_rate_response_time_s"]
    assert "dwell_yaw_rate_ratio_1s_pct_max" in run["settings"]["constraints"]
    tests = pd.read_csv(out / "standard_tests.csv")
    assert set(tests["procedure"]) == {"step", "circular", "dwell"}
    assert set(tests["design"]) == {"baseline", "compromise"}
    report = (out / "report.html").read_text(encoding="utf-8")
    assert "Standard tests" in report and "standard_handling_diagram.png" in report
    assert "Sine with dwell:</b> the baseline" in report
    # the compromise's step value in the report's table is the one the API gives
    sel = json.loads((out / "selected.json").read_text())
    comp = np.array([sel["design"][k] for k in ("front_spring_n_per_mm", "rear_spring_n_per_mm",
                                                "front_bar_nm_per_rad", "rear_bar_nm_per_rad")])
    veh = rm.load_vehicle("paper-sedan")
    api = rm.step_steer(veh, comp[None], model="linear")
    row = tests[(tests["design"] == "compromise")
                & (tests["metric"] == "step_yaw_rate_response_time_s")]
    assert float(row["value"].iloc[0]) == pytest.approx(
        float(api.values["step_yaw_rate_response_time_s"][0]), rel=1e-9)


def test_default_study_stays_the_papers_six(tmp_path):
    from rollmatch.studies.study import load_study

    kw = load_study("default")
    assert "objectives" not in kw and not kw["constraints"].metrics


# -- docs/standard-tests.md --------------------------------------------------------------------
def _doc():
    from pathlib import Path

    return (Path(__file__).resolve().parents[1] / "docs" / "standard-tests.md").read_text(
        encoding="utf-8")


def test_doc_table_is_what_the_library_gives(veh):
    import re

    from rollmatch.output.report import standard_tests_markdown
    from rollmatch.studies.study import standard_tests

    block = re.search(r"<!-- generated: standard tests of paper-sedan -->\n(.*?)"
                      r"<!-- end generated -->", _doc(), re.S).group(1)
    assert block == standard_tests_markdown(standard_tests(veh, veh.design()[None]))


def test_doc_study_example_is_a_valid_study_file(tmp_path):
    import re

    from rollmatch.studies.study import load_study

    toml = re.search(r"```toml\n(.*?)```", _doc(), re.S).group(1)
    (tmp_path / "s.toml").write_text(toml, encoding="utf-8")
    kw = load_study(tmp_path / "s.toml")
    assert kw["objectives"] == ("step_yaw_rate_response_time_s",)
    assert {k for k, _, _ in kw["constraints"].metrics} == {"dwell_yaw_rate_ratio_1s_pct",
                                                            "max_lateral_acceleration_g"}


def test_doc_states_the_circular_continuations_constants():
    """The numbers of docs/standard-tests.md's description of the limit are the module's."""
    from rollmatch.manoeuvres import circular as c

    doc = " ".join(_doc().split())
    for text in (f"({c.FIRST_STEP:g} m/s², then steps of {c.MAX_STEP:g} m/s²",
                 f"{c.SWITCH:g} times as fast", f"less than {c.LIMIT_TOL:.0e} m/s²".replace("e-0", "e-"),
                 f"bisection in a_y to {c.BISECT_TOL:.0e} m/s²".replace("e-0", "e-"),
                 f"bracketed in {c.MAX_STEER_STEPS} steer steps"):
        assert text in doc, text


def test_doc_commands_run(tmp_path):
    import re

    block = re.search(r"```\n(rollmatch test.*?)```", _doc(), re.S).group(1)
    for line in block.strip().splitlines():
        args = line.split("#")[0].split()[1:]
        if "--designs" in args:
            continue  # needs a front; the --designs path has its own test
        if args[:2] == ["test", "dwell"]:
            args += ["--amplitude-factor", "2"]  # the series is the slow part; one run here
        proc = _cli(*args, "--json", "--out", tmp_path / "-".join(args[:2]), cwd=tmp_path)
        assert proc.returncode == 0, (line, proc.stderr)
        json.loads(proc.stdout)


def test_a_sine_companion_can_be_an_objective_and_a_constraint(veh):
    from rollmatch.studies.optimization import Constraints, evaluate_objectives

    X = np.array([veh.design(), 1.4 * veh.design()])
    c = Constraints(metrics=(("understeer_gradient_deg_per_g", 1.0, None),
                             ("max_lateral_acceleration_g", 0.8, None)))
    F, G, m = evaluate_objectives(veh, X, model="linear", constraints=c,
                                  objectives=("yaw_peak_ratio",))
    assert F.shape == (2, 7)
    assert np.allclose(F[:, 6], m.extra["yaw_peak_ratio"])  # sense +1: the value itself
    ku = np.asarray(m.extra["understeer_gradient_deg_per_g"])
    assert np.allclose(G[:, -2], (1.0 - ku) / 1.0)
    amax = np.asarray(rm.steady_state_circular(veh, X).values["max_lateral_acceleration_g"])
    assert np.allclose(G[:, -1], (0.8 - amax) / 0.8)
    with pytest.raises(rm.InputError, match="objectives: yaw_rate_gain"):
        rm.optimize(veh, pop=8, gen=1, objectives=("yaw_rate_gain",))


def test_a_design_that_cannot_run_the_test_is_nan_with_a_note_when_not_strict(veh):
    """A design unstable at the speed (very soft springs and bars at 350 km/h): strict raises
    naming the designs; strict=False (an optimiser's population) gives NaN and says why, the
    others unchanged."""
    from rollmatch.models.linear import is_stable, linear_model, transfer_functions

    X = np.array([veh.design(), [6.6, 12.1, 4840.0, 1902.0], 1.2 * veh.design()])
    speed = 350.0
    stable = is_stable(transfer_functions(linear_model(veh.with_designs(X), speed / 3.6)).den)
    assert stable.tolist() == [True, False, True]
    with pytest.raises(rm.InputError, match="unstable"):
        rm.step_steer(veh, X, model="linear", speed_kmh=speed)
    res = rm.step_steer(veh, X, model="linear", speed_kmh=speed, strict=False)
    bad = ~stable
    for k, v in res.values.items():
        assert np.all(np.isnan(np.asarray(v)[bad])), k
        assert np.all(np.asarray(res.notes[k])[bad] != ""), k
    ok = rm.step_steer(veh, X[stable], model="linear", speed_kmh=speed)
    for k, v in ok.values.items():
        assert np.allclose(np.asarray(res.values[k])[stable], v, equal_nan=True), k
