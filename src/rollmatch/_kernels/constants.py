"""The quasi-linear algorithm's constants, one module for both paths: the numpy reference
(:mod:`rollmatch.models.quasilinear`) and its compiled twin (:mod:`rollmatch._kernels.quasilinear`)
import them from here (numba bakes them into its machine code: an edit here makes the kernel's
cache stale, which the loader sees through the import)."""

from __future__ import annotations

__all__ = ["H_PEAK", "STOP_FACTOR", "STOP_RATE", "PEAK_TOL_FIRST", "PEAK_TOL"]

#: relative frequency step of the yaw-peak search's central differences (truncation about
#: 2e-7 f; the noise from the fixed points' tolerance PEAK_TOL = 1e-11 is below 1e-7 f)
H_PEAK = 1e-3

#: the fixed point's stopping rule: a pass whose change is below the tolerance, or below
#: STOP_FACTOR times it while converging at least 1/STOP_RATE times faster than the pass
#: before, is the last; the accelerated step after it is the result (its error about
#: STOP_RATE times that pass's change: measured against a 1e-14 solve on 4000 designs at tol
#: 1e-9, 3.5e-11 at most, against 1.2e-9 for the pass's own point, with 19 % fewer passes)
STOP_FACTOR = 10.0
STOP_RATE = 0.1

#: tolerances of the yaw-peak search's fixed points: its first step (a coarse move), the others
#: (with the stopping rule within about 2e-12 of a 1e-14 solve near the peak, the fixed points'
#: noise floor, as at 1e-12)
PEAK_TOL_FIRST = 1e-6
PEAK_TOL = 1e-11
