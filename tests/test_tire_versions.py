"""MF 6.1/6.2 tyre files with inflation pressure, the aligning moment, and the file's validity
ranges, against the independent scalar implementation of the printed equations in
``tests/_mf_reference.py`` (not the package's code)."""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
import sys
from importlib import resources

import _mf_reference as ref
import numpy as np
import pytest

import rollmatch as rm
from rollmatch.core.errors import InputError
from rollmatch.physics.tires import read_tir

PRESETS = resources.files("rollmatch.presets")
MF52 = "pacejka2006_205_60R15.tir"
MF61 = "rollmatch-example-mf61.tir"
NUM = re.compile(r"^\s*([A-Za-z_0-9]+)\s*=\s*([-+0-9.eEdD]+)\s*(\$.*)?$")


def coefficients(text: str) -> dict:
    """The numeric keys of a .tir text, parsed here (not by the package's reader)."""
    out = {}
    for line in text.splitlines():
        m = NUM.match(line)
        if m:
            out[m.group(1).upper()] = float(m.group(2).replace("D", "e").replace("d", "e"))
    return out


TEXT52 = (PRESETS / MF52).read_text(encoding="utf-8")
TEXT61 = (PRESETS / MF61).read_text(encoding="utf-8")
#: an MF 5.2 file with aligning-moment coefficients: the preset plus the example's Q* block
TEXT52_MZ = TEXT52 + "[ALIGNING_COEFFICIENTS]\n" + "\n".join(
    f"{k} = {v!r}" for k, v in coefficients(TEXT61).items() if k.startswith("Q")) + "\n"
FILES = {"5.2": TEXT52, "5.2+Mz": TEXT52_MZ, "6.1": TEXT61}
LOADS = (800.0, 2500.0, 4000.0, 6500.0)
SLIPS = np.deg2rad([-12.0, -3.0, -0.4, 0.0, 0.7, 4.0, 11.0])
CAMBERS = (-0.05, 0.0, 0.03)
#: the coefficients that make a tyre asymmetric at zero camber (set to 0: the symmetric tyre)
OFFSETS = ("PHY1", "PHY2", "PVY1", "PVY2", "PEY3", "PEY4", "QHZ1", "QHZ2", "QDZ6", "QDZ7", "QEZ4",
           "QEZ5")


def tire_from(tmp_path, text, name="t.tir"):
    (tmp_path / name).write_text(text, encoding="utf-8")
    return read_tir(tmp_path / name)


def version_of(kind):
    return "6.1" if kind == "6.1" else "5.2"


@pytest.mark.parametrize("kind", FILES)
def test_lateral_force_equals_the_printed_equations(tmp_path, kind):
    t = tire_from(tmp_path, FILES[kind])
    p = coefficients(FILES[kind])
    for fz in LOADS:
        for g in CAMBERS:
            got = t.lateral_force(fz, SLIPS, g)
            want = [-ref.lateral(p, fz, a, g, version_of(kind))["fy"] for a in SLIPS]
            np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * fz)


@pytest.mark.parametrize("kind", ["5.2+Mz", "6.1"])
def test_aligning_moment_equals_the_printed_equations(tmp_path, kind):
    t = tire_from(tmp_path, FILES[kind])
    p = coefficients(FILES[kind])
    assert t.mz_given
    for fz in LOADS:
        for g in CAMBERS:
            got = t.aligning_moment(fz, SLIPS, g)
            want = [-ref.aligning(p, fz, a, g, version_of(kind)) for a in SLIPS]
            np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * fz * 0.3)


@pytest.mark.parametrize("pressure_kpa", [180.0, 220.0, 250.0, 300.0])
def test_pressure_terms(tmp_path, pressure_kpa):
    """At the nominal pressure the pressure terms vanish; elsewhere Fy, Mz follow 4.E2b."""
    t = tire_from(tmp_path, TEXT61).with_pressure(pressure_kpa * 1e3)
    p = coefficients(TEXT61)
    for fz in LOADS:
        got = t.lateral_force(fz, SLIPS, 0.02)
        want = [-ref.lateral(p, fz, a, 0.02, "6.1", pressure_kpa * 1e3)["fy"] for a in SLIPS]
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * fz)
        got = t.aligning_moment(fz, SLIPS, 0.02)
        want = [-ref.aligning(p, fz, a, 0.02, "6.1", pressure_kpa * 1e3) for a in SLIPS]
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * fz * 0.3)
    if pressure_kpa == 220.0:
        assert t.dpi == 0.0
    # the pressure terms are not a no-op: 250 kPa (the file's) differs from 220 kPa (nominal)
    k250 = tire_from(tmp_path, TEXT61).cornering_stiffness(4000.0)
    k220 = tire_from(tmp_path, TEXT61).with_pressure(220e3).cornering_stiffness(4000.0)
    assert abs(k250 / k220 - 1) > 0.03


