"""Measured logs: reading, preparing, estimating, with known truth.

The truth is the nonlinear model of ``paper-sedan``: its swept sine written as a log with the
errors of a data logger (``rollmatch.measured.synthetic``), its stepped sine (an independent
method: steady sines, harmonics fitted) the reference of the metrics, its own noiseless
swept-sine metrics the value a swept-sine measurement estimates.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import rollmatch as rm
from rollmatch.core.errors import InputError
from rollmatch.measured import synthetic as S
from rollmatch.measured.estimate import measure
from rollmatch.measured.logs import read_log
from rollmatch.physics.suspension import GRAVITY

GAINS = ("yaw_rate_gain", "roll_gain", "sideslip_gain")
DELAYS = ("ay_delay_s", "yaw_ay_delay_s")
MAPPING = {"accelerometer": {"position_m": [0.5, 0.0, 0.0]}}
SEEDS = 50


@pytest.fixture(scope="module")
def car():
    return rm.load_vehicle("paper-sedan")


@pytest.fixture(scope="module")
def truth(car):
    return S.sweep_truth(car)


@pytest.fixture(scope="module")
def stepped(car):
    return rm.handling_metrics(car, model="nonlinear", method="stepped").to_dict()


@pytest.fixture(scope="module")
def swept(car):
    return rm.handling_metrics(car, model="nonlinear").to_dict()


@pytest.fixture(scope="module")
def round_trips(truth, tmp_path_factory):
    """The metrics of SEEDS logs of the same sweep: 20 dB noise on every channel, sensor
    offsets, 100 Hz with 1 ms timing jitter, one 0.2 s dropout at a random time in 6-16 s,
    the accelerometer 0.5 m ahead of the CG."""
    folder = tmp_path_factory.mktemp("logs")
    out = []
    for seed in range(SEEDS):
        path = folder / f"sweep-{seed}.parquet"
        S.synthetic_log(truth, seed=seed, snr_db=20.0).to_parquet(path)
        out.append(measure(path, MAPPING))
    return out


def _err(key, value, ref):
    return (value / ref - 1.0) if key in GAINS else (value - ref)


def test_round_trip_intervals_cover_the_sweeps_value(round_trips, swept):
    """The 95 % intervals are calibrated: they contain the noiseless swept sine's value of
    the same car (what a swept-sine measurement estimates) in >= 90 % of the seeds."""
    for k in GAINS + DELAYS:
        inside = [m.intervals[k][0] <= swept[k] <= m.intervals[k][1] for m in round_trips]
        assert np.mean(inside) >= 0.9, (k, np.mean(inside))


def test_round_trip_against_the_stepped_sine(round_trips, stepped):
    """Against the stepped sine (an independent method): the intervals contain its value in
    >= 90 % of seeds for f1, f5 and f6; every gain estimate is within 3 %, the delays' mean
    within 5 ms. (f2, f3 and single delay estimates fall short: docs/measured.md.)"""
    for k in ("yaw_rate_gain", "ay_delay_s", "yaw_ay_delay_s"):
        inside = [m.intervals[k][0] <= stepped[k] <= m.intervals[k][1] for m in round_trips]
        assert np.mean(inside) >= 0.9, (k, np.mean(inside))
    for k in GAINS:
        errs = np.array([_err(k, m.values[k], stepped[k]) for m in round_trips])
        assert np.max(np.abs(errs)) <= 0.03, (k, errs)
    for k in DELAYS:
        errs = np.array([_err(k, m.values[k], stepped[k]) for m in round_trips])
        assert abs(errs.mean()) <= 0.005, (k, errs.mean())


def test_intervals_shrink_with_the_noise_to_a_floor(truth, stepped, tmp_path):
    """The intervals narrow with the noise, down to the floor of a noiseless log: what the
    local polynomials do not fit and the sweep's nonlinear distortion both count as noise
    (docs/measured.md). At 40 dB every estimate lies within 1.5 % and 2.5 ms of the stepped
    sine (the noiseless sweep itself is 0.8 % below it in f2)."""
    widths, got = {}, {}
    for db in (20.0, 40.0, 300.0):
        path = tmp_path / f"log-{db:g}.csv"
        S.synthetic_log(truth, seed=7, snr_db=db).to_csv(path, index=False)
        got[db] = m = measure(path, MAPPING)
        widths[db] = {k: m.intervals[k][1] - m.intervals[k][0] for k in GAINS + DELAYS}
    for k in GAINS:
        assert widths[20.0][k] > 1.5 * widths[40.0][k], (k, widths)
    for k in GAINS + DELAYS:
        assert widths[20.0][k] >= 0.98 * widths[40.0][k], (k, widths)
        assert widths[40.0][k] == pytest.approx(widths[300.0][k], rel=0.3), (k, widths)
    for k in GAINS:
        assert abs(_err(k, got[40.0].values[k], stepped[k])) < 0.015, k
    for k in DELAYS:
        assert abs(_err(k, got[40.0].values[k], stepped[k])) < 0.0025, k


def test_sae_log_in_g_and_rad_gives_the_same_metrics(truth, tmp_path):
    """The same samples written in SAE signs (y right, z down), a_y in g, angles in rad give
    the ISO log's metrics through a mapping that says so."""
    iso = S.synthetic_log(truth, seed=3)
    sae = S.synthetic_log(truth, seed=3, convention="SAE", angle_unit="rad", ay_unit="g")
    sae.columns = ["t", "SWA", "Vx", "YawRate", "AccY", "Roll", "Beta"]
    iso.to_csv(tmp_path / "iso.csv", index=False)
    sae.to_csv(tmp_path / "sae.csv", index=False)
    (tmp_path / "sae.toml").write_text(
        'convention = "SAE"\n'
        "[channels]\n"
        'time = {column = "t", unit = "s"}\n'
        'steering_wheel_angle = {column = "SWA", unit = "rad"}\n'
        'speed = {column = "Vx", unit = "km/h"}\n'
        'yaw_rate = {column = "YawRate", unit = "rad/s"}\n'
        'lateral_acceleration = {column = "AccY", unit = "g"}\n'
        'roll_angle = {column = "Roll", unit = "rad"}\n'
        'sideslip_angle = {column = "Beta", unit = "rad"}\n'
        "[accelerometer]\nposition_m = [0.5, 0.0, 0.0]\n", encoding="utf-8")
    a = measure(tmp_path / "iso.csv", MAPPING)
    b = measure(tmp_path / "sae.csv", tmp_path / "sae.toml")
    # the same log with its own headers, SAE by the option alone
    S.synthetic_log(truth, seed=3, convention="SAE").to_csv(tmp_path / "sae2.csv", index=False)
    c = measure(tmp_path / "sae2.csv", MAPPING, convention="SAE")
    for k in GAINS + DELAYS + ("yaw_resonance_hz",):
        assert b.values[k] == pytest.approx(a.values[k], rel=1e-9), k
        assert c.values[k] == pytest.approx(a.values[k], rel=1e-9), k
    wrong = measure(tmp_path / "sae2.csv", MAPPING)  # read as ISO: the signs say so
    assert wrong.values["ay_delay_s"] != pytest.approx(a.values["ay_delay_s"], abs=0.01)
    assert a.values["yaw_rate_gain"] > 0 and a.values["ay_delay_s"] > 0  # signs are ISO's


