"""Property tests (hypothesis) over random valid vehicles and designs, and interruption."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rollmatch as rm
from rollmatch.models.nonlinear import time_response as simulate

BASE = rm.load_vehicle("paper-sedan")
N_EXAMPLES = 200
PROFILE = settings(max_examples=N_EXAMPLES, deadline=None,
                   suppress_health_check=[HealthCheck.too_slow])


@st.composite
def vehicles(draw):
    """Random, physically valid vehicles around a mid-size car, linear or MF tyres."""
    mass = draw(st.floats(900.0, 2500.0))
    ms = mass * draw(st.floats(0.75, 0.92))
    wb = draw(st.floats(2.2, 3.2))
    a = wb * draw(st.floats(0.35, 0.6))
    p = {
        "vehicle.mass_kg": mass,
        "vehicle.sprung_mass_kg": ms,
        "vehicle.wheelbase_mm": wb * 1e3,
        "vehicle.cg_to_front_axle_mm": a * 1e3,
        "vehicle.sprung_cg_above_roll_axis_mm": draw(st.floats(200.0, 500.0)),
        "vehicle.yaw_inertia_kgm2": mass * a * (wb - a) * draw(st.floats(0.7, 1.2)),
        "vehicle.roll_inertia_kgm2": draw(st.floats(200.0, 800.0)),
        "vehicle.roll_yaw_product_kgm2": draw(st.floats(-100.0, 100.0)),
        "vehicle.steering_ratio": draw(st.floats(12.0, 20.0)),
    }
    for ax in ("front", "rear"):
        p[f"{ax}.track_mm"] = draw(st.floats(1300.0, 1700.0))
        p[f"{ax}.spring_rate_n_per_mm"] = draw(st.floats(15.0, 120.0))
        p[f"{ax}.spring_motion_ratio"] = draw(st.floats(0.5, 1.0))
        p[f"{ax}.antiroll_bar_nm_per_rad"] = draw(st.floats(5000.0, 60000.0))
        p[f"{ax}.damper_rate_ns_per_m"] = draw(st.floats(1000.0, 6000.0))
        p[f"{ax}.roll_center_height_mm"] = draw(st.floats(0.0, 150.0))
        p[f"{ax}.roll_steer"] = draw(st.floats(-0.05, 0.1))
        p[f"{ax}.roll_camber"] = draw(st.floats(0.0, 1.0))
    v = BASE.with_params(p)
    if draw(st.booleans()):  # linear tyres
        front = dataclasses.replace(v.front, tire_cornering_stiffness=draw(st.floats(3e4, 9e4)),
                                    camber_stiffness=draw(st.floats(0.0, 5e3)))
        rear = dataclasses.replace(v.rear, tire_cornering_stiffness=draw(st.floats(3e4, 9e4)),
                                   camber_stiffness=draw(st.floats(0.0, 5e3)))
        v = dataclasses.replace(v, tire=None, front=front, rear=rear)
    return v


designs = st.lists(st.tuples(*(st.floats(0.5, 2.0) for _ in range(4))), min_size=1, max_size=6).map(
    lambda rows: np.array(rows)
)


@PROFILE
@given(v=vehicles(), scale=designs)
def test_no_exception_no_nan_and_batched_equals_single(v, scale):
    X = v.design() * scale
    for model in ("linear", "quasi-linear"):
        m = rm.handling_metrics(v, designs=X, model=model)
        A = m.as_array()
        st_ = np.asarray(m.status)
        ok = st_ == "ok"
        assert np.all(np.isfinite(A[ok]))  # no NaN where the status says ok
        nopeak = st_ == "no-peak"
        assert np.all(np.isnan(A[nopeak, 3])) and np.all(np.isfinite(np.delete(A[nopeak], 3, 1)))
        assert np.all(np.isnan(A[st_ == "unstable"]))
        assert set(st_) <= {"ok", "no-peak", "unstable"}
        i = len(X) - 1  # the last design alone gives the same numbers as inside the batch
        one = rm.handling_metrics(v, designs=X[i : i + 1], model=model).as_array()[0]
        # (f4 of the quasi-linear model is a maximum found by Newton steps on central
        # differences, which amplify rounding, and stopped after a step below 1e-5 f4 — the
        # next would be about 1e-10 f4 — so it is settled to a few 1e-10 where the peak is
        # sharp; hypothesis found 1.35e-10 at f4 = 0.1999 Hz, on the code of 9815d2f too, and
        # 1.2e-8 at the flat peak of a car with f4 = 0.094 Hz, where the differences' rounding
        # moves the stop: 1e-7, far below any f4 that matters and far above a wrong design)
        np.testing.assert_allclose(np.delete(one, 3), np.delete(A[i], 3), rtol=1e-12,
                                   equal_nan=True)
        np.testing.assert_allclose(one[3], A[i, 3], rtol=1e-12 if model == "linear" else 1e-7,
                                   equal_nan=True)


@PROFILE
@given(v=vehicles(), scale=designs)
def test_optimizer_objectives_never_nan(v, scale):
    from rollmatch.studies.optimization import evaluate_objectives

    F, G, _ = evaluate_objectives(v, v.design() * scale, model="quasi-linear")
    assert np.all(np.isfinite(F)) and np.all(np.isfinite(G))


@PROFILE
@given(v=vehicles(), s=st.floats(0.5, 2.0))
def test_equivalent_files_give_equal_metrics(v, s):
    """The same car written another way: spring rate x s^2 with motion ratio / s (same wheel
    rate), damper likewise; bar and everything else unchanged."""
    p = {}
    for ax in ("front", "rear"):
        p[f"{ax}.spring_rate_n_per_mm"] = v.get_param(f"{ax}.spring_rate_n_per_mm") * s * s
        p[f"{ax}.spring_motion_ratio"] = v.get_param(f"{ax}.spring_motion_ratio") / s
        p[f"{ax}.damper_rate_ns_per_m"] = v.get_param(f"{ax}.damper_rate_ns_per_m") * s * s
        p[f"{ax}.damper_motion_ratio"] = v.get_param(f"{ax}.damper_motion_ratio") / s
    w = v.with_params(p)
    a = rm.handling_metrics(v, designs=v.design()[None]).as_array()
    b_designs = w.design()[None]
    b = rm.handling_metrics(w, designs=b_designs).as_array()
    np.testing.assert_allclose(a, b, rtol=1e-8, equal_nan=True)


@settings(max_examples=N_EXAMPLES, deadline=None)
@given(amp=st.floats(0.5, 60.0), f=st.floats(0.2, 2.0))
def test_mirrored_steer_mirrors_the_response(amp, f):
    """Nonlinear model (MF tyres): δ(t) → −δ(t) gives exactly the negated response."""

    class Steer:
        def __init__(self, sign):
            self.sign = sign

        def time(self):
            return np.linspace(0.0, 2.0, 41)

        def __call__(self, t):
            return self.sign * np.deg2rad(amp) * np.sin(2 * np.pi * f * np.asarray(t))

    X = BASE.design() * np.array([[1.0] * 4, [1.3, 0.8, 1.1, 0.7]])
    v = BASE.with_designs(X)
    a = simulate(v, Steer(1.0), 100 / 3.6, step_s=0.05)
    b = simulate(v, Steer(-1.0), 100 / 3.6, step_s=0.05)
    for k in ("yaw_rate", "roll", "sideslip", "lateral_acceleration"):
        np.testing.assert_allclose(getattr(a, k), -getattr(b, k), rtol=0, atol=1e-13)


# -- interruption -----------------------------------------------------------------------------
OPTIMIZE_ARGS = ["optimize", "--pop", "40", "--gen", "120", "--model", "linear", "--seed", "11",
                 "--quiet"]

#: The CLI in a child process that signals itself at a chosen point: during the optimisation
#: (after generation 30; a checkpoint is then written after every generation) or while the
#: report is written (after pareto.csv and selected.json). Deterministic: no timing involved.
_CHILD = """
import os, signal, sys
import rollmatch.output.report, rollmatch.studies.study
from rollmatch.cli import main

