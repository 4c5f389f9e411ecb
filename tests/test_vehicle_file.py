"""In-process tests of the vehicle file: loading, SI conversion, round trip, errors, designs.

Expected values are those written in the preset file (file units) times the unit factor implied
by the key name, written out here, never taken from the code under test.
"""

from __future__ import annotations

import math
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from _toml import to_toml

import rollmatch as rm
from rollmatch import InputError
from rollmatch.inputs.vehicle import _AXLE_KEYS, _VEHICLE_KEYS

TIR_NAME = "pacejka2006_205_60R15.tir"
PRESET_TEXT = (resources.files("rollmatch.presets") / "paper-sedan.toml").read_text("utf-8")


def si_factor(key: str) -> float:
    """Factor from file units to SI, read from the unit in the key name."""
    if key.endswith("_n_per_mm"):
        return 1e3
    if key.endswith("_mm"):
        return 1e-3
    if key.endswith("_kpa"):
        return 1e3
    if key.endswith("_deg_per_kn") or key.endswith("_deg_per_knm"):
        return math.pi / 180 / 1e3
    return 1.0


# -- helpers --------------------------------------------------------------------------------------
def linear_dict() -> dict:
    d = tomllib.loads(PRESET_TEXT)
    d["name"] = "linear-sedan"
    d["tire"] = {"model": "linear"}
    d["front"]["tire_cornering_stiffness_n_per_rad"] = 60000.0
    d["rear"]["tire_cornering_stiffness_n_per_rad"] = 55000.0
    return d


#: axle keys that only an MF 6.x tyre file allows (tested in tests/test_tire_versions.py)
MF6_ONLY = ("tire_inflation_pressure_kpa",)


def full_linear_dict() -> dict:
    """Every key of the schema, each with a distinct value of at most 6 significant digits."""
    d = {"schema": 1, "name": "every-key", "vehicle": {}, "front": {}, "rear": {}}
    base = linear_dict()
    extra = {
        "camber_stiffness_n_per_rad": 1500.0,
        "unsprung_mass_kg": 80.5,
        "unsprung_cg_height_mm": 310.0,
        "lateral_force_steer_deg_per_kn": 0.125,
        "aligning_torque_steer_deg_per_knm": 1.5,
        "pneumatic_trail_mm": 28.0,
    }
    for key in _VEHICLE_KEYS:
        if key != "cg_height_mm":
            d["vehicle"][key] = base["vehicle"][key]
    d["vehicle"]["roll_yaw_product_kgm2"] = -123.25
    for i, ax in enumerate(("front", "rear")):
        for key in _AXLE_KEYS:
            if key in MF6_ONLY:
                continue
            d[ax][key] = base[ax].get(key, extra.get(key))
            assert d[ax][key] is not None, key
        d[ax]["roll_steer"] = (-0.0125, 0.0625)[i]
        d[ax]["camber_stiffness_n_per_rad"] += 100.0 * i
        d[ax]["unsprung_mass_kg"] += 5.0 * i
    d["tire"] = {"model": "linear"}
    v, f, r = d["vehicle"], d["front"], d["rear"]  # a CG height that agrees with the parts
    h_ra = f["roll_center_height_mm"] + (r["roll_center_height_mm"] - f["roll_center_height_mm"]) \
        * v["cg_to_front_axle_mm"] / v["wheelbase_mm"]
    h = (v["sprung_mass_kg"] * (v["sprung_cg_above_roll_axis_mm"] + h_ra)
         + f["unsprung_mass_kg"] * f["unsprung_cg_height_mm"]
         + r["unsprung_mass_kg"] * r["unsprung_cg_height_mm"]) / v["mass_kg"]
    v["cg_height_mm"] = round(h, 1) + 0.5
    return d


def write(folder: Path, data: dict | str, name: str = "car.toml") -> Path:
    p = folder / name
    p.write_text(data if isinstance(data, str) else to_toml(data), encoding="utf-8")
    return p


