"""Latency of the decision page, driven through a real headless Chromium.

Run from the repository root (needs the app extra, Playwright and a system Chromium)::

    python benchmarks/bench_app.py [--n 20] [--sessions 20] [--screenshot docs/app.png]
    python benchmarks/bench_app.py --load-only [--sessions 20]   # no browser needed

Prints, in one run:

(a) the latency from committing a new front spring rate in ``#input-front_spring_n_per_mm``
    (Enter) until ``#metric-roll_gain`` shows the new value **and** the FRF figure has been
    redrawn with the new design (its first trace changed), over ``--n`` changes: median, 90th
    percentile and worst [ms];
(b) side by side, the server's share: the same two library calls the callbacks make
    (``evaluate_design`` and ``frf_curves``), timed in-process, median [ms], and the ratio
    (a)/(b): what the browser, HTTP and Plotly add;
(c) optionally, a full-page screenshot of the page (``--screenshot``);
(d) the page under load: ``--sessions`` sessions at once (callback level, over HTTP as the
    browser calls it: tests/browser.py's ``DashClient``), each typing five designs and then
    verifying its last one while the others type: the updates' median, p95 and worst latency
    [ms] (target: p95 <= 500 ms), the sessions whose answers were not their own design's
    (cross-talk: must be 0), the verifications finished, and whether the server still serves;
    first with the page served as users serve it (``rollmatch app --study-dir``, a process of
    its own), then side by side in a thread of the clients' process.
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from browser import (  # noqa: E402
    FRF_FIRST_Y,
    DashClient,
    browser,
    chromium_path,
    serving,
    set_input,
)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20, help="input changes to time")
    ap.add_argument("--screenshot", default=None, help="write a full-page PNG here")
    ap.add_argument("--sessions", type=int, default=20, help="concurrent sessions of (d)")
    ap.add_argument("--load-only", action="store_true", help="only (d): no browser")
    ap.add_argument("--no-verify", action="store_true",
                    help="(d) without the verifications: the updates alone")
    args = ap.parse_args(argv)
    if chromium_path() is None and not args.load_only:
        sys.exit("no Chromium on this machine (apt-get install -y chromium)")
    from _common import machine_line

    print(machine_line())

    import numpy as np

    from rollmatch.app import core
    from rollmatch.cli import main as cli

    study = tempfile.TemporaryDirectory()
    tmp = study.name
    try:
        cli(["run", "--out", tmp])
    except SystemExit as e:
        if e.code not in (0, None):
            raise
    data = core.load_study_dir(tmp)
    if args.load_only:
        load(data, args.sessions, verify=not args.no_verify, study_dir=tmp)
        return
    rates = np.linspace(30, 80, args.n)

    # (b) the server's share, in-process
    server = []
    for x in rates:
        d = [x, 32, 29400, 12800]
        t0 = time.perf_counter()
        core.evaluate_design(data, d)
        core.frf_curves(data, np.array([d]))
        server.append(time.perf_counter() - t0)

    # (a) through the browser
    lat = []
    with serving(data) as url, browser() as b:
        page = b.new_page(viewport={"width": 1400, "height": 2200})
        page.goto(url)
        page.wait_for_selector("#metric-roll_gain", timeout=30000)
        page.wait_for_function(FRF_FIRST_Y)
        for x in rates:
            old = page.inner_text("#metric-roll_gain")
            y_old = page.evaluate(FRF_FIRST_Y)
            t0 = time.perf_counter()
            set_input(page, "front_spring_n_per_mm", f"{x:.3f}")
            page.wait_for_function(
                "([o, y]) => document.querySelector('#metric-roll_gain').innerText !== o"
                f" && ({FRF_FIRST_Y})() !== y", arg=[old, y_old], polling="raf")
            lat.append(time.perf_counter() - t0)
        if args.screenshot:
            set_input(page, "front_spring_n_per_mm", "55")
            time.sleep(1.0)
            page.screenshot(path=args.screenshot, full_page=True)
            print(f"wrote {args.screenshot}")

    ms = [1e3 * v for v in sorted(lat)]
    p90 = ms[min(len(ms) - 1, int(round(0.9 * (len(ms) - 1))))]
    srv = 1e3 * statistics.median(server)
    print(f"(a) browser latency, input -> metrics and FRF redrawn, {len(ms)} changes: "
          f"median {statistics.median(ms):.0f} ms, p90 {p90:.0f} ms, worst {ms[-1]:.0f} ms "
          f"(target <= 250 ms)")
    print(f"(b) server share (evaluate_design + frf_curves in-process): median {srv:.1f} ms; "
          f"ratio (a)/(b) = {statistics.median(ms) / srv:.1f}")
    load(data, args.sessions, study_dir=tmp)


@contextlib.contextmanager
def own_process(study_dir):
    """The page as users serve it, ``rollmatch app --study-dir DIR`` in a process of its own
    (its interpreter not shared with the load's clients); yields its URL."""
    import urllib.request

    from browser import free_port

    port = free_port()
    p = subprocess.Popen([sys.executable, "-m", "rollmatch.cli", "app", "--study-dir",
                          str(study_dir), "--port", str(port), "--no-browser"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}/"
    try:
        for _ in range(600):
            try:
                with urllib.request.urlopen(url, timeout=2):
                    break
            except OSError:
                if p.poll() is not None:
                    raise RuntimeError("rollmatch app ended before serving") from None
                time.sleep(0.1)
        yield url
    finally:
        p.terminate()
        p.wait(30)


def load(data, sessions, verify=True, study_dir=None):
    """(d): ``sessions`` sessions at once, each typing five designs and (``verify``)
    verifying: the page in a process of its own (``rollmatch app``, as users run it) and,
    side by side, in a thread of this process beside the clients (their HTTP and JSON then
    share its interpreter)."""
    if study_dir is not None:
        with own_process(study_dir) as url:
            _load(data, sessions, verify, url, "server in its own process")
    with serving(data) as url:
        _load(data, sessions, verify, url, "server in the clients' process")


def _load(data, sessions, verify, url, where):
    import concurrent.futures

    import numpy as np
    from test_app_load import session

    from rollmatch.app import core
    from rollmatch.core.results import METRIC_KEYS

    session(url, 999, n_updates=2)  # the page's first calls (figure layouts built once)
    t0 = time.perf_counter()
    with concurrent.futures.ThreadPoolExecutor(sessions) as pool:
        runs = list(pool.map(lambda k: session(url, k, n_updates=5, verify=verify,
                                               timeout=900), range(sessions)))
    wall = time.perf_counter() - t0
    alive = DashClient(url).call("design.data", ["43", "32", "29400", "12800"])
    lat = sorted(1e3 * v for _, _, ls in runs for v in ls)
    p95 = lat[min(len(lat) - 1, int(round(0.95 * (len(lat) - 1))))]
    crossed = 0
    for answers, result, _ in runs:
        own = [core.evaluate_design(data, np.array(d))["metrics"] for _, d, _ in answers]
        ok = all(d == [float(v) for v in vals] and all(abs(m[k] - o[k]) <= 1e-12 * abs(o[k])
                                                       for k in METRIC_KEYS)
                 for (vals, d, m), o in zip(answers, own, strict=True))
        ok = ok and (not verify or (result is not None
                                    and result["design"] == answers[-1][1]))
        crossed += not ok
    what = "then verifying" if verify else "(no verification)"
    print(f"(d) {where}: {sessions} sessions at once, each typing 5 designs {what} (wall "
          f"{wall:.1f} s): update latency median {statistics.median(lat):.0f} ms, p95 "
          f"{p95:.0f} ms, worst {lat[-1]:.0f} ms (target p95 <= 500 ms); sessions with an "
          f"answer not their own: {crossed}; verifications finished: "
          f"{sum(r is not None for _, r, _ in runs)} of {sessions}; serving after: "
          f"{'yes' if alive.get('design') else 'no'}")


if __name__ == "__main__":
    main()
