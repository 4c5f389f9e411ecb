"""Optimisation, compromise selection, the study's outputs and the report."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from html.parser import HTMLParser

import numpy as np
import pandas as pd
import pytest

import rollmatch as rm
from rollmatch.output.report import PAIRS, write_study
from rollmatch.studies.decision import knee, minmax, select, topsis
from rollmatch.studies.optimization import (
    UNSTABLE_PENALTY,
    Constraints,
    evaluate_objectives,
    optimize,
)
from rollmatch.studies.study import run_study

KEYS = list(rm.METRIC_KEYS)


# -- compromise selection on hand-made fronts ------------------------------------------------
def test_minmax_picks_the_balanced_point():
    F = np.array([[0.0, 1.0], [1.0, 0.0], [0.45, 0.55], [0.3, 0.9]])
    assert minmax(F) == 2  # worst normalised objective 0.55 is the smallest


def test_minmax_weights_shift_the_choice():
    F = np.array([[0.0, 1.0], [1.0, 0.0], [0.2, 0.6], [0.6, 0.2]])
    assert minmax(F, weights=[3, 1]) == 2  # objective 1 matters more: small f1 preferred
    assert minmax(F, weights=[1, 3]) == 3


def test_topsis_known_answer():
    # on the normalised square, (0.2, 0.2) is closest to the ideal and farthest from the worst
    F = np.array([[0.0, 1.0], [1.0, 0.0], [0.2, 0.2], [0.5, 0.5]])
    assert topsis(F) == 2
    # weights move the choice: with f1 ten times as important, the point with f1 = 0 wins
    # (closeness by hand: (0, 1) -> d+ = 1, d- = 10·1 -> 10/11 > (0.2, 0.2) -> 0.2·√101 each,
    # ratio 8/10 = 0.8)
    assert topsis(F, weights=[10, 1]) == 0


def test_knee_of_a_convex_front():
    # points on x^p + y^p = 1 with p < 1 bulge towards the origin; the knee is the middle
    t = np.linspace(0, 1, 21)
    F = np.stack([t**2, (1 - t) ** 2], axis=1)  # sqrt(x) + sqrt(y) = 1
    assert knee(F) == 10
    # a front that bulges on one side has its knee there, not in the middle
    H = np.stack([t, (1 - t) ** 4], axis=1)
    assert knee(H) < 10


def test_selection_scale_invariant():
    rng = np.random.default_rng(0)
    F = rng.random((30, 6))
    S = F * np.array([1, 10, 100, 0.1, 5, 2]) + np.array([0, 3, -1, 7, 0, 1])
    for m in ("minmax", "topsis", "knee"):
        assert select(F, m) == select(S, m)


def test_select_rejects_bad_input():
    with pytest.raises(rm.InputError):
        select(np.ones((3, 2)), "best")
    with pytest.raises(rm.InputError):
        select(np.array([[np.nan, 1.0]]), "minmax")
    with pytest.raises(rm.InputError):
        select(np.ones((3, 2)), "minmax", weights=[1, -1])


# -- objectives: never NaN -------------------------------------------------------------------
def test_no_nan_reaches_the_optimizer(veh):
    front = dataclasses.replace(veh.front, tire_cornering_stiffness=60000.0)
    rear = dataclasses.replace(veh.rear, tire_cornering_stiffness=55000.0)
    lin = dataclasses.replace(veh, tire=None, front=front, rear=rear)
    # very soft rear tyres: oversteer beyond the critical speed -> unstable
    bad = lin.with_params({"rear.tire_cornering_stiffness_n_per_rad": 8000.0})
    F, G, m = evaluate_objectives(bad, bad.design()[None], model="linear", speed_kmh=200.0)
    assert np.all(np.isfinite(F)) and np.all(F == UNSTABLE_PENALTY)
    assert G[0, 0] > 0  # infeasible
    assert m.status[0] == "unstable"
    # this car at 60 km/h has a monotone yaw-rate gain: no peak -> f4 objective 0 (worst)
    F, G, m = evaluate_objectives(lin, lin.design()[None], model="linear", speed_kmh=60.0)
    assert m.status[0] == "no-peak" and np.isnan(m.yaw_resonance_hz[0])
    assert F[0, 3] == 0.0 and np.all(np.isfinite(F)) and G[0, 0] < 0


# -- optimisation ----------------------------------------------------------------------------
def _dominated_rows(F):
    bad = []
    for i in range(len(F)):
        dom = np.all(F <= F[i], axis=1) & np.any(F < F[i], axis=1)
        if dom.any():
            bad.append(i)
    return bad


def test_pareto_rows_are_non_dominated_and_deterministic(veh):
    a = optimize(veh, pop=24, gen=8, seed=3, model="linear")
    b = optimize(veh, pop=24, gen=8, seed=3, model="linear")
    c = optimize(veh, pop=24, gen=8, seed=4, model="linear")
    pa, pb = a.to_frame(), b.to_frame()
    pd.testing.assert_frame_equal(pa, pb)
    assert not np.array_equal(a.designs, c.designs) or len(a.designs) != len(c.designs)
    F = pa[KEYS].to_numpy().copy()
    F[:, 3] *= -1
    assert _dominated_rows(F) == []
    lo, hi = 0.5 * veh.design(), 2.0 * veh.design()
    assert np.all(a.designs >= lo - 1e-9) and np.all(a.designs <= hi + 1e-9)
    assert len(a.hypervolume) == 8 and all(np.isfinite(a.hypervolume))


class _Stop(Exception):
    pass


@pytest.mark.parametrize("algorithm", ["nsga2", "nsga3"])
def test_resume_gives_the_same_front(veh, tmp_path, algorithm):
    ref = optimize(veh, pop=20, gen=6, seed=7, model="linear", algorithm=algorithm)
    ck = tmp_path / "ck.npz"

    def interrupt(g, n, hv):
        if g >= 3:
            raise _Stop

    with pytest.raises(_Stop):
        optimize(veh, pop=20, gen=6, seed=7, model="linear", algorithm=algorithm,
                 checkpoint=ck, progress=interrupt, checkpoint_interval_s=0.0)
    assert ck.is_file()
    with np.load(ck, allow_pickle=False) as z:  # data only: loads without pickle
        assert {"meta", "pop.X", "pop.F", "pop.G"} <= set(z.files)
    seen = []
    res = optimize(veh, pop=20, gen=6, seed=7, model="linear", algorithm=algorithm,
                   checkpoint=ck, resume=True, progress=lambda g, n, hv: seen.append(g))
    assert len(seen) == 3  # it continued after generation 3, it did not start again
    np.testing.assert_array_equal(res.designs, ref.designs)
    np.testing.assert_array_equal(res.objectives, ref.objectives)
    assert res.hypervolume == ref.hypervolume and res.n_evaluations == ref.n_evaluations


def test_resume_refuses_other_inputs(veh, tmp_path):
    ck = tmp_path / "ck.npz"
    optimize(veh, pop=8, gen=2, seed=1, model="linear", checkpoint=ck)
    with pytest.raises(rm.InputError, match="other inputs"):
        optimize(veh, pop=8, gen=3, seed=1, model="linear", checkpoint=ck, resume=True)
    other_car = veh.with_params({"vehicle.yaw_inertia_kgm2": 2000.0})
    with pytest.raises(rm.InputError, match="other inputs"):
        optimize(other_car, pop=8, gen=2, seed=1, model="linear", checkpoint=ck, resume=True)


def test_resume_refuses_another_version_and_garbage(veh, tmp_path):
    import json

    ck = tmp_path / "ck.npz"
    optimize(veh, pop=8, gen=2, seed=1, model="linear", checkpoint=ck)
    with np.load(ck, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays["meta"]))
    meta["versions"]["pymoo"] = "0.0.1"
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez(ck, **arrays)
    with pytest.raises(rm.InputError, match="0.0.1"):
        optimize(veh, pop=8, gen=2, seed=1, model="linear", checkpoint=ck, resume=True)
    ck.write_bytes(b"not a checkpoint")
    with pytest.raises(rm.InputError, match="not a rollmatch checkpoint"):
        optimize(veh, pop=8, gen=2, seed=1, model="linear", checkpoint=ck, resume=True)


def test_a_planted_pickle_is_never_loaded(tmp_path):
    """--resume reads checkpoint.npz as data only; a pickle in the folder (the old format, or
    a planted file) is never unpickled."""
    import pickle

    marker = tmp_path / "pwned"

    class Evil:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    out = tmp_path / "o"
    out.mkdir()
    (out / "checkpoint.pkl").write_bytes(pickle.dumps(Evil()))
    (out / "checkpoint.npz").write_bytes(pickle.dumps(Evil()))  # a pickle under the new name
    args = [sys.executable, "-m", "rollmatch.cli", "optimize", "--pop", "8", "--gen", "2",
            "--model", "linear", "--quiet", "--resume", "--out", str(out)]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2 and "not a rollmatch checkpoint" in proc.stderr, proc.stderr
    assert not marker.exists()
    (out / "checkpoint.npz").unlink()
    proc = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert not marker.exists()


def test_constraints_hold_on_the_front(veh):
    c = Constraints(front_roll_share=(0.55, 0.65), roll_gradient_max_deg_per_g=4.5)
    res = optimize(veh, pop=30, gen=10, seed=2, model="linear", constraints=c)
    assert len(res.designs) > 0
    v = veh.with_designs(res.designs)
    share = rm.roll_stiffness(v).front_share
    assert np.all((share >= 0.55 - 1e-9) & (share <= 0.65 + 1e-9))
    from rollmatch.physics.suspension import GRAVITY, roll_gradient

    k = rm.roll_stiffness(v).total
    g = np.rad2deg(roll_gradient(v.sprung_mass, v.sprung_cg_above_roll_axis, k)) * GRAVITY
    assert np.all(g <= 4.5 + 1e-9)


def test_band_objectives_average_over_the_band(veh):
    X = veh.design()[None]
    Fb, _, mb = evaluate_objectives(veh, X, model="linear", band_hz=(0.2, 1.0))
    ms = [
        rm.handling_metrics(veh, X, model="linear", frequency_hz=f) for f in np.linspace(0.2, 1, 9)
    ]
    assert mb.yaw_rate_gain[0] == pytest.approx(np.mean([m.yaw_rate_gain[0] for m in ms]))
    F0, _, _ = evaluate_objectives(veh, X, model="linear")
    assert Fb[0, 3] == F0[0, 3]  # f4 is not a band quantity
    assert Fb[0, 0] != F0[0, 0]


def test_bad_optimizer_inputs(veh):
    with pytest.raises(rm.InputError, match="bounds"):
        optimize(veh, pop=8, gen=1, bounds={"front_spring_n_per_mm": [90.0, 30.0]})
    with pytest.raises(rm.InputError, match="unknown variable"):
        optimize(veh, pop=8, gen=1, bounds={"front_spring": [30.0, 90.0]})
    with pytest.raises(rm.InputError):
        optimize(veh, pop=8, gen=1, algorithm="moead")
    with pytest.raises(rm.InputError):
        Constraints(front_roll_share=(0.8, 0.5))


# -- the study's outputs and the report ----------------------------------------------------------
class _Collect(HTMLParser):
    def __init__(self):
        super().__init__()
        self.imgs, self.tables, self.h2 = [], 0, []
        self._in_h2 = False

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            self.imgs.append(dict(attrs))
        if tag == "table":
            self.tables += 1
        self._in_h2 = tag == "h2"

    def handle_data(self, data):
        if self._in_h2:
            self.h2.append(data)
            self._in_h2 = False


@pytest.fixture(scope="module")
def study(veh, tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    result = run_study(veh, pop=16, gen=4, seed=5)
    write_study(result, out)
    return out, result


def test_study_writes_everything(study):
    out, info = study
    for name in ("pareto.csv", "selected.json", "tables.csv", "report.html", "run.json",
                 "frf_designs.png", "hypervolume.png", "frf.csv", "frf.png", "baseline.json"):
        assert (out / name).is_file(), name
    for x, y, n in PAIRS:
        assert (out / f"pareto_fig{n}_{x}_vs_{y}.png").is_file()
    assert not (out / "checkpoint.npz").exists()
    assert not list(out.glob(".*tmp"))
    pareto = pd.read_csv(out / "pareto.csv")
    assert list(pareto.columns) == list(rm.DESIGN_KEYS) + KEYS
    sel = json.loads((out / "selected.json").read_text())
    assert sel["method"] == "minmax"
    row = pareto.iloc[sel["pareto_index"]]
    assert [row[k] for k in rm.DESIGN_KEYS] == pytest.approx(list(sel["design"].values()))
    run = json.loads((out / "run.json").read_text())
    assert run["seed"] == 5 and "numpy" in run["versions"] and run["timings_s"]["total_s"] > 0


def test_tables_have_the_papers_structure(study, veh):
    out, _ = study
    t = pd.read_csv(out / "tables.csv")
    t3 = t[(t.table == 3) & (t.source == "rollmatch nonlinear")]
    assert list(t3.design) == ["baseline", "compromise", "solution 2 (x1.2)", "solution 3 (x0.8)"]
    base = veh.design()
    sol2 = t3[t3.design == "solution 2 (x1.2)"][list(rm.DESIGN_KEYS)].to_numpy()[0]
    assert sol2 == pytest.approx(1.2 * base)
    # Table 4 rows are the percent changes of the Table 3 rows
    t4 = t[(t.table == 4) & (t.source == "rollmatch quasi-linear")].set_index("design")
    t3q = t[(t.table == 3) & (t.source == "rollmatch quasi-linear")].set_index("design")
    pct = 100 * (t3q.loc["compromise", KEYS] / t3q.loc["baseline", KEYS] - 1)
    change = [f"{k}_change_pct" for k in KEYS]  # Table 4's own columns, in percent
    assert t4.loc["compromise", change].to_numpy(float) == pytest.approx(pct.to_numpy(float))
    assert t4[list(KEYS)].isna().all().all()  # no percent under a unit-named column
    paper = t[(t.table == 3) & (t.source == "paper")].set_index("design")
    assert paper.loc["baseline", "rear_spring_n_per_mm"] == 32.0  # paper-notes item 2


def test_report_is_self_contained_and_complete(study):
    out, _ = study
    text = (out / "report.html").read_text(encoding="utf-8")
    p = _Collect()
    p.feed(text)
    pngs = sorted(x.name for x in out.glob("*.png") if x.name not in ("frf.png",))
    assert len(p.imgs) == len(pngs)
    assert all(i["src"].startswith("data:image/png;base64,") for i in p.imgs)
    assert {i["alt"] for i in p.imgs} == set(pngs)
    # baseline facts, design, metrics, vehicle consequences, sensitivity, paper designs,
    # Table 3 and Table 4, the standard tests
    assert p.tables == 9
    for h in ("The baseline vehicle", "What was optimised", "The compromise",
              "Comparison with the paper (Table 3: values)", "Standard tests"):
        assert h in p.h2
    assert "http://" not in text and "https://" not in text  # no external assets


def test_optimize_cli_same_seed_same_files(tmp_path):
    outs = []
    for k in range(2):
        out = tmp_path / f"o{k}"
        proc = subprocess.run(
            [sys.executable, "-m", "rollmatch.cli", "optimize", "--pop", "12", "--gen", "3",
             "--model", "linear", "--quiet", "--out", str(out)],
            capture_output=True, text=True, timeout=300,
        )
        assert proc.returncode == 0, proc.stderr
        outs.append(out)
    for name in ("pareto.csv", "selected.json"):
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes()
    assert (outs[0] / "report.html").is_file() and (outs[0] / "run.json").is_file()


def test_band_study_compares_the_baseline_like_with_like(veh):
    """With band objectives the baseline in selected.json is band-averaged too (it was once
    taken at 0.5 Hz, a false 7–9 % change)."""
    from rollmatch.output.report import selected_summary

    band = (0.2, 1.0)
    res = run_study(veh, pop=8, gen=2, seed=2, model="linear", band_hz=band, full=False)
    freqs = np.linspace(*band, 9)
    by_f = np.stack([rm.handling_metrics(veh, model="linear", frequency_hz=f).as_array()
                     for f in freqs])
    want = by_f.mean(axis=0)
    want[3] = rm.handling_metrics(veh, model="linear").yaw_resonance_hz
    np.testing.assert_allclose(res.baseline_metrics.as_array(), want, rtol=1e-12)
    at_05 = rm.handling_metrics(veh, model="linear").as_array()
    assert np.max(np.abs(want / at_05 - 1)) > 0.05  # the band average is not the 0.5 Hz value
    sel = selected_summary(res)
    got = [sel["baseline_metrics"][k] for k in rm.METRIC_KEYS]
    np.testing.assert_allclose(got, want, rtol=1e-12)


@pytest.mark.parametrize("algorithm", ["nsga2", "nsga3"])
@pytest.mark.parametrize("case", ["constrained", "last generation", "nothing feasible"])
def test_resume_with_infeasible_designs_and_at_the_end(veh, tmp_path, algorithm, case):
    """Checkpoints of populations where only some individuals carry the survival's data (the
    feasible ones), of an NSGA-III without a feasible front yet, and one generation before the
    end all resume to the uninterrupted result."""
    cons, gen, stop = {
        "constrained": (Constraints(front_roll_share=(0.6, 0.7)), 8, 3),
        "last generation": (None, 6, 5),
        "nothing feasible": (Constraints(front_roll_share=(0.95, 0.99)), 5, 2),
    }[case]
    kw = dict(pop=20, gen=gen, seed=3, model="linear", algorithm=algorithm, constraints=cons)
    ref = optimize(veh, **kw)
    ck = tmp_path / "ck.npz"

    def interrupt(g, n, hv):
        if g >= stop:
            raise _Stop

    with pytest.raises(_Stop):
        optimize(veh, checkpoint=ck, progress=interrupt, checkpoint_interval_s=0.0, **kw)
    res = optimize(veh, checkpoint=ck, resume=True, **kw)
    np.testing.assert_array_equal(res.designs, ref.designs)
    assert res.hypervolume == ref.hypervolume and res.n_evaluations == ref.n_evaluations


def test_compromise_weak_points_are_flagged(veh):
    """A variable within 1 % of its bound and a constraint within 1 % of its limit are named in
    selected.json (and the report), never hidden."""
    import dataclasses as dc

    from rollmatch.studies.study import _weak_points

    res = optimize(veh, pop=8, gen=2, seed=1, model="linear")
    lo, hi = np.array(res.settings["lower_bounds"]), np.array(res.settings["upper_bounds"])
    x = 0.5 * (lo + hi)
    x[0], x[3] = lo[0] + 0.004 * (hi[0] - lo[0]), hi[3] - 0.002 * (hi[3] - lo[3])
    # the front ride frequency of x, by hand: wheel rate k·MR² in series with the tyre
    f = veh.front
    kw = x[0] * 1e3 * f.spring_motion_ratio**2
    k = kw * f.tire_vertical_stiffness / (kw + f.tire_vertical_stiffness)
    corner = veh.sprung_mass * veh.cg_to_rear_axle / veh.wheelbase / 2
    f_front = np.sqrt(k / corner) / (2 * np.pi)
    cons = Constraints(ride_frequency_front_hz=(0.998 * f_front, 5.0),
                       roll_gradient_max_deg_per_g=25.0)
    res = dc.replace(res, designs=x[None], objectives=res.objectives[:1],
                     settings={**res.settings, "constraints": cons.names})
    opts = dict(speed_kmh=100.0, frequency_hz=0.5, amplitude_deg=24.5)
    weak = _weak_points(veh, res, 0, cons, opts)
    assert weak["at_bounds"] == {"front_spring_n_per_mm": "lower", "rear_bar_nm_per_rad": "upper"}
    assert list(weak["active_constraints"]) == ["ride_frequency_front_hz_low"]


def test_selected_json_has_the_weak_point_keys(study):
    out, _ = study
    sel = json.loads((out / "selected.json").read_text())
    assert isinstance(sel["at_bounds"], dict) and isinstance(sel["active_constraints"], dict)


def test_band_study_tables_compare_like_with_like(veh):
    """A band study's Table 3 rows are band averages in every fidelity (objective model and
    nonlinear sweep); the stepped sine, which has no band average, is left out."""
    from rollmatch.analysis import handling_metrics

    band = (0.3, 0.8)
    res = run_study(veh, pop=8, gen=2, seed=2, model="linear", band_hz=band, full=True)
    t = res.tables
    assert "rollmatch nonlinear-stepped" not in set(t["source"])
    comp = t[(t.table == 3) & (t.source == "rollmatch linear") & (t.design == "compromise")]
    pareto = res.compromise_metrics
    for k in rm.METRIC_KEYS:
        assert float(comp[k].iloc[0]) == pytest.approx(float(getattr(pareto, k)), rel=1e-9), k
    nl = t[(t.table == 3) & (t.source == "rollmatch nonlinear") & (t.design == "baseline")]
    freqs = np.linspace(*band, 9)
    want = np.mean([handling_metrics(veh, model="nonlinear", frequency_hz=f).roll_gain
                    for f in freqs])
    assert float(nl["roll_gain"].iloc[0]) == pytest.approx(float(want), rel=1e-9)


def test_a_reference_point_picks_the_front_design_at_it(veh):
    """With the reference point at a front design's own metrics, the minmax pick is that
    design (its achievement is 0, every other non-dominated design is worse somewhere)."""
    from rollmatch.studies.decision import select

    res = run_study(veh, pop=12, gen=3, seed=3, model="linear", full=False)
    F = res.optimization.objectives
    j = int(np.argmax(F[:, 1]))  # an extreme design: the worst roll gain of the front
    metrics = res.optimization.metrics.as_array()[j]
    with_ref = run_study(veh, pop=12, gen=3, seed=3, model="linear", full=False,
                         reference=list(metrics))
    assert np.allclose(with_ref.compromise, res.optimization.designs[j])
    with pytest.raises(rm.InputError, match="minmax"):
        select(F, "topsis", reference=F[j])


def test_study_file_reference_is_checked(tmp_path):
    from rollmatch.studies.study import load_study

    p = tmp_path / "s.toml"
    p.write_text("reference = [0.45, 0.07, 0.06, 0.7, 0.2]\n")
    with pytest.raises(rm.InputError, match="reference") as e:
        load_study(p)
    assert "6 metric values" in str(e.value)
    p.write_text("reference = [0.45, 0.07, 0.06, 0.7, 0.2, 0.13]\n")
    assert load_study(p)["reference"] == [0.45, 0.07, 0.06, 0.7, 0.2, 0.13]
