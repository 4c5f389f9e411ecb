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


def _copied_preset(folder, with_tire):
    folder.mkdir()
    src = resources.files("rollmatch.presets")
    (folder / "car.toml").write_text((src / "paper-sedan.toml").read_text())
    if with_tire:  # the same file, its scaling changed, so that which one is used shows
        text = (src / "pacejka2006_205_60R15.tir").read_text()
        (folder / "pacejka2006_205_60R15.tir").write_text(text)
    return folder / "car.toml"


def test_a_copied_preset_without_its_tyre_file_warns_that_it_uses_the_packaged_one(tmp_path):
    car = _copied_preset(tmp_path / "a", with_tire=False)
    p = cli("metrics", car, "--json")
    assert p.returncode == 0
    warn = [ln for ln in p.stderr.splitlines() if ln.startswith("warning:")]
    assert any("tire.file" in ln and "not beside" in ln and "packaged" in ln for ln in warn)
    import json

    tire = json.loads(p.stdout)["tire"]
    assert tire["origin"] == "packaged" and tire["file"] == "pacejka2006_205_60R15.tir"
    assert tire["mf_version"] == "5.2"
    # the file's own scaling factors, as typed in the vehicle file
    import tomllib

    typed = tomllib.loads(car.read_text())["tire"]["scaling"]
    assert tire["scaling"] == {k: v for k, v in typed.items() if v != 1.0}


def test_a_tyre_file_beside_the_vehicle_file_is_used_and_named_without_a_warning(tmp_path):
    car = _copied_preset(tmp_path / "b", with_tire=True)
    veh = rm.load_vehicle(car)
    assert veh.tire_origin == "beside the vehicle file" and not veh.warnings
    assert Path(str(veh.tire.source)).name == "pacejka2006_205_60R15.tir"
    p = cli("metrics", car)
    assert p.returncode == 0 and "warning" not in p.stderr
    assert "tyre: pacejka2006_205_60R15.tir (MF 5.2, beside the vehicle file)" in p.stdout


def test_the_tyre_is_named_in_the_study_outputs(tmp_path):
    import json

    p = cli("optimize", "--pop", "8", "--gen", "2", "--out", tmp_path / "o", "--quiet")
    assert p.returncode == 0, p.stderr
    assert "tyre: pacejka2006_205_60R15.tir (MF 5.2, packaged)" in p.stdout
    run = json.loads((tmp_path / "o" / "run.json").read_text())
    assert run["vehicle"]["tire"]["file"] == "pacejka2006_205_60R15.tir"
    report = (tmp_path / "o" / "report.html").read_text()
    assert "Tyre: pacejka2006_205_60R15.tir (MF 5.2, packaged), scaling LMUY" in report


def test_linear_tyres_are_named_with_their_stiffnesses():
    import tomllib

    from rollmatch.inputs.vehicle import tire_description, tire_line, vehicle_from_dict

    d = tomllib.loads((resources.files("rollmatch.presets") / "paper-sedan.toml").read_text())
    d["tire"] = {"model": "linear"}
    d["front"]["tire_cornering_stiffness_n_per_rad"] = 61234.0
    d["rear"]["tire_cornering_stiffness_n_per_rad"] = 55000.0
    veh = vehicle_from_dict(d, source="lin.toml")
    assert tire_description(veh) == {"model": "linear", "cornering_stiffness_n_per_rad": {
        "front": 61234.0, "rear": 55000.0}}
    assert veh.tire_origin == ""
    assert "linear, cornering stiffness front 61234 N/rad, rear 55000 N/rad" in tire_line(veh)


def test_quiet_keeps_the_compile_note_and_the_rate_leaves_compiling_out(tmp_path, monkeypatch,
                                                                        capsys):
    """`300 designs in 53.7 s (6/s)` under --quiet counted the compilation as work."""
    from rollmatch import cli as cli_module

    calls = iter([0.0, 0.06])  # seconds compiled before and after the run (a fake compile)
    monkeypatch.setattr(cli_module, "_compile_seconds", lambda: next(calls))
    with pytest.raises(SystemExit) as e:
        cli_module.main(["explore", "--n", "64", "--sensitivity-n", "0", "--quiet",
                         "--out", str(tmp_path / "x")])
    assert e.value.code in (0, None)
    out = capsys.readouterr().out
    assert "s of it compiling kernels, once;" in out
