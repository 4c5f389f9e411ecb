"""Tests of the ``rollmatch`` command line, through the real entry point in a subprocess.

The error catalogue checks the rule of docs/interfaces.md: a bad vehicle file, bad option or
impossible vehicle exits with status 2 and exactly one line on stderr,
``error: <where>: <what is wrong> (got <value>)``, no traceback and no output files.
Vehicle files are generated in ``tmp_path`` from the packaged preset (no data files in the repo).
"""

from __future__ import annotations

import copy
import json
import math
import os
import shutil
import subprocess
import sys
import tomllib
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import pandas as pd
import pytest
from _toml import to_toml

import rollmatch as rm

TIR_NAME = "pacejka2006_205_60R15.tir"
PAPER_TABLE3_BASELINE = {
    "yaw_rate_gain": 0.48,
    "roll_gain": 0.09,
    "sideslip_gain": 0.06,
    "yaw_resonance_hz": 0.61,
    "ay_delay_s": 0.20,
    "yaw_ay_delay_s": 0.14,
}
SIX_KEYS = tuple(PAPER_TABLE3_BASELINE)
COMMANDS = {
    "metrics": ("--model", "--speed-kmh", "--frequency-hz", "--amplitude-deg", "--json"),
    "frf": ("--model", "--out", "--f-min", "--f-max", "--points", "--speed-kmh"),
    "calibrate": ("--targets", "--out", "--json"),
    "run": ("--out",),
}


