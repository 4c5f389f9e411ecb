"""Design of experiments, sensitivity, and the dask backend (in-process LocalCluster)."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

import rollmatch as rm
from rollmatch.manoeuvres.sweep import sine_sweep
from rollmatch.studies.backends import DaskBackend, LocalBackend, get_backend
from rollmatch.studies.exploration import elasticities, explore, sample_designs, sobol_indices
from rollmatch.studies.optimization import optimize

KEYS = list(rm.METRIC_KEYS)


@pytest.fixture(scope="module")
def dask_backend():
    pytest.importorskip("distributed")
    b = DaskBackend(workers=2, processes=False)
    yield b
    b.close()


# -- sampling -----------------------------------------------------------------------------
@pytest.mark.parametrize("method", ["sobol", "lhs", "grid", "random"])
def test_samples_in_bounds_and_chunks_equal_the_whole(veh, method):
    n = 300
    whole = sample_designs(veh, n, method, seed=3)
    lo, hi = 0.5 * veh.design(), 2.0 * veh.design()
    assert np.all(whole >= lo) and np.all(whole <= hi)
    parts = np.concatenate([sample_designs(veh, n, method, seed=3, start=i, stop=min(i + 70, len(whole)))
                            for i in range(0, len(whole), 70)])
    np.testing.assert_array_equal(parts, whole)


def test_grid_is_a_full_factorial(veh):
    X = sample_designs(veh, 81, "grid")
    assert X.shape == (81, 4)
    for j in range(4):
        assert len(np.unique(X[:, j])) == 3


def test_lhs_one_point_per_stratum(veh):
    n = 50
    X = sample_designs(veh, n, "lhs", seed=1)
    lo, hi = 0.5 * veh.design(), 2.0 * veh.design()
    strata = np.floor((X - lo) / (hi - lo) * n).astype(int)
    for j in range(4):
        assert sorted(strata[:, j]) == list(range(n))


# -- explore ----------------------------------------------------------------------------------
@pytest.mark.parametrize("fmt", ["parquet", "csv"])
def test_explore_table_one_row_per_design(veh, tmp_path, fmt):
    res = explore(veh, n=1000, method="sobol", model="linear", out=tmp_path / f"x.{fmt}", chunk=300)
    df = pd.read_parquet(res.path) if fmt == "parquet" else pd.read_csv(res.path)
    assert len(df) == 1000 and res.chunks == 4
    assert list(df.columns) == list(rm.DESIGN_KEYS) + KEYS + ["status"]
    X = sample_designs(veh, 1000, "sobol")
    np.testing.assert_allclose(df[list(rm.DESIGN_KEYS)].to_numpy(), X, rtol=1e-15)
    ref = rm.handling_metrics(veh, X, model="linear").as_array()
    np.testing.assert_allclose(df[KEYS].to_numpy(), ref, rtol=1e-12, equal_nan=True)
    assert not list(tmp_path.glob(".*"))  # no parts or temp files left


class _Stop(Exception):
    pass


def test_interrupted_explore_resumes_to_the_same_file(veh, tmp_path):
    ref = explore(veh, n=900, model="linear", out=tmp_path / "ref.parquet", chunk=200)

    def stop(done, total):
        if done >= 400:
            raise _Stop

    with pytest.raises(_Stop):
        explore(veh, n=900, model="linear", out=tmp_path / "x.parquet", chunk=200, progress=stop)
    assert not (tmp_path / "x.parquet").exists()  # never a half-written output
    res = explore(veh, n=900, model="linear", out=tmp_path / "x.parquet", chunk=200, resume=True)
    assert res.resumed_chunks == 2
    pd.testing.assert_frame_equal(pd.read_parquet(res.path), pd.read_parquet(ref.path))


def test_elasticities_match_finite_differences(veh):
    el = elasticities(veh, model="quasi-linear")
    x0 = veh.design()
    h = 1e-2
    for j, var in enumerate(rm.DESIGN_KEYS):
        up, dn = x0.copy(), x0.copy()
        up[j] *= 1 + h
        dn[j] *= 1 - h
        m = rm.handling_metrics(veh, np.stack([up, dn])).as_array()
        fd = (np.log(m[0]) - np.log(m[1])) / (np.log(1 + h) - np.log(1 - h))
        np.testing.assert_allclose(el[var].to_numpy(), fd, rtol=2e-3, atol=1e-5)


def test_roll_gain_elasticities_are_negative(veh):
    el = elasticities(veh, model="linear")
    assert np.all(el.loc["roll_gain"].to_numpy() < 0)  # stiffer -> less roll, every variable


def test_sobol_indices_are_sensible(veh):
    s = sobol_indices(veh, n=256, model="linear", seed=1)
    assert len(s) == 24
    tol = s["ST_conf"] + s["S1_conf"] + 0.02
    assert np.all(s["S1"] <= s["ST"] + tol)
    sums = s.groupby("metric")["S1"].sum()
    assert np.all(sums <= 1.1) and np.all(sums >= 0.5)  # nearly additive in the 0.5-2x box
    # each variable scales its own roll-stiffness contribution over the same 0.5-2x range: the
    # larger contribution at the baseline has the larger share of the roll gain's variance
    roll = s[s.metric == "roll_gain"].set_index("variable")["ST"]
    k = rm.roll_stiffness(veh)
    pairs = {"front_spring_n_per_mm": float(k.front_spring), "front_bar_nm_per_rad": float(k.front_bar),
             "rear_spring_n_per_mm": float(k.rear_spring), "rear_bar_nm_per_rad": float(k.rear_bar)}
    for ax in ("front", "rear"):  # per axle: spring against bar
        spring, bar = f"{ax}_spring_n_per_mm", f"{ax}_bar_nm_per_rad"
        assert (roll[spring] > roll[bar]) == (pairs[spring] > pairs[bar]), ax


def test_spring_contribution_linear_in_spring_rate(veh):
    """Paper Fig. 7: the roll stiffness of the suspension grows linearly with the spring rate."""
    k = np.linspace(20.0, 90.0, 8)
    X = np.tile(veh.design(), (8, 1))
    X[:, 0] = k
    rs = rm.roll_stiffness(veh.with_designs(X))
    assert np.all(np.diff(np.diff(rs.front), 1) < 0)  # with the tyres in series: concave


def test_explore_cli_writes_all(tmp_path):
    import subprocess

    out = tmp_path / "ex"
    proc = subprocess.run(
        [sys.executable, "-m", "rollmatch.cli", "explore", "--n", "2000", "--model", "linear",
         "--sensitivity-n", "64", "--quiet", "--out", str(out)],
        capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    for name in ("explore.parquet", "elasticities.csv", "sobol.csv", "explore.json",
                 "roll_stiffness_vs_bar.png", "roll_stiffness_vs_spring.png",
                 "metrics_vs_variables.png", "sensitivity.png"):
        assert (out / name).is_file(), name
    assert len(pd.read_parquet(out / "explore.parquet")) == 2000


# -- dask ------------------------------------------------------------------------------------
def test_dask_explore_equals_local(veh, tmp_path, dask_backend):
    a = explore(veh, n=1500, model="quasi-linear", out=tmp_path / "a.parquet", chunk=400)
    b = explore(veh, n=1500, model="quasi-linear", out=tmp_path / "b.parquet", chunk=400,
                backend=dask_backend)
    assert b.backend == "dask"
    pd.testing.assert_frame_equal(pd.read_parquet(a.path), pd.read_parquet(b.path))


def test_dask_optimize_same_front(veh, dask_backend):
    a = optimize(veh, pop=16, gen=4, seed=9, model="linear")
    b = optimize(veh, pop=16, gen=4, seed=9, model="linear", backend=dask_backend)
    np.testing.assert_array_equal(a.designs, b.designs)
    np.testing.assert_array_equal(a.objectives, b.objectives)


def test_dask_sweep_equals_local(veh, dask_backend):
    from rollmatch.manoeuvres.inputs import SineSweep

    sw = SineSweep(duration_s=6.0, samples=615)
    X = veh.design() * np.array([[1.0] * 4, [1.2] * 4, [0.8] * 4, [1.5, 0.7, 1.1, 0.9]])
    a = sine_sweep(veh, X, sweep=sw)
    b = sine_sweep(veh, X, sweep=sw, backend=dask_backend, chunk=1)
    np.testing.assert_array_equal(a.simulation.yaw_rate, b.simulation.yaw_rate)
    np.testing.assert_array_equal(a.metrics.as_array(), b.metrics.as_array())


def _die_once(args):
    """Kills its worker process the first time it runs (a marker file remembers)."""
    marker, x = args
    if not os.path.exists(marker):
        with open(marker, "w") as fh:
            fh.write("died")
        os._exit(1)
    return x * 2


def test_worker_killed_mid_run_loses_no_result(tmp_path):
    pytest.importorskip("distributed")
    with DaskBackend(workers=2, processes=True, retries=3) as b:
        marker = str(tmp_path / "marker")
        out = b.map(_die_once, [(marker, i) for i in range(8)])
    assert out == [2 * i for i in range(8)]
    assert os.path.exists(marker)


def test_missing_dask_gives_a_clear_message(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(rm.InputError, match=r"pip install -e \".\[dask\]\""):
        get_backend(workers=2)


def test_local_backend_keeps_order():
    assert LocalBackend().map(lambda x: x * x, [3, 1, 2]) == [9, 1, 4]


def test_grid_size_other_than_n_is_said(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "rollmatch.cli", "explore", "--n", "20",
                           "--method", "grid", "--model", "linear", "--sensitivity-n", "0",
                           "--quiet", "--format", "csv", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "3 levels per variable has 81 designs, not the --n 20" in proc.stderr
