"""One table of every benchmark of rollmatch, each measured side by side in this run.

    python benchmarks/run_all.py [--quick] [--markdown FILE] [--json FILE]

Rows: the public calls beside their numpy reference paths (the compiled kernels off): the six
metrics (linear, vs a per-design scipy freqresp loop too; default fidelity) and the nonlinear
swept-sine metrics (vs a per-design solve_ivp loop too); `rollmatch run` in a fresh process; optimize wall time (pop 100 x gen 200, quasi-linear); explore throughput and
peak memory; dask LocalCluster (2 workers) vs one local process for the nonlinear sweep at
several chunk sizes; suspension kinematics (10,000 geometries x 41 points) vs a per-point
fsolve loop; cold start: a fresh process's first `rollmatch metrics`, and the first large
default-fidelity call with the compiled kernels' disk cache empty (compile) and filled (load).
Prints the machine's core count and load; ``--markdown`` / ``--json`` also write the table so
that the next change can be compared with this one.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))  # the reference state-space model

import rollmatch as rm  # noqa: E402


def best_of(fn, repeats=3):
    best = np.inf
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def designs(veh, n, seed=12345):
    return veh.design() * np.random.default_rng(seed).uniform(0.5, 2.0, (n, 4))


class numpy_reference:
    """Within: every compiled kernel off (their thresholds out of reach, the nonlinear
    integration's dispatch returning None), so the public calls run their numpy references."""

    #: the kernels of the public calls measured here (the swept sine's fit stays compiled)
    KERNELS = ("metrics.metrics", "linear.coefficients", "quasilinear.metric_point",
               "linear.response", "tires.harmonic")

    def __enter__(self):
        from rollmatch._kernels.policy import NUMBA_MIN
        from rollmatch.models import nonlinear

        self.thresholds = dict(NUMBA_MIN)
        NUMBA_MIN.update(dict.fromkeys(self.KERNELS, 10**15))
        self.saved = (nonlinear, nonlinear._compiled_integration)
        nonlinear._compiled_integration = lambda *a, **kw: None
        return self

    def __exit__(self, *exc):
        from rollmatch._kernels.policy import NUMBA_MIN

        NUMBA_MIN.update(self.thresholds)
        self.saved[0]._compiled_integration = self.saved[1]


def bench_metrics(veh, quick):
    import _statespace as ss

    from rollmatch.models.linear import linear_model

    n = 50_000 if quick else 200_000
    X = designs(veh, n)
    rm.handling_metrics(veh, X[:4096], model="linear")  # load the kernels
    t_b, _ = best_of(lambda: rm.handling_metrics(veh, X, model="linear"), 5)
    with numpy_reference():
        t_r, _ = best_of(lambda: rm.handling_metrics(veh, X, model="linear"))
    grid = ss.frequency_grid()
    Xl = X[: 100 if quick else 300]

    def loop():
        out = []
        for x in Xl:
            m = linear_model(veh.with_designs(x), 100 / 3.6)
            out.append(ss.metrics_from_grid(grid, ss.frf(m, grid)))
        return out

    t_l, _ = best_of(loop, 1 if quick else 3)
    rate_b, rate_l = n / t_b, len(Xl) / t_l
    nq = n // 10
    rm.handling_metrics(veh, X[:256])  # load the kernels
    t_q, _ = best_of(lambda: rm.handling_metrics(veh, X[:nq]), 5)
    nr = nq // 4
    with numpy_reference():
        t_qr, _ = best_of(lambda: rm.handling_metrics(veh, X[:nr]), 1)
    # the stepped sine, the nonlinear reference: cost per design and frequency
    Xs, fs = X[:8], np.array([0.2, 0.35, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0])
    t_s, _ = best_of(lambda: rm.stepped_sine(veh, fs, designs=Xs), 1)
    return [(f"handling_metrics(model='linear'), {n:,} designs (six metrics, exact peak, "
             "companions)", f"{rate_b:,.0f} designs/s"),
            ("  the same, numpy reference path", f"{n / t_r:,.0f} designs/s "
             f"(compiled {t_r / t_b:.1f} x)"),
            ("  per-design freqresp loop (400 pts)", f"{rate_l:,.0f} designs/s"),
            ("  ratio batched / loop", f"{rate_b / rate_l:,.0f} x"),
            (f"handling_metrics() default fidelity (quasi-linear), {nq:,} designs",
             f"{nq / t_q:,.0f} designs/s"),
            (f"  the same, numpy reference path ({nr:,} designs)",
             f"{nr / t_qr:,.0f} designs/s (compiled {(nq / t_q) / (nr / t_qr):.1f} x)"),
            ("stepped sine (24.5 deg, 8 designs x 8 frequencies)",
             f"{1e3 * t_s / (len(Xs) * fs.size):,.1f} ms per design and frequency")]


def bench_sweep(veh, quick):
    from rollmatch.manoeuvres.inputs import SineSweep
    from rollmatch.models.nonlinear import NonlinearVehicle
    from rollmatch.models.nonlinear import time_response as simulate

    n = 200 if quick else 1000
    X = designs(veh, n)
    sw = SineSweep(tail_s=4.0)
    rm.handling_metrics(veh, X[:8], model="nonlinear")  # load the kernel
    t_m, _ = best_of(lambda: rm.handling_metrics(veh, X, model="nonlinear"), 5)
    t_b, _ = best_of(lambda: simulate(veh.with_designs(X), sw, 100 / 3.6), 3)
    # the compiled RK4 one design and one wheel at a time
    simulate(veh.with_designs(X[:8]), sw, 100 / 3.6, path="numba-wheels")
    t_w, _ = best_of(lambda: simulate(veh.with_designs(X), sw, 100 / 3.6, path="numba-wheels"),
                     3)
    nr = n // 5
    with numpy_reference():
        t_r, _ = best_of(lambda: rm.handling_metrics(veh, X[:nr], model="nonlinear"), 1)
    from scipy.integrate import solve_ivp

    def one(x):
        nv = NonlinearVehicle.from_vehicle(veh.with_designs(x), 100 / 3.6)
        ay = [0.0]

        def rhs(t, y):
            d, a = nv.derivatives(y, sw(t), ay[0])
            d, a = nv.derivatives(y, sw(t), a)  # consistent a_y (fixed point)
            ay[0] = a
            return d

        t = sw.time()
        return solve_ivp(rhs, (t[0], t[-1]), np.zeros(4), t_eval=t, rtol=1e-6, atol=1e-9,
                         max_step=0.02)

    nl = 2 if quick else 5
    t_l, _ = best_of(lambda: [one(x) for x in X[:nl]], 1)
    rb, rl, rm_ = n / t_b, nl / t_l, n / t_m
    return [(f"handling_metrics(model='nonlinear'), {n} designs (Table 2 sweep, FRF, metrics)",
             f"{rm_:,.1f} sweeps/s"),
            (f"  the same, numpy reference path ({nr} designs)",
             f"{nr / t_r:,.1f} sweeps/s (compiled {rm_ / (nr / t_r):.1f} x)"),
            ("  its simulation alone (compiled RK4, 4 designs' wheels in SIMD lanes)",
             f"{rb:,.1f} sweeps/s"),
            ("  the same, one design and one wheel at a time",
             f"{n / t_w:,.1f} sweeps/s (lanes {rb / (n / t_w):.2f} x)"),
            ("  per-design solve_ivp RK45 loop (simulation)", f"{rl:,.2f} sweeps/s"),
            ("  ratio public call / loop", f"{rm_ / rl:,.0f} x")]


def bench_run():
    """`rollmatch run` in a fresh process (the default study, report included), best of 2."""
    best = np.inf
    with tempfile.TemporaryDirectory() as d:
        for k in range(2):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "rollmatch.cli", "run", "--out", f"{d}/{k}"],
                           check=True, capture_output=True)
            best = min(best, time.perf_counter() - t0)
    return [("`rollmatch run` (default study + report, fresh process, wall)", f"{best:.1f} s")]


