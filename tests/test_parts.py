"""Parts by their geometry: the anti-roll bar and the coil spring against textbook closed forms
reached by another route (strain energy, the wire's own torsion), and the vehicle file's
[front.antiroll_bar] / [front.spring] tables.

Sources: Budynas & Nisbett, *Shigley's Mechanical Engineering Design*, 10th ed. (2015),
ch. 3 (torsion of round bars) and ch. 10 (helical springs); Wahl, *Mechanical Springs*, 2nd
ed. (1963), the stress correction factor."""

from __future__ import annotations

import copy
import tomllib
from importlib import resources

import numpy as np
import pytest
from scipy import integrate

import rollmatch as rm
from rollmatch.core.errors import InputError
from rollmatch.inputs.vehicle import dump_vehicle, vehicle_from_dict
from rollmatch.physics import parts as P

G = 79.3e9
PRESET = tomllib.loads((resources.files("rollmatch.presets") / "paper-sedan.toml").read_text())


def test_polar_moment_is_the_integral_of_r2_over_the_section():
    for d, t in ((0.024, None), (0.030, 0.004), (0.030, 0.015)):
        ri = 0.0 if t is None else max(d / 2 - t, 0.0)
        J, _ = integrate.quad(lambda r: r**2 * 2 * np.pi * r, ri, d / 2)
        assert P.bar_polar_moment(d, t) == pytest.approx(J, rel=1e-12)
    # a tube whose wall reaches the centre is the solid bar; a thin tube is 2π r³ t
    assert P.bar_polar_moment(0.03, 0.015) == pytest.approx(P.bar_polar_moment(0.03))
    r, t = 0.02, 1e-4
    assert P.bar_polar_moment(2 * r + t, t) == pytest.approx(2 * np.pi * r**3 * t, rel=1e-3)


def test_bar_roll_stiffness_is_the_second_derivative_of_its_strain_energy():
    """U(φ) = ½ G J θ²/L with the twist θ = φ s / a: K_φ = d²U/dφ² (by finite differences),
    not the force route of the module."""
    d, L, a, s = 0.024, 0.9, 0.2, 1.05
    J = np.pi * d**4 / 32

    def energy(phi):
        theta = phi * s / a
        return 0.5 * G * J * theta**2 / L

    h = 1e-3
    k_energy = (energy(h) - 2 * energy(0.0) + energy(-h)) / h**2
    assert P.antiroll_bar_roll_stiffness(d, L, a, s, G) == pytest.approx(k_energy, rel=1e-9)
    # twice the arm: a quarter of the stiffness; twice the length: half
    k = P.antiroll_bar_roll_stiffness(d, L, a, s, G)
    assert P.antiroll_bar_roll_stiffness(d, L, 2 * a, s, G) == pytest.approx(k / 4)
    assert P.antiroll_bar_roll_stiffness(d, 2 * L, a, s, G) == pytest.approx(k / 2)


def test_bar_stress_is_torque_times_radius_over_j():
    d, L, a, s, phi = 0.024, 0.9, 0.2, 1.05, np.deg2rad(4)
    J = np.pi * d**4 / 32
    torque = G * J * (phi * s / a) / L  # θ = T L / (G J)
    assert P.antiroll_bar_stress(phi, d, L, a, s, G) == pytest.approx(torque * (d / 2) / J)


def test_spring_rate_from_the_torsion_of_its_wire():
    """A coil is a wire of length π D n twisted by T = F D / 2; its twist θ = T L / (G J)
    moves the load by θ D / 2, so k = F / δ (= G d⁴ / (8 D³ n), the closed form)."""
    d, D, n = 0.013, 0.11, 6.5
    J = np.pi * d**4 / 32
    F = 1000.0
    twist = (F * D / 2) * (np.pi * D * n) / (G * J)  # θ = T L / (G J)
    delta = twist * D / 2  # the load point moves the twist times the coil radius
    assert P.coil_spring_rate(d, D, n, G) == pytest.approx(F / delta, rel=1e-12)