def copy_tir(folder: Path) -> Path:
    dst = folder / TIR_NAME
    dst.write_bytes((resources.files("rollmatch.presets") / TIR_NAME).read_bytes())
    return dst


def file_values(veh) -> dict:
    """All schema values of a vehicle in file units, keyed ``section.key``."""
    out = {}
    for key, (attr, factor, _) in _VEHICLE_KEYS.items():
        out[f"vehicle.{key}"] = getattr(veh, attr) / factor
    for ax in ("front", "rear"):
        for key, (attr, factor, _) in _AXLE_KEYS.items():
            v = getattr(getattr(veh, ax), attr)
            if v is not None:
                out[f"{ax}.{key}"] = v / factor
    return out


# -- the preset -----------------------------------------------------------------------------------
def test_preset_names_contains_paper_sedan():
    names = rm.preset_names()
    assert "paper-sedan" in names
    assert all(isinstance(n, str) and not n.endswith(".toml") for n in names)


def test_preset_loads_in_si_units():
    veh = rm.load_vehicle("paper-sedan")
    assert isinstance(veh, rm.Vehicle)
    assert veh.name == "paper-sedan"
    assert veh.wheelbase == pytest.approx(2.7021, rel=1e-12)
    assert veh.cg_to_front_axle == pytest.approx(1.2495, rel=1e-12)
    assert veh.cg_to_rear_axle == pytest.approx(2.7021 - 1.2495, rel=1e-12)
    assert veh.mass == 1662.0
    assert veh.sprung_mass == 1067.0
    assert veh.unsprung_mass == pytest.approx(595.0)
    # derived from the parts (the preset leaves cg_height_mm out): m_s (h_s + h_ra) + m_u h_u
    h_ra = 60.0 + (110.0 - 60.0) * 1249.5 / 2702.1
    assert veh.cg_height * 1e3 == pytest.approx((1067.0 * (330.0 + h_ra) + 595.0 * 313.0) / 1662.0)
    assert veh.sprung_cg_above_roll_axis == pytest.approx(0.330)
    assert veh.front.spring_rate == pytest.approx(43000.0, rel=1e-12)
    assert veh.rear.spring_rate == pytest.approx(32000.0, rel=1e-12)
    assert veh.front.track == pytest.approx(1.5083, rel=1e-12)
    assert veh.rear.track == pytest.approx(1.4878, rel=1e-12)
    assert veh.front.antiroll_bar == 29400.0
    assert veh.rear.antiroll_bar == 12800.0
    assert veh.front.tire_vertical_stiffness == pytest.approx(210000.0, rel=1e-12)
    assert veh.front.roll_center_height == pytest.approx(0.060)
    assert veh.rear.roll_center_height == pytest.approx(0.110)
    # magic-formula tyre: no per-axle linear stiffnesses
    assert veh.tire is not None
    assert veh.front.tire_cornering_stiffness is None
    assert veh.tire.scaling()["LKY"] == pytest.approx(1.2550)
    assert veh.tire.scaling()["LMUY"] == pytest.approx(1.0109)
    assert veh.front.lateral_force_steer == pytest.approx(0.14714 * np.pi / 180 / 1e3)
    assert veh.front.antiroll_bar_motion_ratio == pytest.approx(0.67002)


def test_default_spec_is_the_preset():
    assert file_values(rm.load_vehicle()) == file_values(rm.load_vehicle("paper-sedan"))


def test_path_and_str_path_load_the_same(tmp_path):
    car = write(tmp_path, linear_dict())
    a, b = rm.load_vehicle(car), rm.load_vehicle(str(car))
    assert file_values(a) == file_values(b)
    assert a.tire is None


def test_vehicle_is_frozen():
    veh = rm.load_vehicle()
    with pytest.raises(AttributeError):
        veh.mass = 1.0


