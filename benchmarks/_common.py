"""Helpers shared by the benchmark scripts."""

from __future__ import annotations

import time

import numpy as np

SEED = 12345


def random_designs(veh, n, seed=SEED):
    """``n`` designs with each variable uniform in 0.5×–2× of the vehicle's baseline."""
    rng = np.random.default_rng(seed)
    return veh.design() * rng.uniform(0.5, 2.0, size=(n, 4))


def best_of(fn, repeats=3):
    """Smallest wall time [s] of ``repeats`` calls, and the last result."""
    best, out = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def machine_line() -> str:
    """The CPU model, its core count, the load and numba's threading layer (as benchmarks
    report them beside their numbers)."""
    import os
    import platform

    cpu = platform.processor() or "unknown CPU"
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    try:
        import numba

        @numba.njit(parallel=True)
        def _touch(n):
            s = 0.0
            for i in numba.prange(n):
                s += i
            return s

        _touch(8)
        layer = numba.threading_layer()
    except Exception as exc:  # noqa: BLE001 - a report, never a failure
        layer = f"unknown ({type(exc).__name__})"
    return (f"{cpu}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}, "
            f"numba threading layer: {layer}")