def bench_optimize(veh, quick):
    from rollmatch.studies.optimization import optimize

    pop, gen = (100, 50) if quick else (100, 200)
    t, res = best_of(lambda: optimize(veh, pop=pop, gen=gen, seed=1), 1)
    return [(f"optimize NSGA-II pop {pop} x gen {gen} (quasi-linear)", f"{t:.1f} s "
             f"({res.n_evaluations / t:,.0f} evaluations/s)")]


def bench_explore(quick):
    n = 200_000 if quick else 1_000_000
    with tempfile.TemporaryDirectory() as d:
        # the peak resident set of this process's own memory (VmHWM; getrusage's maxrss is
        # inherited across exec from this large parent)
        code = (
            "import rollmatch as rm\n"
            "from rollmatch.studies.exploration import explore\n"
            "def hwm():\n"
            "    for line in open('/proc/self/status'):\n"
            "        if line.startswith('VmHWM'):\n"
            "            return float(line.split()[1]) * 1024\n"
            "v = rm.load_vehicle()\n"
            "r0 = hwm()\n"
            f"res = explore(v, n={n}, model='quasi-linear', out=r'{d}/x.parquet')\n"
            "r1 = hwm()\n"
            "print(res.designs_per_second, r1 / 2**20, r0 / 2**20)\n"
        )
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True).stdout.split()
    rate, peak, base = map(float, out)
    return [(f"explore {n:,} designs (quasi-linear, Parquet)", f"{rate:,.0f} designs/s"),
            ("  peak RSS of that process", f"{peak:,.0f} MiB (at start {base:,.0f} MiB)")]


