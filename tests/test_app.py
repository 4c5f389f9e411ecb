"""The decision page's pure functions and callbacks (no browser; see test_app_browser.py)."""

from __future__ import annotations

import inspect
import json
import math

import numpy as np
import pandas as pd
import pytest

import rollmatch as rm
from rollmatch.app import core
from rollmatch.core.results import DESIGN_KEYS, METRIC_KEYS

pytest.importorskip("dash")

BASE = np.array([43.0, 32.0, 29400.0, 12800.0])


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    from rollmatch.cli import main

    with pytest.raises(SystemExit) as e:
        main(["optimize", "--pop", "16", "--gen", "4", "--out", str(out)])
    assert e.value.code in (0, None)
    return out


@pytest.fixture(scope="module")
def data(study_dir):
    return core.load_study_dir(study_dir)


def test_load_study_dir_reads_the_front_and_the_compromise(data, study_dir):
    front = pd.read_csv(study_dir / "pareto.csv")
    sel = json.loads((study_dir / "selected.json").read_text())
    assert len(data.pareto) == len(front)
    assert np.allclose(data.compromise, [sel["design"][k] for k in DESIGN_KEYS])
    assert np.allclose(data.baseline, BASE)
    assert set(data.marked) == {"baseline", "compromise", "paper solution 1", "paper x1.2",
                                "paper x0.8"}
    # the paper's x1.2 design is the baseline times 1.2 (paper-notes item 2)
    assert np.allclose(data.marked["paper x1.2"], 1.2 * BASE)


@pytest.mark.parametrize("break_it, where", [
    (lambda d: (d / "pareto.csv").unlink(), "pareto.csv"),
    (lambda d: (d / "run.json").write_text("{not json"), "unreadable"),
])
def test_load_study_dir_errors_name_what_to_fix(study_dir, tmp_path, break_it, where):
    import shutil

    d = tmp_path / "s"
    shutil.copytree(study_dir, d)
    break_it(d)
    with pytest.raises(rm.InputError, match=where):
        core.load_study_dir(d)
    with pytest.raises(rm.InputError, match="not a folder"):
        core.load_study_dir(tmp_path / "nowhere")


@pytest.mark.parametrize("values, key, text", [
    (["abc", 32, 29400, 12800], "front_spring_n_per_mm", "not a number"),
    ([43, "", 29400, 12800], "rear_spring_n_per_mm", "enter a number"),
    ([43, 32, -5, 12800], "front_bar_nm_per_rad", "positive"),
    ([43, 32, 29400, "nan"], "rear_bar_nm_per_rad", "finite"),
    ([43, 32, 29400, "1e400"], "rear_bar_nm_per_rad", "1e400 N·m/rad: must be a finite number"),
    ([43, 32, 29400, 1e6], "rear_bar_nm_per_rad", "allowed 6400 to 25600"),
])
def test_parse_design_names_the_bad_field(values, key, text):
    x, err = core.parse_design(values, BASE * 0.5, BASE * 2)
    assert x is None and list(err) == [key] and text in err[key]


def test_parse_design_accepts_text_numbers():
    x, err = core.parse_design(["43", " 32.0 ", 29400, "1.28e4"], BASE * 0.5, BASE * 2)
    assert err == {} and np.allclose(x, BASE)


def test_evaluate_design_baseline_has_no_change_and_closed_form_checks(data):
    ev = core.evaluate_design(data, BASE)
    assert all(abs(v) < 1e-12 for v in ev["change_pct"].values())
    veh = data.vehicle
    checks = {c["key"]: c for c in ev["checks"]}
    # ride frequency of a corner, closed form: wheel rate k·MR² in series with the tyre
    f = veh.front
    kw = f.spring_rate * f.spring_motion_ratio**2
    k = kw * f.tire_vertical_stiffness / (kw + f.tire_vertical_stiffness)
    m_corner = veh.sprung_mass * veh.cg_to_rear_axle / veh.wheelbase / 2
    assert checks["ride_frequency_front_hz"]["value"] == pytest.approx(
        math.sqrt(k / m_corner) / (2 * math.pi), rel=1e-9)
    share = ev["roll_stiffness"]["front_nm_per_rad"] / ev["roll_stiffness"]["total_nm_per_rad"]
    assert checks["front_roll_share"]["value"] == pytest.approx(share)
    assert checks["front_roll_share"]["ok"] == (0.5 <= share <= 0.75)


