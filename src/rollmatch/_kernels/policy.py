"""When the compiled kernels run: the one table of batch sizes from which each is used.

Below its threshold a call takes the numpy reference path, whose first call needs no
compilation (a single design, the calibration's small batches, the tests' scalar checks);
from it on, the kernel (when numba is installed and ``ROLLMATCH_NUMBA`` is not ``0``). The
callers read the table at call time, so ``monkeypatch.setitem(NUMBA_MIN, key, 0)`` forces a
kernel in a test. ``docs/performance.md`` quotes these values (a test checks it).
"""

from __future__ import annotations

import contextlib
import threading

__all__ = ["NUMBA_MIN", "compiled_from"]

_LOCAL = threading.local()


class _Thresholds(dict):
    """The table, with this thread's overrides of :func:`compiled_from` read first."""

    def __getitem__(self, key):
        over = getattr(_LOCAL, "over", None)
        if over and key in over:
            return over[key]
        return dict.__getitem__(self, key)


@contextlib.contextmanager
def compiled_from(size: int, keys):
    """Within the block, in this thread only, the kernels ``keys`` run from batches of
    ``size`` on (the decision page: one design on the compiled path, whose kernels it has
    compiled already; other threads keep the table).

    Parameters
    ----------
    size : int
        The threshold [-].
    keys : sequence of str
        Keys of :data:`NUMBA_MIN`.
    """
    old = getattr(_LOCAL, "over", None)
    _LOCAL.over = {**(old or {}), **{k: int(size) for k in keys}}
    try:
        yield
    finally:
        _LOCAL.over = old


#: {kernel (module.function of :mod:`rollmatch._kernels`): the batch size from which it runs}
NUMBA_MIN = _Thresholds({
    "quasilinear.metric_point": 64,  # designs per call: the default fidelity's analysis
    "metrics.metrics": 64,  # designs: the six metrics of transfer functions, the yaw mode
    "spectral.peak_fit": 64,  # designs: the swept sine's rational fit of r/δ
    "linear.coefficients": 2048,  # designs: transfer-function coefficients
    "linear.response": 2048,  # (design, frequency) values: the 3 × 3 response at a frequency
    "tires.harmonic": 2048,  # values: an axle's describing-function harmonic
    "kinematics.solve_corners": 4096,
    "nonlinear.steady_turns": 64,
    "step.linear_step": 256,  # designs: the linear step steer's values  # designs per solve: the steady turns of the standard tests  # travel points: the upright's pose on its rods
})
