"""Docs are code: the README's worked example and the code blocks of ``docs/`` run, and the
numbers the docs quote are those their commands give (compared at the precision quoted).

A quoted number ``q`` with d decimals matches a computed ``x`` when |x − q| ≤ ½·10⁻ᵈ (plus a
hair for binary rounding): the doc may round, not be wrong.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

import rollmatch as rm

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = sorted((ROOT / "docs").glob("*.md"))
#: the car of docs/nonlinear.md
REFERENCE_CAR = str(ROOT / "docs" / "reference-sedan.toml")
MINUS = {"\u2212": "-", "\u2009": "", "\u202f": ""}


def _num(text: str) -> tuple[float, int]:
    """A quoted number and its decimals: '−3.8 %' → (-3.8, 1); '18 338' → (18338.0, 0)."""
    t = text.strip()
    for a, b in MINUS.items():
        t = t.replace(a, b)
    t = t.replace("**", "").replace("%", "").replace(" ", "").replace("+", "")
    t = re.sub(r"(Hz|s|kN/rad)$", "", t)
    m = re.fullmatch(r"-?\d+(\.(\d+))?", t)
    if not m:
        raise ValueError(f"not a number: {text!r}")
    return float(t), len(m.group(2) or "")


def assert_quoted(quoted: str, value: float, what: str = ""):
    """``quoted`` (as written in a doc) is ``value`` rounded to the quoted decimals."""
    q, d = _num(quoted)
    tol = 0.5 * 10.0**-d * (1 + 1e-9) + 1e-12
    assert abs(value - q) <= tol, f"{what}: doc says {quoted}, the command gives {value:.6g}"


def test_quoted_number_check_can_fail():
    assert_quoted("0.462", 0.46249)
    assert_quoted("−3.8 %", -3.84)
    with pytest.raises(AssertionError):
        assert_quoted("0.462", 0.4626)
    with pytest.raises(AssertionError):
        assert_quoted("18 338", 18339.0)


def code_blocks(path: Path, lang: str | None = None) -> list[str]:
    """Fenced code blocks of a Markdown file (``lang`` '' for blocks without a language)."""
    blocks = re.findall(r"^```(\w*)\n(.*?)^```", path.read_text(encoding="utf-8"), re.M | re.S)
    return [body for tag, body in blocks if lang is None or tag == lang]


def table(path: Path, header_start: str) -> list[list[str]]:
    """Rows (cells as text) of the Markdown table whose header row starts with ``header_start``."""
    lines = path.read_text(encoding="utf-8").splitlines()
    for i, ln in enumerate(lines):
        if ln.startswith("| " + header_start):
            rows = []
            for row in lines[i + 2 :]:
                if not row.startswith("|"):
                    break
                rows.append([c.strip() for c in row.strip().strip("|").split("|")])
            return rows
    raise AssertionError(f"{path.name}: no table starting with {header_start!r}")


def _text(path: Path) -> str:
    """The file's text with every run of whitespace made one space (prose wraps anywhere)."""
    return " ".join(path.read_text(encoding="utf-8").split())


