"""Throughput of the batched six handling metrics vs a per-design state-space loop.

Run from the repository root::

    python benchmarks/bench_metrics.py [--n 200000] [--loop-n 300] [--profile]

Prints, in one run:

(a) designs/s of ``handling_metrics(veh, designs=X, model="linear")`` (exact yaw peak), best
    of 3, N random designs in 0.5×–2× of the paper-sedan baseline (seeded);
(b) designs/s of the per-design alternative: a Python loop over ``--loop-n`` designs that builds
    the state-space model (``tests/_statespace.py``), calls ``scipy.signal.freqresp`` on a 400-point
    grid (0.005–4 Hz incl. 0.5 Hz) and takes the metrics from the grid, best of 3;
(c) the speed ratio;
(d) the largest relative disagreement of each metric between the two on the loop designs;
(e) designs/s of the batched quasi-linear metrics (N/10 designs, best of 3), beside its
    single 0.5 Hz operating point alone (the former default);
(f) peak memory of evaluating 1,000,000 linear designs (tracemalloc peak of the call, and the
    peak-RSS growth of a fresh child process doing only that);
(g) the stepped sine's wall time per (design, frequency) pair (8 designs × 19 frequencies).

Below 300,000 designs/s (or with ``--profile``) it also times the pipeline stages, runs cProfile
on one 65536-design chunk and measures the sensitivity to the chunk size (by overriding
``rollmatch.analysis.CHUNK`` at run time, restored afterwards; no file is changed).
"""

from __future__ import annotations

import argparse
import cProfile
import io
import os
import pstats
import resource
import subprocess
import sys
import tracemalloc
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))  # the reference model

import _statespace as ss  # noqa: E402
from _common import best_of, random_designs  # noqa: E402

import rollmatch as rm  # noqa: E402
from rollmatch.metrics.handling import METRIC_KEYS  # noqa: E402
from rollmatch.models.linear import linear_model  # noqa: E402

SPEED_KMH = 100.0
SEED = 12345
MEMORY_N = 1_000_000
TARGET_RATE = 300_000.0  # designs/s below which the batched path is profiled


def single_operating_point(veh, X):
    """The quasi-linear model with one operating point (0.5 Hz) for the whole curve: the
    fixed point and the six metrics of its transfer functions (what the default was)."""
    from rollmatch.metrics.handling import metrics_from_tf
    from rollmatch.models.linear import transfer_functions
    from rollmatch.models.quasilinear import in_phase_model

    model, _ = in_phase_model(veh.with_designs(X), SPEED_KMH / 3.6, np.deg2rad(24.5), 0.5)
    return metrics_from_tf(transfer_functions(model), 0.5)


def loop_metrics(veh, X, grid):
    """Per-design alternative: state space → freqresp on ``grid`` → metrics from the grid."""
    u = SPEED_KMH / 3.6
    rows = []
    for x in X:
        lm = linear_model(veh.with_designs(x), u)
        rows.append(ss.metrics_from_grid(grid, ss.frf(lm, grid)))
    return {k: np.array([r[k] for r in rows]) for k in METRIC_KEYS}


def _high_water_mib():
    """Peak resident set size of this process [MiB]: VmHWM (Linux), else ru_maxrss.

    VmHWM belongs to the process's own address space, whereas ru_maxrss survives fork/exec
    and so may report the parent's peak in a child process.
    """
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux


def memory_child(n):
    """Child-process body: peak-RSS growth [MiB] of one ``n``-design linear evaluation."""
    veh = rm.load_vehicle("paper-sedan")
    rm.handling_metrics(veh, designs=random_designs(veh, 16), model="linear")  # warm imports
    X = random_designs(veh, n)
    before = _high_water_mib()
    m = rm.handling_metrics(veh, designs=X, model="linear")
    after = _high_water_mib()
    assert m.yaw_rate_gain.shape == (n,)
    print(f"{after - before:.1f} {after:.1f}")


