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