def test_wahl_factor_values_and_limit():
    assert P.wahl_factor(8.0) == pytest.approx(31 / 28 + 0.615 / 8)  # 1.18402
    assert P.wahl_factor(8.0) == pytest.approx(1.18402, abs=1e-5)
    assert P.wahl_factor(1e6) == pytest.approx(1.0, abs=2e-6)  # a straight wire: no correction
    assert np.all(np.diff(P.wahl_factor(np.linspace(3, 12, 10))) < 0)  # tighter coil, more


def test_spring_stress_is_the_wires_torsion_times_wahl():
    d, D, F = 0.013, 0.11, 5000.0
    tau_torsion = (F * D / 2) * (d / 2) / (np.pi * d**4 / 32)
    assert P.coil_spring_stress(F, d, D) == pytest.approx(P.wahl_factor(D / d) * tau_torsion)


# -- the vehicle file --------------------------------------------------------------------------
BAR = {"type": "solid", "diameter_mm": 24.0, "active_length_mm": 900.0, "lever_arm_mm": 200.0,
       "link_spacing_mm": 1050.0, "allowed_stress_mpa": 700.0}
SPRING = {"wire_diameter_mm": 13.0, "coil_diameter_mm": 110.0, "active_coils": 6.5}


def _car(front=None, rear=None):
    d = copy.deepcopy(PRESET)
    for ax, tables in (("front", front or {}), ("rear", rear or {})):
        for part, spec in tables.items():
            d[ax].pop({"antiroll_bar": "antiroll_bar_nm_per_rad",
                       "spring": "spring_rate_n_per_mm"}[part], None)
            d[ax][part] = dict(spec)
    return d


def test_a_bar_and_a_spring_by_geometry_equal_their_rates_typed_in():
    veh = vehicle_from_dict(_car(front={"antiroll_bar": BAR, "spring": SPRING}), "parts.toml")
    k_bar = P.antiroll_bar_roll_stiffness(0.024, 0.9, 0.2, 1.05, G)
    k_spring = P.coil_spring_rate(0.013, 0.11, 6.5, G)
    assert veh.front.antiroll_bar == pytest.approx(k_bar)
    assert veh.front.spring_rate == pytest.approx(k_spring)
    typed = copy.deepcopy(PRESET)
    typed["front"]["antiroll_bar_nm_per_rad"] = float(k_bar)
    typed["front"]["spring_rate_n_per_mm"] = float(k_spring) / 1e3
    a = rm.handling_metrics(veh).as_array()
    b = rm.handling_metrics(vehicle_from_dict(typed, "typed.toml")).as_array()
    np.testing.assert_allclose(a, b, rtol=1e-12)


def test_the_report_names_the_parts_and_their_stress():
    from rollmatch.studies.characteristics import part_line, part_summary

    veh = vehicle_from_dict(_car(front={"antiroll_bar": BAR}, rear={"spring": SPRING}), "p.toml")
    rows = {(r["axle"], r["part"]): r for r in part_summary(veh)}
    bar = rows[("front", "antiroll_bar")]
    assert bar["stress_mpa"] == pytest.approx(
        P.antiroll_bar_stress(np.deg2rad(4.0), 0.024, 0.9, 0.2, 1.05, G) / 1e6)
    assert "front 24 mm solid bar, 900 mm active, 200 mm arms" in part_line(bar)
    assert bar["over"] == (bar["stress_mpa"] > 700.0)
    spring = rows[("rear", "spring")]
    assert "N/mm" in part_line(spring) and "80 mm bump" in part_line(spring)


def test_a_tubular_bar_and_the_dump_round_trip(tmp_path):
    tube = {**BAR, "type": "tubular", "wall_mm": 4.0, "diameter_mm": 28.0}
    veh = vehicle_from_dict(_car(front={"antiroll_bar": tube}), "t.toml")
    assert veh.front.antiroll_bar == pytest.approx(
        P.antiroll_bar_roll_stiffness(0.028, 0.9, 0.2, 1.05, G, wall=0.004))
    text = dump_vehicle(veh, tire_file="pacejka2006_205_60R15.tir")
    assert "[front.antiroll_bar]" in text and "antiroll_bar_nm_per_rad" not in \
        text.split("[front]")[1].split("[rear]")[0].split("[front.antiroll_bar]")[0]
    again = vehicle_from_dict(tomllib.loads(text), "again.toml")
    assert again.parts == veh.parts
    assert again.front.antiroll_bar == pytest.approx(veh.front.antiroll_bar, rel=1e-12)


