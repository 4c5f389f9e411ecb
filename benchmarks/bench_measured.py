"""Measured logs: a 10-minute, 200 Hz, 6-channel log read, prepared and estimated.

    python benchmarks/bench_measured.py

The log is 22 swept-sine runs of paper-sedan's nonlinear model written as a data logger would
(rollmatch.measured.synthetic: 20 dB of noise, offsets, 1 ms jitter, a dropout in the first
run), 2 s apart: 10.2 minutes at 200 Hz. Timed: ``rollmatch.measure`` on the Parquet and on
the CSV file (reading, preparation, the local polynomial estimate of every run, combination,
metrics with intervals), best of 3; beside it, the obvious implementation of the same
estimate, one ``numpy.linalg.lstsq`` per local window, on the same prepared runs, and the
target (≤ 2 s).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import best_of, machine_line  # noqa: E402

import rollmatch as rm  # noqa: E402
from rollmatch.measured import estimate as E  # noqa: E402
from rollmatch.measured import synthetic as S  # noqa: E402

RUNS = 22
RATE_HZ = 200.0
MAPPING = {"accelerometer": {"position_m": [0.5, 0.0, 0.0]}}


def loop_lpm(x, ys, rate_hz, f_max, order=E.LPM_ORDER, n=E.LPM_HALF_WIDTH,
             rt=E.LPM_TRANSIENT_ORDER):
    """The local polynomial estimate written window by window (no breaks, no delays)."""
    X = np.fft.rfft(x)
    Y = np.fft.rfft(ys, axis=-1)
    df = rate_hz / x.size
    top = min(int(np.floor(f_max / df)), X.size - 1)
    out = np.zeros((top, ys.shape[0]), complex)
    for c in range(1, top + 1):
        first = int(np.clip(c - n, 1, X.size - 2 * n - 1))
        idx = np.arange(first, first + 2 * n + 1)
        r = (idx - c) / n
        K = np.concatenate([X[idx, None] * r[:, None] ** np.arange(order + 1),
                            (r[:, None] ** np.arange(rt + 1)).astype(complex)], axis=1)
        theta = np.linalg.lstsq(K, Y[:, idx].T, rcond=None)[0]
        out[c - 1] = theta[0]
    return out


def main():
    print(machine_line())
    car = rm.load_vehicle("paper-sedan")
    tr = S.sweep_truth(car)
    df = S.synthetic_log([tr] * RUNS, seed=1, rate_hz=RATE_HZ)
    dur = df["time [s]"].iloc[-1] - df["time [s]"].iloc[0]
    print(f"log: {len(df)} rows x {df.shape[1] - 1} channels, {dur / 60:.2f} min at "
          f"{RATE_HZ:g} Hz, {RUNS} runs")
    with tempfile.TemporaryDirectory() as tmp:
        pq = Path(tmp) / "long.parquet"
        csv = Path(tmp) / "long.csv"
        df.to_parquet(pq)
        df.to_csv(csv, index=False)
        rm.measure(pq, MAPPING)  # imports, warm caches
        t_pq, m = best_of(lambda: rm.measure(pq, MAPPING))
        t_csv, _ = best_of(lambda: rm.measure(csv, MAPPING))
        t0 = time.perf_counter()
        prepared = rm.prepare_log(rm.read_log(pq, MAPPING))
        t_prep = time.perf_counter() - t0
    seg = prepared.segments[1]
    ys = np.stack([seg.channels[c] for c in ("yaw_rate", "roll_angle", "sideslip_angle",
                                             "lateral_acceleration")])
    x = seg.channels["steering_wheel_angle"]
    t_vec, _ = best_of(lambda: E.lpm_frf(x, ys, prepared.rate_hz, 4.3))
    t_loop, _ = best_of(lambda: loop_lpm(x, ys, prepared.rate_hz, 4.3), repeats=1)
    print(f"rollmatch.measure, Parquet: {t_pq:.3f} s   (target <= 2 s: "
          f"{'met' if t_pq <= 2 else 'NOT met'})")
    print(f"rollmatch.measure, CSV:     {t_csv:.3f} s   (target <= 2 s: "
          f"{'met' if t_csv <= 2 else 'NOT met'})")
    print(f"  of which read + prepare (Parquet): {t_prep:.3f} s")
    print(f"one run's LPM: batched {t_vec * 1e3:.1f} ms, window by window {t_loop * 1e3:.1f} ms "
          f"({t_loop / t_vec:.0f} x)")
    print(f"records combined: {m.extra['records']}; f1 = {m.values['yaw_rate_gain']:.4f} "
          f"[{m.intervals['yaw_rate_gain'][0]:.4f}, {m.intervals['yaw_rate_gain'][1]:.4f}]")


if __name__ == "__main__":
    main()
