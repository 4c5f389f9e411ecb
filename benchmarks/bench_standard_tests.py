"""Throughput of the standard handling tests, the public calls beside the obvious alternative
(a per-design loop of scipy), side by side in one run.

Run from the repository root::

    python benchmarks/bench_standard_tests.py [--quick] [--json FILE]

Rows (designs uniform in 0.5×–2× of the paper sedan's four stiffnesses, seed 12345):

* ISO 7401 step steer, linear: ``rm.step_steer(..., model="linear")`` vs a loop of
  ``scipy.signal.lsim`` of each design's transfer functions (same values);
* ISO 7401 step steer, nonlinear: ``rm.step_steer(...)`` (0.4 g, 80 km/h, 4.2 s record) vs a
  loop of ``scipy.integrate.solve_ivp`` (RK45, rtol 1e-6) of each design's numpy model;
* ISO 4138 steady-state circular, 20 points to the limit: ``rm.steady_state_circular(...)``
  vs a loop of ``scipy.optimize.root`` at each point and in the limit's bisection;
* sine with dwell, one amplitude (6.5 A): ``rm.sine_with_dwell(..., amplitude_factor=6.5)``
  vs a loop of ``solve_ivp`` per design.

The public calls are timed after a first call (compilation excluded: the first-run compile
is the cold-start benchmark's, ``run_all.py``); the loops on a few designs (their rate does
not depend on the batch). The machine line gives the CPU, its cores, the load and numba's
threading layer.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from _common import best_of, machine_line, random_designs  # noqa: E402

import rollmatch as rm  # noqa: E402
from rollmatch.models.nonlinear import NonlinearVehicle  # noqa: E402


def _rate(fn, n, repeats=2):
    fn_small = fn  # the first call compiles (excluded)
    fn_small()
    t, _ = best_of(fn, repeats)
    return n / t


def _loop_lsim(veh, X):
    from scipy import signal

    from rollmatch.models.linear import linear_model, transfer_functions

    t = np.arange(0.0, 4.1, 0.005)
    for x in X:
        tf = transfer_functions(linear_model(veh.with_designs(x), 80 / 3.6))
        steer = np.clip(t / 0.15, 0, 1)
        for k in ("yaw_rate", "lateral_acceleration", "roll"):
            signal.lsim((getattr(tf, k)[::-1], tf.den[::-1]), steer, t)


def _ivp(nv, steer, t_end):
    from scipy.integrate import solve_ivp

    u = float(nv.lm.speed)
    ay = [0.0]

    def f(t, x):
        d, a = nv.derivatives(x, steer(t), ay[0])
        ay[0] = a
        return d

    return solve_ivp(f, (0.0, t_end), np.zeros(4), rtol=1e-6, atol=1e-9, max_step=0.02,
                     t_eval=np.arange(0.0, t_end, 0.005)), u


def _loop_step(veh, X):
    for x in X:
        nv = NonlinearVehicle.from_vehicle(veh.with_designs(x), 80 / 3.6)
        amp = np.deg2rad(25.0)
        _ivp(nv, lambda t, a=amp: a * np.clip((t - 0.2) / 0.15, 0, 1), 4.3)


def _loop_dwell(veh, X):
    steer = rm.SineWithDwell(amplitude_deg=120.0)
    for x in X:
        nv = NonlinearVehicle.from_vehicle(veh.with_designs(x), 80 / 3.6)
        _ivp(nv, lambda t: float(steer(t)), float(steer.time()[-1]))


def _loop_circular(veh, X, points=20):
    from scipy.optimize import root

    from rollmatch.models.nonlinear import with_speed

    R = 100.0

    def solve(nv, ay, z0):
        u = np.sqrt(ay * R)
        r = u / R
        nvu = with_speed(nv, u)

        def f(z):
            d, _ = nvu.derivatives(np.array([z[0], r, z[1], 0.0]), z[2], u * r)
            return [d[0], d[1], d[3]]

        return root(f, z0, tol=1e-11)

    for x in X:
        nv = NonlinearVehicle.from_vehicle(veh.with_designs(x), 20.0)

        z = np.array([0.0, 0.0, 0.5])
        lo, hi = 0.5, None
        ay = 0.5
        while hi is None and ay < 20:  # the obvious way: march in a_y, then bisect
            sol = solve(nv, ay, z)
            if sol.success:
                lo, z = ay, sol.x
                ay += 1.0
            else:
                hi = ay
        for _ in range(9):
            mid = 0.5 * (lo + hi)
            sol = solve(nv, mid, z)
            if sol.success:
                lo, z = mid, sol.x
            else:
                hi = mid
        z = np.array([0.0, 0.0, 0.5])
        for a in np.linspace(lo / points, lo, points):
            sol = solve(nv, a, z)
            z = sol.x


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="Smaller batches.")
    ap.add_argument("--json", default=None, help="Write the table as JSON to this file.")
    args = ap.parse_args(argv)
    veh = rm.load_vehicle("paper-sedan")
    big = 20000 if args.quick else 100000
    mid = 1000 if args.quick else 4000
    few = 3
    print(machine_line())
    rows = []

    def row(name, n, call, loop, loop_n=few):
        rate = _rate(call, n)
        X = random_designs(veh, loop_n, seed=7)
        t0 = time.perf_counter()
        loop(veh, X)
        loop_rate = loop_n / (time.perf_counter() - t0)
        rows.append({"test": name, "designs": n, "designs_per_s": rate,
                     "loop_designs_per_s": loop_rate, "speedup": rate / loop_rate})
        print(f"{name:44s} {n:7d} designs  {rate:10.0f}/s   scipy loop {loop_rate:8.2f}/s   "
              f"x{rate / loop_rate:,.0f}", flush=True)

    Xb = random_designs(veh, big)
    Xm = random_designs(veh, mid)
    row("step steer, linear (closed form)", big,
        lambda: rm.step_steer(veh, Xb, model="linear"), _loop_lsim, 20)
    row("step steer, nonlinear (0.4 g)", mid, lambda: rm.step_steer(veh, Xm), _loop_step)
    row("steady-state circular, 20 points to the limit", mid,
        lambda: rm.steady_state_circular(veh, Xm, points=20), _loop_circular, 2)
    row("sine with dwell, one amplitude (6.5 A)", mid,
        lambda: rm.sine_with_dwell(veh, Xm, amplitude_factor=6.5), _loop_dwell)
    if args.json:
        Path(args.json).write_text(json.dumps({"machine": machine_line(), "rows": rows},
                                              indent=2) + "\n", encoding="utf-8")
    return rows


if __name__ == "__main__":
    main()