def _slope(f, h=1e-4):
    """5-point central difference."""
    return (-f(2 * h) + 8 * f(h) - 8 * f(-h) + f(-2 * h)) / (12 * h)


@pytest.mark.parametrize("kind", ["5.2+Mz", "6.1"])
def test_slopes_at_zero_slip(tmp_path, kind):
    t = tire_from(tmp_path, FILES[kind])
    p = {k: (0.0 if k in OFFSETS else v) for k, v in coefficients(FILES[kind]).items()}
    v = version_of(kind)
    for fz in LOADS:
        k = _slope(lambda a, fz=fz: -ref.lateral(p, fz, a, 0.0, v)["fy"])
        assert t.cornering_stiffness(fz) == pytest.approx(k, rel=1e-8)
        assert float(_slope(lambda a, fz=fz: t.lateral_force(fz, a, offsets=False))) == \
            pytest.approx(k, rel=1e-8)
        kz = _slope(lambda a, fz=fz: ref.aligning(p, fz, a, 0.0, v))  # file sign: restoring > 0
        assert t.aligning_stiffness(fz) == pytest.approx(kz, rel=1e-7)
        assert float(-_slope(lambda a, fz=fz: t.aligning_moment(fz, a, offsets=False))) == \
            pytest.approx(kz, rel=1e-7)
        cg = _slope(lambda g, fz=fz: -ref.lateral(p, fz, 0.0, g, v)["fy"], h=1e-5)
        assert t.camber_stiffness(fz, offsets=False) == pytest.approx(cg, rel=1e-6)


def test_mf61_camber_stiffness_is_kyg0(tmp_path):
    t = tire_from(tmp_path, TEXT61)
    p = coefficients(TEXT61)
    for fz in LOADS:
        kyg0 = ref.lateral(p, fz, 0.0, 0.0, "6.1")["kyg0"]
        assert t.camber_stiffness(fz, offsets=False) == pytest.approx(-kyg0, rel=1e-12)


def test_mf52_file_unchanged_and_without_mz(tmp_path):
    t = read_tir(PRESETS / MF52)
    assert t.mf_version == "5.2" and t.dpi == 0.0 and not t.mz_given
    with pytest.raises(InputError, match="no aligning-moment"):
        t.aligning_moment(4000.0, 0.01)
    with pytest.raises(InputError, match="MF 5.2"):
        t.with_pressure(2e5)


def test_fittyp_chooses_the_version_and_unknown_is_refused(tmp_path):
    text = TEXT61.replace("FITTYP                   = 61", "FITTYP                   = 62")
    assert tire_from(tmp_path, text).mf_version == "6.2"
    for bad in ("5", "63", "61.5"):
        text = TEXT61.replace("FITTYP                   = 61", f"FITTYP = {bad}")
        with pytest.raises(InputError, match="unknown Magic Formula version") as info:
            tire_from(tmp_path, text)
        assert "FITTYP" in info.value.field


def test_pressure_terms_in_an_mf52_file_are_refused(tmp_path):
    text = TEXT52.replace("PVY4                     = 0.039", "PVY4 = 0.039\nPPY1 = -0.6")
    with pytest.raises(InputError, match="FITTYP says MF 5.2") as info:
        tire_from(tmp_path, text)
    assert info.value.field.endswith("PPY1")


def test_an_mf6_fit_marked_fittyp_6_is_told_to_say_61(tmp_path):
    """FITTYP 6 is an MF 5.x code: an MF 6.x file so marked is refused with what to set."""
    text = TEXT61.replace("FITTYP                   = 61", "FITTYP                   = 6")
    with pytest.raises(InputError) as info:
        tire_from(tmp_path, text)
    assert "FITTYP = 61" in info.value.rule and "MF 6" in info.value.rule


