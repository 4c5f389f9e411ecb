"""Every compiled kernel against its numpy reference path, through the call that uses it, in one
table parametrised over the two paths (the kernel policy's contract).

Each row of ``CASES`` runs a call once with the kernel's threshold out of reach (the numpy
path) and once with it at 0 (the kernel), on random designs, and compares every output to a
relative tolerance of its largest magnitude. ``test_every_kernel_has_a_case`` fails when a
kernel enters ``_kernels/policy.py`` without a row here. The modules of the numpy paths test
the finer points (MF 6.x tyres, relaxation, compliance, single designs) on their own.
"""

from __future__ import annotations

import numpy as np
import pytest

import rollmatch as rm
from rollmatch._kernels.policy import NUMBA_MIN

pytest.importorskip("numba")

SEED = 31


def _designs(veh, n, spread=1.0):
    """``n`` random designs, each variable within 2^±spread of the baseline (fixed seed)."""
    return veh.design() * 2.0 ** np.random.default_rng(SEED).uniform(-spread, spread, (n, 4))


def _metrics(model, spread=1.0):
    def run(veh):
        m = rm.handling_metrics(veh, _designs(veh, 80, spread), model=model)
        extra = {k: np.asarray(v, float) for k, v in m.extra.items()
                 if np.asarray(v).dtype.kind == "f"}
        return {"metrics": m.as_array(), **extra}
    return run


def _quasilinear(veh):
    """The metrics of 80 designs (a fixed point per design at the metric frequency) and the
    FRF of three designs at 30 frequencies (one per pair: the decision page's curves)."""
    out = _metrics("quasi-linear")(veh)
    fr = rm.frequency_response(veh, np.linspace(0.05, 4.0, 30), _designs(veh, 3))
    return out | {f"frf_{k}": getattr(fr, k) for k in ("yaw_rate", "roll", "sideslip",
                                                        "lateral_acceleration")}


def _transfer(veh):
    from rollmatch.models.linear import linear_model, transfer_functions

    tf = transfer_functions(linear_model(veh.with_designs(_designs(veh, 2100)), 100 / 3.6))
    return {k: getattr(tf, k) for k in ("den", "yaw_rate", "roll", "sideslip",
                                        "lateral_acceleration")}


def _response(veh):
    f = np.linspace(0.1, 3.0, 30)
    fr = rm.frequency_response(veh, f, _designs(veh, 80))
    return {k: getattr(fr, k) for k in ("yaw_rate", "roll", "sideslip", "lateral_acceleration")}


def _harmonic(veh):
    from rollmatch.physics.tires import axle_force_harmonic

    n, rng = 3000, np.random.default_rng(SEED)
    fz = rng.uniform(2000, 6000, n)
    dfz = rng.uniform(0, 1500, n) * np.exp(1j * rng.uniform(0, 1, n))
    h = axle_force_harmonic(veh.tire, fz, dfz, rng.uniform(0, 0.1, n) + 0.01j, 0.0)
    return {"harmonic": h}


def _kinematics(veh):
    from rollmatch.physics.kinematics import solve_kinematics

    hp = rm.load_vehicle("paper-sedan-hardpoints")
    k = solve_kinematics(hp.hardpoints["front"], np.linspace(-0.08, 0.08, 4100))
    return {"camber": k.camber, "toe": k.toe, "roll_centre": k.roll_center_height}


def _turns(veh):
    res = rm.steady_state_circular(veh, _designs(veh, 80), points=6)
    out = {k: np.asarray(v, float) for k, v in (res.values | res.series).items()}
    return {k: v for k, v in out.items() if np.isfinite(v).any()}  # (no oversteerer: no
    # critical speed)


def _linear_step(veh):
    res = rm.step_steer(veh, _designs(veh, 600), model="linear")
    return {k: np.asarray(v, float) for k, v in res.values.items()}


#: kernel (its NUMBA_MIN key) -> (the call through which it runs, relative tolerance)
CASES = {
    "quasilinear.metric_point": (_quasilinear, 1e-9),
    "metrics.metrics": (_metrics("linear"), 1e-11),
    # the swept sine's fit near the baseline: far off it, a flat peak's resolvability flips
    # with rounding (docs/nonlinear.md)
    "spectral.peak_fit": (_metrics("nonlinear", 0.3), 1e-9),
    "linear.coefficients": (_transfer, 1e-12),
    "linear.response": (_response, 1e-9),
    "tires.harmonic": (_harmonic, 1e-12),
    "kinematics.solve_corners": (_kinematics, 1e-10),
    "nonlinear.steady_turns": (_turns, 1e-9),
    "step.linear_step": (_linear_step, 1e-10),
}


def test_every_kernel_has_a_case():
    assert set(CASES) == set(NUMBA_MIN)


