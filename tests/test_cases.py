"""Load cases: payloads (mass, centre, inertias against a direct sum over point masses),
per-case evaluation, the worst / mean / weighted aggregate, and the study file's [[cases]]."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import rollmatch as rm
from rollmatch.core.errors import InputError
from rollmatch.inputs.cases import Case, Mass, apply_case, read_cases, with_payload
from rollmatch.inputs.vehicle import roll_axis_height
from rollmatch.physics.suspension import GRAVITY

EXAMPLE = Path(__file__).resolve().parents[1] / "docs" / "examples" / "study-cases.toml"
PAYLOAD = (Mass(75.0, 1.1, 0.5), Mass(150.0, 2.0, 0.52, 0.3), Mass(100.0, 3.2, 0.6))


@pytest.fixture(scope="module")
def veh():
    return rm.load_vehicle("paper-sedan")


def _cloud(veh):
    """Six point masses with the sprung mass's mass, centre and yaw / roll inertias (about
    its own centre), and the unsprung rest at the centre of mass: a stand-in body whose
    inertia about any point is a plain sum."""
    ms, a = veh.sprung_mass, veh.cg_to_front_axle
    hs = veh.sprung_cg_above_roll_axis + roll_axis_height(veh, a)
    # ±dx along x, ±dz along z, ±dy along y, each pair m/6: I_z = m/3 (dx² + dy²), I_x = m/3 (dz² + dy²)
    # choose dy = 0 for I_z and I_x separately: dx² = 3 I_z / m, dz² = 3 I_x / m
    dx = np.sqrt(3 * veh.yaw_inertia / ms)
    dz = np.sqrt(3 * veh.roll_inertia / ms)
    pts = [(ms / 6, a + dx, hs, 0.0), (ms / 6, a - dx, hs, 0.0), (ms / 6, a, hs + dz, 0.0),
           (ms / 6, a, hs - dz, 0.0), (ms / 6, a, hs, 0.0), (ms / 6, a, hs, 0.0)]
    return pts, hs


def test_payload_inertias_equal_a_direct_sum_over_point_masses(veh):
    """The whole car's yaw inertia about the new centre, summed over a point-mass stand-in
    (whose yaw part is the sprung mass's; the unsprung rest sits at the old centre), and the
    sprung roll inertia about the new sprung centre."""
    pts, hs = _cloud(veh)
    # the stand-in's yaw inertia: its own (I_z) plus nothing; the unsprung share as a point at a
    rest = veh.mass - veh.sprung_mass
    body = [(m, x, z, y) for m, x, z, y in pts] + [(rest, veh.cg_to_front_axle, 0.0, 0.0)]
    added = [(p.mass, p.x, p.z, p.y) for p in PAYLOAD]
    allm = body + added
    M = sum(m for m, *_ in allm)
    a2 = sum(m * x for m, x, *_ in allm) / M
    got = with_payload(veh, PAYLOAD)
    assert got.mass == pytest.approx(M) and got.cg_to_front_axle == pytest.approx(a2)
    # yaw: the stand-in's x spread carries I_z (dz points add no yaw)
    iz = sum(m * ((x - a2) ** 2 + y**2) for m, x, z, y in allm)
    assert got.yaw_inertia == pytest.approx(iz, rel=1e-12)
    # roll of the sprung mass (the stand-in plus the payload) about its new centre
    sprung = pts + added
    ms2 = sum(m for m, *_ in sprung)
    hs2 = sum(m * z for m, x, z, y in sprung) / ms2
    ix = sum(m * ((z - hs2) ** 2 + y**2) for m, x, z, y in sprung)
    assert got.roll_inertia == pytest.approx(ix, rel=1e-12)
    assert got.sprung_cg_above_roll_axis + roll_axis_height(got, got.cg_to_front_axle) == \
        pytest.approx(hs2)
    assert got.sprung_mass == pytest.approx(ms2)


def test_static_axle_loads_follow_by_moments(veh):
    got = with_payload(veh, PAYLOAD)
    L = veh.wheelbase

    def front_load(v):
        return v.mass * GRAVITY * (L - v.cg_to_front_axle) / L

    added = sum(p.mass * GRAVITY * (L - p.x) / L for p in PAYLOAD)
    assert front_load(got) == pytest.approx(front_load(veh) + added, rel=1e-12)


def test_no_payload_is_the_vehicle_and_a_mass_at_the_centre_moves_nothing(veh):
    assert with_payload(veh, ()) is veh
    hs = veh.sprung_cg_above_roll_axis + roll_axis_height(veh, veh.cg_to_front_axle)
    at_cg = with_payload(veh, (Mass(50.0, veh.cg_to_front_axle, hs),))
    assert at_cg.cg_to_front_axle == pytest.approx(veh.cg_to_front_axle)
    assert at_cg.yaw_inertia == pytest.approx(veh.yaw_inertia)
    assert at_cg.roll_inertia == pytest.approx(veh.roll_inertia)


def test_each_cases_metrics_are_its_vehicles_and_the_aggregate_is_the_worst(veh):
    from rollmatch.studies.optimization import evaluate_objectives

    cases = (Case("a"), Case("laden, 60", speed_kmh=60.0, payload=PAYLOAD))
    X = veh.design() * np.array([[1.0, 1.0, 1.0, 1.0], [1.3, 0.8, 1.5, 0.7]])
    F, G, m = evaluate_objectives(veh, X, cases=cases, aggregate="worst")
    per = []
    for c in cases:
        want = rm.handling_metrics(apply_case(veh, c), X,
                                   speed_kmh=c.speed_kmh or 100.0).as_array()
        got = np.stack([m.extra[f"{k}@{c.name}"] for k in rm.METRIC_KEYS], axis=1)
        np.testing.assert_allclose(got, want, rtol=1e-12)
        per.append(evaluate_objectives(apply_case(veh, c), X,
                                       speed_kmh=c.speed_kmh or 100.0)[0])
    np.testing.assert_array_equal(F, np.maximum(per[0], per[1]))
    Fm, _, _ = evaluate_objectives(veh, X, cases=cases, aggregate="mean")
    np.testing.assert_allclose(Fm, 0.5 * (per[0] + per[1]))
    w = (dataclasses.replace(cases[0], weight=3.0), cases[1])
    Fw, _, _ = evaluate_objectives(veh, X, cases=w, aggregate="weighted")
    np.testing.assert_allclose(Fw, 0.75 * per[0] + 0.25 * per[1])


def test_the_example_study_holds_its_constraints_in_every_case(tmp_path, veh):
    p = subprocess.run([sys.executable, "-m", "rollmatch.cli", "optimize", "--study", EXAMPLE,
                        "--pop", "16", "--gen", "4", "--out", tmp_path / "o", "--quiet"],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    import tomllib

    study = tomllib.loads(EXAMPLE.read_text())
    cases = read_cases(study["cases"])
    front = pd.read_csv(tmp_path / "o" / "pareto.csv")
    keys = list(study["variables"])
    X = front[keys].to_numpy()
    from rollmatch.inputs.design_space import design_space
    from rollmatch.studies.characteristics import vehicle_characteristics

    space = design_space(veh, study["variables"])
    for c in cases:  # every front design inside the ride bands in every case
        ch = vehicle_characteristics(space.apply(apply_case(veh, c), X))
        for key in ("ride_frequency_front_hz", "ride_frequency_rear_hz"):
            v = np.asarray(ch[key])
            lo, hi = study["constraints"][key]
            assert np.all((v >= lo - 1e-9) & (v <= hi + 1e-9)), (c.name, key)
        for k in rm.METRIC_KEYS:
            assert f"{k}@{c.name}" in front
    # the plain columns are the worst over the cases (sense: f4 the lowest, the rest highest)
    for k in rm.METRIC_KEYS:
        per = front[[f"{k}@{c.name}" for c in cases]].to_numpy()
        want = per.min(axis=1) if k == "yaw_resonance_hz" else per.max(axis=1)
        np.testing.assert_allclose(front[k].to_numpy(), want, rtol=1e-12)
    html = (tmp_path / "o" / "report.html").read_text()
    assert "Load cases" in html and "laden, 60 km/h" in html
    # the compromise's constrained quantities in each case: that case's car, typed in
    import json

    sel = json.loads((tmp_path / "o" / "selected.json").read_text())
    typed = veh.with_params({k: sel["design"][k] for k in keys})
    for c in cases:
        lim = sel["cases"][c.name]["constraints"]
        ch = vehicle_characteristics(apply_case(typed, c))
        for key in ("ride_frequency_front_hz", "ride_frequency_rear_hz"):
            assert lim[key]["compromise"] == pytest.approx(float(ch[key]), rel=1e-12)
            assert lim[key]["limit"] == study["constraints"][key]
    laden, empty = (sel["cases"][n]["constraints"]["ride_frequency_rear_hz"]["compromise"]
                    for n in ("laden, 100 km/h", "driver, 100 km/h"))
    assert laden < empty  # the payload lowers the rear ride frequency
    assert "rear ride frequency [Hz]" in html


@pytest.mark.parametrize("items, field, words", [
    ([{"name": "x", "payload": [{"mass_kg": -75, "x_mm": 1100, "z_mm": 500}]}],
     "cases[0].payload[0].mass_kg", "must be in"),
    ([{"name": "x", "gravity": 9.81}], "cases[0].gravity", "unknown field"),
    ([{"name": "x", "payload": [{"mass_kg": 75, "x_mm": 1100}]}], "cases[0].payload[0].z_mm",
     "required"),
    ([{"name": "x"}, {"name": "x"}], "cases.name", "its own name"),
    ([], "cases", "at least one"),
    ([{"name": "x", "speed_kmh": 0}], "cases[0].speed_kmh", "must be in"),
])
def test_bad_cases_name_the_key(items, field, words):
    with pytest.raises(InputError) as info:
        read_cases(items)
    assert info.value.field == field and words in info.value.rule


def test_a_study_file_with_an_unknown_aggregate_or_none_to_aggregate(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('aggregate = "median"\n[[cases]]\nname = "a"\n')
    with pytest.raises(InputError, match="must be one of worst, mean, weighted"):
        rm.load_study(bad)
    lone = tmp_path / "lone.toml"
    lone.write_text('aggregate = "mean"\n')
    with pytest.raises(InputError, match="needs \\[\\[cases\\]\\]"):
        rm.load_study(lone)


def test_an_aggregate_per_objective_and_one_cases_value(veh):
    from rollmatch.inputs.cases import check_aggregate
    from rollmatch.studies.optimization import evaluate_objectives

    cases = (Case("a"), Case("laden, 60", speed_kmh=60.0, payload=PAYLOAD))
    how = check_aggregate({"roll_gain": "mean", "yaw_rate_gain": "laden, 60"}, cases,
                          rm.METRIC_KEYS)
    assert how["default"] == "worst"
    X = veh.design() * np.array([[1.0, 1.0, 1.0, 1.0], [1.3, 0.8, 1.5, 0.7]])
    F, _, m = evaluate_objectives(veh, X, cases=cases, aggregate=how)
    per = [evaluate_objectives(apply_case(veh, c), X, speed_kmh=c.speed_kmh or 100.0)[0]
           for c in cases]
    j = {k: i for i, k in enumerate(rm.METRIC_KEYS)}
    np.testing.assert_allclose(F[:, j["roll_gain"]],
                               0.5 * (per[0][:, j["roll_gain"]] + per[1][:, j["roll_gain"]]))
    np.testing.assert_array_equal(F[:, j["yaw_rate_gain"]], per[1][:, j["yaw_rate_gain"]])
    for k in ("sideslip_gain", "ay_delay_s"):
        np.testing.assert_array_equal(F[:, j[k]], np.maximum(per[0][:, j[k]], per[1][:, j[k]]))
    np.testing.assert_allclose(m.yaw_rate_gain, m.extra["yaw_rate_gain@laden, 60"])


@pytest.mark.parametrize("how, field, words", [
    ({"roll_gian": "mean"}, "aggregate.roll_gian", "not an objective"),
    ({"roll_gain": "median"}, "aggregate.roll_gain", "or a case's name"),
    ({"roll_gain": "nowhere"}, "aggregate.roll_gain", "a"),
    ("best", "aggregate", "must be one of"),
    ([], "aggregate", "must be one of"),
])
def test_a_bad_aggregate_names_the_key(how, field, words):
    from rollmatch.inputs.cases import check_aggregate

    with pytest.raises(InputError) as info:
        check_aggregate(how, (Case("a"), Case("b")), rm.METRIC_KEYS)
    assert info.value.field == field and words in str(info.value)
