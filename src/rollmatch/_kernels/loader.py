"""Loading rollmatch's compiled kernels (numba), once per kernel module.

The kernels are optional accelerations of numpy reference paths: :func:`compiled` returns
``None`` (the caller keeps its numpy path) when numba cannot be imported or when the
environment sets ``ROLLMATCH_NUMBA=0``.

Every kernel call holds one process-wide lock (and releases the interpreter's, ``nogil``: the
decision page's server threads go on while a verification runs): a kernel already runs on all
cores, and
numba's ``workqueue`` threading layer (the only one where neither TBB nor OpenMP is available)
aborts the process when two threads launch parallel kernels at once (the decision page's
verification thread beside its server, a user's own threads).

A kernel compiles on its first call with argument types that numba's on-disk cache does not
hold yet (a fresh install; a tyre formula variant not used before: MF 6.x, p_Ky4 != 2), which
takes seconds to a minute. :func:`compile_notice` reports it (the CLI says so on stderr) and
every such compilation is logged on the ``rollmatch`` logger (INFO) with its duration.
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import functools
import importlib
import logging
import os
import threading
import time

__all__ = ["CompileReport", "compile_notice", "compiled", "compiling_elsewhere", "is_cached"]

#: the modules of this package that hold no kernel
NOT_KERNELS = ("__init__", "loader", "policy")

_LOADED: dict = {}
#: {(module, function): whether the process compiling it ahead still runs} (compiling_elsewhere)
_AHEAD: dict = {}
_LOCK = threading.RLock()
_LOG = logging.getLogger("rollmatch")


@dataclasses.dataclass
class CompileReport:
    """What :func:`compile_notice` saw compiled (not loaded from numba's disk cache).

    Attributes
    ----------
    kernels : list of str
        The rollmatch kernels compiled, outermost calls only (``module.function``).
    seconds : float
        Wall time spent compiling them [s].
    """

    kernels: list = dataclasses.field(default_factory=list)
    seconds: float = 0.0


def _kernel_name(event):
    """``module.function`` of a numba compile event's function if it is one of rollmatch's,
    else None."""
    func = getattr(event.data.get("dispatcher"), "py_func", None)
    mod = getattr(func, "__module__", "") or ""
    return f"{mod}.{func.__name__}" if mod.startswith("rollmatch.") else None


def _listener(report, on_start=None, on_done=None):
    """A numba event listener that fills ``report`` with the outermost compilations of
    rollmatch kernels, calling ``on_start(name)`` as one begins and ``on_done(name, seconds)``
    as it ends (numba fires ``numba:compile`` only for a real compilation: a cache hit returns
    before it; compilations run one at a time under numba's compiler lock)."""
    from numba.core import event

    class Watch(event.Listener):
        def __init__(self):
            self.depth = 0
            self.t0 = 0.0

        def on_start(self, ev):
            name = _kernel_name(ev)
            if name is None:
                return
            if self.depth == 0:
                self.t0 = time.perf_counter()
                if on_start is not None:
                    on_start(name)
            self.depth += 1

        def on_end(self, ev):
            name = _kernel_name(ev)
            if name is None or self.depth == 0:
                return
            self.depth -= 1
            if self.depth == 0:
                dt = time.perf_counter() - self.t0
                report.kernels.append(name)
                report.seconds += dt
                if on_done is not None:
                    on_done(name, dt)

    return Watch()


@contextlib.contextmanager
def compile_notice(on_start=None):
    """Watch the block for compilations of rollmatch's kernels.

    Parameters
    ----------
    on_start : callable, optional
        Called with the kernel's name when the block's first compilation begins (to tell the
        user why the next seconds are slow).

    Yields
    ------
    CompileReport
        Filled in as kernels compile; complete when the block ends. Empty without numba or
        when everything came from the disk cache.
    """
    report = CompileReport()
    try:
        from numba.core import event
    except ImportError:
        yield report
        return

    def first(name):
        if on_start is not None and not report.kernels:
            on_start(name)

    listener = _listener(report, first)
    event.register("numba:compile", listener)
    try:
        yield report
    finally:
        event.unregister("numba:compile", listener)


def _kernel_sources(pkg):
    """{kernel module: the mtime of the newest kernel source it depends on (itself and, through
    its ``from ._x import`` lines, transitively the others)}."""
    import re

    files = {p.stem: p for p in pkg.glob("*.py") if p.stem not in NOT_KERNELS}
    deps = {m: set(re.findall(r"^from \.(\w+) import", f.read_text(), re.M)) & files.keys()
            for m, f in files.items()}
    newest = {}
    for m in files:
        seen, todo = set(), [m]
        while todo:
            d = todo.pop()
            if d not in seen:
                seen.add(d)
                todo += deps[d]
        newest[m] = max(files[d].stat().st_mtime for d in seen)
    return newest


@functools.cache
def _drop_stale_caches():
    """Remove numba's cache index of every rollmatch kernel that is older than a kernel source
    its module imports (once per process).

    numba keys a kernel's disk cache on its own module's file only: after an edit of
    ``tires.py`` or ``vmath.py`` in a source checkout, the quasi-linear and nonlinear
    kernels that inline them would load their old machine code silently. An install writes
    all sources at once, before any index, so there this removes nothing. A removed index
    makes numba compile that kernel again on its next call (and say so: :func:`compile_notice`).
    """
    from pathlib import Path

    try:
        pkg = Path(__file__).parent
        newest = _kernel_sources(pkg)
        dirs = [pkg / "__pycache__"]
        if os.environ.get("NUMBA_CACHE_DIR"):  # recent numba: rollmatch_<hash>; older:
            user = Path(os.environ["NUMBA_CACHE_DIR"])  # the source path mirrored
            dirs += [*user.glob(f"{pkg.name}_*"), user / pkg.relative_to(pkg.anchor)]
        for d in dirs:
            for index in d.glob("*.nbi") if d.is_dir() else ():
                module = index.name.split(".", 1)[0]
                if module in newest and index.stat().st_mtime < newest[module]:
                    index.unlink(missing_ok=True)
    except OSError:  # a read-only or vanished cache: numba copes on its own
        pass


@functools.cache
def _log_compilations():
    """Log every compilation of a rollmatch kernel in this process (installed once)."""
    from numba.core import event

    def start(name):
        _LOG.info("compiling %s for this machine (once: numba keeps it in its disk cache)", name)

    def done(name, seconds):
        _LOG.info("compiled %s in %.1f s", name, seconds)

    event.register("numba:compile", _listener(CompileReport(), start, done))


def _serialised(func):
    """``func`` (a numba dispatcher) called under the kernels' lock; other objects as they
    are."""
    if not hasattr(func, "py_func"):
        return func

    @functools.wraps(func)
    def call(*args, **kwargs):
        with _LOCK:
            return func(*args, **kwargs)

    call.dispatcher = func
    return call


def compiled(module: str, *names: str):
    """The functions ``names`` of the kernel module ``rollmatch._kernels.<module>``, or None
    without numba or with ``ROLLMATCH_NUMBA=0``: a single function for one name, else a named
    tuple whose fields are the names (``k.metric_point``; it unpacks in their order).

    Parameters
    ----------
    module : str
        Kernel module of :mod:`rollmatch._kernels`, e.g. ``"tires"``.
    *names : str
        Functions to take from it.
    """
    if _AHEAD:
        for n in names:
            _wait_for_elsewhere(module, n)
    key = (module, names)
    if key not in _LOADED:
        _LOADED[key] = None
        if os.environ.get("ROLLMATCH_NUMBA", "1") != "0":
            _drop_stale_caches()
            try:
                mod = importlib.import_module(f"{__package__}.{module}")
            except ImportError:
                pass
            else:
                _log_compilations()
                found = tuple(_serialised(getattr(mod, n)) for n in names)
                if len(found) == 1:
                    _LOADED[key] = found[0]
                else:
                    _LOADED[key] = collections.namedtuple(f"{module}_kernels", names)(*found)
    return _LOADED[key]


def is_cached(module: str, name: str):
    """Whether numba's disk cache holds the kernel ``module.name`` (its index file exists:
    compiled before on this machine, for some argument types), or None without numba or with
    ``ROLLMATCH_NUMBA=0``.

    Parameters
    ----------
    module : str
        Kernel module of :mod:`rollmatch._kernels`, e.g. ``"nonlinear"``.
    name : str
        The kernel function.
    """
    kernel = compiled(module, name)
    if kernel is None:
        return None
    try:
        return os.path.exists(kernel.dispatcher._cache._cache_file._index_path)
    except AttributeError:  # another numba's layout: say cold, the helper then loads it
        return False


def compiling_elsewhere(kernels, running) -> None:
    """Say that another process compiles ``kernels`` into numba's disk cache: the first
    :func:`compiled` of one of them then waits until its cache index appears or ``running()``
    turns false (at most :data:`AHEAD_WAIT_S`), and loads it from the cache instead of
    compiling it a second time here.

    Parameters
    ----------
    kernels : iterable of (str, str)
        ``(module, function)`` pairs.
    running : callable
        Whether that process still runs.
    """
    for k in kernels:
        _AHEAD[tuple(k)] = running


#: the longest a first use waits for a kernel compiled elsewhere [s]
AHEAD_WAIT_S = 120.0


def _wait_for_elsewhere(module, name):
    running = _AHEAD.pop((module, name), None)
    if running is None:
        return
    t0 = time.monotonic()
    while running() and is_cached(module, name) is False \
            and time.monotonic() - t0 < AHEAD_WAIT_S:
        time.sleep(0.05)
