"""Throughput and accuracy of the batched nonlinear swept-sine simulation vs a solve_ivp loop.

Run from the repository root::

    python benchmarks/bench_sweep.py [--n 1000] [--loop-n 5] [--repeats 5] [--profile] [--docs]

Prints, in one run (paper sedan, 100 km/h, the paper's sweep of Table 2 with a 4 s ring-down
tail, ``SineSweep(tail_s=4.0)``: 2048 + 409 output samples, 0–24 s):

(a) sweeps/s of :func:`rollmatch.models.nonlinear.simulate` (fixed-step RK4, ``--step``, default
    0.02 s) for ``--n`` designs uniform in 0.5×–2× of the baseline (seeded), best of
    ``--repeats``; also the full :func:`rollmatch.manoeuvres.sweep.sine_sweep` (simulation + FRF estimate +
    metrics) and ``simulate(..., workers=2)``;
(b) sweeps/s of the obvious alternative: a Python loop over ``--loop-n`` of those designs, each
    integrated by ``scipy.integrate.solve_ivp`` (RK45, rtol 1e-6, atol 1e-9, ``max_step``
    ``--max-step``, default 0.01 s = 26 steps per period at 3.8 Hz, ``t_eval`` at the output
    samples) of the same model, and the speed ratio (a)/(b);
(c) the accuracy of both against a tight reference (solve_ivp DOP853, rtol 1e-10, atol 1e-12)
    on the loop designs: max |error| of the yaw rate, roll and a_y time series relative to each
    signal's max |value|, and the relative error of the six metrics estimated from each
    (``estimate_frf`` + ``metrics_from_frf`` on the record plus tail, as ``sweep.py`` does);
(d) a step convergence table on the baseline design at 24.5°: the six metrics for step_s in
    (0.04, 0.02, 0.01, 0.005) plus the package default ``rollmatch.manoeuvres.sweep.DEFAULT_STEP_S`` and
    its half, the relative change against the next-finer step, and the error against the DOP853
    reference of the baseline. Where the package default differs from ``--step``, (a) and (c)
    also show it.

The a_y lag. ``NonlinearVehicle.derivatives(x, δ, ay_prev)`` takes the lateral acceleration of
the geometric/unsprung load transfer as an input (the model's one algebraic loop); ``simulate``
feeds it the previous RK stage's a_y. An adaptive solver needs a function of (t, x) only, so the
solve_ivp right-hand side solves the loop by a fixed-point iteration: it calls ``derivatives``
with the a_y of the previous RHS call, then again with the a_y that returned, and returns the
second derivative. The map a_y → a_y is a strong contraction (slope ~2e-4 at small slip, up to
~0.02 in the 24.5° sweep of the paper sedan), so the derivative returned is off by about
slope × |a_y2 − a_y1|; the benchmark prints the largest |a_y2 − a_y1| and slope seen. The a_y time series of the solve_ivp solutions is computed after
the solve from the states at the samples with the same iteration run to convergence.

With ``--docs`` it also prints the numbers of ``docs/nonlinear.md``: the FRF estimator
comparison at 1° (ETFE + tail, ETFE without tail, Welch H1) against the linear analytic FRF,
and the metrics at 24.5° of the linear, quasi-linear and nonlinear models.

Timings on a shared VM are noisy (back-to-back identical calls differed by up to 1.7x here), so
(a) prints the best, the median and every repeat. Below 500 sweeps/s median in (a) (or with
``--profile``) it profiles ``simulate`` for ``--n`` designs: cProfile, the wall time of each part
of one RK4 step, and the rate versus the batch size.
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import io
import os
import pstats
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import best_of, random_designs  # noqa: E402

import rollmatch as rm  # noqa: E402
from rollmatch.analysis import MODELS
from rollmatch.manoeuvres.inputs import SineSweep
from rollmatch.manoeuvres.spectral import estimate_frf, metrics_from_frf
from rollmatch.manoeuvres.sweep import DEFAULT_STEP_S, sine_sweep
from rollmatch.metrics.handling import METRIC_KEYS
from rollmatch.models.nonlinear import NonlinearVehicle
from rollmatch.models.nonlinear import time_response as simulate

#: the car of docs/nonlinear.md (the preset as first calibrated, kept so its numbers reproduce)
VEHICLE = str(Path(__file__).resolve().parents[1] / "docs" / "reference-sedan.toml")

SPEED_KMH = 100.0
U = SPEED_KMH / 3.6
SEED = 12345
TAIL_S = 4.0
TARGET_RATE = 500.0  # sweeps/s
TARGET_RATIO = 100.0  # batched / solve_ivp loop
STEPS = (0.04, 0.02, 0.01, 0.005)
SIGNALS = (("yaw_rate", "r"), ("roll", "phi"), ("lateral_acceleration", "a_y"))
SHORT = dict(zip(METRIC_KEYS, ("f1", "f2", "f3", "f4", "f5", "f6"), strict=True))


def all_of(fn, repeats=5):
    """Wall times [s] of ``repeats`` calls (the spread shows the machine's noise)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return np.array(times)


# ---------------------------------------------------------------------------------------------
# solve_ivp of the same model
# ---------------------------------------------------------------------------------------------
class FixedPointRHS:
    """f(t, x) of one design for solve_ivp, with a_y solved by two fixed-point passes.

    Records the number of calls, the largest |a_y2 − a_y1| (second minus first pass) and the
    largest contraction slope |a_y2 − a_y1| / |a_y1 − a_y_prev| seen.
    """

    def __init__(self, nv, steer):
        self.nv, self.steer = nv, steer
        self.ay = 0.0
        self.calls = 0
        self.max_step2 = 0.0
        self.max_slope = 0.0

    def __call__(self, t, x):
        d = self.steer(t)
        _, ay1 = self.nv.derivatives(x, d, self.ay)
        dx, ay2 = self.nv.derivatives(x, d, ay1)
        d1, d2 = abs(ay1 - self.ay), abs(ay2 - ay1)
        self.max_step2 = max(self.max_step2, d2)
        if d1 > 1e-9:
            self.max_slope = max(self.max_slope, d2 / d1)
        self.ay = ay2
        self.calls += 1
        return dx


def consistent_ay(veh, design, x, delta, iterations=6):
    """a_y = v' + u·r of one design at its states ``x`` (4, T), the algebraic loop iterated to
    convergence (the design repeated T times, so that ``derivatives`` sees a (4, N) batch)."""
    nv = NonlinearVehicle.from_vehicle(veh.with_designs(np.tile(design, (x.shape[1], 1))), U)
    ay = nv.lm.speed * x[1]
    for _ in range(iterations):
        _, ay = nv.derivatives(x, delta, ay)
    return ay


def solve_design(veh, design, sw, method, rtol, atol, max_step):
    """One design by solve_ivp: dict of the time series (as SimulationResult fields)."""
    nv = NonlinearVehicle.from_vehicle(veh.with_designs(design), U)
    t = sw.time()
    rhs = FixedPointRHS(nv, sw)
    sol = solve_ivp(rhs, (t[0], t[-1]), np.zeros(4), method=method, rtol=rtol, atol=atol,
                    max_step=max_step, t_eval=t)
    if sol.status != 0:
        raise RuntimeError(f"solve_ivp {method} failed: {sol.message}")
    x = sol.y
    return {
        "time": t,
        "steer": sw(t),
        "yaw_rate": x[1],
        "roll": x[2],
        "sideslip": x[0] / U,
        "lateral_acceleration": consistent_ay(veh, design, x, sw(t)),
        "nfev": rhs.calls,
        "max_step2": rhs.max_step2,
        "max_slope": rhs.max_slope,
    }


def solve_loop(veh, X, sw, method, rtol, atol, max_step):
    """Python loop over the designs: stacked time series (n, T) and solver statistics."""
    runs = [solve_design(veh, x, sw, method, rtol, atol, max_step) for x in X]
    out = {k: np.stack([r[k] for r in runs]) for k in ("yaw_rate", "roll", "sideslip",
                                                        "lateral_acceleration")}
    out["time"], out["steer"] = runs[0]["time"], runs[0]["steer"]
    out["nfev"] = int(sum(r["nfev"] for r in runs))
    out["max_step2"] = max(r["max_step2"] for r in runs)
    out["max_slope"] = max(r["max_slope"] for r in runs)
    return out


def series_of(sim):
    """The fields estimate_frf needs, from a SimulationResult."""
    return {
        "time": sim.time,
        "steer": sim.steer,
        "yaw_rate": sim.yaw_rate,
        "roll": sim.roll,
        "sideslip": sim.sideslip,
        "lateral_acceleration": sim.lateral_acceleration,
    }


def metrics_of(series, sw):
    """The six metrics from time series (record + tail), exactly as ``sine_sweep`` does."""
    t = series["time"]
    outputs = {k: series[k] for k in ("yaw_rate", "roll", "sideslip", "lateral_acceleration")}
    est = estimate_frf(t, series["steer"], outputs, f_max=min(10.0, 0.5 / (t[1] - t[0])))
    m = metrics_from_frf(est, 0.5, f_low=sw.f0_hz, f_high=sw.f_end_hz)
    return np.stack([np.asarray(getattr(m, k), dtype=float) for k in METRIC_KEYS], axis=-1)


def series_errors(test, ref):
    """Max over designs of max|y − y_ref| / max|y_ref| per signal (per design's own max)."""
    out = {}
    for k, _ in SIGNALS:
        y, yr = np.atleast_2d(test[k]), np.atleast_2d(ref[k])
        scale = np.max(np.abs(yr), axis=-1)
        out[k] = float(np.max(np.max(np.abs(y - yr), axis=-1) / scale))
    return out


def metric_errors(m, m_ref):
    """Max over designs of |m/m_ref − 1| per metric."""
    return np.max(np.abs(np.atleast_2d(m) / np.atleast_2d(m_ref) - 1), axis=0)


# ---------------------------------------------------------------------------------------------
# profile
# ---------------------------------------------------------------------------------------------
def profile_simulate(veh, X, sw, step, wall, repeats, top=22):
    """cProfile of one batched simulate call, the wall time of the parts of one RK4 step
    (``wall``: the unprofiled call [s]) and the rate versus the batch size."""
    veh_x = veh.with_designs(X)
    pr = cProfile.Profile()
    pr.enable()
    t0 = time.perf_counter()
    simulate(veh_x, sw, U, step_s=step)
    prof_wall = time.perf_counter() - t0
    pr.disable()
    buf = io.StringIO()
    pstats.Stats(pr, stream=buf).strip_dirs().sort_stats("tottime").print_stats(top)
    text = buf.getvalue()
    n = NonlinearVehicle.from_vehicle(veh_x, U).lm.shape[0]
    print(f"\n-- cProfile of simulate, {n} designs, sorted by own time (profiled wall "
          f"{prof_wall:.2f} s) --")
    print(text[text.find("   ncalls") :].rstrip())

    # parts of one step, timed in isolation at a state reached mid-sweep
    nv = NonlinearVehicle.from_vehicle(veh_x, U)
    mid = simulate(veh_x, SineSweep(duration_s=10.0, samples=1024), U, step_s=step)
    x = np.stack([mid.lateral_velocity[:, -1], mid.yaw_rate[:, -1], mid.roll[:, -1],
                  mid.roll_rate[:, -1]])
    ay = mid.lateral_acceleration[:, -1]
    d = float(sw(10.0))
    fz = np.array([nv.front.static_load, nv.front.static_load, nv.rear.static_load, nv.rear.static_load])[:, None] * np.ones((4, n))
    tan_a = np.full((4, n), 0.02)
    gam = np.full((4, n), 0.001)
    th = np.linspace(0.1, 0.9, 2).reshape(-1, 1, 1)
    n_steps = int(np.ceil(sw.time()[-1] / step - 1e-9))

    def combos():
        k = x
        return [x + 0.5 * step * k, x + 0.5 * step * k, x + step * k,
                x + (step / 6.0) * (k + 2 * k + 2 * k + k)]

    def hermite():
        h00, h10 = 2 * th**3 - 3 * th**2 + 1, th**3 - 2 * th**2 + th
        h01, h11 = -2 * th**3 + 3 * th**2, th**3 - th**2
        return h00 * x + h10 * step * x + h01 * x + h11 * step * x

    parts = [
        ("derivatives", 4, lambda: nv.derivatives(x, d, ay)),
        ("  forces", 4, lambda: nv.forces(x, d, ay)),
        ("    tyre lateral_force_from_tangent (4, N)", 4,
         lambda: nv.tire_front.lateral_force_from_tangent(fz, tan_a, gam, offsets=False)),
        ("steer(t), 3 scalar calls", 1, lambda: (sw(10.0), sw(10.01), sw(10.02))),
        ("RK4 stage/update combinations", 1, combos),
        ("Hermite dense output (~2 samples/step)", 1, hermite),
    ]
    print(f"\n-- wall time of the parts of one RK4 step, {n} designs "
          f"({n_steps} steps; unprofiled call {wall:.2f} s) --")
    print(f"{'part':<46}{'us/call':>9}{'calls/step':>11}{'s total':>9}{'% of call':>10}")
    for name, per_step, fn in parts:
        tc, _ = best_of(lambda fn=fn: [fn() for _ in range(50)], 3)
        tc /= 50
        whole = tc * per_step * n_steps
        print(f"{name:<46}{1e6 * tc:9.0f}{per_step:11d}{whole:9.3f}{100 * whole / wall:9.1f}%")
    nv1 = NonlinearVehicle.from_vehicle(rm.load_vehicle(VEHICLE), U)
    t1, _ = best_of(lambda: [nv1.derivatives(x[:, 0], d, ay[0]) for _ in range(200)], 3)
    tn, _ = best_of(lambda: [nv.derivatives(x, d, ay) for _ in range(50)], 3)
    print(f"derivatives: {1e6 * t1 / 200:.0f} us for 1 design (the fixed per-call overhead) "
          f"vs {1e6 * tn / 50:.0f} us for {n}: "
          f"{1e9 * (tn / 50 - t1 / 200) / n:.0f} ns per design and call")
    print(f"\n-- simulate rate versus batch size (best of {repeats}) --")
    print(f"{'N':>8}{'sweeps/s':>12}")
    for m in sorted({250, n, 4096}):
        Xm = random_designs(veh, m)
        tm, _ = best_of(lambda Xm=Xm: simulate(veh.with_designs(Xm), sw, U, step_s=step), repeats)
        print(f"{m:8d}{m / tm:12.1f}")


# ---------------------------------------------------------------------------------------------
# --docs: estimator comparison and model comparison
# ---------------------------------------------------------------------------------------------
def linear_tyre_vehicle(veh):
    """The paper sedan with linear tyres (as tests/test_nonlinear.py): no force saturation."""
    front = dataclasses.replace(veh.front, tire_cornering_stiffness=60000.0,
                                camber_stiffness=3000.0)
    rear = dataclasses.replace(veh.rear, tire_cornering_stiffness=55000.0, camber_stiffness=2500.0)
    return dataclasses.replace(veh, tire=None, front=front, rear=rear)


def estimator_errors(v, step, amplitude=1.0, band=(0.3, 2.0)):
    """Max gain / phase error [-, deg] over ``band`` against the linear analytic FRF."""
    keys = ("yaw_rate", "roll", "sideslip", "lateral_acceleration")
    runs = {}
    for tail in (TAIL_S, 0.0):
        sw = SineSweep(amplitude_deg=amplitude, tail_s=tail)
        sim = simulate(v, sw, U, step_s=step)
        runs[tail] = (sim, {k: getattr(sim, k) for k in keys})
    fmax = 10.0
    cases = {
        "ETFE + 4 s tail (default)": estimate_frf(runs[TAIL_S][0].time, runs[TAIL_S][0].steer,
                                                  runs[TAIL_S][1], f_max=fmax),
        "ETFE, no tail": estimate_frf(runs[0.0][0].time, runs[0.0][0].steer, runs[0.0][1],
                                      f_max=fmax),
        "Welch H1 (1024, Hann) + tail": estimate_frf(runs[TAIL_S][0].time, runs[TAIL_S][0].steer,
                                                     runs[TAIL_S][1], method="welch", f_max=fmax),
        "Welch H1 (1024, Hann), no tail": estimate_frf(runs[0.0][0].time, runs[0.0][0].steer,
                                                       runs[0.0][1], method="welch", f_max=fmax),
    }
    out = {}
    for name, est in cases.items():
        f = est.frequency_hz
        sel = (f >= band[0]) & (f <= band[1])
        h = rm.frequency_response(v, f[sel], model="linear")
        row = {}
        for k in keys:
            ratio = getattr(est, k)[sel] / getattr(h, k)
            row[k] = (float(np.max(np.abs(np.abs(ratio) - 1))),
                      float(np.max(np.abs(np.rad2deg(np.angle(ratio))))), int(sel.sum()))
        out[name] = row
    return out


def print_docs(veh, step):
    w = 34
    for label, v in (("paper sedan, Magic Formula tyre", veh),
                     ("paper sedan, linear tyre", linear_tyre_vehicle(veh))):
        print(f"\n-- FRF estimators at 1 deg, {label}: max error vs linear analytic FRF, "
              f"0.3-2 Hz --")
        print(f"{'estimator':<{w}}" + "".join(f"{s:>18}" for s in ("r", "phi", "beta", "a_y")))
        print(f"{'':<{w}}" + "".join(f"{'gain %  phase deg':>18}" for _ in range(4)))
        errs = estimator_errors(v, step)
        for name, row in errs.items():
            cells = "".join(f"{100 * g:9.3f}{p:9.3f}" for g, p, _ in row.values())
            npts = next(iter(row.values()))[2]
            print(f"{name:<{w}}{cells}   ({npts} freqs)")

    print("\n-- six metrics at 24.5 deg, 100 km/h, 0.5 Hz (handling_metrics) --")
    ms = {m: rm.handling_metrics(veh, model=m).as_array() for m in MODELS}
    print(f"{'metric':<20}" + "".join(f"{m:>14}" for m in MODELS)
          + "".join(f"{'rel ' + m[:6] + '/nl-1':>16}" for m in MODELS[:2]))
    nl = ms["nonlinear"]
    for i, k in enumerate(METRIC_KEYS):
        vals = "".join(f"{ms[m][i]:14.4f}" for m in MODELS)
        rel = "".join(f"{100 * (ms[m][i] / nl[i] - 1):15.1f}%" for m in MODELS[:2])
        print(f"{SHORT[k] + ' ' + k:<20}{vals}{rel}")
    idx5 = [0, 1, 2, 4, 5]
    for m in MODELS[:2]:
        d6 = np.mean(np.abs(ms[m] / nl - 1))
        d5 = np.mean(np.abs(ms[m][idx5] / nl[idx5] - 1))
        print(f"mean |{m}/nonlinear - 1|: all six {100 * d6:.1f} %, f1 f2 f3 f5 f6 "
              f"{100 * d5:.1f} %")


# ---------------------------------------------------------------------------------------------
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=1000, help="designs for the batched runs")
    ap.add_argument("--loop-n", type=int, default=5, help="designs for the solve_ivp loop")
    ap.add_argument("--repeats", type=int, default=5, help="timing repeats (best of)")
    ap.add_argument("--step", type=float, default=0.02, help="RK4 step of simulate [s]")
    ap.add_argument("--max-step", type=float, default=0.01, help="solve_ivp max_step [s]")
    ap.add_argument("--profile", action="store_true", help="profile even above the target")
    ap.add_argument("--docs", action="store_true", help="also print the docs/nonlinear.md data")
    args = ap.parse_args(argv)

    veh = rm.load_vehicle(VEHICLE)
    X = random_designs(veh, args.n)
    veh_x = veh.with_designs(X)
    sw = SineSweep(tail_s=TAIL_S)
    t = sw.time()
    simulate(veh.with_designs(X[:8]), sw, U, step_s=args.step)  # warm-up

    # (a) batched RK4; full sine_sweep; two threads
    times_sim = all_of(lambda: simulate(veh_x, sw, U, step_s=args.step), args.repeats)
    t_sim = float(np.min(times_sim))
    rate_sim = args.n / t_sim
    rates_sim = np.sort(args.n / times_sim)
    t_sweep, _ = best_of(
        lambda: sine_sweep(veh, designs=X, sweep=SineSweep(), tail_s=TAIL_S, step_s=args.step),
        args.repeats,
    )
    rate_sweep = args.n / t_sweep
    t_w2, _ = best_of(lambda: simulate(veh_x, sw, U, step_s=args.step, workers=2), args.repeats)
    rate_w2 = args.n / t_w2
    other = DEFAULT_STEP_S != args.step  # the package default differs from --step
    if other:
        rates_def = np.sort(
            args.n / all_of(lambda: simulate(veh_x, sw, U, step_s=DEFAULT_STEP_S), args.repeats)
        )

    # (b) solve_ivp RK45 loop (timed once: it is slow and steady)
    X_loop = X[: args.loop_n]
    t0 = time.perf_counter()
    ivp = solve_loop(veh, X_loop, sw, "RK45", 1e-6, 1e-9, args.max_step)
    t_loop = time.perf_counter() - t0
    rate_loop = args.loop_n / t_loop

    # (c) accuracy against DOP853 on the loop designs
    t0 = time.perf_counter()
    ref = solve_loop(veh, X_loop, sw, "DOP853", 1e-10, 1e-12, args.max_step)
    t_ref = time.perf_counter() - t0
    rk4 = series_of(simulate(veh.with_designs(X_loop), sw, U, step_s=args.step))
    e_rk4, e_ivp = series_errors(rk4, ref), series_errors(ivp, ref)
    m_ref = metrics_of(ref, sw)
    me_rk4, me_ivp = (
        metric_errors(metrics_of(rk4, sw), m_ref),
        metric_errors(metrics_of(ivp, sw), m_ref),
    )
    if other:
        rk4_def = series_of(simulate(veh.with_designs(X_loop), sw, U, step_s=DEFAULT_STEP_S))
        e_def = series_errors(rk4_def, ref)
        me_def = metric_errors(metrics_of(rk4_def, sw), m_ref)

    # (d) convergence on the baseline design
    steps = sorted(set(STEPS) | {DEFAULT_STEP_S, DEFAULT_STEP_S / 2}, reverse=True)
    conv = {h: sine_sweep(veh, step_s=h, tail_s=TAIL_S) for h in steps}
    base_ref = solve_loop(veh, veh.design()[None], sw, "DOP853", 1e-10, 1e-12, args.max_step)
    m_base_ref = metrics_of(base_ref, sw)[0]

    # ---- report
    print(f"rollmatch {rm.__version__}, numpy {np.__version__}, {VEHICLE} @ {SPEED_KMH:g} km/h")
    print(f"sweep: SineSweep(tail_s={TAIL_S}) = Table 2 (24.5 deg, 0.2->3.8 Hz at 0.2 Hz/s from "
          f"2 s, 2048 samples / 20 s) + {t.size - 2048} tail samples, t = 0..{t[-1]:.2f} s")
    print(f"designs: uniform 0.5x-2x of baseline {veh.design().tolist()}, seed {SEED}")
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"{os.cpu_count()} CPUs, load average at the end {load} (other jobs skew timings)\n")
    w = 62
    print(f"{'quantity':<{w}}{'value':>14}")
    print("-" * (w + 14))
    print(f"{f'(a) simulate RK4 h={args.step:g} s, N={args.n}, best of {args.repeats} [sweeps/s]':<{w}}"
          f"{rate_sim:14,.1f}")
    print(f"{'    wall time [s]':<{w}}{t_sim:14.3f}")
    print(f"{'    median of the repeats [sweeps/s]':<{w}}{np.median(rates_sim):14,.1f}")
    print(f"{'    all repeats [sweeps/s]':<{w}}{' '.join(f'{r:.0f}' for r in rates_sim):>14}")
    print(f"{'    full sine_sweep (sim + FRF + metrics) [sweeps/s]':<{w}}{rate_sweep:14,.1f}")
    print(f"{'    simulate(..., workers=2) [sweeps/s]':<{w}}{rate_w2:14,.1f}")
    if other:
        lbl = f"    at the package default step {DEFAULT_STEP_S:g} s: best / median [sweeps/s]"
        print(f"{lbl:<{w}}{f'{rates_def[-1]:.1f} / {np.median(rates_def):.1f}':>14}")
    lbl = f"(b) solve_ivp RK45 loop, n={args.loop_n}, max_step {args.max_step:g} s [sweeps/s]"
    print(f"{lbl:<{w}}{rate_loop:14,.3f}")
    print(f"{'    wall time [s]':<{w}}{t_loop:14.2f}")
    print(f"{'    RHS calls per design (2 derivatives calls each)':<{w}}"
          f"{ivp['nfev'] / args.loop_n:14,.0f}")
    print(f"{'    fixed point: max |a_y2 - a_y1| [m/s^2]':<{w}}{ivp['max_step2']:14.2e}")
    print(f"{'    fixed point: max contraction slope [-]':<{w}}{ivp['max_slope']:14.2e}")
    print(f"{'    speed ratio (a)/(b) simulate / loop':<{w}}{rate_sim / rate_loop:14,.0f}")
    print(f"{'    speed ratio full sine_sweep / loop':<{w}}{rate_sweep / rate_loop:14,.0f}")
    print(f"{'    reference DOP853 rtol 1e-10: wall time per design [s]':<{w}}"
          f"{t_ref / args.loop_n:14.1f}")
    print(f"{'    reference: RHS calls per design':<{w}}{ref['nfev'] / args.loop_n:14,.0f}")
    print(f"{'    reference: fixed point max |a_y2 - a_y1| [m/s^2]':<{w}}{ref['max_step2']:14.2e}")

    print(f"\n(c) accuracy vs DOP853 (rtol 1e-10), worst of the {args.loop_n} loop designs")
    print(f"{'quantity':<36}{'RK4 h=' + format(args.step, 'g'):>14}{'RK45 1e-6':>14}"
          f"{'RK4 <= RK45':>14}"
          + (f"{'RK4 h=' + format(DEFAULT_STEP_S, 'g') + ' (default)':>24}" if other else ""))
    holds = []
    for k, s in SIGNALS:
        ok = e_rk4[k] <= e_ivp[k]
        holds.append(ok)
        print(f"{'max|err|/max|' + s + '|':<36}{e_rk4[k]:14.2e}{e_ivp[k]:14.2e}{str(ok):>14}"
              + (f"{e_def[k]:24.2e}" if other else ""))
    for i, k in enumerate(METRIC_KEYS):
        ok = me_rk4[i] <= me_ivp[i]
        holds.append(ok)
        print(f"{'|' + SHORT[k] + '/ref-1| ' + k:<36}{me_rk4[i]:14.2e}{me_ivp[i]:14.2e}"
              f"{str(ok):>14}" + (f"{me_def[i]:24.2e}" if other else ""))
    worst_rk4 = max(max(e_rk4.values()), float(np.max(me_rk4)))
    worst_ivp = max(max(e_ivp.values()), float(np.max(me_ivp)))
    print(f"{'worst of all the above':<36}{worst_rk4:14.2e}{worst_ivp:14.2e}"
          f"{str(worst_rk4 <= worst_ivp):>14}")

    # (c') the loop at a tolerance that is no more accurate than the batched RK4: the fair
    # "equal accuracy" comparison (RK45 limited by max_step: the loosest rtol is not free)
    print("\n(c') solve_ivp RK45 loop loosened until it is no more accurate than RK4")
    for rtol, max_step in ((1e-4, 0.05), (1e-3, 0.05), (1e-2, 0.1)):
        t0 = time.perf_counter()
        loose = solve_loop(veh, X_loop, sw, "RK45", rtol, rtol * 1e-3, max_step)
        t_loose = time.perf_counter() - t0
        e_l = series_errors(loose, ref)
        me_l = metric_errors(metrics_of(loose, sw), m_ref)
        worst_l = max(max(e_l.values()), float(np.max(me_l)))
        rate_l = args.loop_n / t_loose
        print(f"  rtol {rtol:g}, max_step {max_step:g} s: {rate_l:.3f} sweeps/s, worst error "
              f"{worst_l:.2e} (RK4 {worst_rk4:.2e}) -> RK4 at equal or better accuracy: "
              f"{worst_rk4 <= worst_l}; speed ratio {rate_sim / rate_l:,.0f}x")

    print("\n(d) step convergence, baseline design, 24.5 deg (sine_sweep, 4 s tail)")
    hdr = "".join(f"{SHORT[k]:>11}" for k in METRIC_KEYS)
    print(f"{'step_s':<11}{hdr}{'max rel chg':>13}{'max|err| ts':>13}")
    rows = {h: conv[h].metrics.as_array() for h in steps}
    for j, h in enumerate(steps):
        vals = "".join(f"{v:11.5f}" for v in rows[h])
        print(f"{h:<11g}{vals}")
        if j + 1 < len(steps):
            rel = rows[h] / rows[steps[j + 1]] - 1
            cells = "".join(f"{100 * r:10.4f}%" for r in rel)
            print(
                f"{'  vs ' + format(steps[j + 1], 'g'):<11}{cells}{100 * np.max(np.abs(rel)):12.4f}%"
            )
        rel_ref = rows[h] / m_base_ref - 1
        sim_h = simulate(veh, sw, U, step_s=h)
        ts = max(series_errors(series_of(sim_h), base_ref).values())
        cells = "".join(f"{100 * r:10.4f}%" for r in rel_ref)
        print(f"{'  vs ref':<11}{cells}{100 * np.max(np.abs(rel_ref)):12.4f}%{ts:13.2e}")
    vals = "".join(f"{v:11.5f}" for v in m_base_ref)
    print(f"{'DOP853':<11}{vals}")
    for h in dict.fromkeys((args.step, DEFAULT_STEP_S)):
        half = np.max(np.abs(rows[h] / rows[h / 2] - 1)) if h / 2 in rows else np.nan
        lbl = "package default" if h == DEFAULT_STEP_S else "--step"
        print(f"halving {lbl} {h:g} s -> {h / 2:g} s changes the metrics by at most "
              f"{100 * half:.4f} % ({'<' if half < 1e-3 else '>='} 0.1 %)")

    print("\ntargets")
    med = float(np.median(rates_sim))
    verdict = (
        "MET"
        if med >= TARGET_RATE
        else (
            "NOT MET" if rate_sim < TARGET_RATE else "MET by the best repeat only, not the median"
        )
    )
    print(f"  simulate >= {TARGET_RATE:g} sweeps/s: best {rate_sim:,.1f}, median {med:,.1f} -> "
          f"{verdict}")
    print(f"  >= {TARGET_RATIO:g}x the solve_ivp loop: {rate_sim / rate_loop:,.0f}x -> "
          f"{'MET' if rate_sim / rate_loop >= TARGET_RATIO else 'NOT MET'}")
    print(f"  equal or better accuracy than RK45 rtol 1e-6 (every row of (c)): "
          f"{'HOLDS' if all(holds) else 'DOES NOT HOLD'} ({sum(holds)}/{len(holds)} rows)")

    if args.docs:
        print_docs(veh, args.step)
    if med < TARGET_RATE or args.profile:
        if med < TARGET_RATE:
            print(f"\nsimulate median rate {med:,.1f}/s is below {TARGET_RATE:g}/s: profiling")
        profile_simulate(veh, X, sw, args.step, t_sim, args.repeats)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
