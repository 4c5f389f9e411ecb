"""The decision page end to end in a real headless Chromium (skipped where none is installed;
`.ci/run` installs one)."""

from __future__ import annotations

import time

import numpy as np
import pytest

pytest.importorskip("dash")
pytest.importorskip("playwright")

from browser import FRF_FIRST_Y, browser, chromium_path, serving, set_input, wait_changed  # noqa: E402

import rollmatch as rm  # noqa: E402
from rollmatch.app import core  # noqa: E402

pytestmark = pytest.mark.skipif(chromium_path() is None, reason="no Chromium on this machine")


@pytest.fixture(scope="module")
def url(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    from rollmatch.cli import main

    with pytest.raises(SystemExit):
        main(["optimize", "--pop", "16", "--gen", "4", "--out", str(out)])
    with serving(core.load_study_dir(out)) as u:
        yield u


@pytest.fixture(scope="module")
def chromium():
    with browser() as b:
        yield b


@pytest.fixture
def page(chromium, url):
    ctx = chromium.new_context(viewport={"width": 1400, "height": 1600}, accept_downloads=True)
    pg = ctx.new_page()
    errors = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(url)
    pg.wait_for_selector("#metric-roll_gain", timeout=30000)
    yield pg
    ctx.close()
    assert not errors, errors


def test_page_loads_with_parcoords_table_and_metrics(page):
    page.wait_for_selector("#parcoords .parcoords", timeout=20000)
    assert page.locator("#parcoords .parcoords .axis-title").count() == 10  # 4 + 6 axes
    page.wait_for_selector("#design-table .ag-row", timeout=20000)
    for key in core.METRIC_KEYS:
        float(page.inner_text(f"#metric-{key}"))  # each metric is shown as a number
    page.wait_for_function(FRF_FIRST_Y)  # the FRF figure is drawn


def test_typing_a_spring_rate_updates_metrics_and_frf(page):
    old = page.inner_text("#metric-roll_gain")
    page.wait_for_function(FRF_FIRST_Y)
    y_old = page.evaluate(FRF_FIRST_Y)
    set_input(page, "front_spring_n_per_mm", "70")
    new = wait_changed(page, "#metric-roll_gain", old)
    assert float(new) < float(old)  # a stiffer front spring: less roll
    page.wait_for_function(f"(y) => ({FRF_FIRST_Y})() !== y", arg=y_old)


def test_bad_value_shows_a_message_and_the_page_keeps_working(page):
    old = page.inner_text("#metric-roll_gain")
    set_input(page, "rear_bar_nm_per_rad", "abc")
    msg = wait_changed(page, "#error-rear_bar_nm_per_rad", "")
    assert "not a number" in msg
    assert page.inner_text("#metric-roll_gain") == old  # the last valid design stays shown
    set_input(page, "rear_bar_nm_per_rad", "-5")
    page.wait_for_function("() => document.querySelector('#error-rear_bar_nm_per_rad')"
                           ".innerText.includes('positive')")
    set_input(page, "rear_bar_nm_per_rad", "20000")
    wait_changed(page, "#metric-roll_gain", old)
    assert page.inner_text("#error-rear_bar_nm_per_rad") == ""


def test_brushing_an_axis_filters_the_table(page):
    page.wait_for_selector("#design-table .ag-row", timeout=20000)
    before = page.inner_text("#brush-summary")
    n_all = int(before.split(" of ")[1].split()[0])
    # brush f2 (axis 5) from its lowest value to its median, as a drag on the axis does
    page.evaluate("""() => {
        const g = document.querySelector('#parcoords .js-plotly-plot');
        const v = Array.from(g._fullData[0].dimensions[5].values).sort((a, b) => a - b);
        Plotly.restyle(g, {'dimensions[5].constraintrange': [[v[0], v[Math.floor(v.length / 2)]]]});
    }""")
    after = wait_changed(page, "#brush-summary", before)
    n = int(after.split(" of ")[0])
    assert 0 < n < n_all


def test_picking_a_table_row_sets_the_inputs(page):
    page.wait_for_selector("#design-table .ag-row", timeout=20000)
    cell = page.locator("#design-table .ag-center-cols-container .ag-row[row-index='1'] "
                        "[col-id='front_spring_n_per_mm']")
    shown = float(cell.inner_text())
    old = page.input_value("#input-front_spring_n_per_mm")
    cell.click()
    page.wait_for_function(
        "(o) => document.querySelector('#input-front_spring_n_per_mm').value !== o", arg=old)
    assert float(page.input_value("#input-front_spring_n_per_mm")) == pytest.approx(shown, rel=1e-3)


def test_two_tabs_do_not_share_a_design(chromium, url):
    ctx = chromium.new_context()
    a, b = ctx.new_page(), ctx.new_page()
    for p in (a, b):
        p.goto(url)
        p.wait_for_selector("#metric-roll_gain", timeout=30000)
    old = b.inner_text("#metric-roll_gain")
    set_input(a, "front_spring_n_per_mm", "80")
    wait_changed(a, "#metric-roll_gain", old)
    time.sleep(0.5)
    assert b.inner_text("#metric-roll_gain") == old
    assert b.input_value("#input-front_spring_n_per_mm") == "43"
    ctx.close()


def test_export_toml_loads_with_the_typed_design(page, tmp_path):
    old = page.inner_text("#metric-roll_gain")
    set_input(page, "front_spring_n_per_mm", "55")
    wait_changed(page, "#metric-roll_gain", old)
    with page.expect_download() as dl:
        page.click("#export-toml")
    path = tmp_path / "design.toml"
    dl.value.save_as(path)
    veh = rm.load_vehicle(str(path))
    assert np.allclose(veh.design(), [55, 32, 29400, 12800])
    shown = float(page.inner_text("#metric-roll_gain"))
    assert float(rm.handling_metrics(veh).roll_gain) == pytest.approx(shown, rel=1e-3)


def test_verify_runs_the_nonlinear_model_and_overlays_it(page):
    # the FRF plot is drawn by a callback after the page loads: wait for it (a busy machine)
    page.wait_for_function("() => { const g = document.querySelector('#frf-plot .js-plotly-plot');"
                           " return g && g.data && g.data.length > 0; }", timeout=60000)
    n_traces = page.evaluate("() => document.querySelector('#frf-plot .js-plotly-plot')"
                             ".data.length")
    page.click("#verify-button")
    page.wait_for_function("() => { const t = document.querySelector('#verify-progress').innerText;"
                           " return t.startsWith('verified') || t.startsWith('verification');"
                           " }", timeout=240000)
    said = page.inner_text("#verify-progress")
    assert said.startswith("verified"), said
    f1 = float(page.inner_text("#verify-stepped-yaw_rate_gain"))
    ql = float(page.inner_text("#metric-yaw_rate_gain"))
    assert f1 == pytest.approx(ql, rel=0.05)  # the fidelities agree on f1 (docs/nonlinear.md)
    page.wait_for_function(
        "(n) => document.querySelector('#frf-plot .js-plotly-plot').data.length > n",
        arg=n_traces, timeout=60000)