@pytest.mark.parametrize("front, field, words", [
    ({"antiroll_bar": {**BAR, "diameter_mm": 200.0}}, "front.antiroll_bar.diameter_mm", "must be in"),
    ({"antiroll_bar": {**BAR, "type": "tubular"}}, "front.antiroll_bar.wall_mm", "needs wall_mm"),
    ({"antiroll_bar": {**BAR, "type": "tubular", "wall_mm": 15.0}}, "front.antiroll_bar.wall_mm", "below half"),
    ({"antiroll_bar": {k: v for k, v in BAR.items() if k != "lever_arm_mm"}}, "front.antiroll_bar.lever_arm_mm", "required"),
    ({"antiroll_bar": {**BAR, "colour": "red"}}, "front.antiroll_bar.colour", "unknown key"),
    ({"spring": {**SPRING, "coil_diameter_mm": 30.0}}, "front.spring.coil_diameter_mm", "spring index"),
])
def test_bad_parts_name_the_key(front, field, words):
    with pytest.raises(InputError) as info:
        vehicle_from_dict(_car(front=front), "bad.toml")
    assert info.value.field == f"bad.toml: {field}" and words in info.value.rule


def test_a_part_and_its_rate_both_given_is_refused():
    d = _car(front={"antiroll_bar": BAR})
    d["front"]["antiroll_bar_nm_per_rad"] = 29400.0
    with pytest.raises(InputError, match="must be absent"):
        vehicle_from_dict(d, "both.toml")


def test_a_design_variable_on_a_parts_rate_is_refused_and_setting_it_drops_the_part():
    from rollmatch.inputs.design_space import design_space

    veh = vehicle_from_dict(_car(front={"antiroll_bar": BAR}), "p.toml")
    with pytest.raises(InputError, match="geometry gives this key"):
        design_space(veh, {"front.antiroll_bar_nm_per_rad": [20000, 40000]})
    changed = veh.with_params({"front.antiroll_bar_nm_per_rad": 30000.0})
    assert changed.parts is None  # no longer that bar
    assert veh.with_params({"rear.antiroll_bar_nm_per_rad": 12000.0}).parts == veh.parts


# -- parts as design variables: a geometry key, its choices, a catalogue of whole parts ------
CATALOGUE = [{"wire_diameter_mm": 12.0, "coil_diameter_mm": 110.0, "active_coils": 6.5},
             {"wire_diameter_mm": 13.0, "coil_diameter_mm": 110.0, "active_coils": 6.5},
             {"wire_diameter_mm": 13.5, "coil_diameter_mm": 105.0, "active_coils": 6.0}]


def _parts_car():
    return vehicle_from_dict(_car(front={"antiroll_bar": BAR, "spring": SPRING}), "parts.toml")


@pytest.mark.parametrize("model", ["linear", "quasi-linear", "nonlinear"])
def test_a_bar_diameter_from_the_ones_on_offer_equals_the_file_with_it_typed_in(model):
    from rollmatch.inputs.design_space import design_space

    veh = _parts_car()
    space = design_space(veh, {"front.antiroll_bar.diameter_mm":
                               {"choices": [28, 20, 22, 24, 26]}})
    assert space.variables[0].choices == (20.0, 22.0, 24.0, 26.0, 28.0)
    X = np.array([[23.4], [26.0], [19.0], [30.0]])  # -> 24, 26, 20, 28
    np.testing.assert_array_equal(space.snap(X)[:, 0], [24.0, 26.0, 20.0, 28.0])
    got = rm.handling_metrics(space.apply(veh, X), model=model).as_array()
    for i, d in enumerate([24.0, 26.0, 20.0, 28.0]):
        typed = vehicle_from_dict(_car(front={"antiroll_bar": {**BAR, "diameter_mm": d},
                                              "spring": SPRING}), "typed.toml")
        assert typed.front.antiroll_bar == pytest.approx(
            P.antiroll_bar_roll_stiffness(d * 1e-3, 0.9, 0.2, 1.05, G))
        want = rm.handling_metrics(typed, np.tile(typed.design(), (4, 1)),
                                   model=model).as_array()[0]
        np.testing.assert_allclose(got[i], want, rtol=1e-12)


