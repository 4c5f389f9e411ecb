"""Loading rollmatch's compiled kernels (numba), once per kernel module.

The kernels are optional accelerations of numpy reference paths: :func:`compiled` returns
``None`` (the caller keeps its numpy path) when numba cannot be imported or when the
environment sets ``ROLLMATCH_NUMBA=0``.

Every kernel call holds one process-wide lock: a kernel already runs on all cores, and
numba's ``workqueue`` threading layer (the only one where neither TBB nor OpenMP is available)
aborts the process when two threads launch parallel kernels at once (the decision page's
verification thread beside its server, a user's own threads).
"""

from __future__ import annotations

import functools
import importlib
import os
import threading

__all__ = ["compiled", "not_cached"]

_LOADED: dict = {}
_LOCK = threading.RLock()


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
    """The functions ``names`` of the kernel module ``rollmatch.<module>`` as a tuple (a single
    function for one name), or None without numba or with ``ROLLMATCH_NUMBA=0``.

    Parameters
    ----------
    module : str
        Kernel module inside the package, e.g. ``"_tires_numba"``.
    *names : str
        Functions to take from it.
    """
    key = (module, names)
    if key not in _LOADED:
        _LOADED[key] = None
        if os.environ.get("ROLLMATCH_NUMBA", "1") != "0":
            try:
                mod = importlib.import_module(f"rollmatch.{module}")
            except ImportError:
                pass
            else:
                found = tuple(_serialised(getattr(mod, n)) for n in names)
                _LOADED[key] = found[0] if len(found) == 1 else found
    return _LOADED[key]


def not_cached(module: str, *names: str) -> bool:
    """Whether one of the kernels ``names`` of ``rollmatch.<module>`` has no machine code in
    numba's on-disk cache yet, so that its first call will compile it (seconds to tens of
    seconds). False without numba, with ``ROLLMATCH_NUMBA=0`` or where the cache cannot be
    inspected.

    Parameters
    ----------
    module : str
        Kernel module inside the package, e.g. ``"_quasilinear_numba"``.
    *names : str
        Its kernels.
    """
    funcs = compiled(module, *names)
    if funcs is None:
        return False
    funcs = funcs if isinstance(funcs, tuple) else (funcs,)
    try:  # numba's cache index file of each kernel (not a public API: any failure = unknown)
        return any(not os.path.exists(getattr(f, "dispatcher", f)._cache._cache_file._index_path)
                   for f in funcs)  # fmt: skip
    except Exception:  # noqa: BLE001
        return False
