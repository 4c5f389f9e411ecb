"""The first hour's friction list (reliability round three): each item fixed, shown here."""

from __future__ import annotations

import subprocess
import sys
from importlib import resources
from pathlib import Path

import pytest

import rollmatch as rm

EXAMPLES = Path(__file__).resolve().parents[1] / "docs" / "examples"


def cli(*args):
    return subprocess.run([sys.executable, "-m", "rollmatch.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=300)


def test_the_unknown_vehicle_error_lists_vehicles_only():
    p = cli("metrics", "no-such-car")
    assert p.returncode == 2
    assert "paper-sedan" in p.stderr and "study-" not in p.stderr
    assert all(not n.startswith("study-") for n in rm.preset_names())


def test_pressure_on_an_mf52_file_says_what_is_wrong_in_kpa(tmp_path):
    tir = resources.files("rollmatch.presets") / "pacejka2006_205_60R15.tir"
    p = cli("tire", tir, "--pressure-kpa", "200", "--out", tmp_path / "t")
    assert p.returncode == 2
    line = p.stderr.strip()
    assert "MF 5.2" in line and "(got 200.0)" in line and "200000" not in line


@pytest.mark.slow  # a calibration through the CLI (the worked example runs one in the suite)
def test_an_frf_only_calibration_prints_no_empty_table(tmp_path):
    p = cli("calibrate", "paper-sedan", "--targets", EXAMPLES / "calibrate-measured.toml",
            "--measured", EXAMPLES / "synthetic-sweep.csv", "--map",
            EXAMPLES / "synthetic.map.toml", "--out", tmp_path / "cal.toml")
    assert p.returncode == 0, p.stderr
    assert "Empty DataFrame" not in p.stdout and "posterior_sd" in p.stdout


def test_an_unresolved_f4_is_printed_with_its_band():
    p = cli("metrics", "--model", "nonlinear")
    assert p.returncode == 0, p.stderr
    row = next(ln for ln in p.stdout.splitlines() if "yaw_resonance_hz" in ln)
    d = rm.handling_metrics(rm.load_vehicle("paper-sedan"), model="nonlinear").to_dict()
    assert d["yaw_resonance_resolved"] is False  # the preset's, at 24.5 deg
    assert "not resolved" in row and f"{d['yaw_resonance_low_hz']:.3g}" in row