# -- round trip -----------------------------------------------------------------------------------
def test_every_schema_key_round_trips(tmp_path):
    data = full_linear_dict()
    veh = rm.load_vehicle(write(tmp_path, data))
    for key in _VEHICLE_KEYS:
        attr, factor, _ = _VEHICLE_KEYS[key]
        assert getattr(veh, attr) == pytest.approx(data["vehicle"][key] * si_factor(key))
        assert factor == si_factor(key), key
    for ax in ("front", "rear"):
        for key, (attr, factor, _) in _AXLE_KEYS.items():
            assert factor == si_factor(key), key
            if key in MF6_ONLY:
                continue
            assert getattr(getattr(veh, ax), attr) == pytest.approx(data[ax][key] * factor)
    text = rm.dump_vehicle(veh)
    again = rm.load_vehicle(write(tmp_path, text, "again.toml"))
    assert again.name == "every-key"
    assert file_values(again) == pytest.approx(file_values(veh), rel=1e-15)
    # the dumped file has exactly the keys and values of the original
    dumped = tomllib.loads(text)
    for section in ("vehicle", "front", "rear"):
        assert dumped[section] == data[section], section
    assert dumped["tire"] == {"model": "linear"}


def test_magic_formula_vehicle_round_trips(tmp_path):
    veh = rm.load_vehicle("paper-sedan")
    copy_tir(tmp_path)
    text = rm.dump_vehicle(veh, tire_file=TIR_NAME)
    again = rm.load_vehicle(write(tmp_path, text))
    assert file_values(again) == file_values(veh)
    assert again.tire.scaling() == veh.tire.scaling()
    assert tomllib.loads(text)["tire"]["file"] == TIR_NAME


def test_dump_vehicle_is_lossless(tmp_path):
    data = linear_dict()
    data["vehicle"]["yaw_inertia_kgm2"] = 1834.56789
    data["rear"]["roll_steer"] = 0.0783412345
    veh = rm.load_vehicle(write(tmp_path, data))
    again = rm.load_vehicle(write(tmp_path, rm.dump_vehicle(veh), "again.toml"))
    assert again.yaw_inertia == veh.yaw_inertia
    assert again.rear.roll_steer == veh.rear.roll_steer


def test_dump_vehicle_escapes_the_name(tmp_path):
    data = linear_dict()
    data["name"] = 'sedan "B" \\ test'
    veh = rm.load_vehicle(write(tmp_path, data))
    again = rm.load_vehicle(write(tmp_path, rm.dump_vehicle(veh), "again.toml"))
    assert again.name == data["name"]


def test_identical_file_gives_identical_metrics(tmp_path):
    """The preset's text copied beside its .tir, and the preset dumped to a file: same car."""
    ref = rm.load_vehicle("paper-sedan")
    copy_tir(tmp_path)
    copied = rm.load_vehicle(write(tmp_path, PRESET_TEXT, "copy.toml"))
    dumped = rm.load_vehicle(write(tmp_path, rm.dump_vehicle(ref, tire_file=TIR_NAME), "d.toml"))
    m_ref = rm.handling_metrics(ref).as_array()
    for veh in (copied, dumped):
        assert file_values(veh) == file_values(ref)
        np.testing.assert_array_equal(rm.handling_metrics(veh).as_array(), m_ref)
        np.testing.assert_array_equal(
            rm.handling_metrics(veh, model="linear").as_array(),
            rm.handling_metrics(ref, model="linear").as_array(),
        )


def test_key_order_and_comments_do_not_matter(tmp_path):
    data = linear_dict()
    rev = {
        "tire": data["tire"],
        "rear": dict(reversed(list(data["rear"].items()))),
        "front": data["front"],
        "vehicle": dict(reversed(list(data["vehicle"].items()))),
    }
    text = "# a comment\n" + to_toml({"name": data["name"], "schema": 1, **rev})
    a = rm.load_vehicle(write(tmp_path, data))
    b = rm.load_vehicle(write(tmp_path, text, "b.toml"))
    assert file_values(a) == file_values(b)
    np.testing.assert_array_equal(
        rm.handling_metrics(a, model="linear").as_array(),
        rm.handling_metrics(b, model="linear").as_array(),
    )


