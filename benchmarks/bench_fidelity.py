"""Accuracy of the default fidelity (the quasi-linear model, a per-frequency describing
function) against the nonlinear model's stepped sine, the reference of the metrics.

Run from the repository root::

    python benchmarks/bench_fidelity.py [--markdown FILE]

Designs: the paper-sedan baseline, all four stiffnesses ×1.2 and ×0.8 (the paper's Solutions
2 and 3), and a scrambled Sobol sample of 32 designs uniform in the 0.5×–2× box (seed 12345).
For each design and metric it prints the relative error of the quasi-linear metric against
the stepped sine's (``handling_metrics(..., model="nonlinear", method="stepped")``, 24.5°,
100 km/h), the largest and mean error over all designs, and the same for the quasi-linear
model with its operating point frozen at 0.5 Hz for the whole curve (the former default), and
writes them as Markdown (``docs/quasi-linear.md`` holds the output; ``tests/test_docs.py``
reruns it). About 20 s.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy.stats import qmc

import rollmatch as rm
from rollmatch.metrics.handling import yaw_resonance
from rollmatch.models.linear import transfer_functions
from rollmatch.models.quasilinear import in_phase_model

SEED = 12345
N_SOBOL = 32
SHORT = ("f1", "f2", "f3", "f4", "f5", "f6")


def designs(veh):
    """Named designs and the Sobol sample, rows in file units."""
    b = veh.design()
    s = qmc.Sobol(4, scramble=True, seed=SEED).random(N_SOBOL)
    X = np.vstack([b, 1.2 * b, 0.8 * b, b * (0.5 + 1.5 * s)])
    names = ["baseline", "x1.2", "x0.8"] + [f"sobol {i}" for i in range(N_SOBOL)]
    return names, X


def errors(veh, X):
    """Relative errors [%] of the quasi-linear metrics against the stepped sine (rows per
    design), and of the frozen-operating-point f4."""
    q = rm.handling_metrics(veh, X).as_array()
    s = rm.handling_metrics(veh, X, model="nonlinear", method="stepped").as_array()
    one, _ = in_phase_model(veh.with_designs(X), 100 / 3.6, np.deg2rad(24.5))
    tf = transfer_functions(one)
    f4_one = yaw_resonance(tf.yaw_rate, tf.den)
    return 100 * (q / s - 1), 100 * (f4_one / s[:, 3] - 1)


def _pc(x):
    return ("+" if x >= 0 else "−") + f"{abs(x):.2f} %"


def markdown(names, err, err_one):
    """The tables of ``docs/quasi-linear.md``."""
    head = "| " + " | ".join(SHORT) + " |"
    out = ["| over the 35 designs | " + head[2:], "|---" * 7 + "|"]
    out.append("| largest \\|error\\| | " + " | ".join(f"{x:.2f} %" for x in np.abs(err).max(0))
               + " |")
    out.append("| mean error | " + " | ".join(_pc(x) for x in err.mean(0)) + " |")
    out.append(f"| f4 with the operating point frozen at 0.5 Hz: largest \\|error\\| "
               f"| | | | {np.abs(err_one).max():.2f} % | | |")
    out += ["", "| design | " + head[2:], "|---" * 7 + "|"]
    for name, row in zip(names, err, strict=True):
        out.append(f"| {name} | " + " | ".join(_pc(x) for x in row) + " |")
    return "\n".join(out) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--markdown", type=Path, help="write the tables to this file")
    args = ap.parse_args(argv)
    veh = rm.load_vehicle("paper-sedan")
    names, X = designs(veh)
    err, err_one = errors(veh, X)
    text = markdown(names, err, err_one)
    if args.markdown:
        args.markdown.write_text(text, encoding="utf-8")
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