@pytest.mark.parametrize("model", ["linear", "quasi-linear", "nonlinear"])
def test_a_spring_from_a_catalogue_equals_the_file_with_it_typed_in(model):
    from rollmatch.inputs.design_space import design_space

    veh = _parts_car()
    space = design_space(veh, {"front.spring": {"choices": CATALOGUE}})
    X = np.array([[0.0], [2.0], [1.2], [0.6]])  # -> entries 0, 2, 1, 1
    got = rm.handling_metrics(space.apply(veh, X), model=model).as_array()
    for i, j in enumerate([0, 2, 1, 1]):
        typed = vehicle_from_dict(_car(front={"antiroll_bar": BAR, "spring": {
            **SPRING, **CATALOGUE[j]}}), "typed.toml")
        want = rm.handling_metrics(typed, np.tile(typed.design(), (4, 1)),
                                   model=model).as_array()[0]
        np.testing.assert_allclose(got[i], want, rtol=1e-12)


def test_a_spring_from_a_catalogue_is_the_chosen_part():
    from rollmatch.inputs.design_space import design_space
    from rollmatch.studies.characteristics import part_summary

    veh = _parts_car()
    space = design_space(veh, {"front.spring": {"choices": CATALOGUE}})
    v = space.variables[0]
    assert (v.lower, v.upper, v.baseline) == (0.0, 2.0, 1.0)  # the file's spring is entry 1
    one = space.apply(veh, [[1.7]])  # -> entry 2
    c = CATALOGUE[2]
    assert one.front.spring_rate == pytest.approx(P.coil_spring_rate(
        c["wire_diameter_mm"] * 1e-3, c["coil_diameter_mm"] * 1e-3, c["active_coils"], G))
    row = next(r for r in part_summary(one) if r["part"] == "spring")
    assert "13.5 mm wire, 105 mm mean coil, 6 active coils" in row["text"]


def test_an_optimisation_over_parts_on_offer_returns_parts_on_offer(tmp_path):
    import json

    import pandas as pd

    from rollmatch.inputs.design_space import design_space

    veh = _parts_car()
    space = design_space(veh, {"front.antiroll_bar.diameter_mm": {"choices": [20, 22, 24, 26]},
                               "front.spring": {"choices": CATALOGUE},
                               "rear.spring_rate_n_per_mm": {"relative": [0.5, 2.0]},
                               "rear.antiroll_bar_nm_per_rad": {"relative": [0.5, 2.0]}})
    study = rm.run_study(veh, pop=12, gen=3, seed=5, variables=space, full=False)
    rm.write_study(study, tmp_path)
    front = pd.read_csv(tmp_path / "pareto.csv")
    assert set(front["front.antiroll_bar.diameter_mm"]) <= {20.0, 22.0, 24.0, 26.0}
    assert set(front["front.spring"]) <= {0.0, 1.0, 2.0}
    sel = json.loads((tmp_path / "selected.json").read_text())
    html = (tmp_path / "report.html").read_text()
    d = sel["design"]["front.antiroll_bar.diameter_mm"]
    assert f"Compromise part: front {d:g} mm solid bar" in html


@pytest.mark.parametrize("table, words", [
    ({"front.spring": {"choices": []}}, "lists no parts"),
    ({"front.spring": {"choices": [{"wire_diameter_mm": 60.0}]}}, "must be in"),
    ({"front.antiroll_bar.diameter_mm": {"choices": [20, 200]}}, "outside the key's range"),
    ({"front.antiroll_bar.colour": [1, 2]}, "not a numeric key"),
    ({"rear.antiroll_bar.diameter_mm": [20, 30]}, "no [rear.antiroll_bar] table"),
])
def test_bad_part_variables_name_the_key(table, words):
    from rollmatch.inputs.design_space import design_space

    with pytest.raises(InputError) as info:
        design_space(_parts_car(), table)
    assert words in info.value.rule and list(table)[0] in info.value.field


