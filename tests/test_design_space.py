"""Design spaces: any numeric vehicle-file key as a design variable (a study file's
[variables]), each design's vehicle the file with those values typed in."""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from _toml import typed_in

import rollmatch as rm
from rollmatch.core.errors import InputError
from rollmatch.inputs.design_space import PAPER_KEYS, design_space, paper_space

PRESET = tomllib.loads((resources.files("rollmatch.presets") / "paper-sedan.toml").read_text())
VARIABLES = {  # one of each kind: an axle key, a [vehicle] key, a compliance key, a ratio
    "front.damper_rate_ns_per_m": {"relative": [0.5, 2.0]},
    "vehicle.roll_inertia_kgm2": {"relative": [0.8, 1.2]},
    "rear.lateral_force_steer_deg_per_kn": {"min": -0.1, "max": 0.2},
    "rear.antiroll_bar_motion_ratio": [0.7, 1.3],
}


@pytest.fixture(scope="module")
def veh():
    return rm.load_vehicle("paper-sedan")


def _typed(values: dict):
    """The preset with ``values`` typed into its TOML document, read as a file is."""
    return typed_in(PRESET, values)


@pytest.mark.parametrize("model", ["linear", "quasi-linear", "nonlinear"])
def test_a_design_equals_the_file_with_its_values_typed_in(veh, model):
    space = design_space(veh, VARIABLES)
    rng = np.random.default_rng(3)
    X = space.lower + (space.upper - space.lower) * rng.uniform(size=(4, len(space)))
    got = rm.handling_metrics(space.apply(veh, X), model=model).as_array()
    for i, row in enumerate(X):
        typed = _typed(dict(zip(space.keys, row, strict=True)))
        # the same batch size, so the same (compiled or numpy) path: like with like
        want = rm.handling_metrics(typed, np.tile(typed.design(), (4, 1)),
                                   model=model).as_array()[0]
        np.testing.assert_allclose(got[i], want, rtol=1e-12, atol=1e-15)


def test_the_papers_four_as_paths_are_the_default_space(veh):
    space = paper_space(veh)
    assert space.keys == PAPER_KEYS and space.is_paper
    np.testing.assert_array_equal(space.baseline, veh.design())
    np.testing.assert_allclose(space.lower, 0.5 * veh.design())
    X = veh.design() * np.array([[1.1, 0.9, 1.3, 0.7]])
    a = rm.handling_metrics(space.apply(veh, X)).as_array()
    b = rm.handling_metrics(veh, X).as_array()
    np.testing.assert_array_equal(a, b)


def test_relative_bounds_are_times_the_files_value(veh):
    space = design_space(veh, {"front.damper_rate_ns_per_m": {"relative": [0.5, 2.0]}})
    base = veh.get_param("front.damper_rate_ns_per_m")
    assert space.lower[0] == 0.5 * base and space.upper[0] == 2.0 * base
    assert space.variables[0].unit == "N·s/m"


@pytest.mark.parametrize("table, key, words", [
    ({"front.no_such_key": [1, 2]}, "variables.front.no_such_key", "not a numeric vehicle-file key"),
    ({"middle.spring_rate_n_per_mm": [1, 2]}, "variables.middle.spring_rate_n_per_mm", "must be a path"),
    ({"front.spring_rate_n_per_mm": [90, 20]}, "variables.front.spring_rate_n_per_mm", "below the high"),
    ({"front.spring_rate_n_per_mm": [20, 9000]}, "variables.front.spring_rate_n_per_mm", "physical range"),
    ({"front.spring_motion_ratio": {"relative": [0.5, 9.0]}}, "variables.front.spring_motion_ratio", "physical range"),
    ({"front.spring_rate_n_per_mm": {"min": 20}}, "variables.front.spring_rate_n_per_mm", "both min and max"),
    ({"front.spring_rate_n_per_mm": {"low": 1, "high": 2}}, "variables.front.spring_rate_n_per_mm", "must be [low, high]"),
    ({"front.spring_rate_n_per_mm": "soft"}, "variables.front.spring_rate_n_per_mm", "two finite numbers"),
    ({"tire.pcy1": [0.9, 1.1]}, "variables.tire.pcy1", "scaling factors are design variables"),
    ({"tire.scaling.LXYZ": [0.9, 1.1]}, "variables.tire.scaling.LXYZ", "unknown scaling factor"),
    ({"front.hardpoints.upper_ball.z": [300, 340]}, "variables.front.hardpoints.upper_ball.z", "hardpoint"),
    ({}, "variables", "table of vehicle-file paths"),
])
def test_bad_variables_name_the_key(veh, table, key, words):
    with pytest.raises(InputError) as info:
        design_space(veh, table)
    assert info.value.field == key and words in info.value.rule


def test_a_key_that_hardpoints_derive_is_refused():
    hp = rm.load_vehicle("paper-sedan-hardpoints")
    with pytest.raises(InputError, match="hardpoints derive this key") as info:
        design_space(hp, {"front.roll_center_height_mm": [50, 150]})
    assert info.value.field == "variables.front.roll_center_height_mm"


