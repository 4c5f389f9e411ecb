"""The study's outputs for a design review: default engineering constraints, the paper's
formulation, the verified designs, the sensitivity of the pick, the paper's designs against the
front, and report.html in a real headless Chromium (where one is installed)."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

import rollmatch as rm
from rollmatch.studies.study import load_study

GOOD_HEADERS = {"quantity", "baseline", "compromise", "variable", "metric", "pick",
                "paper design", "feasible here", "front designs dominating it", "source",
                "design", "change [%]", "on a bound of the search?", "weak because", "case"}


@pytest.fixture(scope="module")
def outputs(tmp_path_factory):
    from rollmatch.cli import main

    out = {}
    for command in ("run", "optimize"):
        d = tmp_path_factory.mktemp(command)
        with pytest.raises(SystemExit) as e:
            main([command, "--quiet", "--pop", "24", "--gen", "6", "--out", str(d)])
        assert e.value.code in (0, None)
        out[command] = d
    return out


def ride_frequency(spring, mr, tire, corner_mass):
    """Closed form written here: wheel rate k·MR² in series with the tyre."""
    kw = spring * mr**2
    k = kw * tire / (kw + tire)
    return math.sqrt(k / corner_mass) / (2 * math.pi)


def test_the_default_compromise_satisfies_the_default_constraints(outputs):
    sel = json.loads((outputs["run"] / "selected.json").read_text())
    run = json.loads((outputs["run"] / "run.json").read_text())
    assert run["study"] == "default"
    c = run["settings"]["constraint_values"]
    v = rm.load_vehicle("paper-sedan")
    x = [sel["design"][k] for k in rm.DESIGN_KEYS]
    ms_f = v.sprung_mass * v.cg_to_rear_axle / v.wheelbase / 2
    ms_r = v.sprung_mass * v.cg_to_front_axle / v.wheelbase / 2
    ff = ride_frequency(x[0] * 1e3, v.front.spring_motion_ratio, v.front.tire_vertical_stiffness, ms_f)
    fr = ride_frequency(x[1] * 1e3, v.rear.spring_motion_ratio, v.rear.tire_vertical_stiffness, ms_r)
    tol = 1e-6
    assert c["ride_frequency_front_hz"][0] - tol <= ff <= c["ride_frequency_front_hz"][1]
    assert c["ride_frequency_rear_hz"][0] - tol <= fr <= c["ride_frequency_rear_hz"][1]
    assert c["ride_frequency_ratio"][0] - tol <= fr / ff <= c["ride_frequency_ratio"][1] + tol
    m = rm.handling_metrics(v, designs=np.array([x]), model="linear").extra
    assert float(m["understeer_gradient_deg_per_g"][0]) >= c["understeer_gradient_min_deg_per_g"] - tol
    assert float(m["roll_gradient_deg_per_g"][0]) <= c["roll_gradient_max_deg_per_g"] + tol


def test_packaged_studies():
    d = load_study("default")
    assert d["study"] == "default" and d["constraints"].ride_frequency_ratio == (1.0, 1.3)
    p = load_study("paper")
    assert p == {"study": "paper"}  # the paper's formulation: nothing but the defaults


def test_tables_have_both_nonlinear_verifications(outputs):
    t = pd.read_csv(outputs["run"] / "tables.csv")
    sources = set(t["source"])
    assert {"rollmatch quasi-linear", "rollmatch nonlinear", "rollmatch nonlinear-stepped"} <= sources
    t3 = t[(t.table == 3) & (t.source == "rollmatch nonlinear-stepped")]
    assert np.all(t3["yaw_peak_ratio"] > 1.0)  # a peak above the steady-state gain


def test_paper_designs_dominance_is_what_the_front_says(outputs):
    """Recount, from pareto.csv, the front designs that dominate each paper design."""
    sel = json.loads((outputs["run"] / "selected.json").read_text())
    front = pd.read_csv(outputs["run"] / "pareto.csv")
    sense = np.array([1, 1, 1, -1, 1, 1.0])  # f4 is maximised
    P = front[list(rm.METRIC_KEYS)].to_numpy() * sense
    for name, d in sel["paper_designs"].items():
        f = np.array([d["metrics"][k] for k in rm.METRIC_KEYS]) * sense
        n = int(np.sum(np.all(P <= f + 1e-9, axis=1) & np.any(P < f - 1e-9, axis=1)))
        assert n == d["dominated_by"], name


def test_sensitivity_picks_are_front_designs(outputs):
    sel = json.loads((outputs["run"] / "selected.json").read_text())
    front = pd.read_csv(outputs["run"] / "pareto.csv")
    assert set(sel["sensitivity"]["methods"]) == {"minmax", "topsis", "knee"}
    assert set(sel["sensitivity"]["weights"]) == set(rm.METRIC_KEYS)
    X = front[list(rm.DESIGN_KEYS)].to_numpy()
    for kind in ("methods", "weights"):
        for d in sel["sensitivity"][kind].values():
            x = np.array([d[k] for k in rm.DESIGN_KEYS])
            assert np.min(np.max(np.abs(X / x - 1), axis=1)) < 1e-9
    assert sel["sensitivity"]["methods"]["minmax"]["front_spring_n_per_mm"] == pytest.approx(
        sel["design"]["front_spring_n_per_mm"])


@pytest.mark.parametrize("command", ["run", "optimize"])
def test_report_in_chromium(outputs, command, tmp_path):
    pytest.importorskip("playwright")
    from browser import browser, chromium_path

    if chromium_path() is None:
        pytest.skip("no Chromium on this machine")
    sel = json.loads((outputs[command] / "selected.json").read_text())
    with browser() as b:
        page = b.new_page(viewport={"width": 1300, "height": 1000})
        page.goto((outputs[command] / "report.html").as_uri())
        page.wait_for_load_state("load")
        headers = page.eval_on_selector_all("table th", "els => els.map(e => e.innerText)")
        assert headers
        for h in headers:
            h = h.replace("\n", " ").strip()
            assert "[" in h or h in GOOD_HEADERS, f"a column without a unit: {h!r}"
        images = page.eval_on_selector_all("img", "els => els.map(e => e.naturalWidth)")
        assert images and all(w > 0 for w in images)  # every figure loads
        if sel["at_bounds"]:
            flags = page.locator(".flag")
            assert flags.count() == len(sel["at_bounds"]) and flags.first.is_visible()
        if sel["at_bounds"] or sel["active_constraints"]:
            assert page.locator("text=Weak points").is_visible()
        assert page.locator("text=Its six metrics").count() == 1  # optimize's report too
        assert page.locator("text=Study").count() >= 1
        page.screenshot(path=str(tmp_path / f"report-{command}.png"), full_page=True)
        assert (tmp_path / f"report-{command}.png").stat().st_size > 10_000