def test_integer_values_are_accepted(tmp_path):
    data = linear_dict()
    data["vehicle"]["mass_kg"] = 1662
    data["front"]["spring_rate_n_per_mm"] = 43
    veh = rm.load_vehicle(write(tmp_path, data))
    assert veh.mass == 1662.0 and isinstance(veh.mass, float)
    assert veh.front.spring_rate == pytest.approx(43000.0)


# -- InputError -----------------------------------------------------------------------------------
def test_input_error_carries_field_value_rule(tmp_path):
    data = linear_dict()
    data["front"]["track_mm"] = -12.5
    with pytest.raises(InputError) as info:
        rm.load_vehicle(write(tmp_path, data))
    e = info.value
    assert isinstance(e, ValueError)
    assert e.field == "car.toml: front.track_mm"
    assert e.value == -12.5
    assert e.rule == "must be in [300, 4000] (road vehicles)"
    assert str(e) == "car.toml: front.track_mm: must be in [300, 4000] (road vehicles) (got -12.5)"


@pytest.mark.parametrize(
    "section, key, value, rule_part",
    [
        ("vehicle", "mass_kg", 0.0, "must be in [100, 60000]"),
        ("vehicle", "yaw_inertia_kgm2", float("nan"), "finite"),
        ("rear", "spring_rate_n_per_mm", float("inf"), "finite"),
        ("front", "antiroll_bar_nm_per_rad", -1.0, "must be in [0, 1e+07]"),
        ("front", "spring_motion_ratio", 1e-300, "must be in [0.1, 3]"),
        ("front", "roll_center_height_mm", 1e308, "must be in [-1000, 3000]"),
        ("rear", "spring_rate_n_per_mm", 0.0, "must be in (0, 5000]"),
        ("front", "track_mm", "wide", "number"),
        ("vehicle", "steering_ratio", True, "number"),
    ],
)
def test_bad_values_raise_input_error(tmp_path, section, key, value, rule_part):
    data = linear_dict()
    data[section][key] = value
    with pytest.raises(InputError) as info:
        rm.load_vehicle(write(tmp_path, data))
    assert info.value.field.endswith(f"{section}.{key}")
    assert rule_part in info.value.rule
    if isinstance(value, float) and math.isnan(value):
        assert math.isnan(info.value.value)
    else:
        assert info.value.value == value


def test_missing_and_unknown_keys(tmp_path):
    data = linear_dict()
    del data["vehicle"]["yaw_inertia_kgm2"]
    with pytest.raises(InputError) as info:
        rm.load_vehicle(write(tmp_path, data))
    assert info.value.field.endswith("vehicle.yaw_inertia_kgm2")
    assert "missing" in info.value.rule
    data = linear_dict()
    data["rear"]["spring_rate_n_per_m"] = 32000.0
    with pytest.raises(InputError) as info:
        rm.load_vehicle(write(tmp_path, data))
    assert info.value.field.endswith("rear.spring_rate_n_per_m")
    assert "unknown key" in info.value.rule