def test_accelerometer_corrections_recover_the_cg_acceleration(tmp_path):
    """A body-fixed accelerometer at (x, y, z) reads f = (a_y + x·ṙ − z·ṗ − y·r²)·cos φ +
    g·sin φ (rigid-body kinematics, gravity in body axes); the prepared log gives back a_y."""
    t = np.arange(0, 20, 0.005)
    r = 0.2 * np.sin(2 * np.pi * 0.7 * t) * (t > 2)
    phi = 0.05 * np.sin(2 * np.pi * 0.7 * t - 0.4) * (t > 2)
    ay = 4.0 * np.sin(2 * np.pi * 0.7 * t - 0.3) * (t > 2)
    x, y, z = 0.8, -0.3, 0.4
    rdot = np.gradient(r, t)
    pdot = np.gradient(np.gradient(phi, t), t)
    f = (ay + x * rdot - z * pdot - y * r**2) * np.cos(phi) + GRAVITY * np.sin(phi)
    import pandas as pd

    pd.DataFrame({"time [s]": t, "steering_wheel_angle [rad]": 0.1 * np.sin(t) * (t > 2),
                  "speed [m/s]": np.full(t.size, 25.0), "yaw_rate [rad/s]": r,
                  "lateral_acceleration [m/s²]": f, "roll_angle [rad]": phi}).to_csv(
        tmp_path / "acc.csv", index=False)
    lg = read_log(tmp_path / "acc.csv", {"accelerometer": {"position_m": [x, y, z]}})
    p = rm.prepare_log(lg, cutoff_hz=None, offset_s=1.0)
    got = p.segments[0].channels["lateral_acceleration"]
    inner = slice(100, -100)
    assert np.max(np.abs(got[inner] - ay[inner])) < 2e-3 * np.max(np.abs(ay))
    raw = (f - GRAVITY * np.sin(phi))[inner]
    assert np.max(np.abs(raw - ay[inner])) > 0.05  # the correction did something


