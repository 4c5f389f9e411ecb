"""Valid cars never crash; bad files fail cleanly.

* Whole vehicle files over a plausible range (every number of the preset, tyre scaling factors
  included, scaled by 0.5–1.5 independently) go through the real CLI: exit 0, or exit 2 with one
  ``error:`` line; never a traceback, never a numpy warning (pytest turns warnings into errors,
  so a warning inside the run fails the test).
* Mutation fuzzing: random edits of the preset TOML and its ``.tir`` file (numbers replaced by
  1e308, 1e-300, nan, inf, negative, zero or text; lines deleted or duplicated; the file cut
  short). Each loads and runs, or fails cleanly.

The CLI runs in this process (``rollmatch.cli.main``) so that hundreds of files take seconds;
a few hundred cases run in CI, thousands in the tests marked slow.
"""

from __future__ import annotations

import json
import re
import tomllib
from importlib import resources

import numpy as np
import pytest
from _toml import to_toml

from rollmatch.cli import main

PRESET = (resources.files("rollmatch.presets") / "paper-sedan.toml").read_text(encoding="utf-8")
TIR_NAME = "pacejka2006_205_60R15.tir"
TIR = (resources.files("rollmatch.presets") / TIR_NAME).read_text(encoding="utf-8")
TIR61_NAME = "rollmatch-example-mf61.tir"
TIR61 = (resources.files("rollmatch.presets") / TIR61_NAME).read_text(encoding="utf-8")
#: the preset on the MF 6.1 example tyre (pressure terms, Mz, validity ranges)
PRESET61 = re.sub(r"\[tire.scaling\][^\[]*$", "", PRESET.replace(TIR_NAME, TIR61_NAME), flags=re.S)


def run(args, capsys) -> tuple[int, str, str]:
    """The CLI in this process: (exit status, stdout, stderr)."""
    with pytest.raises(SystemExit) as info:
        main([str(a) for a in args])
    out, err = capsys.readouterr()
    return int(info.value.code or 0), out, err


def assert_clean(code, out, err, what):
    assert "Traceback" not in err, what
    assert "Warning" not in err, what
    if code == 0:
        json.loads(out)
    else:
        assert code == 2, (what, code, err)
        # the vehicle's plausibility warnings may come first; then one error line
        lines = [ln for ln in err.strip().splitlines() if not ln.startswith("warning: ")]
        assert len(lines) == 1 and lines[0].startswith("error: "), (what, err)
        assert out == "", what


def _scale(table: dict, rng) -> dict:
    out = {}
    for k, v in table.items():
        if isinstance(v, dict):
            out[k] = _scale(v, rng)
        elif isinstance(v, int | float) and not isinstance(v, bool) and k != "schema":
            out[k] = float(v) * rng.uniform(0.5, 1.5)
        else:
            out[k] = v
    return out


def plausible_cars(n, seed):
    """``n`` whole vehicle files: every number of the preset scaled by U(0.5, 1.5), then the
    sprung mass and the centre-of-mass position drawn as shares (55–85 % of the mass, 30–70 %
    of the wheelbase) so that the car is a car."""
    rng = np.random.default_rng(seed)
    base = tomllib.loads(PRESET)
    for _ in range(n):
        car = _scale(base, rng)
        v = car["vehicle"]
        v["sprung_mass_kg"] = v["mass_kg"] * rng.uniform(0.55, 0.85)
        v["cg_to_front_axle_mm"] = v["wheelbase_mm"] * rng.uniform(0.3, 0.7)
        yield to_toml(car)


def _check_plausible(n, seed, tmp_path, capsys):
    (tmp_path / TIR_NAME).write_text(TIR, encoding="utf-8")
    car = tmp_path / "car.toml"
    codes = {0: 0, 2: 0}
    for i, text in enumerate(plausible_cars(n, seed)):
        car.write_text(text, encoding="utf-8")
        models = ["quasi-linear"] + (["linear", "nonlinear"] if i % 25 == 0 else [])
        for model in models:
            code, out, err = run(["metrics", car, "--json", "--model", model], capsys)
            assert_clean(code, out, err, f"car {i} ({model}):\n{text}")
            codes[code] += 1
    return codes


def test_plausible_cars_never_crash(tmp_path, capsys):
    codes = _check_plausible(300, 1, tmp_path, capsys)
    assert codes[0] > 200  # most plausible cars are valid cars


