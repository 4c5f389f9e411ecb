"""``rollmatch run`` with any vehicle keys as variables and with load cases: a batch of
vehicles (any parameter an array over the designs) evaluated by every verification step
equals each vehicle on its own, and the study's verified designs are the vehicle file with
their values typed in, in each case."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import rollmatch as rm
from rollmatch.inputs.cases import apply_case
from rollmatch.inputs.design_space import design_space

EXAMPLE = Path(__file__).resolve().parents[1] / "docs" / "examples" / "study-cases.toml"
TABLE = {"front.damper_rate_ns_per_m": {"relative": [0.5, 2.0]},
         "rear.antiroll_bar_nm_per_rad": {"relative": [0.5, 2.0]},
         "vehicle.yaw_inertia_kgm2": {"relative": [0.8, 1.2]}}


@pytest.fixture(scope="module")
def veh():
    return rm.load_vehicle("paper-sedan")


@pytest.fixture(scope="module")
def batch(veh):
    space = design_space(veh, TABLE)
    X = space.baseline * np.array([[1.0, 1.0, 1.0], [1.6, 0.7, 1.1], [0.6, 1.4, 0.9]])
    singles = [veh.with_params(dict(zip(space.keys, x, strict=True))) for x in X]
    return space.apply(veh, X), singles


def test_take_picks_the_rows_of_a_batch(batch, veh):
    vb, singles = batch
    picked = vb.take([2, 0, 2])
    for j, i in enumerate((2, 0, 2)):
        for key in TABLE:
            assert np.asarray(picked.get_param(key))[j] == pytest.approx(
                singles[i].get_param(key), rel=1e-15)
    # scalars stay scalars, every array is as long as the index
    assert np.ndim(picked.mass) == 0 and picked.batch_shape == (3,)
    with pytest.raises(rm.InputError, match="1-D batch"):
        veh.take([0])


def test_a_batch_of_vehicles_in_the_stepped_sine_is_each_vehicle(batch):
    vb, singles = batch
    f = [0.5, 1.1]
    got = rm.stepped_sine(vb, f)
    assert np.shape(got.yaw_rate) == (3, 2)
    for i, v in enumerate(singles):
        one = rm.stepped_sine(v, f)
        for k in ("yaw_rate", "roll", "lateral_acceleration", "sideslip"):
            np.testing.assert_allclose(getattr(got, k)[i], getattr(one, k), rtol=1e-12,
                                       atol=1e-15)


def test_a_batch_of_vehicles_in_the_standard_tests_is_each_vehicle(batch):
    vb, singles = batch
    step = rm.step_steer(vb)
    dwell = rm.sine_with_dwell(vb, amplitude_factor=5.0)
    for i, v in enumerate(singles):
        one_step, one_dwell = rm.step_steer(v), rm.sine_with_dwell(v, amplitude_factor=5.0)
        for res, one in ((step, one_step), (dwell, one_dwell)):
            for k, val in one.values.items():
                np.testing.assert_allclose(np.asarray(res.values[k])[i], val, rtol=1e-9,
                                           atol=1e-12, err_msg=k)


def test_run_with_variables_and_cases_verifies_the_typed_in_vehicles(veh):
    from rollmatch.inputs.cases import Case, Mass
    from rollmatch.studies.study import run_study

    cases = (Case("driver"), Case("laden, 60 km/h", speed_kmh=60.0,
                                  payload=(Mass(300.0, 2.6, 0.55),)))
    space = design_space(veh, TABLE)
    r = run_study(veh, pop=12, gen=2, variables=space, cases=cases, aggregate="mean")
    assert r.design_names == ("baseline", "compromise")
    assert list(r.tables.columns[3:3 + len(TABLE)]) == list(TABLE)  # the space's columns
    assert not (r.tables["source"] == "paper").any()  # not the paper's four: no paper rows
    assert set(r.case_metrics) == {c.name for c in cases}
    comp = dict(zip(space.keys, r.designs[1], strict=True))
    for c in cases:  # the compromise in each case: the file with its values typed in
        typed = apply_case(veh.with_params(comp), c)
        want = rm.sine_sweep(typed, speed_kmh=c.speed_kmh or 100.0, coherence=False,
                             metrics_only=True).metrics.as_array()
        got = r.case_metrics[c.name]["nonlinear"].as_array()[1]
        np.testing.assert_allclose(got, want, rtol=1e-9)
        ql = rm.handling_metrics(typed, speed_kmh=c.speed_kmh or 100.0).as_array()
        np.testing.assert_allclose(r.case_metrics[c.name]["quasi-linear"].as_array()[1], ql,
                                   rtol=1e-9)
        # and so was it in the optimisation (each case's metrics of the front)
        i = r.selection["index"]
        front = [np.asarray(r.optimization.metrics.extra[f"{k}@{c.name}"])[i]
                 for k in rm.METRIC_KEYS]
        np.testing.assert_allclose(front, ql, rtol=1e-9)
    # the tables and the standard tests are the first case's
    np.testing.assert_array_equal(r.metrics["nonlinear"].as_array(),
                                  r.case_metrics["driver"]["nonlinear"].as_array())
    assert set(r.standard_tests) == {"step", "circular", "dwell"}


def test_the_example_study_runs_with_rollmatch_run(tmp_path):
    p = subprocess.run([sys.executable, "-m", "rollmatch.cli", "run", "--study", EXAMPLE,
                        "--pop", "12", "--gen", "2", "--out", tmp_path / "o", "--quiet"],
                       capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr
    out = tmp_path / "o"
    cases = pd.read_csv(out / "cases.csv")
    assert len(cases["case"].unique()) == 4
    assert set(cases["model"]) >= {"quasi-linear", "nonlinear"}
    assert set(cases["design"]) == {"baseline", "compromise"}
    sel = json.loads((out / "selected.json").read_text())
    for c in sel["cases"].values():
        assert c["verified"]["model"] == "nonlinear"
        assert set(c["verified"]["compromise"]) == set(rm.METRIC_KEYS)
    html = (out / "report.html").read_text()
    assert "Load cases" in html and "compromise (nonlinear)" in html
    assert "front.damper_rate_ns_per_m" in html
    tables = pd.read_csv(out / "tables.csv")
    assert "front.damper_rate_ns_per_m" in tables.columns


def test_a_standard_tests_metric_is_an_objective_of_a_study_with_variables(batch, veh):
    from rollmatch.studies.optimization import evaluate_objectives

    vb, singles = batch
    space = design_space(veh, TABLE)
    X = np.stack([np.asarray([v.get_param(k) for k in TABLE]) for v in singles])
    F, _, m = evaluate_objectives(veh, X, space=space,
                                  objectives=("step_yaw_rate_response_time_s",))
    for i, v in enumerate(singles):  # the step steer of each vehicle on its own
        want = rm.step_steer(v).values["step_yaw_rate_response_time_s"]
        assert F[i, 6] == pytest.approx(want, rel=1e-9)
        assert m.extra["step_yaw_rate_response_time_s"][i] == pytest.approx(want, rel=1e-9)