sig, where = int(sys.argv[1]), sys.argv[2]
optimize = rollmatch.studies.study.optimize

def at_generation(*args, progress=None, **kw):
    def prog(g, n, hv):
        progress(g, n, hv)
        if where == "optimisation" and g == 30:
            os.kill(os.getpid(), sig)
    return optimize(*args, progress=prog, **{**kw, "checkpoint_interval_s": 0.0})

rollmatch.studies.study.optimize = at_generation
html = rollmatch.output.report._html_report

def in_report(*args, **kw):
    if where == "report":
        os.kill(os.getpid(), sig)
    return html(*args, **kw)

rollmatch.output.report._html_report = in_report
main(sys.argv[3:])
"""


def _optimize(out, sig=0, where="nowhere", *extra):
    cmd = [sys.executable, "-c", _CHILD, str(int(sig)), where, *OPTIMIZE_ARGS, "--out", str(out),
           *extra]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def reference_run(tmp_path_factory):
    ref = tmp_path_factory.mktemp("ref")
    done = _optimize(ref)
    assert done.returncode == 0, done.stderr
    return ref


@pytest.mark.parametrize("where", ["optimisation", "report"])
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM, signal.SIGINT])
def test_killed_optimization_resumes_to_the_identical_front(tmp_path, sig, where, reference_run):
    ref = reference_run
    out = tmp_path / "run"
    proc = _optimize(out, sig, where)
    if sig == signal.SIGKILL:
        assert proc.returncode == -signal.SIGKILL
    else:
        assert proc.returncode == 130, proc.stderr
        assert proc.stderr.count("error:") == 1
    assert (out / "checkpoint.npz").is_file()
    # what is there is complete: no temporary files; pareto.csv only once the front is final
    assert not [p for p in out.iterdir() if p.name.startswith(".") and p.name.endswith(".tmp")]
    if where == "optimisation":
        assert not (out / "pareto.csv").exists()
    else:
        assert (out / "pareto.csv").read_bytes() == (ref / "pareto.csv").read_bytes()
        assert not (out / "report.html").exists()
    done = subprocess.run([sys.executable, "-m", "rollmatch.cli", *OPTIMIZE_ARGS, "--out",
                           str(out), "--resume"], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert (out / "pareto.csv").read_bytes() == (ref / "pareto.csv").read_bytes()
    a = json.loads((out / "selected.json").read_text())
    b = json.loads((ref / "selected.json").read_text())
    assert a["design"] == b["design"]
    assert not (out / "checkpoint.npz").exists()


def test_interrupted_outputs_are_never_partial(tmp_path, monkeypatch):
    """write_atomic: a failure while writing leaves the old file intact and no temp file."""
    from rollmatch.core.io import write_atomic

    target = tmp_path / "x.csv"
    write_atomic(target, "old\n")

    class Boom(Exception):
        pass

    def boom(*a, **k):
        raise Boom

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(Boom):
        write_atomic(target, "new\n" * 1000)
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["x.csv"]


# -- interrupts at random moments, inside compiled calls ----------------------------------------
RANDOM_ARGS = ["optimize", "--pop", "16", "--gen", "30", "--seed", "5", "--quiet"]
#: the slow test's longer run (ten interrupts fit in it)
RANDOM_ARGS_LONG = ["optimize", "--pop", "24", "--gen", "60", "--seed", "5", "--quiet"]


def _interrupted_chain(tmp_path, n_signals, seed, args=RANDOM_ARGS):
    """An optimisation interrupted ``n_signals`` times (SIGINT, or SIGTERM every third time),
    each at a random moment after its first checkpoint (so inside the generations' compiled
    evaluations, not at a chosen point), resumed each time, then to the end."""
    import random
    import time

    rng = random.Random(seed)
    out = tmp_path / "chain"
    messages = []
    for i in range(n_signals):
        cmd = [sys.executable, "-m", "rollmatch.cli", *args, "--out", str(out)]
        if i:
            cmd.append("--resume")
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        ck = out / "checkpoint.npz"
        before = ck.stat().st_mtime_ns if ck.exists() else None
        t0 = time.monotonic()
        while time.monotonic() - t0 < 120:  # its first own checkpoint
            if ck.exists() and ck.stat().st_mtime_ns != before or proc.poll() is not None:
                break
            time.sleep(0.02)
        time.sleep(rng.uniform(0.0, 0.6))
        proc.send_signal(signal.SIGTERM if i % 3 == 2 else signal.SIGINT)
        _, err = proc.communicate(timeout=300)
        messages.append(err)
        if proc.returncode == 0:  # it finished before the signal: the chain ends early
            break
        assert proc.returncode == 130, err
        lines = [ln for ln in err.strip().splitlines() if not ln.startswith("note:")]
        assert len(lines) == 1 and lines[0].startswith("error: interrupted"), err
        assert "Traceback" not in err and "SystemError" not in err, err
        assert (out / "checkpoint.npz").is_file()
    done = subprocess.run([sys.executable, "-m", "rollmatch.cli", *args, "--out",
                           str(out), "--resume"], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return out, messages, done.stderr


def _reference(folder, args):
    done = subprocess.run([sys.executable, "-m", "rollmatch.cli", *args, "--out",
                           str(folder)], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return folder


@pytest.mark.slow  # about 20 s of subprocesses; the deterministic interrupts above stay in
def test_interrupts_at_random_moments_end_cleanly_and_resume_identically(tmp_path):
    ref = _reference(tmp_path / "ref", RANDOM_ARGS)
    out, messages, last = _interrupted_chain(tmp_path, 2, seed=1)
    assert (out / "pareto.csv").read_bytes() == (ref / "pareto.csv").read_bytes()
    assert "note: resuming from" in last and "continuing with generation" in last


@pytest.mark.slow
def test_ten_random_interrupts_resume_identically(tmp_path):
    ref = _reference(tmp_path / "ref", RANDOM_ARGS_LONG)
    out, messages, _ = _interrupted_chain(tmp_path, 10, seed=2, args=RANDOM_ARGS_LONG)
    assert (out / "pareto.csv").read_bytes() == (ref / "pareto.csv").read_bytes()
