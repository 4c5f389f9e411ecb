"""The numbers the command line prints, gathered into one JSON document (a regression guard).

``tests/test_golden.py`` runs the commands below through the real entry point and compares every
number with ``tests/data/golden.json``, written by this module from an earlier tree::

    python tests/_golden.py tests/data/golden.json

This is not a physics check (the physics tests compare with closed forms and independent
methods); it guards a refactoring: moving code must not move a number. Regenerate the file only
in a commit that says which numbers changed and why.
"""

from __future__ import annotations

import io
import json
import subprocess
import sys
import tempfile
from importlib import resources
from pathlib import Path

import pandas as pd

#: keys whose values depend on the machine, the clock or the install, not on the physics
VOLATILE = {"timings_s", "versions", "python", "platform", "compile_s", "elapsed_s"}


def _cli(*args: str) -> str:
    out = subprocess.run(
        [sys.executable, "-m", "rollmatch.cli", *args],
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )
    if out.returncode:
        raise RuntimeError(f"rollmatch {' '.join(args)} exited {out.returncode}: {out.stderr}")
    return out.stdout


def _strip(obj):
    if isinstance(obj, dict):
        return {k: _strip(v) for k, v in obj.items() if k not in VOLATILE}
    if isinstance(obj, list):
        return [_strip(v) for v in obj]
    return obj


def _json(path: Path):
    return _strip(json.loads(path.read_text(encoding="utf-8")))


def _csv(path: Path):
    frame = pd.read_csv(path)
    return {"columns": list(frame.columns), "rows": json.loads(frame.to_json(orient="values"))}


def capture(workdir) -> dict:
    """Run the commands in ``workdir``; return {output name: its content, volatile keys dropped}."""
    d = Path(workdir)
    tir = resources.files("rollmatch.presets") / "pacejka2006_205_60R15.tir"
    out = {}
    for model in ("linear", "quasi-linear", "nonlinear"):
        out[f"metrics {model}"] = json.loads(_cli("metrics", "--model", model, "--json"))
    out["sweep"] = json.loads(_cli("sweep", "--json", "--out", str(d / "sweep")))
    out["stepped"] = json.loads(_cli("sweep", "--method", "stepped", "--json",
                                     "--out", str(d / "stepped")))
    _cli("frf", "--out", str(d / "frf"))
    out["frf.csv"] = _csv(d / "frf" / "frf.csv")
    _cli("kinematics", "--out", str(d / "kin"))
    out["kinematics.json"] = _json(d / "kin" / "kinematics.json")
    _cli("tire", str(tir), "--out", str(d / "tire"))
    out["tire.json"] = _json(d / "tire" / "tire.json")
    _cli("run", "--out", str(d / "run"), "--quiet")
    for name in ("selected.json", "baseline.json", "run.json"):
        out[f"run {name}"] = _json(d / "run" / name)
    out["run tables.csv"] = _csv(d / "run" / "tables.csv")
    out["run pareto.csv"] = _csv(d / "run" / "pareto.csv")
    return _strip(out)


def differences(got, want, path="", rtol=1e-9, atol=1e-12) -> list[str]:
    """Every place where ``got`` and ``want`` differ: numbers beyond rtol/atol, anything else."""
    if isinstance(want, dict) and isinstance(got, dict):
        diffs = [f"{path}/{k}: missing" for k in want if k not in got]
        diffs += [f"{path}/{k}: new" for k in got if k not in want]
        for k in (k for k in want if k in got):
            diffs += differences(got[k], want[k], f"{path}/{k}", rtol, atol)
        return diffs
    if isinstance(want, list) and isinstance(got, list):
        if len(want) != len(got):
            return [f"{path}: length {len(got)} != {len(want)}"]
        return [d for i, (g, w) in enumerate(zip(got, want, strict=True))
                for d in differences(g, w, f"{path}[{i}]", rtol, atol)]
    num = (int, float)
    if isinstance(want, num) and isinstance(got, num) and not isinstance(want, bool):
        if abs(got - want) <= atol + rtol * abs(want):
            return []
        return [f"{path}: {got!r} != {want!r}"]
    return [] if got == want else [f"{path}: {got!r} != {want!r}"]


if __name__ == "__main__":  # pragma: no cover - run by hand to write the golden file
    target = Path(sys.argv[1])
    with tempfile.TemporaryDirectory() as tmp:
        data = capture(tmp)
    buf = io.StringIO()
    json.dump(data, buf, indent=1, sort_keys=True)
    target.write_text(buf.getvalue() + "\n", encoding="utf-8")
    print(f"wrote {target}")
