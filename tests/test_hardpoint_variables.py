"""Hardpoint coordinates as design variables: each design's corner re-solved (batched), the
lumped values it derives following; a design equals the vehicle file with that coordinate
typed in, at all three fidelities; the kinematic metrics (roll centre, camber and toe gains,
migration) against the kinematics solved on their own; a hardpoint study with kinematic
targets end to end; bad hardpoint variables named in one error line."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from _toml import typed_in

import rollmatch as rm
from rollmatch.core.errors import InputError
from rollmatch.inputs.design_space import design_space
from rollmatch.physics.kinematics import solve_kinematics

PRESETS = Path(str(resources.files("rollmatch.presets")))
DOC = tomllib.loads((PRESETS / "paper-sedan-hardpoints.toml").read_text())
EXAMPLE = Path(__file__).resolve().parents[1] / "docs" / "examples" / "study-hardpoints.toml"
TABLE = {"front.hardpoints.upper_ball.z": [475, 510],
         "front.hardpoints.tie_rod_inner.z": [250, 262],
         "rear.hardpoints.upper_front_inner.z": [440, 460],
         "front.spring_rate_n_per_mm": {"relative": [0.7, 1.4]}}


@pytest.fixture(scope="module")
def veh():
    return rm.load_vehicle("paper-sedan-hardpoints")


def _typed(values: dict):
    """The preset with ``values`` typed into its TOML document, read as a file is."""
    return typed_in(DOC, values, PRESETS)


@pytest.mark.parametrize("model", ["linear", "quasi-linear", "nonlinear"])
def test_a_hardpoint_design_equals_the_file_with_it_typed_in(veh, model):
    space = design_space(veh, TABLE)
    X = space.lower + (space.upper - space.lower) * np.random.default_rng(5).uniform(
        size=(4, len(space)))
    batch = space.apply(veh, X)
    got = rm.handling_metrics(batch, model=model).as_array()
    for i, row in enumerate(X):
        typed = _typed(dict(zip(space.keys, row, strict=True)))
        for attr in ("roll_center_height", "roll_camber", "roll_steer", "spring_motion_ratio"):
            for ax in ("front", "rear"):
                assert np.asarray(getattr(getattr(batch, ax), attr)).reshape(-1)[
                    i if np.ndim(getattr(getattr(batch, ax), attr)) else 0] == pytest.approx(
                    getattr(getattr(typed, ax), attr), rel=1e-12)
        want = rm.handling_metrics(typed, np.tile(typed.design(), (4, 1)),
                                   model=model).as_array()[0]
        np.testing.assert_allclose(got[i], want, rtol=1e-12, atol=1e-15)


def test_the_kinematic_metrics_are_the_corners_own(veh):
    space = design_space(veh, TABLE)
    X = np.stack([space.baseline, space.lower, space.upper])
    res = rm.kinematic_metrics(space.apply(veh, X))
    for i, row in enumerate(X):
        typed = _typed(dict(zip(space.keys, row, strict=True)))
        for ax in ("front", "rear"):
            corner = typed.hardpoints[ax]
            dense = np.linspace(-0.005, 0.005, 11)
            k = solve_kinematics(corner, dense, path="numpy")
            mid = 5  # zero travel
            assert res.values[f"{ax}_camber_gain_deg_per_m"][i] == pytest.approx(
                np.rad2deg(k.camber_gain[mid]), rel=1e-9)
            assert res.values[f"{ax}_toe_gain_deg_per_m"][i] == pytest.approx(
                np.rad2deg(k.toe_gain[mid]), rel=1e-9, abs=1e-9)
            assert res.values[f"{ax}_roll_center_height_mm"][i] == pytest.approx(
                1e3 * k.roll_center_height[mid], rel=1e-9)
            # the migration: the slope of a line fitted to the roll centre over ±5 mm
            slope = np.polyfit(dense, k.roll_center_height, 1)[0]
            assert res.values[f"{ax}_roll_center_migration_mm_per_mm"][i] == pytest.approx(
                abs(slope), rel=2e-3)
    # without hardpoints: the lumped values, and the migration said missing
    plain = rm.kinematic_metrics(rm.load_vehicle("paper-sedan"))
    assert np.isnan(plain.values["front_roll_center_migration_mm_per_mm"])
    assert "hardpoints" in plain.notes["front_roll_center_migration_mm_per_mm"]


def test_a_design_whose_linkage_does_not_close_is_infeasible_not_fatal(veh):
    from rollmatch.studies.optimization import evaluate_objectives

    space = design_space(veh, {"front.hardpoints.upper_ball.z": [250, 700]})
    X = np.array([[490.0], [300.0], [480.0]])  # 300: a roll steer of 1.9 rad/rad, no car
    with pytest.raises(InputError):
        space.apply(veh, X)  # one of them is no car
    F, G, m = evaluate_objectives(veh, X, space=space)
    assert G[1, 0] > 0 and np.all(F[1] >= 1e3) and m.status[1] == "invalid"
    assert G[0, 0] < 0 and G[2, 0] < 0
    ok = rm.handling_metrics(space.apply(veh, X[[0, 2]])).as_array()
    np.testing.assert_allclose(m.as_array()[[0, 2]], ok, rtol=1e-12)


@pytest.mark.parametrize("vehicle, table, words", [
    ("paper-sedan-hardpoints", {"front.hardpoints.no_ball.z": [1, 2]}, "not a hardpoint"),
    ("paper-sedan-hardpoints", {"front.hardpoints.upper_ball.w": [1, 2]}, "x, y or z"),
    ("paper-sedan-hardpoints", {"front.hardpoints.upper_ball": [1, 2]}, "POINT.x|y|z"),
    ("paper-sedan-hardpoints", {"front.hardpoints.upper_ball.z": [520, 470]}, "below the high"),
    ("paper-sedan", {"front.hardpoints.upper_ball.z": [470, 520]}, "no [front.hardpoints]"),
])
def test_bad_hardpoint_variables_name_the_key(vehicle, table, words):
    with pytest.raises(InputError) as info:
        design_space(rm.load_vehicle(vehicle), table)
    assert info.value.field == f"variables.{next(iter(table))}"
    assert words in str(info.value)


def test_the_hardpoint_study_meets_its_kinematic_targets(tmp_path, veh):
    p = subprocess.run([sys.executable, "-m", "rollmatch.cli", "run", "paper-sedan-hardpoints",
                        "--study", EXAMPLE, "--pop", "16", "--gen", "4", "--out",
                        tmp_path / "o", "--quiet"], capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr
    study = tomllib.loads(EXAMPLE.read_text())
    keys = list(study["variables"])
    front = pd.read_csv(tmp_path / "o" / "pareto.csv")
    assert len(front) >= 1
    for _, row in front.iterrows():  # every front design's kinematics, typed in, on target
        typed = _typed({k: row[k] for k in keys})
        kin = rm.kinematic_metrics(typed).values
        for key in ("front_roll_center_height_mm", "front_camber_gain_deg_per_m",
                    "front_toe_gain_deg_per_m"):
            lo, hi = study["constraints"][key]
            assert lo - 1e-9 <= float(kin[key]) <= hi + 1e-9, (key, float(kin[key]))
            assert row[key] == pytest.approx(float(kin[key]), rel=1e-9)
    html = (tmp_path / "o" / "report.html").read_text()
    assert "kinematics at design height" in html and "front.hardpoints.upper_ball.z" in html