def test_evaluate_design_change_follows_the_metrics(data):
    x = BASE * [1.3, 1, 1, 1]
    ev = core.evaluate_design(data, x)
    m = rm.handling_metrics(data.vehicle, np.stack([x, BASE]), **data.options()).as_array()
    for i, k in enumerate(METRIC_KEYS):
        assert ev["change_pct"][k] == pytest.approx(100 * (m[0, i] - m[1, i]) / abs(m[1, i]))
    assert ev["change_pct"]["roll_gain"] < 0  # a stiffer front spring rolls less


def test_delay_of_a_pure_lag_and_of_a_sign_change():
    f = np.linspace(0.1, 2, 20)
    tau = 0.137
    lag = np.exp(-2j * np.pi * f * tau)

    class H:
        yaw_rate = lag
        roll = -lag  # a sign change is not a delay
        sideslip = 2 * lag
        lateral_acceleration = lag

    c = core._curves(H, f)
    for k in ("yaw_rate", "roll", "sideslip"):
        assert np.allclose(c[k]["delay_s"], tau)
    assert np.allclose(c["sideslip"]["gain"], 2)
    assert np.allclose(c["lateral_acceleration"]["gain"], np.pi / 180)  # per degree


def test_brush_ranges_and_filter():
    dims = ["a", "b"]
    r = core.update_ranges({}, [{"dimensions[1].constraintrange": [[2, 1]]}, [0]], dims)
    assert r == {"b": [[1.0, 2.0]]}
    r = core.update_ranges(r, [{"dimensions[0].constraintrange": [0, 5]}, [0]], dims)
    assert r == {"a": [[0.0, 5.0]], "b": [[1.0, 2.0]]}
    frame = pd.DataFrame({"a": [1, 6, 3, 4], "b": [1.5, 1.5, 3.0, 1.0]})
    assert list(core.filter_designs(frame, r).index) == [0, 3]
    # two ranges on one axis: a row in either passes
    r2 = core.update_ranges(r, [{"dimensions[1].constraintrange": [[[0, 1.2], [2.5, 4]]]}, [0]],
                            dims)
    assert list(core.filter_designs(frame, r2).index) == [2, 3]
    cleared = core.update_ranges(r, [{"dimensions[1].constraintrange": None}, [0]], dims)
    assert cleared == {"a": [[0.0, 5.0]]}
    assert core.update_ranges(r, None, dims) == r


def test_exported_toml_loads_and_gives_the_same_metrics(data, tmp_path):
    x = np.array([55.0, 30.0, 25000.0, 14000.0])
    text = core.design_toml(data, x)
    p = tmp_path / "design.toml"
    p.write_text(text)
    veh = rm.load_vehicle(str(p))  # its bare tyre name resolves to the packaged tyre
    assert np.allclose(veh.design(), x)
    a = rm.handling_metrics(veh, **data.options()).as_array()
    b = rm.handling_metrics(data.vehicle, x[None], **data.options()).as_array()
    assert np.allclose(a, b, rtol=1e-10)
    doc = json.loads(core.design_json(data, x))
    assert doc["design"] == dict(zip(DESIGN_KEYS, x.tolist(), strict=True))
    assert doc["metrics"]["roll_gain"] == pytest.approx(float(b[0, 1]))


def test_core_documents_every_parameter_with_units():
    from test_api import NUMERIC, parse_parameters

    for name in core.__all__:
        obj = getattr(core, name)
        if not inspect.isfunction(obj):
            continue
        params = parse_parameters(obj.__doc__)
        for p in inspect.signature(obj).parameters:
            assert p in params, f"{name}: {p} undocumented"
            typ, desc = params[p]
            if NUMERIC.search(typ):
                assert "[" in desc, f"{name}: {p} has no [unit]"


# -- callbacks ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def callbacks(data):
    from rollmatch.app.page import create_app

    return create_app(data).rollmatch_callbacks


