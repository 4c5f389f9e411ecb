"""Speed of the batched suspension-kinematics solve against a per-point
``scipy.optimize.fsolve`` loop, side by side in one run.

Run from the repository root::

    python benchmarks/bench_kinematics.py [--n 10000] [--loop-n 50]

Prints, for the double wishbone and the five-link multilink of ``tests/test_kinematics.py``
with every hardpoint moved by N(0, 5 mm) (seeded), 41 travel points over ±80 mm:

- ``solve_kinematics`` (the public call: solve and every output curve) for ``--n`` geometries,
  best of 3, with the compiled kernel (numba; its first-call compile time printed) and with the
  numpy reference;
- a Python loop over ``--loop-n`` geometries × 41 points, each solved by ``fsolve`` (its own
  numerical Jacobian) on the same nine equations from the same start;
- their ratios and the largest wheel-centre difference between the batched solve and the loop.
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

from test_kinematics import corner, multilink  # noqa: E402

from rollmatch.physics.kinematics import _frame_coefficients, solve_kinematics  # noqa: E402

SEED = 12345
TRAVEL = np.linspace(-0.08, 0.08, 41)


def geometries(make, n):
    g = make()
    rng = np.random.default_rng(SEED)
    return type(g)({k: v + rng.normal(0.0, 0.005, (n, 3)) for k, v in g.points.items()})


def fsolve_point(geom, points, travel):
    """One geometry at one travel by fsolve: the wheel centre [m]."""
    tri = [points["wheel_center"], points["spindle"], points[geom.STEER]]
    abc = [_frame_coefficients(*tri, points[u]) for _, u in geom.LINKS]
    rod2 = [np.sum((points[u] - points[c]) ** 2) for c, u in geom.LINKS]
    side2 = [np.sum((tri[1] - tri[0]) ** 2), np.sum((tri[2] - tri[0]) ** 2),
             np.sum((tri[2] - tri[1]) ** 2)]

    def fun(z):
        o, p, q = z[0:3], z[3:6], z[6:9]
        u, v = p - o, q - o
        res = [u @ u - side2[0], v @ v - side2[1], (q - p) @ (q - p) - side2[2]]
        for (c, _), k, l2 in zip(geom.LINKS, abc, rod2, strict=True):
            x = o + k[0] * u + k[1] * v + k[2] * np.cross(u, v)
            res.append(np.sum((x - points[c]) ** 2) - l2)
        res.append(o[2] - tri[0][2] - travel)
        return res

    z0 = np.concatenate([t + [0.0, 0.0, travel] for t in tri])
    return fsolve(fun, z0, xtol=1e-12)[0:3]


def timed(fn, repeats=3):
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=10_000, help="geometries for the batched solve")
    ap.add_argument("--loop-n", type=int, default=50, help="geometries for the fsolve loop")
    args = ap.parse_args(argv)
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"{os.cpu_count()} CPUs, load {load}; {args.n} geometries x {TRAVEL.size} travel points")
    t0 = time.perf_counter()
    solve_kinematics(geometries(corner, 200), TRAVEL, path="numba")
    print(f"numba kernel: first call (compile or load from cache) {time.perf_counter() - t0:.2f} s")
    for name, make in (("double wishbone", corner), ("multilink", multilink)):
        G = geometries(make, args.n)
        pts = args.n * TRAVEL.size
        t_nb, k = timed(lambda G=G: solve_kinematics(G, TRAVEL, path="numba"))
        t_np, k_np = timed(lambda G=G: solve_kinematics(G, TRAVEL, path="numpy"), 1)
        t0 = time.perf_counter()
        diff = 0.0
        for i in range(args.loop_n):
            p = {nm: v[i] for nm, v in G.points.items()}
            for j, t in enumerate(TRAVEL):
                wc = fsolve_point(G, p, t)
                diff = max(diff, float(np.max(np.abs(wc - k.wheel_center[i, j]))))
        t_loop = time.perf_counter() - t0
        rate_loop = args.loop_n * TRAVEL.size / t_loop
        agree = float(np.max(np.abs(k.wheel_center - k_np.wheel_center)))
        print(f"\n{name}:")
        print(f"  solve_kinematics, numba: {t_nb:.3f} s (best of 3), {pts / t_nb:,.0f} points/s")
        print(f"  solve_kinematics, numpy: {t_np:.3f} s, {pts / t_np:,.0f} points/s "
              f"(numba {t_np / t_nb:.1f}x faster; wheel centres within {agree:.1e} m)")
        print(f"  fsolve loop: {args.loop_n} x {TRAVEL.size} points in {t_loop:.2f} s: "
              f"{rate_loop:,.0f} points/s")
        print(f"  ratio numba / loop: {pts / t_nb / rate_loop:,.0f}; "
              f"numpy / loop: {pts / t_np / rate_loop:,.0f}")
        print(f"  largest wheel-centre difference to the loop: {diff:.2e} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