def test_gaps_and_nan_runs_split_and_short_ones_are_bridged(truth, tmp_path):
    df = S.synthetic_log(truth, seed=1, dropout_length_s=0.0)
    df.iloc[500:502, 3] = np.nan  # 2 samples: bridged
    df.iloc[1500:1530, 4] = np.nan  # 30 samples: a split
    df.to_csv(tmp_path / "nan.csv", index=False)
    p = rm.prepare_log(read_log(tmp_path / "nan.csv"))
    assert len(p.segments) == 2
    assert any("32 samples with a missing value" in s for s in p.steps)


def test_speed_out_of_tolerance_is_flagged(truth, tmp_path):
    df = S.synthetic_log(truth, seed=1, dropout_length_s=0.0)
    df["speed [km/h]"] += np.linspace(0, 6, len(df))
    df.to_csv(tmp_path / "speed.csv", index=False)
    m = measure(tmp_path / "speed.csv")
    assert any("speed:" in f and "tolerance" in f for f in m.flags)


def _bad(tmp_path, df, name="bad.csv", mapping=None):
    path = tmp_path / name
    df.to_csv(path, index=False)
    with pytest.raises(InputError) as exc:
        measure(path, mapping)
    return str(exc.value)


@pytest.fixture(scope="module")
def good_log(truth):
    return S.synthetic_log(truth, seed=2, dropout_length_s=0.0)


def test_bad_logs_name_file_column_and_row(good_log, tmp_path):
    msg = _bad(tmp_path, good_log.drop(columns=["yaw_rate [deg/s]"]))
    assert "bad.csv: yaw_rate" in msg and "missing channel" in msg
    df = good_log.copy()
    df.loc[100, "time [s]"] = df.loc[98, "time [s]"]
    msg = _bad(tmp_path, df)
    assert "bad.csv: column 'time [s]' row 102" in msg and "increase" in msg
    df = good_log.copy()
    df["roll_angle [deg]"] = np.nan
    assert "all NaN" in _bad(tmp_path, df) and "'roll_angle [deg]'" in _bad(tmp_path, df)
    df = good_log.rename(columns={"yaw_rate [deg/s]": "yaw_rate [furlong/s]"})
    msg = _bad(tmp_path, df)
    assert "unknown unit" in msg and "deg/s" in msg and "furlong" in msg
    df = good_log.copy()
    df["lateral_acceleration [m/s²]"] /= GRAVITY  # g written, m/s² said
    assert "says g" in _bad(tmp_path, df)
    df = good_log.rename(columns={"lateral_acceleration [m/s²]": "lateral_acceleration [g]"})
    assert "says m/s²" in _bad(tmp_path, df)
    short = good_log[good_log["time [s]"] < 8.0]
    msg = _bad(tmp_path, short)
    assert "too short for the lowest frequency 0.2 Hz" in msg
    df = good_log.copy()
    df["yaw_rate [deg/s]"] = df["yaw_rate [deg/s]"].astype(object)
    df.loc[10, "yaw_rate [deg/s]"] = "n/a?"
    assert "row 12" in _bad(tmp_path, df) and "must be a number" in _bad(tmp_path, df)