def _cli(*args, cwd=None):
    env = dict(os.environ, COLUMNS="200")
    proc = subprocess.run([sys.executable, "-m", "rollmatch.cli", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


# -- the README -------------------------------------------------------------------------------
def test_readme_python_example_runs(tmp_path, monkeypatch):
    blocks = code_blocks(README, "python")
    assert blocks, "the README has a Python example"
    monkeypatch.chdir(tmp_path)
    for body in blocks:
        ns: dict = {}
        exec(compile(body, "README.md", "exec"), ns)  # noqa: S102 - the doc's own example
        assert len(ns["M"].to_frame()) == 2


def test_readme_metrics_json_is_what_the_command_prints():
    text = README.read_text(encoding="utf-8")
    m = re.search(r"\$ rollmatch metrics --json\n(\{.*?\})\n```", text, re.S)
    assert m, "README shows `rollmatch metrics --json`"
    quoted = dict(re.findall(r'"(\w+)": ([-\d.]+)', m.group(1)))
    got = json.loads(_cli("metrics", "--json"))
    assert set(quoted) == set(rm.METRIC_KEYS)
    for k, q in quoted.items():
        assert_quoted(q, got[k], f"README {k}")


def test_readme_commands_exist():
    text = README.read_text(encoding="utf-8")
    helped = _cli("--help")
    for cmd in sorted(set(re.findall(r"`rollmatch (\w+)", text))):
        assert cmd in helped, f"README names `rollmatch {cmd}`, which the CLI does not have"


# -- docs/calibration.md ----------------------------------------------------------------------
@pytest.fixture(scope="module")
def calibration(tmp_path_factory):
    """Run the doc's own command (its shell block), with --json."""
    block = code_blocks(ROOT / "docs" / "calibration.md", "")[0]
    args = block.replace("\\\n", " ").split()
    assert args[:2] == ["rollmatch", "calibrate"]
    out = tmp_path_factory.mktemp("cal")
    args = [str(ROOT / a) if a.startswith("docs/") else a for a in args[1:]]
    return json.loads(_cli(*args, "--json", cwd=out)), out


def test_calibration_doc_tables_are_what_the_command_writes(calibration):
    res, out = calibration
    written = (out / "calibration-tables.md").read_text(encoding="utf-8")
    text = (ROOT / "docs" / "calibration.md").read_text(encoding="utf-8")
    block = re.search(r"<!-- generated: calibration -->\n(.*?)<!-- end generated -->", text, re.S)
    assert block and block.group(1) == written


def test_the_preset_carries_the_calibrated_values(calibration):
    res, _ = calibration
    v = rm.load_vehicle("paper-sedan")
    for name, x in res["parameters"].items():
        assert v.get_param(name) == pytest.approx(x, rel=5e-4, abs=1e-4), name


def test_the_calibrated_preset_is_a_plausible_car(calibration):
    """Every limit of the issue, computed here from the preset's own values."""
    from rollmatch.physics.suspension import (
        ride_damping_ratios,
        ride_frequencies,
        static_wheel_loads,
    )

    v = rm.load_vehicle("paper-sedan")
    assert 0.85 - 1e-4 <= v.yaw_inertia / (v.mass * v.cg_to_front_axle * v.cg_to_rear_axle) <= 1.1
    assert 0.5 <= (v.roll_inertia / v.sprung_mass) ** 0.5 <= 0.7
    assert abs(v.roll_yaw_product) <= 150
    assert 13 <= v.steering_ratio <= 20
    assert v.front.spring_motion_ratio >= 0.55 and v.rear.spring_motion_ratio >= 0.55
    for f in ride_frequencies(v):
        assert 0.9 <= float(f) <= 2.0
    for z in ride_damping_ratios(v):
        assert float(z) >= 0.2
    for fz in static_wheel_loads(v):
        assert 0.9 <= float(v.tire.friction_coefficient(fz)) <= 1.2
    ku = rm.handling_metrics(v, model="linear").extra["understeer_gradient_deg_per_g"]
    assert 1.0 <= float(ku) <= 4.0


def test_calibration_doc_claims(calibration):
    res, _ = calibration
    text = _text(ROOT / "docs" / "calibration.md")
    err = {k: 100 * e for k, e in res["relative_errors"].items()}
    bound = int(re.search(r"baseline row is met within (\d+) %", text).group(1))
    assert max(abs(e) for e in err.values()) < bound
    assert not any(res["at_bound"].values())
    assert all(c["ok"] for c in res["limits"].values())
    v = rm.load_vehicle("paper-sedan")
    # the bars read at the axle (motion ratio 1): the roll gradient and f2 quoted
    v1 = v.with_params({"front.antiroll_bar_motion_ratio": 1.0,
                        "rear.antiroll_bar_motion_ratio": 1.0})
    m1 = rm.handling_metrics(v1)
    m = re.search(r"roll gradient of (\S+) deg/g and f2 (\d+) % below", text)
    assert_quoted(m.group(1), float(m1.extra["roll_gradient_deg_per_g"]))
    assert_quoted(m.group(2), 100 * (1 - float(m1.roll_gain) / 0.09))
    m = re.search(r"fitted \((\S+) front, (\S+) rear: within (\S+) and (\S+) prior", text)
    fb, rb = (res["parameters"][f"{a}.antiroll_bar_motion_ratio"] for a in ("front", "rear"))
    assert_quoted(m.group(1), fb)
    assert_quoted(m.group(2), rb)
    mu, sd = res["priors"]["front.antiroll_bar_motion_ratio"]
    assert_quoted(m.group(3), abs(fb - mu) / sd)
    assert_quoted(m.group(4), abs(rb - mu) / sd)
    m = re.search(r"the roll gradient is\s+(\S+) deg/g, typical of a sedan, and f2 is within (\d+) %",
                  text)
    assert_quoted(m.group(1), float(rm.handling_metrics(v).extra["roll_gradient_deg_per_g"]))
    assert abs(err["roll_gain"]) < int(m.group(2))
    assert_quoted(re.search(r"dynamic index (\S+), inside", text).group(1),
                  res["checks"]["dynamic_index"])
    ku = res["checks"]["understeer_gradient_deg_per_g"]
    assert_quoted(re.search(r"understeer\s+gradient is about (\S+) deg/g", text).group(1), ku)
    no_compliance = v.with_params({"front.lateral_force_steer_deg_per_kn": 0.0})
    ku0 = float(rm.handling_metrics(no_compliance, model="linear")
                .extra["understeer_gradient_deg_per_g"])
    assert 0.4 <= (ku - ku0) / ku <= 0.6  # "of which the front compliance steer gives about half"
    names = list(res["parameters"])
    c = np.array(res["correlation"], dtype=float)
    m = re.search(r"correlations about (\S+) and (\S+)\)", text)
    rho1 = c[names.index("rear.roll_steer"), names.index("front.lateral_force_steer_deg_per_kn")]
    rho2 = c[names.index("rear.roll_steer"), names.index("tire.scaling.LKY")]
    assert_quoted(m.group(1), rho1)
    assert_quoted(m.group(2), rho2)
    for h in res["holdout"]:
        assert h["metrics"]["yaw_rate_gain"]["sign_agrees"] is False, h["name"]
        assert h["metrics"]["yaw_ay_delay_s"]["sign_agrees"] is False, h["name"]
        assert h["metrics"]["roll_gain"]["sign_agrees"] is True, h["name"]
    assert res["posterior_sd"]["tire.scaling.LMUY"] == pytest.approx(
        res["priors"]["tire.scaling.LMUY"][1], rel=0.02)
    g = float(rm.handling_metrics(v).extra["ay_amplitude_m_s2"]) / 9.80665
    assert_quoted(re.search(r"six targets at (\S+) g", text).group(1), g)


# -- docs/nonlinear.md ------------------------------------------------------------------------
def test_nonlinear_doc_fidelity_table():
    rows = table(ROOT / "docs" / "nonlinear.md", "metric | linear | quasi-linear | nonlinear")
    v = rm.load_vehicle(REFERENCE_CAR)
    got = {m: rm.handling_metrics(v, model=m).as_array()
           for m in ("linear", "quasi-linear", "nonlinear")}
    for i, row in enumerate(rows):
        lin, ql, nl = (got[m][i] for m in ("linear", "quasi-linear", "nonlinear"))
        assert_quoted(row[1], lin, row[0])
        assert_quoted(row[2], ql, row[0])
        assert_quoted(row[3], nl, row[0])
        assert_quoted(row[4], 100 * (lin / nl - 1), row[0])
        assert_quoted(row[5], 100 * (ql / nl - 1), row[0])
    means = {r[0]: r[1:] for r in table(ROOT / "docs" / "nonlinear.md", "| all six")}
    five = [0, 1, 2, 4, 5]
    for m in ("linear", "quasi-linear"):
        d = np.abs(got[m] / got["nonlinear"] - 1)
        assert_quoted(means[m][0], 100 * d.mean(), m)
        assert_quoted(means[m][1], 100 * d[five].mean(), m)


def test_nonlinear_doc_step_table_metrics():
    """The six metrics per internal step (the DOP853 reference columns come from the 5-minute
    benchmark, not rerun here)."""
    rows = table(ROOT / "docs" / "nonlinear.md", "step_s [s] | f1")
    v = rm.load_vehicle(REFERENCE_CAR)
    for row in rows:
        if row[0] == "DOP853":
            continue
        step = float(row[0].split()[0])
        got = rm.sine_sweep(v, step_s=step).metrics.as_array()
        for q, x in zip(row[1:7], got, strict=True):
            assert_quoted(q, x, f"step {step}")


# -- docs/optimization.md ---------------------------------------------------------------------
@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    _cli("run", "--quiet", "--out", out)
    return json.loads((out / "selected.json").read_text()), out


def test_optimization_doc_result_is_what_run_gives(default_run):
    sel, _ = default_run
    text = _text(ROOT / "docs" / "optimization.md")
    var = r"(\S+|\d+ \d+) N(?:/mm|·m/rad) \((\S+) %(, at its bound)?\)"
    m = re.search(rf"Compromise: front spring {var}, rear spring {var},\s+front\s+bar {var}, "
                  rf"rear bar {var}", text)
    assert m, "optimization.md states the compromise"
    vals = m.groups()
    for j, key in enumerate(rm.DESIGN_KEYS):
        assert_quoted(vals[3 * j], sel["design"][key], key)
        assert_quoted(vals[3 * j + 1], sel["percent_change"][key], key)
        assert bool(vals[3 * j + 2]) == (key in sel["at_bounds"]), key
    rows = {r[0]: r[1:] for r in table(ROOT / "docs" / "optimization.md", "change vs baseline")}
    for k, q in zip(rm.METRIC_KEYS, rows["rollmatch, quasi-linear"], strict=True):
        assert_quoted(q, sel["percent_change"][k], k)


def test_optimization_doc_nonlinear_row_is_what_run_gives(default_run):
    import pandas as pd

    sel, out = default_run
    t = pd.read_csv(out / "tables.csv")
    rows = {r[0]: r[1:] for r in table(ROOT / "docs" / "optimization.md", "change vs baseline")}
    for source, label in (("rollmatch nonlinear", "rollmatch, nonlinear re-simulation"),
                          ("rollmatch nonlinear-stepped", "rollmatch, nonlinear stepped sine")):
        row = t[(t.table == 4) & (t.source == source) & (t.design == "compromise")]
        for k, q in zip(rm.METRIC_KEYS, rows[label], strict=True):
            assert_quoted(q, float(row[f"{k}_change_pct"].iloc[0]), k)
            gap = abs(float(row[f"{k}_change_pct"].iloc[0]) - sel["percent_change"][k])
            assert gap < 0.75, (label, k)  # "agree with the objective model within 0.7 points"
    text = _text(ROOT / "docs" / "optimization.md")
    assert not sel["active_constraints"] and not sel["at_bounds"]  # "no constraint is active"
    alt = sel["sensitivity"]["methods"]
    m = re.search(r"front bar\s+(\S+) kN·m/rad, knee (\S+) kN·m/rad", text)
    assert_quoted(m.group(1), alt["topsis"]["front_bar_nm_per_rad"] / 1e3)
    assert_quoted(m.group(2), alt["knee"]["front_bar_nm_per_rad"] / 1e3)
    assert alt["topsis"] == alt["knee"]  # "pick the same other design"
    base = rm.load_vehicle("paper-sedan")
    m0 = rm.handling_metrics(base).to_dict()
    m = re.search(r"f4 up by (\d+) % for a\s+roll gain up by (\d+) %", text)
    assert_quoted(m.group(1), 100 * (alt["topsis"]["yaw_resonance_hz"] / m0["yaw_resonance_hz"] - 1))
    assert_quoted(m.group(2), 100 * (alt["topsis"]["roll_gain"] / m0["roll_gain"] - 1))
    p1 = sel["paper_designs"]["solution 1 (compromise)"]
    m = re.search(r"Solution 1 satisfies the default constraints and is dominated by (\d+)", text)
    assert p1["feasible"] and int(m.group(1)) == p1["dominated_by"]


def test_nonlinear_doc_estimator_row():
    """The default estimator's errors at 1° against the linear analytic FRF (0.3–2 Hz)."""
    from rollmatch.manoeuvres.spectral import estimate_frf

    row = next(r for r in table(ROOT / "docs" / "nonlinear.md", "estimator | r gain")
               if "(default)" in r[0])
    v = rm.load_vehicle(REFERENCE_CAR)
    sim = rm.simulate(v, rm.SineSweep(amplitude_deg=1.0, tail_s=4.0), step_s=0.02)
    keys = ("yaw_rate", "roll", "sideslip", "lateral_acceleration")
    est = estimate_frf(sim.time, sim.steer, {k: getattr(sim, k) for k in keys}, f_max=10.0)
    f = est.frequency_hz
    sel = (f >= 0.3) & (f <= 2.0)
    h = rm.frequency_response(v, f[sel], model="linear")
    for cell, k in zip(row[1:5], keys, strict=True):
        gain, phase = cell.split(" / ")
        ratio = getattr(est, k)[sel] / getattr(h, k)
        assert_quoted(gain, 100 * np.max(np.abs(np.abs(ratio) - 1)), k)
        assert_quoted(phase.rstrip("°"), np.max(np.abs(np.rad2deg(np.angle(ratio)))), k)
    assert_quoted(row[5].split()[0], int(sel.sum()))


def test_vehicle_file_doc_is_the_schema():
    from rollmatch.inputs.vehicle import schema_markdown
    from rollmatch.studies.study import study_schema_markdown

    text = (ROOT / "docs" / "vehicle-file.md").read_text(encoding="utf-8")
    blocks = re.findall(r"<!-- generated: ([\w ]+) -->\n(.*?)<!-- end generated -->", text, re.S)
    got = dict(blocks)
    assert got["vehicle schema"] == schema_markdown()
    assert got["study schema"] == study_schema_markdown()


def test_vehicle_file_doc_example_error_is_what_the_cli_prints(tmp_path):
    text = (ROOT / "docs" / "vehicle-file.md").read_text(encoding="utf-8")
    shown = re.search(r"^error: car\.toml: .*$", text, re.M).group(0)
    import shutil

    preset = resources.files("rollmatch.presets")
    shutil.copy(preset / "pacejka2006_205_60R15.tir", tmp_path)
    car = (preset / "paper-sedan.toml").read_text(encoding="utf-8")
    car = re.sub(r"spring_motion_ratio = [\d.]+ ", "spring_motion_ratio = 1e-300 ", car, count=1)
    (tmp_path / "car.toml").write_text(car, encoding="utf-8")
    proc = subprocess.run([sys.executable, "-m", "rollmatch.cli", "metrics", "car.toml"],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip() == shown


def test_tires_doc_command_runs(tmp_path):
    block = next(b for b in code_blocks(ROOT / "docs" / "tires.md", "") if "rollmatch tire" in b)
    args = block.split()
    args = [str(ROOT / a) if a.startswith("src/") else a for a in args[1:]]
    _cli(*args, cwd=tmp_path)
    for name in ("tire_curves.csv", "tire_load.csv", "tire_fy.png", "tire_mz.png",
                 "tire_load.png", "tire.json"):
        assert (tmp_path / "tyre-out" / name).is_file(), name


def test_nonlinear_doc_f4_table():
    rows = table(ROOT / "docs" / "nonlinear.md", "design | f4 quasi-linear")
    v = rm.load_vehicle(REFERENCE_CAR)
    b = v.design()
    X = np.stack([b, 1.2 * b, 0.8 * b])
    ql = rm.handling_metrics(v, designs=X)
    sw = rm.handling_metrics(v, designs=X, model="nonlinear")
    st = rm.handling_metrics(v, designs=X, model="nonlinear", method="stepped")
    for i, row in enumerate(rows):
        assert_quoted(row[1], ql.yaw_resonance_hz[i], row[0])
        assert_quoted(row[2], sw.yaw_resonance_hz[i], row[0])
        lo, hi = row[3].split("–")
        assert_quoted(lo, sw.extra["yaw_resonance_low_hz"][i], row[0])
        assert_quoted(hi, sw.extra["yaw_resonance_high_hz"][i], row[0])
        assert (row[4] == "yes") == bool(sw.extra["yaw_resonance_resolved"][i])
        assert_quoted(row[5], st.yaw_resonance_hz[i], row[0])
        assert_quoted(row[6], st.extra["yaw_peak_ratio"][i], row[0])


def test_optimization_doc_vehicle_consequences(default_run):
    from rollmatch.physics.suspension import roll_stiffness
    from rollmatch.studies.calibration import vehicle_checks

    sel, _ = default_run
    text = _text(ROOT / "docs" / "optimization.md")
    v = rm.load_vehicle("paper-sedan")
    c = v.with_designs([sel["design"][k] for k in rm.DESIGN_KEYS])
    m = re.search(r"ratio falls from (\S+)\s+to (\S+) \(flat ride\) and the front takes (\d+) % of "
                  r"the roll stiffness \((\d+) % before\)", text)
    for q, veh in ((m.group(1), v), (m.group(2), c)):
        ch = vehicle_checks(veh)
        assert_quoted(q, ch["ride_frequency_rear_hz"] / ch["ride_frequency_front_hz"])
    assert_quoted(m.group(3), 100 * float(roll_stiffness(c).front_share))
    assert_quoted(m.group(4), 100 * float(roll_stiffness(v).front_share))


def test_optimization_doc_paper_study(tmp_path):
    """The unconstrained paper study's compromise is one of the two answers the doc quotes
    (which one depends on the kernels' last-bit rounding: the doc says so), every number and
    bound of it, and the rear ride frequency of both."""
    _cli("optimize", "--quiet", "--study", "paper", "--out", tmp_path)
    sel = json.loads((tmp_path / "selected.json").read_text())
    run = json.loads((tmp_path / "run.json").read_text())
    assert run["study"] == "paper" and run["settings"]["constraints"] == ["stable"]
    text = _text(ROOT / "docs" / "optimization.md")
    answers = re.findall(r"front\s+spring (\S+) N/mm\s+\((\S+) %\), rear spring (\S+) N/mm "
                         r"\(\S+ %, at its bound\), front bar\s+(\d+ \d+) N·m/rad \((\S+) %"
                         r"(,\s+at its bound)?\), rear bar (\d+) N·m/rad \((\S+) %"
                         r"(, at its bound)?\), f2 (\S+) % for f4 (\S+) %", text)
    assert len(answers) == 2, "optimization.md states the paper study's two answers"
    d, pc = sel["design"], sel["percent_change"]
    values = (d["front_spring_n_per_mm"], pc["front_spring_n_per_mm"], d["rear_spring_n_per_mm"],
              d["front_bar_nm_per_rad"], pc["front_bar_nm_per_rad"], None,
              d["rear_bar_nm_per_rad"], pc["rear_bar_nm_per_rad"], None, pc["roll_gain"],
              pc["yaw_resonance_hz"])

    def matches(answer):
        for quoted, value in zip(answer, values, strict=True):
            if value is not None:
                q, dec = _num(quoted)
                if abs(value - q) > 0.5 * 10.0**-dec * (1 + 1e-9) + 1e-12:
                    return False
        flags = (("front_bar_nm_per_rad", answer[5]), ("rear_bar_nm_per_rad", answer[8]))
        bounds = {"rear_spring_n_per_mm"} | {k for k, flag in flags if flag}
        return set(sel["at_bounds"]) == bounds

    assert sum(matches(a) for a in answers) == 1, (d, pc, sel["at_bounds"])
    from rollmatch.studies.calibration import vehicle_checks

    car = rm.load_vehicle("paper-sedan").with_designs([d[k] for k in rm.DESIGN_KEYS])
    m = re.search(r"the rear ride frequency is (\S+) Hz", text)
    assert_quoted(m.group(1), vehicle_checks(car)["ride_frequency_rear_hz"])


# -- docs/quasi-linear.md ---------------------------------------------------------------------
def test_quasi_linear_doc_tables_are_what_the_benchmark_writes(tmp_path):
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        import bench_fidelity
    finally:
        sys.path.remove(str(ROOT / "benchmarks"))
    out = tmp_path / "tables.md"
    bench_fidelity.main(["--markdown", str(out)])
    text = (ROOT / "docs" / "quasi-linear.md").read_text(encoding="utf-8")
    block = re.search(r"<!-- generated: bench_fidelity -->\n(.*?)<!-- end generated -->", text,
                      re.S)
    assert block and block.group(1) == out.read_text(encoding="utf-8")


def test_kinematics_doc_table_is_what_the_library_gives(tmp_path):
    text = (ROOT / "docs" / "kinematics.md").read_text(encoding="utf-8")
    block = re.search(r"<!-- generated: kinematics summary -->\n(.*?)<!-- end generated -->",
                      text, re.S).group(1)
    kin = rm.suspension_kinematics(rm.load_vehicle("paper-sedan-hardpoints"))
    assert block == kin.summary_markdown()
    # the command of the page writes what it lists
    cmd = next(b for b in code_blocks(ROOT / "docs" / "kinematics.md", "")
               if "rollmatch kinematics" in b).split()
    proc = subprocess.run([sys.executable, "-m", "rollmatch.cli", *cmd[1:]], capture_output=True,
                          text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    listed = set(re.findall(r"^\| `([\w.]+)`", text, re.M)) | {
        "kinematics_toe.png", "kinematics_camber.png"}
    written = {p.name for p in (tmp_path / "kin").iterdir()}
    assert listed <= written and written <= listed | {"kinematics_roll_center.png"}
    summary = json.loads((tmp_path / "kin" / "kinematics.json").read_text())["axles"]
    assert summary["front"]["roll_steer"] == kin.summary["front"]["roll_steer"]


def test_the_calibration_does_not_move_with_the_models_rounding(calibration, tmp_path):
    """The same fit through the compiled describing-function harmonic (rounding-level
    differences in every metric) writes the same tables: the fit is converged, not a product
    of the Jacobian's noise."""
    pytest.importorskip("numba")
    res, out = calibration
    block = code_blocks(ROOT / "docs" / "calibration.md", "")[0]
    args = [str(ROOT / a) if a.startswith("docs/") else a
            for a in block.replace("\\\n", " ").split()[1:]]
    code = ("import sys; from rollmatch._kernels.policy import NUMBA_MIN; "
            "NUMBA_MIN['tires.harmonic'] = 0; "
            "from rollmatch.cli import main; sys.exit(main(sys.argv[1:]))")
    proc = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                          cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "calibration-tables.md").read_text(encoding="utf-8") == (
        out / "calibration-tables.md").read_text(encoding="utf-8")


def test_quasi_linear_doc_f4_claim_is_its_table():
    raw = (ROOT / "docs" / "quasi-linear.md").read_text(encoding="utf-8")
    text = _text(ROOT / "docs" / "quasi-linear.md")
    block = re.search(r"<!-- generated: bench_fidelity -->\n(.*?)<!-- end generated -->", raw,
                      re.S).group(1)
    rows = [r for r in block.splitlines() if re.match(r"\| (baseline|x|sobol)", r)]
    f4 = [_num(r.split("|")[5])[0] for r in rows]
    line = next(r for r in block.splitlines() if "frozen at 0.5 Hz" in r)
    frozen = _num(next(c for c in line.split("|") if c.strip().endswith("%")))[0]
    m = re.search(r"f4 is (\S+)–(\S+) % low for every design \(within the\s+issue's 2 % goal\), "
                  r"against up to (\S+) % low", text)
    assert_quoted(m.group(1), -max(f4))
    assert_quoted(m.group(2), -min(f4))
    assert max(abs(x) for x in f4) < 2.0
    assert_quoted(m.group(3), frozen)


# -- docs/performance.md ---------------------------------------------------------------------
def test_performance_doc_names_every_kernel_and_its_threshold():
    """The kernel table lists every compiled module of the package, and the batch sizes it
    quotes for them are those of the one policy table."""
    from rollmatch._kernels.loader import NOT_KERNELS
    from rollmatch._kernels.policy import NUMBA_MIN

    rows = table(ROOT / "docs" / "performance.md", "kernel | what it computes")
    named = {re.match(r"`(\w+)\.", r[0]).group(1) for r in rows}
    modules = {p.stem for p in (ROOT / "src" / "rollmatch" / "_kernels").glob("*.py")}
    assert named == modules - set(NOT_KERNELS) - {"vmath", "constants"}
    used = {re.match(r"`(\w+)\.", r[0]).group(1): r[2] for r in rows}
    for key, value in NUMBA_MIN.items():
        assert f"≥ {value}" in used[key.split(".")[0]], (key, used[key.split(".")[0]], value)