def child_memory(n):
    """(peak-RSS growth, peak RSS) [MiB] of ``n`` linear designs, in a fresh process."""
    out = subprocess.run(
        [sys.executable, __file__, "--_memory-child", str(n)],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.split()
    return float(out[0]), float(out[1])


def peak_memory(veh, n):
    """(tracemalloc peak [MiB], result arrays [MiB], input X [MiB]) of ``n`` linear designs."""
    X = random_designs(veh, n)
    tracemalloc.start()
    tracemalloc.reset_peak()
    base = tracemalloc.get_traced_memory()[0]
    m = rm.handling_metrics(veh, designs=X, model="linear")
    peak = tracemalloc.get_traced_memory()[1] - base
    tracemalloc.stop()
    result_mib = sum(np.asarray(getattr(m, k)).nbytes for k in METRIC_KEYS) / 2**20
    result_mib += np.asarray(m.status).nbytes / 2**20
    return peak / 2**20, result_mib, X.nbytes / 2**20


def profile_batched(veh, X, top=25):
    """cProfile of one batched linear call: the top functions by own time and by cumulative."""
    pr = cProfile.Profile()
    pr.enable()
    rm.handling_metrics(veh, designs=X, model="linear")
    pr.disable()
    for key in ("tottime", "cumulative"):
        buf = io.StringIO()
        pstats.Stats(pr, stream=buf).strip_dirs().sort_stats(key).print_stats(top)
        text = buf.getvalue()
        start = text.find("   ncalls")
        print(f"\n-- cProfile, sorted by {key} ({len(X)} designs) --")
        print(text[start:].rstrip())


def chunk_sweep(veh, X, sizes=(65536, 16384, 8192, 4096, 2048, 1024), repeats=3):
    """designs/s of the batched linear metrics versus the internal chunk size."""
    import rollmatch.analysis as analysis

    saved = analysis.CHUNK
    print(f"\n-- chunk-size sensitivity, {len(X)} designs, best of {repeats} --")
    print(f"{'CHUNK':>8}{'designs/s':>14}")
    try:
        for c in sizes:
            analysis.CHUNK = c
            t, _ = best_of(lambda: rm.handling_metrics(veh, designs=X, model="linear"), repeats)
            print(f"{c:8d}{len(X) / t:14,.0f}")
    finally:
        analysis.CHUNK = saved


def stage_timing(veh, X, repeats=5):
    """Wall time of each stage of the batched linear pipeline (one chunk-sized call)."""
    from rollmatch.metrics.handling import metrics_from_tf, unwrapped_phase, yaw_resonance
    from rollmatch.models.linear import is_stable, transfer_functions

    u = SPEED_KMH / 3.6
    veh_x = veh.with_designs(X)
    lm = linear_model(veh_x, u)
    tf = transfer_functions(lm)
    stable = is_stable(tf.den)
    stages = [
        ("Vehicle.with_designs", lambda: veh.with_designs(X)),
        ("linear_model", lambda: linear_model(veh_x, u)),
        ("transfer_functions", lambda: transfer_functions(lm)),
        ("is_stable", lambda: is_stable(tf.den)),
        ("metrics_from_tf (total)", lambda: metrics_from_tf(tf, stable=stable)),
        ("  yaw_resonance", lambda: yaw_resonance(tf.yaw_rate, tf.den)),
        ("  unwrapped_phase x2", lambda: [
            unwrapped_phase(tf.lateral_acceleration, tf.den, 0.5),
            unwrapped_phase(tf.lateral_acceleration, tf.yaw_rate, 0.5),
        ]),
    ]
    total, _ = best_of(lambda: rm.handling_metrics(veh, designs=X, model="linear"), repeats)
    print(f"\n-- stage timing, best of {repeats}, {len(X)} designs (one call, one chunk) --")
    print(f"{'stage':<26}{'ms':>9}{'% of call':>11}")
    for name, fn in stages:
        t, _ = best_of(fn, repeats)
        print(f"{name:<26}{1e3 * t:9.1f}{100 * t / total:10.1f}%")
    print(f"{'handling_metrics':<26}{1e3 * total:9.1f}{100.0:10.1f}%")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=200_000, help="designs for the batched runs")
    ap.add_argument("--loop-n", type=int, default=300, help="designs for the per-design loop")
    ap.add_argument("--memory-n", type=int, default=MEMORY_N, help="designs for the memory run")
    ap.add_argument("--profile", action="store_true", help="profile even above the target")
    ap.add_argument("--_memory-child", type=int, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args._memory_child is not None:
        memory_child(args._memory_child)
        return 0

    # (f, first) memory in a fresh child process, while this process is still small
    rss_delta, rss_total = child_memory(args.memory_n)

    veh = rm.load_vehicle("paper-sedan")
    X = random_designs(veh, args.n)
    rm.handling_metrics(veh, designs=X[:64], model="linear")  # warm-up (imports, caches)

    # (a) batched linear
    t_lin, m_lin = best_of(lambda: rm.handling_metrics(veh, designs=X, model="linear"))
    rate_lin = args.n / t_lin
    n_bad = int(np.sum(np.asarray(m_lin.status) != "ok"))

    # (b) per-design state-space loop, (d) disagreement on those designs
    grid = ss.frequency_grid(400, 0.005, 4.0, 0.5)
    X_loop = X[: args.loop_n]
    t_loop, m_loop = best_of(lambda: loop_metrics(veh, X_loop, grid))
    rate_loop = args.loop_n / t_loop
    exact = m_lin[: args.loop_n]
    disagreement = {}
    for k in METRIC_KEYS:
        e = np.asarray(getattr(exact, k), dtype=float)
        disagreement[k] = float(np.max(np.abs(m_loop[k] - e) / np.abs(e)))

    # (e) batched quasi-linear (the default: per-frequency describing function), beside the
    # single operating point it replaced (one fixed point at 0.5 Hz, metrics from its transfer
    # functions: the former default's cost)
    n_ql = max(args.n // 10, 1)
    X_ql = X[:n_ql]
    rm.handling_metrics(veh, designs=X_ql[:64], model="quasi-linear")
    t_ql, _ = best_of(lambda: rm.handling_metrics(veh, designs=X_ql, model="quasi-linear"))
    rate_ql = n_ql / t_ql
    t_one, _ = best_of(lambda: single_operating_point(veh, X_ql))
    rate_one = n_ql / t_one

    # (g) the stepped sine's cost per (design, frequency)
    n_st, f_st = 8, np.round(np.arange(0.2, 2.0 + 1e-9, 0.1), 10)
    t_st, _ = best_of(lambda: rm.stepped_sine(veh, f_st, designs=X[:n_st]), repeats=1)

    # (f) memory
    tm_peak, result_mib, input_mib = peak_memory(veh, args.memory_n)

    print(f"rollmatch {rm.__version__}, numpy {np.__version__}, paper-sedan @ {SPEED_KMH:g} km/h")
    print(f"designs: uniform 0.5x-2x of baseline {veh.design().tolist()}, seed {SEED}")
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"{os.cpu_count()} CPUs, load average at the end {load} (other jobs skew timings)\n")
    w = 58
    print(f"{'quantity':<{w}}{'value':>16}")
    print("-" * (w + 16))
    print(f"{f'(a) batched linear, N={args.n}, best of 3 [designs/s]':<{w}}{rate_lin:16,.0f}")
    print(f"{'    wall time [s]':<{w}}{t_lin:16.3f}")
    print(f"{'    designs with status != ok':<{w}}{n_bad:16d}")
    loop_label = f"(b) state-space loop, n={args.loop_n}, 400 pts [designs/s]"
    print(f"{loop_label:<{w}}{rate_loop:16,.1f}")
    print(f"{'    wall time [s], best of 3':<{w}}{t_loop:16.3f}")
    print(f"{'(c) speed ratio batched / loop':<{w}}{rate_lin / rate_loop:16,.0f}")
    print(f"{'(d) max relative disagreement, loop vs batched:':<{w}}")
    for k in METRIC_KEYS:
        flag = ""
        if k == "yaw_resonance_hz":
            flag = "  (< 0.5 %: ok)" if disagreement[k] < 5e-3 else "  (>= 0.5 %: CHECK)"
        print(f"{f'    {k}':<{w}}{disagreement[k]:16.2e}{flag}")
    print(f"{f'(e) batched quasi-linear, N={n_ql}, best of 3 [designs/s]':<{w}}{rate_ql:16,.0f}")
    print(f"{'    its single 0.5 Hz operating point alone [designs/s]':<{w}}{rate_one:16,.0f}")
    print(f"{'    cost of the per-frequency f4 and steady state [x]':<{w}}{rate_one / rate_ql:16.1f}")
    st_label = f"(g) stepped sine, {n_st} designs x {f_st.size} freqs [ms per pair]"
    print(f"{st_label:<{w}}{1e3 * t_st / (n_st * f_st.size):16.1f}")
    print(f"{f'(f) memory, {args.memory_n} linear designs:':<{w}}")
    print(f"{'    tracemalloc peak during the call [MiB]':<{w}}{tm_peak:16.1f}")
    print(f"{'      of which the result arrays [MiB]':<{w}}{result_mib:16.1f}")
    print(f"{'    (input X, not counted) [MiB]':<{w}}{input_mib:16.1f}")
    print(f"{'    fresh process: peak-RSS growth during the call [MiB]':<{w}}{rss_delta:16.1f}")
    print(f"{'    fresh process: peak RSS overall [MiB]':<{w}}{rss_total:16.1f}")

    if rate_lin < TARGET_RATE or args.profile:
        if rate_lin < TARGET_RATE:
            print(f"\nbatched rate {rate_lin:,.0f}/s is below {TARGET_RATE:,.0f}/s: profiling")
        for size in (65536, 4096):
            stage_timing(veh, X[: min(args.n, size)])
        profile_batched(veh, X[: min(args.n, 65536)])
        chunk_sweep(veh, X)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