# -- helpers --------------------------------------------------------------------------------------
def run_cli(*args, cwd=None, timeout=120):
    """Run ``python -m rollmatch.cli ARGS``; return the CompletedProcess (text mode)."""
    return subprocess.run(
        [sys.executable, "-m", "rollmatch.cli", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=timeout,
    )


def preset_dict() -> dict:
    text = (resources.files("rollmatch.presets") / "paper-sedan.toml").read_text(encoding="utf-8")
    return tomllib.loads(text)


def linear_dict() -> dict:
    """The paper sedan with linear tyres (fast, no .tir file needed)."""
    d = preset_dict()
    d["name"] = "linear-sedan"
    d["tire"] = {"model": "linear"}
    d["front"]["tire_cornering_stiffness_n_per_rad"] = 60000.0
    d["rear"]["tire_cornering_stiffness_n_per_rad"] = 55000.0
    return d


def copy_tir(folder: Path, name: str = TIR_NAME) -> Path:
    src = resources.files("rollmatch.presets") / TIR_NAME
    dst = folder / name
    dst.write_bytes(src.read_bytes())
    return dst


def write_vehicle(folder: Path, data: dict, name: str = "car.toml") -> Path:
    p = folder / name
    p.write_text(to_toml(data), encoding="utf-8")
    return p


def snapshot(folder: Path) -> dict:
    """Every file and folder under ``folder`` with its content (to prove nothing was written)."""
    out = {}
    for p in sorted(folder.rglob("*")):
        out[str(p.relative_to(folder))] = p.read_bytes() if p.is_file() else None
    return out


def assert_one_error_line(proc, expect: str):
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    line = lines[0]
    assert line.startswith("error: "), line
    assert expect in line, line
    assert "(got " in line, line
    assert line.rstrip().endswith(")"), line


# -- help and console script ----------------------------------------------------------------------
def test_console_script_exists_and_runs_help():
    exe = shutil.which("rollmatch")
    if exe is None:  # the venv's bin folder may not be on PATH: look beside the interpreter
        cand = Path(sys.executable).parent / "rollmatch"
        exe = str(cand) if cand.is_file() else None
    assert exe is not None, "the rollmatch console script is not installed"
    proc = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    for cmd in COMMANDS:
        assert cmd in proc.stdout


def test_group_help_lists_commands():
    proc = run_cli("--help")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    for cmd in COMMANDS:
        assert cmd in proc.stdout


@pytest.mark.parametrize("command", list(COMMANDS))
def test_command_help(command):
    proc = run_cli(command, "--help")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    for opt in COMMANDS[command]:
        assert opt in proc.stdout, (command, opt)


# -- metrics --------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def default_metrics():
    proc = run_cli("metrics", "--json")
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_metrics_json_is_one_object_with_six_keys(default_metrics):
    m = default_metrics
    assert isinstance(m, dict)
    for k in SIX_KEYS:
        assert k in m
        assert isinstance(m[k], float) and math.isfinite(m[k]), (k, m[k])


def test_metrics_json_matches_python_api(default_metrics):
    api = rm.handling_metrics(rm.load_vehicle("paper-sedan")).to_dict()
    for k in SIX_KEYS:
        assert default_metrics[k] == pytest.approx(api[k], rel=1e-12)


def test_metrics_linear_model_differs_from_quasi_linear(default_metrics):
    proc = run_cli("metrics", "--json", "--model", "linear")
    assert proc.returncode == 0, proc.stderr
    lin = json.loads(proc.stdout)
    for k in SIX_KEYS:
        assert math.isfinite(lin[k])
    diffs = [abs(lin[k] - default_metrics[k]) / abs(default_metrics[k]) for k in SIX_KEYS]
    assert max(diffs) > 0.01, diffs


def test_metrics_table_output():
    proc = run_cli("metrics", "--model", "linear")
    assert proc.returncode == 0, proc.stderr
    for k in SIX_KEYS:
        assert k in proc.stdout


def test_metrics_vehicle_file_and_options(tmp_path):
    car = write_vehicle(tmp_path, linear_dict())
    proc = run_cli("metrics", car, "--json", "--model", "linear", "--speed-kmh", "80")
    assert proc.returncode == 0, proc.stderr
    m = json.loads(proc.stdout)
    api = rm.handling_metrics(rm.load_vehicle(car), model="linear", speed_kmh=80.0).to_dict()
    for k in SIX_KEYS:
        assert m[k] == pytest.approx(api[k], rel=1e-12)


# -- frf and run ----------------------------------------------------------------------------------
def test_frf_writes_csv_and_png(tmp_path):
    out = tmp_path / "frf-out"
    proc = run_cli("frf", "--out", out, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    df = pd.read_csv(out / "frf.csv")
    assert "frequency_hz" in df.columns
    assert len(df) == 400
    assert df["frequency_hz"].iloc[0] == pytest.approx(0.05)
    assert df["frequency_hz"].iloc[-1] == pytest.approx(4.0)
    assert df["frequency_hz"].is_monotonic_increasing
    gains = [c for c in df.columns if "_gain" in c]
    assert len(gains) == 4, df.columns
    for c in gains:
        assert (df[c] > 0).all(), c
    assert (out / "frf.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (tmp_path / "rollmatch-out").exists()


def test_frf_points_and_range(tmp_path):
    out = tmp_path / "o"
    proc = run_cli("frf", "--model", "linear", "--points", 7, "--f-min", 0.1, "--f-max", 2,
                   "--out", out)
    assert proc.returncode == 0, proc.stderr
    df = pd.read_csv(out / "frf.csv")
    assert len(df) == 7
    assert df["frequency_hz"].tolist() == pytest.approx([0.1 + i * 1.9 / 6 for i in range(7)])


def test_run_writes_its_files(tmp_path):
    out = tmp_path / "study"
    proc = run_cli("run", "--pop", "12", "--gen", "3", "--quiet", "--out", out, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    for name in ("pareto.csv", "selected.json", "tables.csv", "report.html", "run.json",
                 "frf_designs.png", "hypervolume.png"):
        assert (out / name).is_file(), name
    sel = json.loads((out / "selected.json").read_text())
    for k in SIX_KEYS:
        assert k in sel["metrics"] and k in sel["baseline_metrics"]
    assert json.loads((out / "run.json").read_text())["command"] == "run"
    assert len(pd.read_csv(out / "frf.csv")) == 400
    assert (out / "frf.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(out.glob(".*.tmp")), "temporary files left behind"


# -- calibrate ------------------------------------------------------------------------------------
def test_calibrate_recovers_parameters(tmp_path):
    """Two parameters, two targets produced by the same vehicle with other parameter values."""
    car = write_vehicle(tmp_path, linear_dict())
    start = rm.load_vehicle(car)
    truth = {"vehicle.yaw_inertia_kgm2": 2300.0, "vehicle.steering_ratio": 16.5}
    targets = rm.handling_metrics(start.with_params(truth), model="linear").to_dict()
    target_keys = ("yaw_rate_gain", "yaw_resonance_hz")
    spec = {
        "model": "linear",
        "targets": {k: float(targets[k]) for k in target_keys},
        "parameters": {"vehicle.yaw_inertia_kgm2": [1500.0, 3500.0],
                       "vehicle.steering_ratio": [13.0, 20.0]},
    }
    tfile = tmp_path / "targets.toml"
    tfile.write_text(to_toml(spec), encoding="utf-8")
    out = tmp_path / "fit" / "calibrated.toml"
    proc = run_cli("calibrate", car, "--targets", tfile, "--out", out, "--json")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    for name, value in truth.items():
        assert report["parameters"][name] == pytest.approx(value, rel=0.01), name
    fitted = rm.load_vehicle(out)
    for name, value in truth.items():
        assert fitted.get_param(name) == pytest.approx(value, rel=0.01), name
    assert fitted.tire is None
    m = rm.handling_metrics(fitted, model="linear").to_dict()
    for k in target_keys:
        assert m[k] == pytest.approx(targets[k], rel=0.01)
    # the other parameters are those of the start vehicle
    assert fitted.front.track == start.front.track
    assert fitted.rear.spring_rate == start.rear.spring_rate


def test_calibrate_text_output(tmp_path):
    car = write_vehicle(tmp_path, linear_dict())
    spec = {
        "model": "linear",
        "targets": {"yaw_rate_gain": 0.45},
        "parameters": {"vehicle.steering_ratio": [13.0, 20.0]},
    }
    tfile = tmp_path / "targets.toml"
    tfile.write_text(to_toml(spec), encoding="utf-8")
    out = tmp_path / "cal.toml"
    proc = run_cli("calibrate", car, "--targets", tfile, "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "vehicle.steering_ratio" in proc.stdout
    assert rm.load_vehicle(out).get_param("vehicle.steering_ratio") > 0


# -- the error catalogue --------------------------------------------------------------------------
@dataclass(frozen=True)
class Bad:
    """One bad input: ``build(tmp_path)`` writes its files and returns the CLI arguments."""

    build: object
    expect: str


def _frf(vehicle, tmp, *extra):
    return ["frf", vehicle, "--model", "linear", "--out", tmp / "out", *extra]


def bad_vehicle(mutate, expect, tire="linear", command="frf"):
    """A vehicle file derived from the preset by ``mutate(dict)``."""

    def build(tmp):
        d = linear_dict() if tire == "linear" else preset_dict()
        if tire != "linear":
            copy_tir(tmp)
        mutate(d)
        car = write_vehicle(tmp, d)
        if command == "metrics":
            return ["metrics", car, "--json", "--model", "linear"]
        if command == "run":
            return ["run", car, "--out", tmp / "out"]
        return _frf(car, tmp)

    return Bad(build, expect)


def bad_text(text, expect):
    def build(tmp):
        car = tmp / "car.toml"
        car.write_text(text, encoding="utf-8")
        return _frf(car, tmp)

    return Bad(build, expect)


def bad_option(expect, *options, command="frf"):
    def build(tmp):
        car = write_vehicle(tmp, linear_dict())
        if command == "metrics":
            return ["metrics", car, "--json", *options]
        if command == "frf":
            return ["frf", car, "--out", tmp / "out", *options]
        return [command, car, *options]

    return Bad(build, expect)


def bad_targets(spec, expect, vehicle_tire="linear"):
    """A calibrate run with a bad targets file (``spec`` None: the file does not exist)."""

    def build(tmp):
        car = write_vehicle(tmp, linear_dict())
        tfile = tmp / "targets.toml"
        if isinstance(spec, str):
            tfile.write_text(spec, encoding="utf-8")
        elif spec is not None:
            tfile.write_text(to_toml(spec), encoding="utf-8")
        return ["calibrate", car, "--targets", tfile, "--out", tmp / "out" / "cal.toml"]

    return Bad(build, expect)


def _set(section, key, value):
    def mutate(d):
        (d if section is None else d[section])[key] = value

    return mutate


def _del(section, key):
    def mutate(d):
        del (d if section is None else d[section])[key]

    return mutate


def _many(*mutations):
    def mutate(d):
        for m in mutations:
            m(d)

    return mutate


def _tiny_roll_stiffness(d):
    for ax in ("front", "rear"):
        d[ax]["spring_rate_n_per_mm"] = 0.001
        d[ax]["antiroll_bar_nm_per_rad"] = 0.0


def _tir_without(key):
    def build(tmp):
        src = (resources.files("rollmatch.presets") / TIR_NAME).read_text(encoding="utf-8")
        kept = [ln for ln in src.splitlines() if not ln.strip().upper().startswith(key)]
        (tmp / "broken.tir").write_text("\n".join(kept) + "\n", encoding="utf-8")
        d = preset_dict()
        d["tire"]["file"] = "broken.tir"
        return _frf(write_vehicle(tmp, d), tmp)

    return Bad(build, f"{key}")


GOOD_TARGETS = {"yaw_rate_gain": 0.45, "roll_gain": 0.09}
GOOD_PARAMS = {"vehicle.steering_ratio": [13.0, 20.0]}


def _out_is_a_file(command):
    def build(tmp):
        car = write_vehicle(tmp, linear_dict())
        (tmp / "out").write_text("not a folder\n", encoding="utf-8")
        if command == "frf":
            return _frf(car, tmp)
        return ["run", car, "--out", tmp / "out"]

    return Bad(build, "--out")


def _out_parent_is_a_file(command):
    def build(tmp):
        car = write_vehicle(tmp, linear_dict())
        (tmp / "out").write_text("not a folder\n", encoding="utf-8")
        if command == "frf":
            return ["frf", car, "--model", "linear", "--out", tmp / "out" / "sub"]
        if command == "run":
            return ["run", car, "--out", tmp / "out" / "sub"]
        tfile = tmp / "targets.toml"
        tfile.write_text(to_toml({"model": "linear", "targets": {"yaw_rate_gain": 0.45},
                                  "parameters": GOOD_PARAMS}), encoding="utf-8")
        return ["calibrate", car, "--targets", tfile, "--out", tmp / "out" / "cal.toml"]

    return Bad(build, "--out")


def _calibrate_out_is_a_folder(tmp):
    (tmp / "in").mkdir()
    copy_tir(tmp / "in")
    car = write_vehicle(tmp / "in", preset_dict())
    (tmp / "out.toml").mkdir()
    tfile = tmp / "targets.toml"
    tfile.write_text(to_toml({"model": "linear", "targets": {"yaw_rate_gain": 0.45},
                              "parameters": GOOD_PARAMS}), encoding="utf-8")
    return ["calibrate", car, "--targets", tfile, "--out", tmp / "out.toml"]


def _not_utf8(tmp):
    (tmp / "car.toml").write_bytes(b'schema = 1\nname = "\xff\xfe"\n')
    return _frf(tmp / "car.toml", tmp)


def _calibrate_out_not_toml(tmp):
    car = write_vehicle(tmp, linear_dict())
    tfile = tmp / "targets.toml"
    spec = {"targets": {"yaw_rate_gain": 0.4}, "parameters": {"vehicle.steering_ratio": [13, 20]}}
    tfile.write_text(to_toml(spec), encoding="utf-8")
    return ["calibrate", car, "--targets", tfile, "--out", tmp / "out" / "cal.txt"]


def _calibrate_bounds_make_vehicle_impossible(tmp):
    car = write_vehicle(tmp, linear_dict())
    tfile = tmp / "targets.toml"
    spec = {
        "targets": {"yaw_rate_gain": 0.4},
        "parameters": {"vehicle.sprung_mass_kg": [1700, 1800]},
    }
    tfile.write_text(to_toml(spec), encoding="utf-8")
    return ["calibrate", car, "--targets", tfile, "--out", tmp / "out" / "cal.toml"]


CATALOGUE = {
    # negative / zero / NaN / inf values in several keys
    "track-negative": bad_vehicle(_set("front", "track_mm", -1508.3), "front.track_mm"),
    "mass-zero": bad_vehicle(_set("vehicle", "mass_kg", 0.0), "vehicle.mass_kg"),
    "rear-spring-nan": bad_vehicle(
        _set("rear", "spring_rate_n_per_mm", float("nan")), "rear.spring_rate_n_per_mm"
    ),
    "yaw-inertia-inf": bad_vehicle(
        _set("vehicle", "yaw_inertia_kgm2", float("inf")), "vehicle.yaw_inertia_kgm2"
    ),
    "tire-vertical-minus-inf": bad_vehicle(
        _set("rear", "tire_vertical_stiffness_n_per_mm", float("-inf")),
        "rear.tire_vertical_stiffness_n_per_mm",
    ),
    "roll-yaw-product-nan": bad_vehicle(
        _set("vehicle", "roll_yaw_product_kgm2", float("nan")), "vehicle.roll_yaw_product_kgm2"
    ),
    "roll-steer-inf": bad_vehicle(_set("rear", "roll_steer", float("inf")), "rear.roll_steer"),
    "bar-negative": bad_vehicle(
        _set("front", "antiroll_bar_nm_per_rad", -1.0), "front.antiroll_bar_nm_per_rad"
    ),
    "damper-negative": bad_vehicle(
        _set("rear", "damper_rate_ns_per_m", -100.0), "rear.damper_rate_ns_per_m"
    ),
    "steering-ratio-zero": bad_vehicle(
        _set("vehicle", "steering_ratio", 0.0), "vehicle.steering_ratio"
    ),
    "motion-ratio-zero": bad_vehicle(
        _set("front", "spring_motion_ratio", 0.0), "front.spring_motion_ratio"
    ),
    "cornering-stiffness-negative": bad_vehicle(
        _set("front", "tire_cornering_stiffness_n_per_rad", -60000.0),
        "front.tire_cornering_stiffness_n_per_rad",
    ),
    "cg-height-negative-metrics": bad_vehicle(
        _set("vehicle", "cg_height_mm", -540.0), "vehicle.cg_height_mm", command="metrics"
    ),
    # missing keys and sections
    "missing-wheelbase": bad_vehicle(_del("vehicle", "wheelbase_mm"), "vehicle.wheelbase_mm"),
    "missing-rear-track": bad_vehicle(_del("rear", "track_mm"), "rear.track_mm"),
    "missing-rear-section": bad_vehicle(_del(None, "rear"), "[rear]"),
    # unknown keys
    "typo-in-vehicle": bad_vehicle(_set("vehicle", "mass_kgs", 1662.0), "vehicle.mass_kgs"),
    "typo-in-front": bad_vehicle(_set("front", "trak_mm", 1508.3), "front.trak_mm"),
    "unknown-top-level-section": bad_vehicle(_set(None, "engine", {"power_kw": 110.0}), "engine"),
    "unknown-key-in-tire": bad_vehicle(_set("tire", "fille", "x.tir"), "tire.fille"),
    # wrong types
    "string-for-number": bad_vehicle(_set("front", "track_mm", "1508.3"), "front.track_mm"),
    "boolean-for-number": bad_vehicle(_set("vehicle", "mass_kg", True), "vehicle.mass_kg"),
    "array-for-number": bad_vehicle(
        _set("rear", "spring_rate_n_per_mm", [32.0, 33.0]), "rear.spring_rate_n_per_mm"
    ),
    "section-not-a-table": bad_vehicle(_set(None, "front", 3.0), "front"),
    "schema-2": bad_vehicle(_set(None, "schema", 2), "schema"),
    "name-not-a-string": bad_vehicle(_set(None, "name", 5), "name"),
    # impossible vehicles
    "cg-behind-rear-axle": bad_vehicle(
        _set("vehicle", "cg_to_front_axle_mm", 2800.0), "vehicle.cg_to_front_axle_mm"
    ),
    "cg-on-rear-axle": bad_vehicle(
        _set("vehicle", "cg_to_front_axle_mm", 2702.1), "vehicle.cg_to_front_axle_mm"
    ),
    "sprung-mass-equals-mass": bad_vehicle(
        _set("vehicle", "sprung_mass_kg", 1662.0), "vehicle.sprung_mass_kg"
    ),
    "sprung-mass-above-mass": bad_vehicle(
        _set("vehicle", "sprung_mass_kg", 2000.0), "vehicle.sprung_mass_kg"
    ),
    "roll-stiffness-below-msghs": bad_vehicle(_tiny_roll_stiffness, "total roll stiffness"),
    "roll-stiffness-below-msghs-run": bad_vehicle(
        _tiny_roll_stiffness, "total roll stiffness", command="run"
    ),
    # files
    "tire-not-a-table": bad_vehicle(_set(None, "tire", "linear"), "tire"),
    "vehicle-file-not-utf8": Bad(_not_utf8, "car.toml"),
    "malformed-toml": bad_text("schema = 1\n[vehicle\nmass_kg = 1662.0\n", "car.toml"),
    "malformed-toml-value": bad_text("schema = 1\n[vehicle]\nmass_kg = 16 62\n", "car.toml"),
    "vehicle-path-missing": Bad(lambda tmp: _frf(tmp / "nope.toml", tmp), "nope.toml"),
    "unknown-preset": Bad(lambda tmp: _frf("paper-sedann", tmp), "paper-sedann"),
    # tyres
    "mf-with-cornering-stiffness": bad_vehicle(
        _set("front", "tire_cornering_stiffness_n_per_rad", 60000.0),
        "front.tire_cornering_stiffness_n_per_rad",
        tire="mf",
    ),
    "mf-with-camber-stiffness": bad_vehicle(
        _set("rear", "camber_stiffness_n_per_rad", 1000.0),
        "rear.camber_stiffness_n_per_rad",
        tire="mf",
    ),
    "tir-file-missing": bad_vehicle(_set("tire", "file", "missing.tir"), "tire.file", tire="mf"),
    "tir-without-PKY1": _tir_without("PKY1"),
    "tire-model-unknown": bad_vehicle(_set("tire", "model", "brush"), "tire.model"),
    "linear-without-cornering-stiffness": bad_vehicle(
        _del("rear", "tire_cornering_stiffness_n_per_rad"),
        "rear.tire_cornering_stiffness_n_per_rad",
    ),
    "scaling-negative": bad_vehicle(
        lambda d: d["tire"]["scaling"].__setitem__("LKY", -1.0), "tire.scaling.LKY", tire="mf"
    ),
    "scaling-unknown-factor": bad_vehicle(
        lambda d: d["tire"]["scaling"].__setitem__("LKYY", 1.1), "LKYY", tire="mf"
    ),
    # options
    "model-choice": pytest.param(bad_option("--model", "--model", "nonlinear-ish")),
    "speed-zero": pytest.param(bad_option("--speed-kmh", "--speed-kmh", "0")),
    "speed-negative": pytest.param(bad_option("--speed-kmh", "--speed-kmh=-100")),
    "speed-nan-metrics": pytest.param(
        bad_option("--speed-kmh", "--speed-kmh", "nan", command="metrics")
    ),
    "frequency-zero": pytest.param(
        bad_option("--frequency-hz", "--frequency-hz", "0")
    ),
    "amplitude-negative": pytest.param(
        bad_option("--amplitude-deg", "--amplitude-deg=-24.5")
    ),
    "points-one": bad_option("--points", "--points", "1"),
    "fmin-above-fmax": bad_option("--f-min", "--f-min", "3", "--f-max", "2"),
    "fmin-zero": bad_option("--f-min", "--f-min", "0"),
    "out-is-a-file-frf": _out_is_a_file("frf"),
    "out-is-a-file-run": _out_is_a_file("run"),
    "out-below-a-file-frf": pytest.param(_out_parent_is_a_file("frf")),
    "out-below-a-file-run": pytest.param(_out_parent_is_a_file("run")),
    "out-below-a-file-calibrate": pytest.param(_out_parent_is_a_file("calibrate")),
    "calibrate-out-is-a-folder": pytest.param(
        Bad(_calibrate_out_is_a_folder, "--out")
    ),
    # calibrate
    "targets-missing": bad_targets(None, "--targets"),
    "targets-malformed": bad_targets("[targets\nyaw_rate_gain = 0.4\n", "targets.toml"),
    "targets-unknown-metric": bad_targets(
        {"targets": {"yaw_gain": 0.45}, "parameters": GOOD_PARAMS}, "targets.yaw_gain"
    ),
    "targets-zero": bad_targets(
        {"targets": {"yaw_rate_gain": 0.0}, "parameters": GOOD_PARAMS}, "targets.yaw_rate_gain"
    ),
    "targets-nan": bad_targets(
        {"targets": {"roll_gain": float("nan")}, "parameters": GOOD_PARAMS}, "targets.roll_gain"
    ),
    "targets-inverted-bounds": bad_targets(
        {"targets": GOOD_TARGETS, "parameters": {"vehicle.steering_ratio": [20.0, 13.0]}},
        "vehicle.steering_ratio",
    ),
    "targets-unknown-parameter": bad_targets(
        {"targets": GOOD_TARGETS, "parameters": {"vehicle.yaw_inertia": [1500.0, 3000.0]}},
        "vehicle.yaw_inertia",
    ),
    "targets-scaling-on-linear-tyre": bad_targets(
        {"targets": GOOD_TARGETS, "parameters": {"tire.scaling.LKY": [0.6, 2.0]}},
        "tire.scaling.LKY",
    ),
    "targets-no-parameters-section": bad_targets({"targets": GOOD_TARGETS}, "[parameters]"),
    "targets-unknown-top-key": bad_targets(
        {"modle": "linear", "targets": GOOD_TARGETS, "parameters": GOOD_PARAMS}, "modle"
    ),
    # rollmatch test
    "test-circular-negative-radius": Bad(
        lambda tmp: ["test", "circular", "--out", tmp / "out", "--radius-m", "-5"],
        "--radius-m"),
    "test-step-ramp-longer-than-record": Bad(
        lambda tmp: ["test", "step", "--model", "linear", "--out", tmp / "out", "--ramp-s",
                     "5"], "--ramp-s"),
    "test-step-above-the-limit": Bad(
        lambda tmp: ["test", "step", "--out", tmp / "out", "--lateral-acceleration-g", "1.2"],
        "--lateral-acceleration-g"),
    "test-designs-missing": Bad(
        lambda tmp: ["test", "step", "--out", tmp / "out", "--designs", tmp / "none.csv"],
        "--designs"),
    "study-unknown-metric": Bad(
        lambda tmp: _study_file(tmp, 'objectives = ["step_yaw_rate_respons_time_s"]\n'),
        "objectives: step_yaw_rate_respons_time_s"),
    "study-unknown-constraint-metric": Bad(
        lambda tmp: _study_file(tmp, "[constraints]\nmax_lateral_accel_g = {min = 0.85}\n"),
        "constraints.max_lateral_accel_g"),
    "study-bad-procedure-setting": Bad(
        lambda tmp: _study_file(tmp, "[procedures.step]\nramp_s = -1.0\n"),
        "procedures.step.ramp_s"),
    "calibrate-out-not-toml": Bad(_calibrate_out_not_toml, "--out"),
    "calibrate-bounds-impossible-vehicle": Bad(
        _calibrate_bounds_make_vehicle_impossible, "vehicle.sprung_mass_kg"
    ),
}


CATALOGUE_TEST = "test_bad_input_exits_2_with_one_error_line"


def _study_file(tmp, text):
    """``rollmatch optimize`` with a study file of ``text``."""
    (tmp / "study.toml").write_text(text, encoding="utf-8")
    return ["optimize", "--study", tmp / "study.toml", "--pop", "8", "--gen", "1", "--out",
            tmp / "out"]


def _case(name) -> Bad:
    case = CATALOGUE[name]
    return case if isinstance(case, Bad) else case.values[0]


def _params():
    for name, case in CATALOGUE.items():
        marks = () if isinstance(case, Bad) else case.marks
        yield pytest.param(name, marks=marks, id=name)


def test_catalogue_is_large_enough():
    assert len(CATALOGUE) >= 30
    assert len({_case(n).expect for n in CATALOGUE}) >= 30


@pytest.fixture(scope="module")
def catalogue_runs(request, tmp_path_factory):
    """Run every selected catalogue case once, a few subprocesses at a time (for speed).

    Returns ``{name: (work folder, snapshot before the run, CompletedProcess)}``.
    """
    names = [
        item.callspec.params["name"]
        for item in request.session.items
        if getattr(item, "originalname", None) == CATALOGUE_TEST
        and item.module is sys.modules[__name__]
    ]
    root = tmp_path_factory.mktemp("catalogue")
    jobs = {}
    for name in names:
        work = root / name
        work.mkdir()
        args = _case(name).build(work)
        jobs[name] = (work, snapshot(work), args)
    with ThreadPoolExecutor(max_workers=max(2, os.cpu_count() or 1)) as pool:
        procs = dict(
            zip(names, pool.map(lambda n: run_cli(*jobs[n][2], cwd=jobs[n][0]), names), strict=True)
        )
    return {n: (jobs[n][0], jobs[n][1], procs[n]) for n in names}


@pytest.mark.parametrize("name", list(_params()))
def test_bad_input_exits_2_with_one_error_line(name, catalogue_runs):
    work, before, proc = catalogue_runs[name]
    assert_one_error_line(proc, _case(name).expect)
    assert proc.stdout == "", proc.stdout
    assert not (work / "out").is_dir(), "an output folder was created"
    assert snapshot(work) == before, "files were created or changed"


@pytest.mark.parametrize(
    "args, expect",
    [
        (["calibrate", "paper-sedan", "--out", "x.toml"], "--targets"),
        (["metrics", "--model", "nonlinear-ish"], "--model"),
        (["frf", "--speed-kmh", "fast", "--out", "o"], "--speed-kmh"),
        (["frf", "--points", "2.5", "--out", "o"], "--points"),
        (["metrics", "--no-such-option"], "--no-such-option"),
        (["nosuchcommand"], "nosuchcommand"),
    ],
    ids=[
        "missing-required-option",
        "bad-model-choice",
        "speed-not-a-number",
        "points-not-an-integer",
        "unknown-option",
        "unknown-command",
    ],
)
def test_usage_errors_exit_2_with_one_line(args, expect, tmp_path):
    """Click's own usage errors: status 2, one ``error:`` line naming the option, no files."""
    proc = run_cli(*args, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
    assert expect in lines[0]
    assert proc.stdout == ""
    assert list(tmp_path.iterdir()) == []


def test_bad_vehicle_metrics_json_prints_nothing_on_stdout(tmp_path):
    d = linear_dict()
    d["front"]["track_mm"] = float("nan")
    proc = run_cli("metrics", write_vehicle(tmp_path, d), "--json")
    assert_one_error_line(proc, "front.track_mm")
    assert proc.stdout == ""


def test_error_names_the_value(tmp_path):
    d = linear_dict()
    d["front"]["track_mm"] = -1234.5
    proc = run_cli(*_frf(write_vehicle(tmp_path, d), tmp_path))
    assert_one_error_line(proc, "car.toml: front.track_mm")
    assert "(got -1234.5)" in proc.stderr


def test_linear_vehicle_baseline_is_valid(tmp_path):
    """The base of the catalogue is itself a good file: every failure above is the mutation's."""
    car = write_vehicle(tmp_path, linear_dict())
    proc = run_cli("metrics", car, "--json", "--model", "linear")
    assert proc.returncode == 0, proc.stderr
    copy_tir(tmp_path)
    mf = write_vehicle(tmp_path, copy.deepcopy(preset_dict()), name="mf.toml")
    proc = run_cli("metrics", mf, "--json", "--model", "linear")
    assert proc.returncode == 0, proc.stderr


# -- error messages: precise content --------------------------------------------------------------
def _run_bad_vehicle(tmp_path, section, key, value):
    d = linear_dict()
    d[section][key] = value
    return run_cli(*_frf(write_vehicle(tmp_path, d), tmp_path))


def test_cg_error_reports_the_value_as_written(tmp_path):
    proc = _run_bad_vehicle(tmp_path, "vehicle", "cg_to_front_axle_mm", 2800.0)
    assert_one_error_line(proc, "vehicle.cg_to_front_axle_mm")
    assert "(got 2800.0)" in proc.stderr
    assert "2702.1 mm" in proc.stderr


def _run_bad_targets(tmp_path, spec):
    car = write_vehicle(tmp_path, linear_dict())
    tfile = tmp_path / "targets.toml"
    tfile.write_text(to_toml(spec), encoding="utf-8")
    return run_cli("calibrate", car, "--targets", tfile, "--out", tmp_path / "o" / "c.toml")


@pytest.mark.parametrize(
    "spec, field",
    [
        ({"targets": {"yaw_gain": 0.45}, "parameters": GOOD_PARAMS}, "targets.yaw_gain"),
        (
            {"targets": GOOD_TARGETS, "parameters": {"vehicle.steering_ratio": [20.0, 13.0]}},
            "parameters.vehicle.steering_ratio",
        ),
        (
            {"targets": GOOD_TARGETS, "parameters": {"vehicle.yaw_inertia": [1500.0, 3000.0]}},
            "parameters.vehicle.yaw_inertia",
        ),
    ],
    ids=["unknown-metric", "inverted-bounds", "unknown-parameter"],
)
def test_targets_errors_name_the_targets_file(tmp_path, spec, field):
    proc = _run_bad_targets(tmp_path, spec)
    assert_one_error_line(proc, f"targets.toml: {field}")


def test_calibrate_parameter_errors_are_specific(tmp_path):
    proc = _run_bad_targets(
        tmp_path, {"targets": GOOD_TARGETS, "parameters": {"vehicle.yaw_inertia": [1500, 3000]}}
    )
    assert_one_error_line(proc, "vehicle.yaw_inertia")
    assert "(got None)" not in proc.stderr
    proc = _run_bad_targets(
        tmp_path, {"targets": GOOD_TARGETS, "parameters": {"tire.scaling.LKY": [0.6, 2.0]}}
    )
    assert_one_error_line(proc, "tire.scaling.LKY")
    assert "magic-formula" in proc.stderr


def test_calibrate_magic_formula_vehicle_copies_tir(tmp_path):
    src = tmp_path / "in"
    src.mkdir()
    copy_tir(src)
    car = write_vehicle(src, preset_dict())
    spec = {
        "model": "linear",
        "targets": {"sideslip_gain": 0.07},
        "parameters": {"tire.scaling.LKY": [0.6, 2.0]},
    }
    tfile = tmp_path / "targets.toml"
    tfile.write_text(to_toml(spec), encoding="utf-8")
    out = tmp_path / "fit" / "cal.toml"
    proc = run_cli("calibrate", car, "--targets", tfile, "--out", out, "--json")
    assert proc.returncode == 0, proc.stderr
    assert (out.parent / TIR_NAME).read_bytes() == (src / TIR_NAME).read_bytes()
    fitted = rm.load_vehicle(out)
    lky = json.loads(proc.stdout)["parameters"]["tire.scaling.LKY"]
    assert fitted.tire.scaling()["LKY"] == pytest.approx(lky, rel=1e-5)
    m = rm.handling_metrics(fitted, model="linear").to_dict()
    assert m["sideslip_gain"] == pytest.approx(0.07, rel=1e-3)


def test_a_compilation_is_reported_and_a_cache_hit_is_not(tmp_path):
    """compile_notice: in a fresh process with an empty NUMBA_CACHE_DIR a kernel's first call
    compiles and is reported (name, seconds, the start callback once); in the next process
    the same call loads it from the disk cache and nothing is reported. The rollmatch logger
    says the same at INFO."""
    pytest.importorskip("numba")
    import os
    import subprocess
    import sys

    code = ("import logging, sys; logging.basicConfig(level=logging.INFO, stream=sys.stdout)\n"
            "from rollmatch._kernels.loader import compile_notice, compiled\n"
            "v = compiled('vmath', 'vatan')\n"
            "with compile_notice(lambda name: print('start', name)) as rep:\n"
            "    v(0.25); v(0.5)\n"
            "print('report', rep.kernels, rep.seconds > 0)")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True, env=env).stdout for _ in range(2)]
    assert runs[0].count("start rollmatch._kernels.vmath.vatan") == 1, runs[0]
    assert "report ['rollmatch._kernels.vmath.vatan'] True" in runs[0]
    assert "INFO:rollmatch:compiled rollmatch._kernels.vmath.vatan in" in runs[0]
    assert "start" not in runs[1] and "report [] False" in runs[1], runs[1]
    assert "INFO:rollmatch" not in runs[1]


def test_the_cli_notes_a_compilation_once_with_its_time(capsys):
    """The CLI's compile notes (installed for every command): one 'compiling' note however
    many kernels compile, the count and time at the end; nothing for code already compiled,
    nothing under --quiet, nothing for a function outside rollmatch."""
    numba = pytest.importorskip("numba")
    from rollmatch import cli

    def kernel(x, k):
        return k * x

    kernel.__module__ = "rollmatch._a_test_kernel"
    f = numba.njit(kernel)
    with cli._compile_notes():
        f(1.0, 2.0)
        f(1, 2)  # a second signature: a second compilation
    err = capsys.readouterr().err
    assert err.count("note: compiling rollmatch's kernels") == 1, err
    assert "note: compiled 2 kernel(s) in" in err
    with cli._compile_notes():
        f(3.0, 2.0)
    assert capsys.readouterr().err == ""
    with cli._compile_notes() as report:  # (--quiet no longer changes the notes)
        f(1j, 2j)
        assert cli._compile_seconds() == report.seconds > 0
    assert "note: compiled 1 kernel(s) in" in capsys.readouterr().err
    other = numba.njit(lambda x: x + 1)  # this test module's: not a rollmatch kernel
    with cli._compile_notes():
        other(1.0)
    assert capsys.readouterr().err == ""


def test_a_kernel_cache_older_than_a_kernel_source_is_dropped(tmp_path):
    """numba keys a kernel's cache on its own file only: an index older than any kernel source
    (an edited vmath.py or tires.py of rollmatch._kernels in a checkout) is removed before the kernels load,
    so the kernel compiles again; an index newer than every source is kept and loaded."""
    pytest.importorskip("numba")
    import os
    import subprocess
    import sys

    code = ("from rollmatch._kernels.loader import compile_notice, compiled\n"
            "v = compiled('vmath', 'vatan')\n"
            "with compile_notice() as rep:\n"
            "    v(0.25)\n"
            "print(rep.kernels)")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}

    def run():
        return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              check=True, env=env).stdout.strip()

    assert run() == "['rollmatch._kernels.vmath.vatan']"
    index = list(tmp_path.rglob("vmath.vatan-*.nbi"))
    assert len(index) == 1
    assert run() == "[]"  # newer than the sources: loaded
    os.utime(index[0], (1e9, 1e9))  # 2001: older than every source
    assert run() == "['rollmatch._kernels.vmath.vatan']"
    assert run() == "[]"


def test_a_kernel_cache_is_stale_only_after_a_source_it_imports(tmp_path):
    """_kernel_sources: a kernel module's newest source is itself or one it imports, directly
    or through another kernel module; an unrelated kernel's edit does not count."""
    import os

    from rollmatch._kernels.loader import _kernel_sources

    files = {"vmath.py": "", "tires.py": "from .vmath import vatan\n",
             "quasilinear.py": "from .tires import harmonic1\n",
             "kinematics.py": "import numpy\n", "loader.py": "from .tires import x\n"}
    for k, (name, text) in enumerate(files.items()):
        (tmp_path / name).write_text(text)
        os.utime(tmp_path / name, (1e9 + k, 1e9 + k))
    os.utime(tmp_path / "vmath.py", (2e9, 2e9))  # the edit
    newest = _kernel_sources(tmp_path)
    assert newest == {"vmath": 2e9, "tires": 2e9, "quasilinear": 2e9,
                      "kinematics": 1e9 + 3}