@pytest.mark.slow
def test_plausible_cars_never_crash_many(tmp_path, capsys):
    _check_plausible(3000, 2, tmp_path, capsys)


def test_the_reported_crash_is_gone(tmp_path, capsys):
    """Issue: ``roll_yaw_product_kgm2 = -1`` crashed the multi-peak branch on one design."""
    (tmp_path / TIR_NAME).write_text(TIR, encoding="utf-8")
    text = re.sub(r"roll_yaw_product_kgm2 = \S+", "roll_yaw_product_kgm2 = -1.0", PRESET)
    (tmp_path / "car.toml").write_text(text, encoding="utf-8")
    code, out, err = run(["metrics", tmp_path / "car.toml", "--json"], capsys)
    assert code == 0, err
    assert json.loads(out)["yaw_resonance_hz"] > 0


# -- mutation fuzzing -------------------------------------------------------------------------
NUMBER = re.compile(r"(?<![\w.])[-+]?\d+(\.\d*)?([eEdD][-+]?\d+)?(?![\w.])")
REPLACEMENTS = ["1e308", "-1e308", "1e-300", "-1e-300", "nan", "inf", "-1", "0", "-0.0",
                "1e5", '"abc"', "abc", "true", "[1, 2]"]


def mutate(text: str, rng) -> str:
    """One to three random edits of a file's text."""
    for _ in range(rng.integers(1, 4)):
        lines = text.splitlines()
        kind = rng.integers(0, 10)
        if kind < 6:  # replace a number
            spots = [m for m in NUMBER.finditer(text)]
            if spots:
                m = spots[rng.integers(len(spots))]
                new = REPLACEMENTS[rng.integers(len(REPLACEMENTS))]
                if rng.random() < 0.2:  # or scale it by a power of ten
                    new = repr(float(m.group(0).replace("D", "e").replace("d", "e"))
                               * 10.0 ** int(rng.integers(-6, 7)))
                text = text[: m.start()] + new + text[m.end() :]
        elif kind == 6 and lines:  # delete a line
            del lines[rng.integers(len(lines))]
            text = "\n".join(lines) + "\n"
        elif kind == 7 and lines:  # duplicate a line
            i = rng.integers(len(lines))
            lines.insert(i, lines[i])
            text = "\n".join(lines) + "\n"
        elif kind == 8:  # cut the file short
            text = text[: rng.integers(len(text) + 1)]
        else:  # garble one character
            if text:
                i = rng.integers(len(text))
                text = text[:i] + "=[]{}\"'#$\x00é"[rng.integers(11)] + text[i + 1 :]
    return text


def fuzz(n, seed, tmp_path, capsys):
    """``n`` mutants: of the TOML, of the MF 5.2 .tir, and of the MF 6.1 .tir (with a car on
    it) in turn; returns {error field: count}."""
    rng = np.random.default_rng(seed)
    car = tmp_path / "car.toml"
    found = {"ok": 0}
    for i in range(n):
        kind = ("toml", "tir", "tir61")[i % 3]
        toml_text, name, tir_text = (PRESET61, TIR61_NAME, TIR61) if kind == "tir61" else (
            PRESET, TIR_NAME, TIR)
        if kind == "toml":
            toml_text = mutate(PRESET, rng)
        else:
            tir_text = mutate(tir_text, rng)
        car.write_text(toml_text, encoding="utf-8", errors="surrogateescape")
        (tmp_path / name).write_text(tir_text, encoding="utf-8", errors="surrogateescape")
        code, out, err = run(["metrics", car, "--json"], capsys)
        what = f"mutant {i} of the {kind}"
        assert_clean(code, out, err, what)
        if code == 0:
            found["ok"] += 1
        else:
            where = err.split(": ", 2)[1:3]
            key = ": ".join(where[:2]).split(" (got")[0][:90]
            found[key] = found.get(key, 0) + 1
    return found


def test_mutated_files_fail_cleanly(tmp_path, capsys):
    found = fuzz(400, 3, tmp_path, capsys)
    assert 0 < found["ok"] < 400  # some mutants are still valid cars, most are not


@pytest.mark.slow
def test_mutated_files_fail_cleanly_many(tmp_path, capsys):
    found = fuzz(4000, 4, tmp_path, capsys)
    print(json.dumps(dict(sorted(found.items(), key=lambda kv: -kv[1])), indent=1))
