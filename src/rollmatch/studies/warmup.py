"""Compiling ahead: the kernels a first run will need later compile in a second process, on
the other core, while the command compiles and runs the ones it needs first.

numba compiles one kernel at a time per process (its compiler lock), and on a fresh install a
study's kernels take most of a first ``rollmatch run`` to compile. The kernels of the
optimisation (the quasi-linear fixed point and its f4 search) are needed at once; the six
metrics of transfer functions a little later and the nonlinear swept sine only after the
optimisation. :func:`start` launches ``python -m rollmatch.studies.warmup VEHICLE KERNEL...``
for the ones numba's disk cache does not hold yet; that process calls the public functions
that compile them with the command's own argument types (the same vehicle file, so the same
tyre variant) and exits, leaving them in the cache; the command's first use of one of them
waits for it there (:func:`rollmatch._kernels.loader.compiling_elsewhere`) instead of compiling
it a second time. Results are the same either way: the same kernels run.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np

__all__ = ["AHEAD", "cold_kernels", "start", "stop"]

#: {command: the kernels to compile ahead for it, in the order the helper compiles them}
AHEAD = {
    "run": (("metrics", "metrics"), ("nonlinear", "integrate_lanes")),
    "optimize": (("metrics", "metrics"),),
}


def cold_kernels(kernels) -> list:
    """The ``(module, function)`` pairs of ``kernels`` that numba's disk cache does not hold
    (none without numba or with ``ROLLMATCH_NUMBA=0``)."""
    from rollmatch._kernels.loader import is_cached

    return [k for k in kernels if is_cached(*k) is False]


def start(vehicle_spec: str, command: str):
    """Start the helper process for ``command``'s cold kernels, or None when all are cached
    (or ``ROLLMATCH_COMPILE_AHEAD=0``: everything compiles in the command's own process).

    Parameters
    ----------
    vehicle_spec : str
        The vehicle as the command was given it (preset name or file path).
    command : str
        A key of :data:`AHEAD`.
    """
    if os.environ.get("ROLLMATCH_COMPILE_AHEAD", "1") == "0":
        return None
    cold = cold_kernels(AHEAD.get(command, ()))
    if not cold:
        return None
    from rollmatch._kernels.loader import compiling_elsewhere

    args = [sys.executable, "-m", "rollmatch.studies.warmup", str(vehicle_spec),
            *(f"{m}.{f}" for m, f in cold)]
    proc = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, env=dict(os.environ))
    compiling_elsewhere(cold, lambda: proc.poll() is None)
    return proc


def stop(proc) -> None:
    """End the helper if it still runs (numba replaces its cache files whole: an interrupted
    helper leaves no half-written kernel; a first use waiting for it then goes on at once)."""
    if proc is not None and proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()


def _compile(vehicle_spec: str, names) -> None:
    """The helper: the public calls that compile each kernel of ``names``."""
    from rollmatch.analysis import handling_metrics
    from rollmatch.inputs.vehicle import load_vehicle
    from rollmatch.manoeuvres.sweep import sine_sweep

    veh = load_vehicle(vehicle_spec)
    base = veh.design()
    X = base * np.linspace(0.9, 1.1, 64)[:, None]  # a batch above every kernel's threshold
    calls = {
        "metrics.metrics": lambda: handling_metrics(veh, X, model="linear"),
        "nonlinear.integrate_lanes": lambda: sine_sweep(veh, base[None]),
    }
    for name in names:
        calls[name]()


if __name__ == "__main__":  # pragma: no cover - the helper process (tests/test_kernels.py)
    _compile(sys.argv[1], sys.argv[2:])
