"""The decision page under load, over HTTP as the browser calls it: twenty sessions editing
designs while some verify, each session's answers its own; malformed requests answered without
a traceback while the server goes on serving (the latencies: benchmarks/bench_app.py)."""

from __future__ import annotations

import concurrent.futures
import json
import logging
import time

import numpy as np
import pytest
from browser import DashClient, serving

pytest.importorskip("dash")

from rollmatch.app import core  # noqa: E402
from rollmatch.core.results import DESIGN_KEYS, METRIC_KEYS  # noqa: E402

BASE = np.array([43.0, 32.0, 29400.0, 12800.0])
SESSIONS = 20
#: sessions of the twenty that also verify (each a nonlinear swept and stepped sine; the
#: benchmark verifies in all twenty)
VERIFYING = 2


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    from rollmatch.cli import main

    with pytest.raises(SystemExit) as e:
        main(["optimize", "--pop", "16", "--gen", "4", "--out", str(out), "--quiet"])
    assert e.value.code in (0, None)
    return core.load_study_dir(out)


@pytest.fixture(scope="module")
def url(data):
    with serving(data) as u:
        yield u


def session(url, k, n_updates=3, verify=False, timeout=300):
    """One browser tab's worth of calls: ``n_updates`` typed designs, then (``verify``) a
    verification polled to its end. Returns [(typed values, design, metrics)], the verified
    result or None, and the updates' latencies [s]."""
    client = DashClient(url)
    rng = np.random.default_rng(1000 + k)
    answers, latencies = [], []
    for _ in range(n_updates):
        values = [f"{v:.6g}" for v in BASE * rng.uniform(0.8, 1.25, 4)]
        t0 = time.perf_counter()
        r = client.call("design.data", values)
        latencies.append(time.perf_counter() - t0)
        answers.append((values, r["design"]["data"], r["design-metrics"]["data"]))
    result = None
    if verify:
        design = answers[-1][1]
        job = client.call("verify-job.data", [1], [design])["verify-job"]["data"]
        t0 = time.time()
        for n in range(1, 100000):
            r = client.call("verify-progress.children", [n], [job])
            if "verify-result" in r:
                result = r["verify-result"]["data"]
                break
            assert not str(r["verify-progress"]["children"]).startswith("verification failed")
            assert time.time() - t0 < timeout, "verification did not finish"
            time.sleep(0.25)
    return answers, result, latencies


def test_twenty_sessions_at_once_each_get_their_own_answers(url, data):
    with concurrent.futures.ThreadPoolExecutor(SESSIONS) as pool:
        runs = list(pool.map(lambda k: session(url, k, verify=k < VERIFYING), range(SESSIONS)))
    for k, (answers, result, _) in enumerate(runs):
        for values, design, metrics in answers:
            assert design == [float(v) for v in values]  # this session's design, no other's
            own = core.evaluate_design(data, np.array(design))["metrics"]
            for key in METRIC_KEYS:  # the metrics of this design, computed anew in-process
                assert metrics[key] == pytest.approx(own[key], rel=1e-12, abs=1e-15)
        if k < VERIFYING:
            assert result["design"] == answers[-1][1]
            assert result["stepped"]["yaw_rate_gain"] == pytest.approx(
                answers[-1][2]["yaw_rate_gain"], rel=0.1)  # nonlinear near the quasi-linear
    designs = {tuple(a[1]) for run in runs for a in run[0]}
    assert len(designs) == SESSIONS * 3  # the sessions typed different designs


BAD_VALUES = ["1e400", "-1e308", "nan", "", "abc", None, {"a": 1}, [1, 2], True, "9" * 400]


@pytest.mark.parametrize("body", [
    b"garbage{", b"", b"[]", b"null", json.dumps({"output": "nothing.here"}).encode(),
    json.dumps({"output": "..design.data...design-metrics.data.."}).encode(),
    b"\xff\xfe\x00",
], ids=["garbage", "empty", "list", "null", "unknown-output", "no-inputs", "not-utf8"])
def test_malformed_requests_are_answered_without_a_traceback(url, body, caplog):
    client = DashClient(url)
    with caplog.at_level(logging.WARNING):
        status, text = client.post(body)
    assert 400 <= status < 500
    assert b"Traceback" not in text and b"File \"" not in text
    assert not [r for r in caplog.records if r.exc_info]  # logged as a line, if at all
    r = client.call("design.data", ["43", "32", "29400", "12800"])  # still serving
    assert r["design"]["data"] == list(BASE)


@pytest.mark.parametrize("bad", BAD_VALUES, ids=[repr(b)[:12] for b in BAD_VALUES])
def test_values_of_the_wrong_kind_are_marked_on_the_field(url, bad, caplog):
    client = DashClient(url)
    with caplog.at_level(logging.WARNING):
        r = client.call("design.data", [bad, "32", "29400", "12800"])
    assert "design" not in r  # the last valid design stays
    msg = r[f"error-{DESIGN_KEYS[0]}"]["children"]
    assert msg and "N/mm" in msg and len(msg) < 120
    assert not [rec for rec in caplog.records if rec.exc_info]
    assert client.call("design.data", ["44", "32", "29400", "12800"])["design"]["data"][0] == 44.0


def test_a_poll_for_a_job_that_does_not_exist_says_so(url):
    r = DashClient(url).call("verify-progress.children", [1], ["no-such-job"])
    assert r["verify-progress"]["children"] == "no verification running"