def _texts(component):
    """{id: text} of a Dash component tree."""
    out = {}

    def walk(c):
        if isinstance(c, list | tuple):
            for x in c:
                walk(x)
            return
        cid = getattr(c, "id", None)
        ch = getattr(c, "children", None)
        if cid is not None and isinstance(ch, str):
            out[cid] = ch
        if ch is not None and not isinstance(ch, str):
            walk(ch)

    walk(component)
    return out


def test_design_callback_updates_metrics_and_reports_bad_fields(callbacks):
    from dash import no_update

    base = _texts(callbacks["on_design"]("43", "32", "29400", "12800")[2])
    stiffer = _texts(callbacks["on_design"]("60", "32", "29400", "12800")[2])
    assert float(stiffer["metric-roll_gain"]) < float(base["metric-roll_gain"])
    assert {f"metric-{k}" for k in METRIC_KEYS} <= set(base)
    out = callbacks["on_design"]("-1", "32", "abc", "12800")
    assert out[0] is no_update and out[1] is no_update and out[2] is no_update
    assert "positive" in out[6] and "not a number" in out[8] and out[7] == ""
    fig = callbacks["on_design"]("60", "32", "29400", "12800")[5]
    assert {t["name"] for t in fig["data"]} == {"design", "baseline", "compromise"}


def test_frf_callback_draws_design_baseline_and_compromise(callbacks, data):
    fig = callbacks["on_frf"](None, list(BASE * [1.2, 1, 1, 1]))
    names = {t["name"] for t in fig["data"]}
    assert {"design", "baseline", "compromise"} <= names
    assert len(fig["data"]) == 8 * 3  # 4 outputs x (gain, delay) x 3 designs


def test_brush_callback_filters_the_table(callbacks, data):
    ranges = callbacks["on_brush"]([{"dimensions[5].constraintrange": [[0.0, 1e9]]}, [0]], {})
    rows, msg = callbacks["on_ranges"](ranges)
    assert len(rows) == len(data.pareto) + len(data.marked)
    lo = float(np.median(data.pareto["roll_gain"]))
    rows, msg = callbacks["on_ranges"]({"roll_gain": [[lo, 1e9]]})
    assert all(r["roll_gain"] >= lo for r in rows)
    assert f"{int((data.pareto['roll_gain'] >= lo).sum())} of {len(data.pareto)}" in msg


def test_missing_dash_says_how_to_install(monkeypatch):
    import sys

    from rollmatch.app import require_dash

    monkeypatch.setitem(sys.modules, "dash", None)
    with pytest.raises(rm.InputError, match=r"pip install"):
        require_dash()


def test_cli_app_bad_study_dir_is_one_error_line(tmp_path, capsys):
    from rollmatch.cli import main

    with pytest.raises(SystemExit) as e:
        main(["app", "--study-dir", str(tmp_path / "none"), "--no-browser"])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --study-dir")