def test_impossible_vehicles(tmp_path):
    data = linear_dict()
    data["vehicle"]["sprung_mass_kg"] = 1662.0
    with pytest.raises(InputError, match="sprung_mass_kg"):
        rm.load_vehicle(write(tmp_path, data))
    data = linear_dict()
    data["vehicle"]["cg_to_front_axle_mm"] = 2702.1
    with pytest.raises(InputError, match="cg_to_front_axle_mm"):
        rm.load_vehicle(write(tmp_path, data))
    # total roll stiffness K = sum over axles of K_susp*K_tyre/(K_susp+K_tyre) must exceed
    # m_s*g*h_s = 1067*9.80665*0.330 = 3453.0 N*m/rad
    data = linear_dict()
    for ax in ("front", "rear"):
        data[ax]["spring_rate_n_per_mm"] = 0.001
        data[ax]["antiroll_bar_nm_per_rad"] = 0.0
    with pytest.raises(InputError) as info:
        rm.load_vehicle(write(tmp_path, data))
    assert "roll stiffness" in info.value.field
    assert "3453.0" in info.value.rule
    # just above the limit: a bar alone of 3500 N*m/rad on each axle is stiff enough
    for ax in ("front", "rear"):
        data[ax]["antiroll_bar_nm_per_rad"] = 3500.0
    rm.load_vehicle(write(tmp_path, data))


def test_unknown_spec_and_missing_file(tmp_path):
    with pytest.raises(InputError) as info:
        rm.load_vehicle("no-such-preset")
    assert info.value.field == "vehicle"
    assert info.value.value == "no-such-preset"
    with pytest.raises(InputError, match="file not found"):
        rm.load_vehicle(tmp_path / "absent.toml")


def test_tire_model_consistency(tmp_path):
    data = tomllib.loads(PRESET_TEXT)
    copy_tir(tmp_path)
    data["front"]["tire_cornering_stiffness_n_per_rad"] = 60000.0
    with pytest.raises(InputError) as info:
        rm.load_vehicle(write(tmp_path, data))
    assert info.value.field.endswith("front.tire_cornering_stiffness_n_per_rad")
    data = linear_dict()
    del data["front"]["tire_cornering_stiffness_n_per_rad"]
    with pytest.raises(InputError) as info:
        rm.load_vehicle(write(tmp_path, data))
    assert info.value.field.endswith("front.tire_cornering_stiffness_n_per_rad")


def test_missing_tire_table_means_linear(tmp_path):
    data = linear_dict()
    del data["tire"]
    assert rm.load_vehicle(write(tmp_path, data)).tire is None


# -- designs --------------------------------------------------------------------------------------
DESIGN_ATTRS = (
    ("front", "spring_rate", 1e3),
    ("rear", "spring_rate", 1e3),
    ("front", "antiroll_bar", 1.0),
    ("rear", "antiroll_bar", 1.0),
)


def test_with_designs_gives_arrays_of_shape_n():
    veh = rm.load_vehicle()
    X = np.array([[43, 32, 29400, 12800], [51.6, 38.4, 35280, 15360], [40, 30, 20000, 9000.0]])
    batch = veh.with_designs(X)
    assert batch.batch_shape == (3,)
    for j, (ax, attr, factor) in enumerate(DESIGN_ATTRS):
        v = getattr(getattr(batch, ax), attr)
        assert isinstance(v, np.ndarray) and v.shape == (3,), (ax, attr)
        np.testing.assert_allclose(v, X[:, j] * factor, rtol=1e-15)
    # the other parameters are unchanged, and the original vehicle too
    assert batch.front.track == veh.front.track
    assert veh.front.spring_rate == pytest.approx(43000.0)
    np.testing.assert_allclose(veh.design(), [43.0, 32.0, 29400.0, 12800.0])


def test_with_designs_single_row():
    veh = rm.load_vehicle()
    one = veh.with_designs([50.0, 30.0, 25000.0, 10000.0])
    assert float(one.front.spring_rate) == pytest.approx(50000.0)
    assert float(one.rear.antiroll_bar) == pytest.approx(10000.0)
    assert np.shape(one.front.spring_rate) == ()


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("column", range(4))
def test_with_designs_rejects_non_finite(bad, column):
    X = np.array([[43, 32, 29400, 12800], [51.6, 38.4, 35280, 15360]], dtype=float)
    X[1, column] = bad
    with pytest.raises(InputError) as info:
        rm.load_vehicle().with_designs(X)
    assert "designs" in info.value.field
    assert str(column) in info.value.field
    assert "finite" in info.value.rule


