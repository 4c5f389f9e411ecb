"""The first ``rollmatch run`` after an install: from an empty kernel cache, with and without
the helper process that compiles the later kernels ahead (``rollmatch.studies.warmup``), side
by side with a run whose cache is filled.

    python benchmarks/bench_first_run.py

Each run is a fresh ``python -m rollmatch.cli run --quiet`` with its own ``NUMBA_CACHE_DIR``
(empty for the first two, the second's for the third); prints the wall times, the seconds the
command itself spent compiling (its own ``note: compiled N kernel(s) in X s``) and the ratios.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
import time

from _common import machine_line


def run(cache, ahead=True):
    env = {**os.environ, "NUMBA_CACHE_DIR": cache,
           "ROLLMATCH_COMPILE_AHEAD": "1" if ahead else "0"}
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-m", "rollmatch.cli", "run", "--out", out,
                            "--quiet"], env=env, capture_output=True, text=True, check=True)
        wall = time.perf_counter() - t0
    m = re.search(r"compiled (\d+) kernel\(s\) in ([\d.]+) s", p.stderr)
    return wall, (int(m.group(1)), float(m.group(2))) if m else (0, 0.0)


def main():
    print(machine_line())
    with tempfile.TemporaryDirectory() as a, tempfile.TemporaryDirectory() as b:
        alone, (n1, c1) = run(a, ahead=False)
        print(f"first run, empty cache, one process:    {alone:5.1f} s wall, {n1} kernels "
              f"compiled in it ({c1:.1f} s)")
        ahead, (n2, c2) = run(b, ahead=True)
        print(f"first run, empty cache, helper process: {ahead:5.1f} s wall, {n2} kernels "
              f"compiled in it ({c2:.1f} s)")
        warm, _ = run(b)
        print(f"second run, cache filled:               {warm:5.1f} s wall")
    print(f"helper / one process: {ahead / alone:.2f}; the compilation's share of the first "
          f"run: {(ahead - warm) / ahead:.0%} with the helper, {(alone - warm) / alone:.0%} "
          f"without")


if __name__ == "__main__":
    main()