def test_cli_app_runs_a_quick_study_and_serves_on_localhost():
    import subprocess
    import sys
    import time
    import urllib.request

    from browser import free_port

    port = free_port()
    proc = subprocess.Popen([sys.executable, "-c", "from rollmatch.cli import main; main()", "app",
                             "--no-browser", "--port", str(port)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        lines = []
        t0 = time.time()
        while time.time() - t0 < 120:
            line = proc.stdout.readline()
            lines.append(line)
            if f"http://127.0.0.1:{port}/" in line or proc.poll() is not None:
                break
        assert any("quick study" in ln for ln in lines), lines
        assert any(f"rollmatch app: http://127.0.0.1:{port}/" in ln for ln in lines), lines
        for _ in range(50):
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=5) as r:
                    html = r.read()
                break
            except OSError:
                time.sleep(0.2)
        assert b"rollmatch" in html
    finally:
        proc.terminate()
        proc.wait(10)
        proc.stdout.close()


def test_a_late_poll_does_not_overwrite_the_verified_result(callbacks):
    """Two polls in flight when the verification finishes: the second changes nothing."""
    import time

    from dash import no_update

    job, enabled = callbacks["on_verify"](1, list(BASE))
    assert enabled is False  # the poll interval starts
    t0 = time.time()
    while True:
        text, result, disabled, _ = callbacks["on_poll"](1, job)
        if result is not no_update or time.time() - t0 > 120:
            break
        time.sleep(0.2)
    assert text.startswith("verified") and disabled is True
    assert result["stepped"]["yaw_rate_gain"] > 0
    late = callbacks["on_poll"](2, job)
    assert late[0] is no_update and late[1] is no_update and late[2] is True


def test_an_unresolved_verified_f4_shows_its_band():
    from rollmatch.app.page import verified

    m = {"yaw_resonance_hz": 0.6244, "yaw_resonance_low_hz": 0.4846,
         "yaw_resonance_high_hz": 0.7553, "yaw_resonance_resolved": False, "roll_gain": 0.0855}
    assert verified(m, "yaw_resonance_hz") == "0.6244 (not resolved: 0.485–0.755 Hz)"
    assert verified({**m, "yaw_resonance_resolved": True}, "yaw_resonance_hz") == "0.6244"
    assert verified(m, "roll_gain") == "0.0855"
    assert verified({"yaw_resonance_hz": None, "yaw_resonance_resolved": False},
                    "yaw_resonance_hz") == "—"


def test_the_grid_shows_bars_without_exponents_and_counts_the_marked_rows(callbacks, data):
    from rollmatch.app.page import _layout

    def find(c, cid):
        if getattr(c, "id", None) == cid:
            return c
        kids = getattr(c, "children", None)
        for k in kids if isinstance(kids, list | tuple) else [kids] if kids is not None else []:
            hit = find(k, cid)
            if hit is not None:
                return hit
        return None

    grid = find(_layout(data), "design-table")
    fmts = {c["valueFormatter"]["function"] for c in grid.columnDefs if "valueFormatter" in c}
    assert fmts == {"d3.format('.4~r')(params.value)"}  # 58800, not 5.88e+4
    rows, msg = callbacks["on_ranges"]({})
    n_marked = len(rows) - len(data.pareto)
    assert f"{len(data.pareto)} of {len(data.pareto)} front designs" in msg
    assert f"and {n_marked} marked design" in msg


def test_marked_designs_labels_take_turns_around_their_markers(data):
    from rollmatch.app.page import scatter_figure

    fig = scatter_figure(data, data.pareto, "yaw_resonance_hz", "yaw_rate_gain")
    marked = [t for t in fig["data"] if t.get("mode") == "markers+text"]
    assert len(marked) >= 2
    pos = [t["textposition"] for t in marked]
    assert all(a != b for a, b in zip(pos, pos[1:], strict=False))  # neighbours apart


@pytest.mark.parametrize("host, warned", [("127.0.0.1", False), ("localhost", False),
                                          ("0.0.0.0", True), ("192.168.1.20", True)])
def test_serving_beyond_localhost_says_there_is_no_authentication(monkeypatch, data, host,
                                                                  warned):
    import rollmatch.app as app_pkg
    from rollmatch.app import page

    class NoServer:
        def run(self, **kw):
            self.kw = kw

    monkeypatch.setattr(page, "create_app", lambda d: NoServer())
    said = []
    app_pkg.serve(data, host=host, port=8123, open_browser=False, echo=said.append)
    lines = [s for s in said if s.startswith("warning:")]
    assert bool(lines) == warned
    if warned:
        assert "no authentication" in lines[0] and host in lines[0] and "8123" in lines[0]


def test_serving_loads_every_kernel_a_session_calls_first(monkeypatch, data):
    """serve() warms the kernels (the baseline's update, FRF and verification) before the
    server runs, and says how long it took: a fresh server's first verification would load
    them with every session's update waiting (docs/app.md)."""
    import rollmatch.app as app_pkg
    from rollmatch.app import core, page

    order = []

    class NoServer:
        def run(self, **kw):
            order.append("run")

    monkeypatch.setattr(page, "create_app", lambda d: NoServer())
    for name in ("evaluate_design", "frf_curves", "verify_design"):
        monkeypatch.setattr(core, name, lambda *a, _n=name, **k: order.append(_n))
    said = []
    app_pkg.serve(data, port=8124, open_browser=False, echo=said.append)
    assert order == ["evaluate_design", "frf_curves", "verify_design", "run"]
    assert any(s.startswith("kernels ready in ") for s in said)