@pytest.mark.parametrize(
    "X",
    [
        np.zeros((2, 3)),
        np.zeros((2, 5)),
        np.zeros((2, 2, 4)),
        np.float64(43.0),
        np.zeros((0,)),
        np.zeros((4, 1)),
    ],
    ids=["N-by-3", "N-by-5", "3-D", "scalar", "empty", "4-by-1"],
)
def test_with_designs_rejects_wrong_shapes(X):
    with pytest.raises(InputError) as info:
        rm.load_vehicle().with_designs(X)
    assert info.value.field == "designs"
    assert "shape" in info.value.rule


@pytest.mark.parametrize(
    "row, field",
    [
        ([-43, 32, 29400, 12800], "front.spring_rate_n_per_mm"),
        ([43, 0, 29400, 12800], "rear.spring_rate_n_per_mm"),
        ([43, 32, -1, 12800], "front.antiroll_bar_nm_per_rad"),
    ],
)
def test_with_designs_rejects_out_of_rule_values(row, field):
    X = np.array([[43, 32, 29400, 12800], row], dtype=float)
    with pytest.raises(InputError) as info:
        rm.load_vehicle().with_designs(X)
    assert field in info.value.field




# -- consistent geometry: the CG height ------------------------------------------------------
def _cg_by_hand(d):
    """(m_s (h_s + h_ra) + m_u h_u)/m from the file's numbers, h_u = 0.3 m (linear tyres)."""
    v, f, r = d["vehicle"], d["front"], d["rear"]
    a, wb = v["cg_to_front_axle_mm"], v["wheelbase_mm"]
    h_ra = f["roll_center_height_mm"] + (r["roll_center_height_mm"] - f["roll_center_height_mm"]) * a / wb
    mu = v["mass_kg"] - v["sprung_mass_kg"]
    return (v["sprung_mass_kg"] * (v["sprung_cg_above_roll_axis_mm"] + h_ra) + mu * 300.0) / v["mass_kg"]


def test_cg_height_is_derived_when_absent(tmp_path):
    data = linear_dict()
    data["vehicle"].pop("cg_height_mm", None)
    veh = rm.load_vehicle(write(tmp_path, data))
    assert veh.cg_height * 1e3 == pytest.approx(_cg_by_hand(data), rel=1e-12)


def test_contradicting_cg_height_is_refused_with_the_derived_value(tmp_path):
    data = linear_dict()
    want = _cg_by_hand(data)
    data["vehicle"]["cg_height_mm"] = want + 10.0  # within 5 % / 25 mm: accepted as given
    assert rm.load_vehicle(write(tmp_path, data)).cg_height == pytest.approx((want + 10) / 1e3)
    data["vehicle"]["cg_height_mm"] = 540.0
    with pytest.raises(InputError) as info:
        rm.load_vehicle(write(tmp_path, data))
    assert info.value.field.endswith("vehicle.cg_height_mm") and info.value.value == 540.0
    assert f"{want:.0f} mm" in info.value.rule


def test_a_copied_preset_finds_its_packaged_tyre(tmp_path):
    """A preset copied elsewhere names its .tir bare: the packaged tyre of that name is used."""
    (tmp_path / "car.toml").write_text(PRESET_TEXT, encoding="utf-8")
    veh = rm.load_vehicle(tmp_path / "car.toml")
    assert veh.tire.source == "pacejka2006_205_60R15.tir"
    assert veh.tire == rm.load_vehicle("paper-sedan").tire
    bad = PRESET_TEXT.replace('file = "pacejka2006_205_60R15.tir"', 'file = "nosuch.tir"')
    (tmp_path / "bad.toml").write_text(bad, encoding="utf-8")
    with pytest.raises(InputError, match="packaged tyres: .*rollmatch-example-mf61.tir"):
        rm.load_vehicle(tmp_path / "bad.toml")
