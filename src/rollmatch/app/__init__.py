"""``rollmatch app``: the interactive decision page (needs the ``app`` extra: Dash).

:mod:`rollmatch.app.core` computes what the page shows (no web framework);
:mod:`rollmatch.app.page` wires it to Dash widgets; :func:`serve` runs it on localhost.
"""

from __future__ import annotations

from rollmatch.app.core import AppData, load_study_dir, quick_study

__all__ = ["AppData", "load_study_dir", "quick_study", "require_dash", "serve"]


#: the interfaces that keep the page on this machine
LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1")


def require_dash():
    """Import Dash, or raise an :class:`~rollmatch.InputError` saying how to install it."""
    from rollmatch.core.errors import InputError

    try:
        import dash  # noqa: F401
        import dash_ag_grid  # noqa: F401
        import plotly  # noqa: F401
    except ImportError:
        raise InputError("rollmatch app", "dash not installed",
                         "the app needs the app extra (Dash, dash-ag-grid): pip install -e \".[app]\"") from None


def serve(data: AppData, host="127.0.0.1", port=8050, open_browser=True, echo=print):
    """Serve the page for ``data`` until interrupted.

    Parameters
    ----------
    data : AppData
        The study to explore.
    host : str
        Interface to bind (localhost by default: the page is not shared on the network).
    port : int
        TCP port [-].
    open_browser : bool
        Open the page in the default browser.
    echo : callable
        Where to print the URL.
    """
    require_dash()
    import time

    from rollmatch.app.core import warm_up
    from rollmatch.app.page import create_app

    t0 = time.perf_counter()
    warm_up(data)  # (the first verification would load the kernels under every session's feet)
    echo(f"kernels ready in {time.perf_counter() - t0:.1f} s")
    app = create_app(data)
    url = f"http://{host}:{port}/"
    echo(f"rollmatch app: {url}  (Ctrl+C to stop)")
    if host not in LOCAL_HOSTS:
        echo(f"warning: --host {host}: the page has no authentication; anyone who can reach "
             f"this machine on port {port} can use it and start verifications")
    if open_browser:
        import webbrowser

        threading_timer(1.0, lambda: webbrowser.open(url))
    app.run(host=host, port=port, debug=False)


def threading_timer(delay, fn):
    """Call ``fn`` after ``delay`` [s] on a daemon thread."""
    import threading

    t = threading.Timer(delay, fn)
    t.daemon = True
    t.start()
    return t
