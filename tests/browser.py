"""Serve the decision page in a thread and drive it with Playwright and the system Chromium
(shared by tests/test_app_browser.py and benchmarks/bench_app.py)."""

from __future__ import annotations

import contextlib
import shutil
import socket
import threading


def chromium_path() -> str | None:
    """The system Chromium, or None."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        p = shutil.which(name)
        if p:
            return p
    return None


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def serving(data):
    """The page of ``data`` on a free localhost port; yields its URL."""
    from werkzeug.serving import make_server

    from rollmatch.app.page import create_app

    app = create_app(data)
    port = free_port()
    server = make_server("127.0.0.1", port, app.server, threaded=True)
    t = threading.Thread(target=server.serve_forever, daemon=True)
    t.start()
    try:
        yield f"http://127.0.0.1:{port}/"
    finally:
        server.shutdown()
        t.join(5)


@contextlib.contextmanager
def browser():
    """A headless Chromium (Playwright against the system binary)."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium_path(), args=["--no-sandbox"])
        try:
            yield b
        finally:
            b.close()


#: JavaScript: the first y value of the first trace of the FRF plot (changes with the design)
FRF_FIRST_Y = "() => { const g = document.querySelector('#frf-plot .js-plotly-plot');" \
    " return g && g._fullData && g._fullData.length ? g._fullData[0].y[0] : null; }"


def set_input(page, key, text):
    """Type ``text`` into the input of design key ``key`` and commit it (Enter)."""
    box = page.locator(f"#input-{key}")
    box.fill(str(text))
    box.press("Enter")


def wait_changed(page, selector, old, timeout=10000):
    """Wait until the text of ``selector`` differs from ``old``; return the new text."""
    page.wait_for_function(
        "([s, o]) => { const e = document.querySelector(s); return e && e.innerText !== o; }",
        arg=[selector, old], timeout=timeout)
    return page.inner_text(selector)


class DashClient:
    """Call the page's callbacks over HTTP as the browser does (``/_dash-update-component``),
    one client per session: the load test's and the benchmark's driver.

    Parameters
    ----------
    url : str
        The page's URL (``http://127.0.0.1:PORT/``).
    """

    def __init__(self, url):
        import json
        import urllib.request

        self.url = url.rstrip("/")
        with urllib.request.urlopen(f"{self.url}/_dash-dependencies", timeout=30) as r:
            self.deps = json.loads(r.read())

    def _dep(self, output):
        """The callback one of whose outputs is ``output`` (``"id.property"``)."""
        for d in self.deps:
            outs = self._outputs(d["output"])
            if output in [f"{o['id']}.{o['property']}" for o in
                          (outs if isinstance(outs, list) else [outs])]:
                return d
        raise KeyError(output)

    @staticmethod
    def _outputs(spec):
        parts = spec[2:-2].split("...") if spec.startswith("..") else [spec]
        out = []
        for p in parts:
            cid, prop = p.split("@")[0].rsplit(".", 1)
            out.append({"id": cid, "property": prop})
        return out if spec.startswith("..") else out[0]

    def post(self, body, timeout=60):
        """POST ``body`` (bytes, or an object sent as JSON); returns (status, bytes)."""
        import json
        import urllib.error
        import urllib.request

        data = body if isinstance(body, bytes) else json.dumps(body).encode()
        req = urllib.request.Request(f"{self.url}/_dash-update-component", data=data,
                                     headers={"Content-Type": "application/json"})
        try:
            with urllib.request.urlopen(req, timeout=timeout) as r:
                return r.status, r.read()
        except urllib.error.HTTPError as e:
            return e.code, e.read()

    def request(self, output, inputs, state=()):
        """The request body of the callback with the output ``output`` (``"id.property"``),
        with its inputs' and states' values in order."""
        dep = self._dep(output)
        ins = [{"id": i["id"], "property": i["property"], "value": v}
               for i, v in zip(dep["inputs"], inputs, strict=True)]
        sts = [{"id": s["id"], "property": s["property"], "value": v}
               for s, v in zip(dep["state"], state, strict=True)]
        return {"output": dep["output"], "outputs": self._outputs(dep["output"]),
                "inputs": ins, "changedPropIds": [f"{ins[0]['id']}.{ins[0]['property']}"],
                "state": sts}

    def call(self, output, inputs, state=()):
        """Call the callback with the output ``output``; returns its ``response`` ({id:
        {property: value}}, without the outputs it left unchanged)."""
        import json

        status, text = self.post(self.request(output, inputs, state))
        if status == 204:
            return {}
        if status != 200:
            raise RuntimeError(f"HTTP {status}: {text[:200]!r}")
        return json.loads(text)["response"]