def test_bad_mapping_names_the_key(good_log, tmp_path):
    good_log.to_csv(tmp_path / "ok.csv", index=False)
    (tmp_path / "m.toml").write_text('[channels]\nyaw_rate = {column = "r", unit = "deg/s"}\n')
    with pytest.raises(InputError, match="m.toml: channels.yaw_rate|yaw_rate"):
        measure(tmp_path / "ok.csv", tmp_path / "m.toml")
    (tmp_path / "m2.toml").write_text('[channels]\nyaw = {column = "r"}\n')
    with pytest.raises(InputError, match="unknown channel"):
        measure(tmp_path / "ok.csv", tmp_path / "m2.toml")
    (tmp_path / "m3.toml").write_text('convention = "NED"\n')
    with pytest.raises(InputError, match="convention"):
        measure(tmp_path / "ok.csv", tmp_path / "m3.toml")


def test_step_logs_give_the_iso_7401_values_of_the_model(car, tmp_path):
    """Three step-steer runs at 40 dB: the run-averaged response times within 10 ms and the
    steady-state gains within 1 % of rm.step_steer on the same car (its own time-domain
    evaluation), with a run-to-run spread."""
    tr = S.step_truth(car, speed_kmh=80.0, amplitude_deg=40.0)
    df = S.synthetic_log([tr, tr, tr], seed=5, snr_db=40.0, dropout_length_s=0.0)
    df.to_csv(tmp_path / "step.csv", index=False)
    m = measure(tmp_path / "step.csv", MAPPING, test="step")
    ref = rm.step_steer(car, amplitude_deg=40.0, speed_kmh=80.0, ramp_s=0.15,
                        duration_s=4.0).to_dict()["values"]
    assert len(m.runs) == 3
    for k in ("step_yaw_rate_response_time_s", "step_lateral_acceleration_response_time_s",
              "step_yaw_rate_peak_time_s"):
        assert abs(m.values[k] - ref[k]) < 0.010, (k, m.values[k], ref[k])
        lo, hi = m.intervals[k]
        assert lo < m.values[k] < hi
    for k in ("step_yaw_rate_gain", "step_lateral_acceleration_gain"):
        assert m.values[k] == pytest.approx(ref[k], rel=0.01), k


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "rollmatch.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=300)


def test_cli_measure_writes_its_files_and_json(truth, tmp_path):
    S.synthetic_log(truth, seed=4).to_csv(tmp_path / "log.csv", index=False)
    (tmp_path / "map.toml").write_text("[accelerometer]\nposition_m = [0.5, 0.0, 0.0]\n")
    out = tmp_path / "out"
    p = run_cli("measure", tmp_path / "log.csv", "--map", tmp_path / "map.toml", "--json",
                "--out", out, "--vehicle", "paper-sedan")  # the correlation's own columns
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    for k in rm.METRIC_KEYS:
        assert k in d and k in d["ci95"]
    assert d["model"] == "measured"
    for f in ("measured.json", "measured_values.csv", "measured_frf.csv", "measured_frf.png",
              "correlation.csv"):
        assert (out / f).is_file(), f
    import pandas as pd

    corr = pd.read_csv(out / "correlation.csv")
    assert set(corr["key"]) == set(rm.METRIC_KEYS)
    # the nonlinear model is the car that made the log: its gains within the intervals' width
    g = corr.set_index("key").loc[list(GAINS)]
    assert (g["nonlinear_z"].abs() < 2.5).all(), g