def test_a_design_outside_a_keys_range_is_refused_like_a_file(veh):
    space = design_space(veh, {"front.spring_motion_ratio": [0.5, 1.0]})
    with pytest.raises(InputError) as info:
        space.apply(veh, [[5.0]])
    assert "spring_motion_ratio" in info.value.field


def test_optimize_over_any_keys(veh):
    space = design_space(veh, {"front.damper_rate_ns_per_m": {"relative": [0.5, 2.0]},
                               "rear.damper_rate_ns_per_m": {"relative": [0.5, 2.0]},
                               **{k: {"relative": [0.5, 2.0]} for k in PAPER_KEYS}})
    res = rm.optimize(veh, pop=12, gen=3, seed=2, variables=space)
    df = res.to_frame()
    assert list(df.columns[:6]) == list(space.keys)
    assert np.all(df[list(space.keys)].to_numpy() >= space.lower - 1e-9)
    assert np.all(df[list(space.keys)].to_numpy() <= space.upper + 1e-9)
    # each front design's metrics are its vehicle's, evaluated anew
    again = rm.handling_metrics(space.apply(veh, res.designs)).as_array()
    np.testing.assert_allclose(res.metrics.as_array(), again, rtol=1e-12)
    assert res.settings["variables"] == list(space.keys)


EXAMPLE = Path(__file__).resolve().parents[1] / "docs" / "examples" / "study-variables.toml"


def _cli(*args):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "rollmatch.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=600)


def test_the_example_study_optimises_springs_bars_dampers_and_compliance(tmp_path):
    import json

    import pandas as pd

    p = _cli("optimize", "--study", EXAMPLE, "--pop", "16", "--gen", "4", "--out",
             tmp_path / "o", "--quiet")
    assert p.returncode == 0, p.stderr
    table = tomllib.loads(EXAMPLE.read_text())["variables"]
    front = pd.read_csv(tmp_path / "o" / "pareto.csv")
    assert list(front.columns[:len(table)]) == list(table)
    sel = json.loads((tmp_path / "o" / "selected.json").read_text())
    assert list(sel["design"]) == list(table)
    run = json.loads((tmp_path / "o" / "run.json").read_text())
    assert run["settings"]["variables"] == list(table)
    html = (tmp_path / "o" / "report.html").read_text()
    assert "front.damper_rate_ns_per_m" in html and "N·s/m" in html
    # the compromise's metrics are its vehicle's: the file with its values typed in
    veh = rm.load_vehicle("paper-sedan")
    typed = veh.with_params(sel["design"])
    m = rm.handling_metrics(typed).to_dict()
    for k in rm.METRIC_KEYS:
        assert sel["metrics"][k] == pytest.approx(m[k], rel=1e-9)


def test_bad_variables_are_one_error_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[variables]\n"front.spring_rate_nper_mm" = [20, 90]\n')
    p = _cli("optimize", "--study", bad, "--out", tmp_path / "b")
    assert p.returncode == 2 and "front.spring_rate_nper_mm" in p.stderr
    assert "Traceback" not in p.stderr
    both = tmp_path / "both.toml"
    both.write_text('[variables]\n"front.damper_rate_ns_per_m" = [2000, 4000]\n'
                    '[bounds]\nfront_spring_n_per_mm = [30, 60]\n')
    p = _cli("optimize", "--study", both, "--out", tmp_path / "c")
    assert p.returncode == 2 and "bounds" in p.stderr


def test_the_front_pressing_against_a_bound_is_counted_from_the_front(tmp_path):
    """Recount, from pareto.csv and the bounds, the designs within 1 % of each bound."""
    import json

    import pandas as pd

    from rollmatch.output.report import front_pressing

    study = rm.run_study(rm.load_vehicle("paper-sedan"), pop=24, gen=8, seed=4, full=False)
    rm.write_study(study, tmp_path)
    front = pd.read_csv(tmp_path / "pareto.csv")
    sel = json.loads((tmp_path / "selected.json").read_text())
    s = study.optimization.settings
    for i, k in enumerate(rm.DESIGN_KEYS):
        lo, hi = s["lower_bounds"][i], s["upper_bounds"][i]
        n_hi = int((front[k] >= hi - 0.01 * (hi - lo)).sum())
        n_lo = int((front[k] <= lo + 0.01 * (hi - lo)).sum())
        got = sel["front_at_bounds"].get(k, {"lower": 0, "upper": 0})
        assert (got["lower"], got["upper"]) == (n_lo, n_hi), k
    lines = front_pressing(sel)
    for line in lines:
        assert f" of {len(front)} front designs at the " in line
    named = {k for k, c in sel["front_at_bounds"].items()
             if max(c.values()) >= 0.1 * len(front)}
    assert len(lines) >= len(named)
