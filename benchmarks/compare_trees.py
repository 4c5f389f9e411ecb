"""This checkout against another one, side by side: the public calls' rates, alternating.

    python benchmarks/compare_trees.py OTHER_CHECKOUT [--rounds 2] [--json FILE]

For a change that must not move the speed (a refactoring): each round measures, in a fresh
process per tree and per measurement, the default fidelity (``handling_metrics``, 20,000
designs, best of 5), the linear fidelity (200,000 designs, best of 3), the nonlinear swept
sine (``handling_metrics(model="nonlinear")``, 1,000 designs, best of 3) and a whole
``rollmatch run`` (wall time), one tree then the other, each first in turn, so that both see the
same load; the table gives the best of each and the median of the rounds' paired ratios.
Each tree runs its own source (``PYTHONPATH=<tree>/src``) with its own numba cache (kernels
compiled before the timed calls). Prints the CPU, the threading layer, the load and a table of
both trees' best rates and their ratio.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

#: one measurement per process: prints {"name": rate}
PROBE = r"""
import json, sys, time
import numpy as np
import rollmatch as rm
which = sys.argv[1]
veh = rm.load_vehicle("paper-sedan")
def designs(n):
    return veh.design() * np.random.default_rng(12345).uniform(0.5, 2.0, (n, 4))
def best(fn, k):
    t = np.inf
    for _ in range(k):
        t0 = time.perf_counter(); fn(); t = min(t, time.perf_counter() - t0)
    return t
if which == "default":
    X = designs(20000); rm.handling_metrics(veh, X[:256])
    print(json.dumps({"default fidelity [designs/s]": len(X) / best(lambda: rm.handling_metrics(veh, X), 5)}))
elif which == "linear":
    X = designs(200000); rm.handling_metrics(veh, X[:4096], model="linear")
    print(json.dumps({"linear [designs/s]": len(X) / best(lambda: rm.handling_metrics(veh, X, model="linear"), 3)}))
elif which == "nonlinear":
    X = designs(1000); rm.handling_metrics(veh, X[:8], model="nonlinear")
    print(json.dumps({"nonlinear [sweeps/s]": len(X) / best(lambda: rm.handling_metrics(veh, X, model="nonlinear"), 3)}))
"""


def _env(tree: Path, cache: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree / "src"), NUMBA_CACHE_DIR=str(cache))
    env.pop("ROLLMATCH_NUMBA", None)
    return env


def _probe(tree, cache, which):
    out = subprocess.run([sys.executable, "-c", PROBE, which], env=_env(tree, cache),
                         capture_output=True, text=True, check=True, cwd=tempfile.gettempdir())
    return json.loads(out.stdout.strip().splitlines()[-1])


def _run(tree, cache):
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "rollmatch.cli", "run", "--out", d, "--quiet"],
                       env=_env(tree, cache), capture_output=True, check=True, cwd=d)
        return {"rollmatch run [s]": time.perf_counter() - t0}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("other", type=Path, help="the other checkout (its src/ is imported)")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--only", nargs="+", choices=("default", "linear", "nonlinear", "run"),
                    default=("default", "linear", "nonlinear", "run"), help="what to measure")
    ap.add_argument("--cache", type=Path, help="keep each tree's numba cache below this folder "
                    "(a later run starts warm)")
    args = ap.parse_args(argv)
    trees = {"this": HERE.parent, "other": args.other.resolve()}
    if args.cache:
        caches = {k: args.cache / k for k in trees}
        for c in caches.values():
            c.mkdir(parents=True, exist_ok=True)
    else:
        caches = {k: Path(tempfile.mkdtemp(prefix=f"numba-{k}-")) for k in trees}
    probes = [w for w in ("default", "linear", "nonlinear") if w in args.only]
    from _common import machine_line

    print(machine_line())
    for k in trees:  # compile each tree's kernels into its own cache, untimed
        for which in probes:
            _probe(trees[k], caches[k], which)
        if "run" in args.only:
            _run(trees[k], caches[k])
    best = {k: {} for k in trees}
    ratios = {}
    for r in range(args.rounds):
        order = list(trees) if r % 2 == 0 else list(trees)[::-1]  # each tree first in turn
        this_round = {}
        for k in order:
            got = {}
            for which in probes:
                got.update(_probe(trees[k], caches[k], which))
            if "run" in args.only:
                got.update(_run(trees[k], caches[k]))
            print(f"round {r + 1} {k}: " + ", ".join(f"{n} {v:,.1f}" for n, v in got.items()),
                  flush=True)
            this_round[k] = got
            for n, v in got.items():
                keep = min if n.endswith("[s]") else max
                best[k][n] = keep(best[k].get(n, v), v)
        for n, v in this_round["this"].items():
            ratios.setdefault(n, []).append(v / this_round["other"][n])
    import statistics

    print(f"\n| measurement | this (best) | other (best) | best / best | median of the rounds' "
          f"ratios (min–max) | load {os.getloadavg()[0]:.2f} |")
    print("|---|---|---|---|---|---|")
    for n in best["this"]:
        a, b, r = best["this"][n], best["other"][n], ratios[n]
        print(f"| {n} | {a:,.1f} | {b:,.1f} | {a / b:.3f} | {statistics.median(r):.3f} "
              f"({min(r):.3f}–{max(r):.3f}) | |")
    if args.json:
        args.json.write_text(json.dumps(best, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    sys.path.insert(0, str(HERE))
    main()