def test_the_example_parts_study_runs_and_picks_parts_on_offer(tmp_path):
    import json
    import subprocess
    import sys
    from pathlib import Path

    import pandas as pd

    ex = Path(__file__).resolve().parents[1] / "docs" / "examples"
    p = subprocess.run([sys.executable, "-m", "rollmatch.cli", "optimize", ex / "parts-sedan.toml",
                        "--study", ex / "study-parts.toml", "--pop", "16", "--gen", "4",
                        "--out", tmp_path / "o", "--quiet"], capture_output=True, text=True,
                       timeout=600)
    assert p.returncode == 0, p.stderr
    table = tomllib.loads((ex / "study-parts.toml").read_text())["variables"]
    front = pd.read_csv(tmp_path / "o" / "pareto.csv")
    for key in ("front.antiroll_bar.diameter_mm", "rear.antiroll_bar.diameter_mm",
                "rear.spring.active_coils"):
        assert set(front[key]) <= {float(c) for c in table[key]["choices"]}, key
    assert set(front["front.spring"]) <= set(range(len(table["front.spring"]["choices"])))
    sel = json.loads((tmp_path / "o" / "selected.json").read_text())
    veh = rm.load_vehicle(ex / "parts-sedan.toml")
    d = sel["design"]["front.antiroll_bar.diameter_mm"]
    spec = veh.parts["front"]["antiroll_bar"]
    html = (tmp_path / "o" / "report.html").read_text()
    k = P.antiroll_bar_roll_stiffness(d * 1e-3, spec["active_length_mm"] * 1e-3,
                                      spec["lever_arm_mm"] * 1e-3,
                                      spec["link_spacing_mm"] * 1e-3, G)
    assert f"Compromise part: front {d:g} mm solid bar" in html
    assert f"{k / 1e3:.1f} kN·m/rad" in html


def test_parts_on_offer_keep_within_their_allowed_stress():
    """A bar whose thicker choices are over its allowed stress: the front holds none of them
    (the stress recomputed here from the closed form)."""
    from rollmatch.inputs.design_space import design_space

    bar = {**BAR, "lever_arm_mm": 220.0, "allowed_stress_mpa": 330.0}
    veh = vehicle_from_dict(_car(front={"antiroll_bar": bar, "spring": SPRING}), "s.toml")
    choices = [18.0, 20.0, 22.0, 24.0, 26.0, 28.0]
    tau = {d: P.antiroll_bar_stress(np.deg2rad(4.0), d * 1e-3, 0.9, 0.22, 1.05, G) / 1e6
           for d in choices}
    assert any(t > 330 for t in tau.values()) and any(t <= 330 for t in tau.values())
    space = design_space(veh, {"front.antiroll_bar.diameter_mm": {"choices": choices},
                               "rear.antiroll_bar_nm_per_rad": {"relative": [0.5, 2.0]}})
    res = rm.optimize(veh, pop=16, gen=6, seed=3, variables=space)
    assert "front.antiroll_bar_stress" in res.settings["constraints"]
    used = set(res.to_frame()["front.antiroll_bar.diameter_mm"])
    assert used and all(tau[d] <= 330 for d in used), (used, tau)


def test_a_catalogue_without_the_files_part_keeps_the_file_as_the_baseline(tmp_path):
    import json

    from rollmatch.inputs.design_space import design_space

    veh = _parts_car()
    others = [c for c in CATALOGUE if c["wire_diameter_mm"] != 13.0]
    space = design_space(veh, {"front.spring": {"choices": others},
                               "rear.antiroll_bar_nm_per_rad": {"relative": [0.5, 2.0]}})
    assert np.isnan(space.variables[0].baseline)
    study = rm.run_study(veh, pop=8, gen=2, seed=1, variables=space, full=False)
    rm.write_study(study, tmp_path)
    sel = json.loads((tmp_path / "selected.json").read_text())
    want = rm.handling_metrics(veh).to_dict()
    for k in rm.METRIC_KEYS:
        assert sel["baseline_metrics"][k] == pytest.approx(want[k], rel=1e-9)
    assert sel["percent_change"]["front.spring"] is None  # no index to compare with