def test_cli_bad_log_is_one_error_line(tmp_path):
    (tmp_path / "x.csv").write_text("time [s],speed [km/h]\n0,100\n0.01,100\n")
    p = run_cli("measure", tmp_path / "x.csv", "--out", tmp_path / "o")
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: x.csv:"), p.stderr
    assert not (tmp_path / "o").exists()


# -- docs/measured.md: its generated tables are what this file's runs give ----------------------
DOC = __import__("pathlib").Path(__file__).resolve().parents[1] / "docs" / "measured.md"
EXAMPLES = DOC.parent / "examples"
TRUE_EXAMPLE = {"vehicle.yaw_inertia_kgm2": 2850.0, "tire.scaling.LKY": 1.15}


def _block(name):
    import re

    text = DOC.read_text(encoding="utf-8")
    m = re.search(rf"<!-- generated: {name} -->\n(.*?)<!-- end generated -->", text, re.S)
    assert m, name
    return m.group(1).strip()


def round_trip_table(round_trips, stepped, swept):
    rows = ["| metric | bias vs stepped sine | sd | largest error | intervals with the stepped "
            "sine's value | with the noiseless sweep's |", "|---|---|---|---|---|---|"]
    for k in GAINS + DELAYS:
        e = np.array([_err(k, m.values[k], stepped[k]) for m in round_trips])
        scale, unit = (100.0, "%") if k in GAINS else (1000.0, "ms")
        a = np.mean([m.intervals[k][0] <= stepped[k] <= m.intervals[k][1] for m in round_trips])
        b = np.mean([m.intervals[k][0] <= swept[k] <= m.intervals[k][1] for m in round_trips])
        rows.append(f"| {k} | {e.mean() * scale:+.2f} {unit} | {e.std() * scale:.2f} {unit} | "
                    f"{np.max(np.abs(e)) * scale:.2f} {unit} | {a:.0%} | {b:.0%} |")
    return "\n".join(rows)


def test_measured_doc_round_trip_table(round_trips, stepped, swept):
    assert _block("round trip") == round_trip_table(round_trips, stepped, swept)
    text = DOC.read_text(encoding="utf-8")
    # the doc's "0.8 % (roll) and 0.7 % (sideslip) below its steady-state one"
    for k, pct in (("roll_gain", "0.8 % (roll)"), ("sideslip_gain", "0.7 % (sideslip)")):
        assert round(100 * (1 - swept[k] / stepped[k]), 1) == float(pct.split()[0]), k
        assert pct in text


