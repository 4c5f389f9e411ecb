"""Speed of the batched double-wishbone solve against a per-point ``scipy.optimize.fsolve``
loop, side by side in one run.

Run from the repository root::

    python benchmarks/bench_kinematics.py [--n 10000] [--loop-n 50]

Prints: geometries × travel points per second of ``solve_double_wishbone`` for ``--n``
geometries (the typical corner of ``tests/test_kinematics.py`` with every hardpoint moved by
N(0, 5 mm), seeded) at 41 travel points over ±80 mm; the same for a Python loop over
``--loop-n`` geometries × 41 points, each solved by ``fsolve`` (its own numerical Jacobian) on
the same nine equations from the same start; their ratio; and the largest difference of the
wheel-centre positions between the two.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import fsolve

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_kinematics import corner  # noqa: E402

from rollmatch.kinematics import (  # noqa: E402
    _CARRIED,
    _LINKS,
    _MOVING,
    DoubleWishbone,
    _carried,
    _frame_coefficients,
    solve_double_wishbone,
)

SEED = 12345
TRAVEL = np.linspace(-0.08, 0.08, 41)


def geometries(n):
    g = corner()
    rng = np.random.default_rng(SEED)
    return DoubleWishbone({k: v + rng.normal(0.0, 0.005, (n, 3)) for k, v in g.points.items()})


def fsolve_point(points, travel):
    """One geometry at one travel by fsolve: the wheel centre [m]."""
    abc = _frame_coefficients(*(points[n] for n in _CARRIED["wheel_center"]),
                              points["wheel_center"])  # fmt: skip
    l2 = [np.sum((points[a] - points[b]) ** 2) for a, b in _LINKS]

    def fun(z):
        x = {k: z[3 * i : 3 * i + 3] for i, k in enumerate(_MOVING)}
        res = [np.sum((x.get(a, points[a]) - x.get(b, points[b])) ** 2) - sq
               for (a, b), sq in zip(_LINKS, l2, strict=True)]  # fmt: skip
        wc = _carried(x["lower_ball"], x["upper_ball"], x["tie_rod_outer"], abc)
        res.append(wc[2] - points["wheel_center"][2] - travel)
        return res

    z0 = np.concatenate([points[k] + [0.0, 0.0, travel] for k in _MOVING])
    z = fsolve(fun, z0, xtol=1e-12)
    x = {k: z[3 * i : 3 * i + 3] for i, k in enumerate(_MOVING)}
    return _carried(x["lower_ball"], x["upper_ball"], x["tie_rod_outer"], abc)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=10_000, help="geometries for the batched solve")
    ap.add_argument("--loop-n", type=int, default=50, help="geometries for the fsolve loop")
    args = ap.parse_args(argv)
    G = geometries(args.n)
    solve_double_wishbone(geometries(8), TRAVEL)  # warm-up
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        k = solve_double_wishbone(G, TRAVEL)
        best = min(best, time.perf_counter() - t0)
    rate = args.n * TRAVEL.size / best
    t0 = time.perf_counter()
    diff = 0.0
    for i in range(args.loop_n):
        pts = {name: p[i] for name, p in G.points.items()}
        for j, t in enumerate(TRAVEL):
            wc = fsolve_point(pts, t)
            diff = max(diff, float(np.max(np.abs(wc - k.wheel_center[i, j]))))
    t_loop = time.perf_counter() - t0
    rate_loop = args.loop_n * TRAVEL.size / t_loop
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"{os.cpu_count()} CPUs, load {load}")
    print(f"batched: {args.n} geometries x {TRAVEL.size} points in {best:.2f} s (best of 3): "
          f"{rate:,.0f} points/s")  # fmt: skip
    print(f"fsolve loop: {args.loop_n} x {TRAVEL.size} points in {t_loop:.2f} s: "
          f"{rate_loop:,.0f} points/s")  # fmt: skip
    print(f"ratio batched / loop: {rate / rate_loop:,.0f}")
    print(f"largest wheel-centre difference: {diff:.2e} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