@pytest.mark.parametrize("kernel", sorted(CASES))
def test_kernel_equals_its_numpy_path(kernel, veh, monkeypatch):
    run, rtol = CASES[kernel]
    monkeypatch.setitem(NUMBA_MIN, kernel, 10**15)
    ref = run(veh)
    monkeypatch.setitem(NUMBA_MIN, kernel, 0)
    fast = run(veh)
    for k, a in ref.items():
        a, b = np.asarray(a), np.asarray(fast[k])
        assert a.shape == b.shape, k
        scale = np.nanmax(np.abs(a))
        assert np.array_equal(np.isnan(a), np.isnan(b)), k
        assert np.nanmax(np.abs(a - b)) <= rtol * scale, (k, np.nanmax(np.abs(a - b)) / scale)


@pytest.mark.parametrize("path", ["numba", "numba-wheels"])
def test_nonlinear_integration_equals_its_numpy_path(path, veh):
    from rollmatch.models.nonlinear import time_response

    batch = veh.with_designs(_designs(veh, 6))
    steer = rm.SineSweep(duration_s=6.0, samples=600)
    ref = time_response(batch, steer, 100 / 3.6, path="numpy")
    fast = time_response(batch, steer, 100 / 3.6, path=path)
    for k in ("lateral_velocity", "yaw_rate", "roll", "roll_rate", "lateral_acceleration"):
        a, b = getattr(ref, k), getattr(fast, k)
        assert np.max(np.abs(a - b)) < 1e-11 * np.max(np.abs(a)), k


def test_a_first_use_waits_for_a_kernel_compiled_elsewhere(monkeypatch):
    """The first run's helper process (rollmatch.studies.warmup): the command's first use of a
    kernel it compiles waits until the kernel's cache index appears or the helper ends, and
    goes on at once when the kernel is cached."""
    import time

    pytest.importorskip("numba")
    from rollmatch._kernels import loader

    t_end = time.monotonic() + 0.4
    monkeypatch.setattr(loader, "is_cached", lambda m, n: False)
    loader.compiling_elsewhere([("metrics", "yaw_mode")], lambda: time.monotonic() < t_end)
    t0 = time.monotonic()
    assert loader.compiled("metrics", "yaw_mode") is not None
    assert time.monotonic() - t0 >= 0.35  # waited for the helper
    t0 = time.monotonic()
    loader.compiled("metrics", "yaw_mode")
    assert time.monotonic() - t0 < 0.1  # once only
    monkeypatch.setattr(loader, "is_cached", lambda m, n: True)
    loader.compiling_elsewhere([("metrics", "yaw_mode")], lambda: True)  # running, but cached
    t0 = time.monotonic()
    loader.compiled("metrics", "yaw_mode")
    assert time.monotonic() - t0 < 0.1


def test_the_helper_starts_only_for_cold_kernels(monkeypatch):
    from rollmatch.studies import warmup

    started = []

    class Proc:
        def __init__(self, args, **kw):
            started.append(args)

        def poll(self):
            return 0

    monkeypatch.setattr(warmup.subprocess, "Popen", Proc)
    monkeypatch.setattr(warmup, "cold_kernels", lambda ks: [])
    assert warmup.start("paper-sedan", "run") is None and not started
    monkeypatch.setattr(warmup, "cold_kernels", lambda ks: list(ks))
    proc = warmup.start("my-car.toml", "run")
    assert started[0][1:] == ["-m", "rollmatch.studies.warmup", "my-car.toml",
                              "metrics.metrics", "nonlinear.integrate_lanes"]
    warmup.stop(proc)
    assert warmup.start("paper-sedan", "metrics") is None  # a command without a helper


@pytest.mark.slow  # compiles two kernels from an empty cache
def test_the_helper_leaves_its_kernels_in_the_cache(tmp_path):
    import os
    import subprocess
    import sys

    pytest.importorskip("numba")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    probe = ("from rollmatch._kernels.loader import is_cached; "
             "print(is_cached('metrics', 'metrics'), is_cached('nonlinear', 'integrate_lanes'))")
    before = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True,
                            text=True, check=True).stdout.split()
    subprocess.run([sys.executable, "-m", "rollmatch.studies.warmup", "paper-sedan",
                    "metrics.metrics", "nonlinear.integrate_lanes"], env=env, check=True,
                   timeout=600)
    after = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True,
                           text=True, check=True).stdout.split()
    assert before == ["False", "False"] and after == ["True", "True"]


def test_a_threads_override_of_the_thresholds_stays_in_that_thread(veh):
    import threading

    from rollmatch._kernels.policy import compiled_from

    key = "quasilinear.metric_point"
    base = NUMBA_MIN[key]
    seen = {}

    def other():
        seen["other"] = NUMBA_MIN[key]

    with compiled_from(1, [key]):
        assert NUMBA_MIN[key] == 1
        t = threading.Thread(target=other)
        t.start()
        t.join()
        one = rm.handling_metrics(veh, veh.design()[None]).as_array()  # the compiled path
    assert seen["other"] == base and NUMBA_MIN[key] == base
    ref = rm.handling_metrics(veh, veh.design()[None]).as_array()  # the numpy path
    np.testing.assert_allclose(one, ref, rtol=1e-9)