def test_example_logs_are_what_their_script_makes(tmp_path, monkeypatch):
    """docs/examples/make_logs.py, run anew, writes the committed logs (to 6 digits)."""
    import importlib.util

    import pandas as pd

    spec = importlib.util.spec_from_file_location("make_logs", EXAMPLES / "make_logs.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    monkeypatch.setattr(mod, "HERE", tmp_path)
    mod.main()
    for name in ("synthetic-sweep.csv", "synthetic-steps.csv"):
        a, b = pd.read_csv(EXAMPLES / name), pd.read_csv(tmp_path / name)
        assert list(a.columns) == list(b.columns)
        np.testing.assert_allclose(a.to_numpy(), b.to_numpy(), rtol=2e-5, atol=1e-9)


def example_tables():
    """The worked example's tables: the sweep measured against paper-sedan, and the
    calibration to it (the CLI's own numbers, through its JSON)."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        p = run_cli("measure", EXAMPLES / "synthetic-sweep.csv", "--map",
                    EXAMPLES / "synthetic.map.toml", "--vehicle", "paper-sedan", "--json",
                    "--out", f"{tmp}/m")
        assert p.returncode == 0, p.stderr
        d = json.loads(p.stdout)
        from pathlib import Path

        corr = {r["key"]: r for r in json.loads(
            Path(f"{tmp}/m/measured.json").read_text(encoding="utf-8"))["correlation"]}
        q = run_cli("calibrate", "paper-sedan", "--targets",
                    EXAMPLES / "calibrate-measured.toml", "--measured",
                    EXAMPLES / "synthetic-sweep.csv", "--map", EXAMPLES / "synthetic.map.toml",
                    "--out", f"{tmp}/cal.toml", "--json")
        assert q.returncode == 0, q.stderr
        c = json.loads(q.stdout)
    rows = ["| metric | measured | 95 % interval | paper-sedan, nonlinear | z |",
            "|---|---|---|---|---|"]
    for k in rm.METRIC_KEYS:
        lo, hi = d["ci95"][k]
        rows.append(f"| {k} | {d[k]:.4g} | {lo:.4g}–{hi:.4g} | {corr[k]['nonlinear']:.4g} | "
                    f"{corr[k]['nonlinear_z']:+.1f} |")
    cal = ["| parameter | paper-sedan | calibrated | posterior sd | the car that made the log |",
           "|---|---|---|---|---|"]
    for n, v in c["parameters"].items():
        cal.append(f"| `{n}` | {c['initial'][n]:.4g} | {v:.4g} | {c['posterior_sd'][n]:.2g} | "
                   f"{TRUE_EXAMPLE[n]:.4g} |")
    return "\n".join(rows), "\n".join(cal), c


def test_measured_doc_worked_example():
    """The doc's example tables are what the commands print; the calibration finds the car
    that made the log within its posterior intervals."""
    measured, cal, c = example_tables()
    assert _block("example measure") == measured
    assert _block("example calibrate") == cal
    for n, v in c["parameters"].items():
        assert abs(v - TRUE_EXAMPLE[n]) < 1.96 * c["posterior_sd"][n], (n, v)


@pytest.mark.slow  # three fits; the worked example's (in the suite) checks one
def test_calibration_recovers_the_two_parameters_of_the_log(car, tmp_path):
    """Three noise seeds of a log of a car with other yaw inertia and cornering stiffness:
    the fit from paper-sedan finds both within their 95 % posterior intervals."""
    true = car.with_params(TRUE_EXAMPLE)
    tr = S.sweep_truth(true)
    bounds = {"vehicle.yaw_inertia_kgm2": [2000.0, 4000.0], "tire.scaling.LKY": [0.6, 1.6]}
    for seed in range(3):
        S.synthetic_log(tr, seed=100 + seed).to_csv(tmp_path / "c.csv", index=False)
        m = measure(tmp_path / "c.csv", MAPPING)
        res = rm.calibrate(car, parameters=bounds, frf=m.frf.to_frame(), model="nonlinear",
                           speed_kmh=100.0, amplitude_deg=24.5)
        for n, v in res.parameters.items():
            assert abs(v - TRUE_EXAMPLE[n]) < 1.96 * res.posterior_sd[n], (seed, n, v)
            assert res.posterior_sd[n] < 0.05 * TRUE_EXAMPLE[n]


def test_stepped_logs_against_the_models_stepped_sine(car, stepped, tmp_path):
    """Stepped-sine runs at six frequencies (20 dB, offsets, jitter, the accelerometer ahead):
    the 95 % intervals contain the model's stepped sine (the same method on the noiseless
    car) in >= 85 % of 20 seeds, every estimate within 1.5 % and 5 ms of it."""
    trs = S.sine_truths(car, [0.3, 0.5, 0.65, 0.8, 1.0, 1.3])
    inside = {k: [] for k in GAINS + DELAYS}
    for seed in range(20):  # about 0.3 s each
        path = tmp_path / f"stepped-{seed}.csv"
        S.synthetic_log(trs, seed=seed, dropout_length_s=0.0).to_csv(path, index=False)
        m = measure(path, MAPPING, test="stepped")
        assert len(m.runs) == 6
        for k in GAINS + DELAYS:
            inside[k].append(m.intervals[k][0] <= stepped[k] <= m.intervals[k][1])
            assert abs(_err(k, m.values[k], stepped[k])) < (0.015 if k in GAINS else 0.005), k
    for k, v in inside.items():
        assert np.mean(v) >= 0.85, (k, np.mean(v))


def test_steps_in_both_directions_are_one_sense_and_flagged(car, tmp_path):
    left = S.step_truth(car, speed_kmh=80.0, amplitude_deg=40.0)
    right = S.Truth(**{k: (-v if k in ("steer", "yaw_rate", "lateral_acceleration", "roll",
                                       "sideslip") else v)
                       for k, v in vars(left).items()})
    S.synthetic_log([left, right, left], seed=6, snr_db=40.0, dropout_length_s=0.0).to_csv(
        tmp_path / "lr.csv", index=False)
    m = measure(tmp_path / "lr.csv", MAPPING, test="step")
    ref = rm.step_steer(car, amplitude_deg=40.0, speed_kmh=80.0, duration_s=4.0).to_dict()
    assert any("both directions" in f for f in m.flags)
    assert m.values["step_steer_deg"] == pytest.approx(40.0, rel=0.01)
    assert m.values["step_roll_steady_deg"] == pytest.approx(
        ref["values"]["step_roll_steady_deg"], rel=0.02)


def test_a_steer_that_does_not_move_and_a_mapping_typo_are_errors(good_log, tmp_path):
    df = good_log.copy()
    df["steering_wheel_angle [deg]"] = 0.0
    assert "hardly moves" in _bad(tmp_path, df)
    good_log.to_csv(tmp_path / "ok.csv", index=False)
    with pytest.raises(InputError, match="accelerometer.positon_m"):
        measure(tmp_path / "ok.csv", {"accelerometer": {"positon_m": [0.5, 0, 0]}})


def test_repeated_stepped_runs_are_pooled(car, tmp_path):
    trs = S.sine_truths(car, [0.3, 0.5, 0.8])
    S.synthetic_log(trs + trs, seed=8, dropout_length_s=0.0).to_csv(tmp_path / "two.csv",
                                                                   index=False)
    S.synthetic_log(trs, seed=8, dropout_length_s=0.0).to_csv(tmp_path / "one.csv",
                                                             index=False)
    two = measure(tmp_path / "two.csv", MAPPING, test="stepped")
    one = measure(tmp_path / "one.csv", MAPPING, test="stepped")
    assert two.frf.frequency_hz.size == 3 and any("pooled" in f for f in two.flags)
    w1 = np.diff(one.intervals["yaw_rate_gain"])[0]
    w2 = np.diff(two.intervals["yaw_rate_gain"])[0]
    assert w2 < w1  # twice the data, a narrower interval


def test_calibration_to_a_stepped_frf_moves_the_parameter(car, tmp_path):
    trs = S.sine_truths(car.with_params({"vehicle.yaw_inertia_kgm2": 3000.0}), [0.3, 0.5, 0.8])
    S.synthetic_log(trs, seed=9, snr_db=40.0, dropout_length_s=0.0).to_csv(
        tmp_path / "st.csv", index=False)
    m = measure(tmp_path / "st.csv", MAPPING, test="stepped")
    res = rm.calibrate(car, parameters={"vehicle.yaw_inertia_kgm2": [2000.0, 4000.0]},
                       frf=m.frf.to_frame())
    assert res.cost > 0 and abs(res.parameters["vehicle.yaw_inertia_kgm2"] - 2641.1) > 20