def bench_dask(veh, quick):
    try:
        from rollmatch.studies.backends import DaskBackend
    except ImportError:
        return [("dask", "not installed (pip install -e '.[dask]')")]
    from rollmatch.manoeuvres.sweep import sine_sweep

    n = 400 if quick else 2000
    X = designs(veh, n)
    t_local, _ = best_of(lambda: sine_sweep(veh, X, metrics_only=True, coherence=False), 1)
    rows = [
        (f"nonlinear sine_sweep, {n} designs, local (1 process)", f"{n / t_local:,.1f} sweeps/s")
    ]
    with DaskBackend(workers=2) as b:
        sine_sweep(veh, X[:4], backend=b, chunk=2)  # warm the workers
        for chunk in (n // 8, n // 4, n // 2):
            t, _ = best_of(
                lambda c=chunk: sine_sweep(
                    veh, X, backend=b, chunk=c, metrics_only=True, coherence=False
                ),
                1,
            )
            rows.append((f"  dask 2 workers, chunk {chunk}", f"{n / t:,.1f} sweeps/s "
                         f"({t_local / t:.2f} x local)"))
    return rows


def bench_kinematics(quick):
    import bench_kinematics as bk

    from rollmatch.physics.kinematics import solve_kinematics

    n = 2000 if quick else 10_000
    rows = []
    for name, make in (("double wishbone", bk.corner), ("multilink", bk.multilink)):
        G = bk.geometries(make, n)
        solve_kinematics(bk.geometries(make, 100), bk.TRAVEL)  # compile or load the kernel
        t, _ = best_of(lambda G=G: solve_kinematics(G, bk.TRAVEL))
        pts = {nm: v[0] for nm, v in G.points.items()}
        t0 = time.perf_counter()
        for s in bk.TRAVEL:
            bk.fsolve_point(G, pts, s)
        rate_loop = bk.TRAVEL.size / (time.perf_counter() - t0)
        rate = n * bk.TRAVEL.size / t
        rows.append((f"kinematics {name}, {n:,} x {bk.TRAVEL.size} points",
                     f"{t:.2f} s, {rate:,.0f} points/s ({rate / rate_loop:,.0f} x an fsolve "
                     "loop)"))
    return rows


def bench_memory(quick):
    """Peak resident memory of a fresh process computing 1,000,000 designs' linear metrics."""
    n = 200_000 if quick else 1_000_000
    code = ("import numpy as np, rollmatch as rm\n"
            "def hwm():\n"
            "    for line in open('/proc/self/status'):\n"
            "        if line.startswith('VmHWM'):\n"
            "            return float(line.split()[1]) / 1024\n"
            "v = rm.load_vehicle()\n"
            f"X = v.design() * np.random.default_rng(1).uniform(0.5, 2.0, ({n}, 4))\n"
            "rm.handling_metrics(v, X[:4096], model='linear')\n"
            "r0 = hwm()\n"
            "m = rm.handling_metrics(v, X, model='linear')\n"
            "print(hwm(), r0)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    peak, base = map(float, out)
    return [(f"handling_metrics(model='linear'), {n:,} designs: peak RSS of a fresh process",
             f"{peak:,.0f} MiB ({base:,.0f} MiB before the call, the designs included)")]


def bench_cold():
    """A fresh process: `rollmatch metrics`, and the first large default-fidelity call with the
    kernels' cache empty and then filled (NUMBA_CACHE_DIR in a temporary folder)."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "rollmatch.cli", "metrics", "--json"], check=True,
                   capture_output=True)
    rows = [("cold `rollmatch metrics` (fresh process, wall)",
             f"{time.perf_counter() - t0:.2f} s")]
    code = ("import time, numpy as np, rollmatch as rm\n"
            "v = rm.load_vehicle(); X = v.design() * np.ones((4096, 4))\n"
            "t0 = time.perf_counter(); rm.handling_metrics(v, X); t1 = time.perf_counter()\n"
            "rm.handling_metrics(v, X); t2 = time.perf_counter()\n"
            "print(t1 - t0, t2 - t1)\n")
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, NUMBA_CACHE_DIR=d)
        for label in ("cache empty (compile)", "cache filled (load)"):
            out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                 check=True, env=env).stdout.split()
            first, second = map(float, out)
            rows.append((f"first 4096-design default-fidelity call, {label}",
                         f"{first:.2f} s (the second call {second:.2f} s)"))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="smaller sizes (a few minutes)")
    ap.add_argument("--markdown", default=None, help="also write the table as Markdown")
    ap.add_argument("--json", dest="json_file", default=None, help="also write it as JSON")
    args = ap.parse_args(argv)
    veh = rm.load_vehicle("paper-sedan")
    from _common import machine_line

    rows = [("machine", machine_line())]
    rows += bench_cold()
    rows += bench_run()
    rows += bench_kinematics(args.quick)
    for fn in (bench_metrics, bench_sweep, bench_optimize):
        rows += fn(veh, args.quick)
        print(f"  done {fn.__name__}", file=sys.stderr)
    rows += bench_memory(args.quick)
    rows += bench_explore(args.quick)
    rows += bench_dask(veh, args.quick)
    rows.append(("load at the end", f"{os.getloadavg()[0]:.2f}"))
    rows.append(("this process peak RSS",
                 f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:,.0f} MiB"))
    w = max(len(r[0]) for r in rows) + 2
    print(f"{'benchmark':{w}s}result")
    print("-" * (w + 40))
    for a, b in rows:
        print(f"{a:{w}s}{b}")
    if args.markdown:
        lines = ["| benchmark | result |", "|---|---|"]
        lines += [f"| {a.strip()} | {b} |" for a, b in rows]
        Path(args.markdown).write_text("\n".join(lines) + "\n", encoding="utf-8")
    if args.json_file:
        import json

        Path(args.json_file).write_text(json.dumps(
            {"rollmatch": rm.__version__, "quick": args.quick,
             "rows": [{"benchmark": a.strip(), "result": b} for a, b in rows]}, indent=1),
            encoding="utf-8")


if __name__ == "__main__":
    main()