def test_the_mfeval_residual_torque_drops_the_last_cos_alpha(tmp_path):
    """With the trail zeroed (QDZ1 = QDZ2 = 0) Mz is the residual torque alone: the book's
    (4.E36) is MFeval's times cos α, at every slip, camber and load; they agree at α = 0."""
    import dataclasses

    t = read_tir(PRESETS / MF61)
    no_trail = dataclasses.replace(t, qdz1=0.0, qdz2=0.0)
    fz = np.array([2500.0, 4000.0, 6000.0])[:, None]
    alpha = np.deg2rad(np.linspace(-12, 12, 25))[None, :]
    for gamma in (0.0, np.deg2rad(4.0)):
        book = no_trail.aligning_moment(fz, alpha, gamma)
        mfeval = no_trail.aligning_moment(fz, alpha, gamma, residual="mfeval")
        assert np.allclose(book, mfeval * np.cos(alpha), rtol=1e-12, atol=1e-12)
        assert np.any(np.abs(book - mfeval) > 1e-3) or gamma == 0.0
    full = t.aligning_moment(fz, 0.0, np.deg2rad(4.0))
    assert np.allclose(full, t.aligning_moment(fz, 0.0, np.deg2rad(4.0), residual="mfeval"))
    with pytest.raises(InputError, match="residual"):
        t.aligning_moment(fz, alpha, residual="tno")


def test_pressure_terms_need_nompres(tmp_path):
    text = re.sub(r"NOMPRES\s*=.*\n", "", TEXT61)
    with pytest.raises(InputError, match="NOMPRES"):
        tire_from(tmp_path, text)


# -- the vehicle ------------------------------------------------------------------------------
def car(tmp_path, tire_lines: str, axle_lines: str = "", tir_text: str = TEXT61) -> str:
    (tmp_path / MF61).write_text(tir_text, encoding="utf-8")
    text = (PRESETS / "paper-sedan.toml").read_text(encoding="utf-8")
    # no compliance steer here (tests/test_compliance.py): the axle stiffness is the tyre's
    text = re.sub(r"^lateral_force_steer_deg_per_kn = .*\n", "", text, flags=re.M)
    text = re.sub(r'file = "pacejka2006_205_60R15.tir".*', f'file = "{MF61}"\n{tire_lines}', text)
    text = re.sub(r"\[tire.scaling\][^\[]*$", "", text, flags=re.S)
    if axle_lines:
        text = text.replace("[rear]\n", f"[rear]\n{axle_lines}\n")
    (tmp_path / "car.toml").write_text(text, encoding="utf-8")
    return str(tmp_path / "car.toml")


def test_mf61_example_loads_and_linear_stiffness_is_its_slope(tmp_path):
    from rollmatch.models.linear import linear_model
    from rollmatch.physics.suspension import static_wheel_loads

    veh = rm.load_vehicle(car(tmp_path, ""))
    assert veh.tire.mf_version == "6.1" and veh.tire.inflation_pressure == 250e3
    p = {k: (0.0 if k in OFFSETS else v) for k, v in coefficients(TEXT61).items()}
    lm = linear_model(veh, 100 / 3.6)
    for fz, axle_c in zip(static_wheel_loads(veh), (lm.cf, lm.cr), strict=True):
        slope = _slope(lambda a, fz=fz: -ref.lateral(p, fz, a, 0.0, "6.1")["fy"])
        assert float(axle_c) / 2 == pytest.approx(slope, rel=1e-8)
    m = rm.handling_metrics(veh)
    assert np.all(np.isfinite(m.as_array()))


