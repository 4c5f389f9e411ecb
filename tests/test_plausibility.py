"""Plausibility checks on the vehicle: a unit slip is named, not passed on silently.

The reference values are computed here from their textbook forms (a corner's ride and
wheel-hop frequencies, the unsprung share), not by the package's functions.
"""

from __future__ import annotations

import math
import subprocess
import sys
import tomllib
from importlib import resources

import pytest

import rollmatch as rm
from rollmatch.core.errors import InputError
from rollmatch.studies.characteristics import plausibility

PRESET = (resources.files("rollmatch.presets") / "paper-sedan.toml").read_text(encoding="utf-8")
TIR = "pacejka2006_205_60R15.tir"


def _slip_file(tmp_path, value="0.043"):
    """paper-sedan with the front spring typed in kN/mm."""
    text = PRESET
    i = text.index("[front]")
    j = text.index("spring_rate_n_per_mm", i)
    k = text.index("\n", j)
    (tmp_path / "slip.toml").write_text(text[:j] + f"spring_rate_n_per_mm = {value}" + text[k:],
                                        encoding="utf-8")
    (tmp_path / TIR).write_text((resources.files("rollmatch.presets") / TIR)
                                .read_text(encoding="utf-8"), encoding="utf-8")
    return tmp_path / "slip.toml"


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "rollmatch.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=300, cwd=cwd)


def test_the_unit_slip_is_named_with_its_ride_frequency(tmp_path):
    path = _slip_file(tmp_path)
    p = cli("metrics", path, "--json")
    assert p.returncode == 0
    warn = [ln for ln in p.stderr.splitlines() if ln.startswith("warning:")]
    first = warn[0]
    assert "front.spring_rate_n_per_mm" in first and "front ride frequency 0.0355 Hz" in first
    assert "unit slip" in first
    # the textbook corner: f = √(k_w·k_t/(k_w + k_t)/(m_s,corner))/2π with k_w = k·MR²
    d = tomllib.loads(path.read_text(encoding="utf-8"))
    v, f = d["vehicle"], d["front"]
    m_corner = v["sprung_mass_kg"] * (1 - v["cg_to_front_axle_mm"] / v["wheelbase_mm"]) / 2
    kw = 43.0 * f["spring_motion_ratio"] ** 2
    kt = f["tire_vertical_stiffness_n_per_mm"] * 1e3
    freq = math.sqrt(kw * kt / (kw + kt) / m_corner) / (2 * math.pi)
    assert f"{freq:.3g}" == "0.0355"


def test_strict_makes_it_an_error_and_the_infeasible_optimize_leaves_no_folder(tmp_path):
    path = _slip_file(tmp_path)
    p = cli("--strict", "metrics", path)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: slip.toml: front.spring_rate_n_per_mm")
    out = tmp_path / "out"
    q = cli("optimize", path, "--pop", "8", "--gen", "3", "--out", out, "--quiet")
    assert q.returncode == 2
    err = [ln for ln in q.stderr.splitlines() if ln.startswith("error:")]
    assert len(err) == 1 and "ride_frequency_front_hz 0.03554 (must be >= 0.9)" in err[0]
    assert not out.exists()  # as it was: no checkpoint, no folder


def test_the_presets_are_plausible_or_say_why_not():
    for name in ("paper-sedan", "paper-sedan-hardpoints"):
        v = rm.load_vehicle(name)
        found = plausibility(v)
        assert all(f["accepted"] for f in found), [f["quantity"] for f in found]
        # the paper's 36 % unsprung mass is one of them, and it is the textbook share
        share = next(f for f in found if f["quantity"] == "unsprung_share")
        assert share["value"] == pytest.approx((v.mass - v.sprung_mass) / v.mass)
    p = cli("metrics")
    assert p.returncode == 0 and "warning" not in p.stderr


def test_wheel_hop_is_the_textbook_corner(tmp_path):
    v = rm.load_vehicle("paper-sedan")
    f = next(x for x in plausibility(v) if x["quantity"] == "wheel_hop_front_hz")
    share = v.cg_to_rear_axle / v.wheelbase  # the unsprung mass split like the static loads
    m_u = (v.front.unsprung_mass or (v.mass - v.sprung_mass) * share) / 2
    k = v.front.spring_rate * v.front.spring_motion_ratio**2 + v.front.tire_vertical_stiffness
    assert f["value"] == pytest.approx(math.sqrt(k / m_u) / (2 * math.pi), rel=1e-12)


def test_an_unknown_accepted_check_is_an_error(tmp_path):
    text = PRESET.replace('accept_implausible = ["unsprung_share"',
                          'accept_implausible = ["unsprung_sharee"')
    (tmp_path / "bad.toml").write_text(text, encoding="utf-8")
    (tmp_path / TIR).write_text((resources.files("rollmatch.presets") / TIR)
                                .read_text(encoding="utf-8"), encoding="utf-8")
    with pytest.raises(InputError, match="accept_implausible.*unsprung_sharee"):
        plausibility(rm.load_vehicle(tmp_path / "bad.toml"))