def test_pressure_from_the_vehicle_file(tmp_path):
    from rollmatch.models.linear import linear_model

    p = coefficients(TEXT61)
    veh = rm.load_vehicle(car(tmp_path, "inflation_pressure_kpa = 200.0",
                              "tire_inflation_pressure_kpa = 280.0"))
    front, rear = veh.axle_tires()
    assert front.inflation_pressure == 200e3 and rear.inflation_pressure == 280e3
    lm = linear_model(veh, 100 / 3.6)
    from rollmatch.physics.suspension import static_wheel_loads

    fzf, fzr = static_wheel_loads(veh)
    kf = ref.lateral(p, fzf, 0.0, 0.0, "6.1", 200e3)["kya"]
    kr = ref.lateral(p, fzr, 0.0, 0.0, "6.1", 280e3)["kya"]
    assert float(lm.cf) == pytest.approx(-2 * kf, rel=1e-12)
    assert float(lm.cr) == pytest.approx(-2 * kr, rel=1e-12)
    with pytest.raises(InputError, match="MF 6.1/6.2"):  # an MF 5.2 file has no pressure terms
        text = (PRESETS / "paper-sedan.toml").read_text(encoding="utf-8")
        shutil.copy(PRESETS / MF52, tmp_path / MF52)
        text = text.replace('file = "pacejka2006_205_60R15.tir"',
                            'file = "pacejka2006_205_60R15.tir"\ninflation_pressure_kpa = 220')
        (tmp_path / "c52.toml").write_text(text, encoding="utf-8")
        rm.load_vehicle(tmp_path / "c52.toml")


def test_load_outside_fzmin_fzmax_is_an_error_or_a_warning(tmp_path):
    tight = TEXT61.replace("FZMAX                    = 9000", "FZMAX                    = 4000")
    with pytest.raises(InputError) as info:
        rm.load_vehicle(car(tmp_path, "", tir_text=tight))
    assert info.value.field.endswith("FZMAX") and "front static wheel load" in info.value.rule
    assert "allow_extrapolation" in info.value.rule
    path = car(tmp_path, "allow_extrapolation = true", tir_text=tight)
    veh = rm.load_vehicle(path)
    assert len(veh.warnings) == 1 and "FZMAX = 4000" in veh.warnings[0]
    proc = subprocess.run([sys.executable, "-m", "rollmatch.cli", "metrics", path, "--json"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["warnings"] == list(veh.warnings)
    assert proc.stderr.startswith("warning: ") and "FZMAX" in proc.stderr


def test_pressure_outside_presmin_presmax_is_an_error(tmp_path):
    with pytest.raises(InputError) as info:
        rm.load_vehicle(car(tmp_path, "inflation_pressure_kpa = 400.0"))
    assert info.value.field.endswith("PRESMAX")


def test_time_outside_the_slip_range_is_reported(tmp_path):
    narrow = TEXT61.replace("ALPMAX                   = 0.2618", "ALPMAX = 0.01").replace(
        "ALPMIN                   = -0.2618", "ALPMIN = -0.01")
    veh = rm.load_vehicle(car(tmp_path, "", tir_text=narrow))
    m = rm.handling_metrics(veh, model="nonlinear")
    t_out = float(m.extra["time_outside_slip_range_s"])
    assert 0 < t_out < 24.0
    wide = rm.load_vehicle(car(tmp_path, ""))
    assert float(rm.handling_metrics(wide, model="nonlinear").extra[
        "time_outside_slip_range_s"]) == 0.0


def test_tire_command_writes_curves(tmp_path):
    shutil.copy(PRESETS / MF61, tmp_path / MF61)
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "rollmatch.cli", "tire", str(tmp_path / MF61),
                           "--out", str(out)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    import pandas as pd

    curves = pd.read_csv(out / "tire_curves.csv")
    assert {"fz_n", "alpha_deg", "fy_n", "mz_nm"} <= set(curves.columns)
    load = pd.read_csv(out / "tire_load.csv")
    t = read_tir(tmp_path / MF61)
    row = load.iloc[(load.fz_n - 4000).abs().argmin()]
    assert row.cornering_stiffness_n_per_rad == pytest.approx(t.cornering_stiffness(row.fz_n))
    for name in ("tire_fy.png", "tire_mz.png", "tire_load.png", "tire.json"):
        assert (out / name).is_file(), name
    info = json.loads((out / "tire.json").read_text())
    assert info["mf_version"] == "6.1" and info["inflation_pressure_kpa"] == 250.0
    assert math.isclose(info["limits"]["FZMAX"], 9000.0)
    # an MF 5.2 file without Mz: no Mz figure, no error
    proc = subprocess.run([sys.executable, "-m", "rollmatch.cli", "tire", str(PRESETS / MF52),
                           "--out", str(tmp_path / "o52")], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert not (tmp_path / "o52" / "tire_mz.png").exists()
