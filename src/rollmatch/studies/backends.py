"""Execution backends: where chunks of designs are evaluated.

One small interface, :meth:`Backend.map`: apply a function to a list of chunks and return the
results in order. ``local`` runs them in this process (vectorised; the fastest for the linear and
quasi-linear models, whose chunks cost milliseconds). ``dask`` sends them to a
``dask.distributed`` cluster — a :class:`~distributed.LocalCluster` of ``workers`` processes,
or an existing scheduler at ``scheduler`` — with retries on worker loss; worth it when each
chunk is costly (the nonlinear swept-sine model). Dask is an optional extra:
``pip install -e ".[dask]"``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from rollmatch.core.errors import InputError

__all__ = ["Backend", "LocalBackend", "DaskBackend", "get_backend", "chunk_slices"]


def chunk_slices(n: int, chunk: int) -> list[slice]:
    """Contiguous slices of ``chunk`` rows covering ``range(n)``."""
    if not isinstance(chunk, int | np.integer) or chunk < 1:
        raise InputError("--chunk", chunk, "must be an integer >= 1")
    return [slice(i, min(i + chunk, n)) for i in range(0, n, chunk)]


class Backend:
    """Interface: ``map(fn, items)`` → list of ``fn(item)`` in the order of ``items``."""

    name = "base"

    def map(self, fn: Callable, items: Sequence, progress: Callable | None = None) -> list:
        """Apply ``fn`` to every item; ``progress(k_done, n)`` after each finished item."""
        raise NotImplementedError

    def close(self):
        """Release resources."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class LocalBackend(Backend):
    """Evaluate in this process, one chunk after the other."""

    name = "local"

    def map(self, fn, items, progress=None):
        out = []
        for k, it in enumerate(items):
            out.append(fn(it))
            if progress is not None:
                progress(k + 1, len(items))
        return out


class DaskBackend(Backend):
    """Evaluate on a dask.distributed cluster (retries on worker loss, results in order).

    Parameters
    ----------
    workers : int, optional
        Start a LocalCluster with this many single-threaded worker processes.
    scheduler : str, optional
        Address of an existing scheduler (``tcp://host:8786``) instead.
    retries : int
        Times a task is retried when its worker dies.
    processes : bool
        Worker processes (True) or threads in this process (False, e.g. for tests).
    """

    name = "dask"

    def __init__(self, workers: int | None = None, scheduler: str | None = None, retries: int = 3,
                 processes: bool = True):
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise InputError(
                "--workers" if scheduler is None else "--scheduler",
                workers if scheduler is None else scheduler,
                'the dask backend needs the optional extra: pip install -e ".[dask]"',
            ) from None
        if scheduler is None:
            if not isinstance(workers, int) or workers < 1:
                raise InputError("--workers", workers, "must be an integer >= 1")
            self._cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                         processes=processes, dashboard_address=":0")
            self.n_workers = workers
            self.client = Client(self._cluster)
        else:
            self._cluster = None
            try:
                self.client = Client(scheduler, timeout="10s")
            except OSError as exc:
                raise InputError("--scheduler", scheduler, f"cannot connect ({exc})") from None
            self.n_workers = max(len(self.client.scheduler_info().get("workers", {})), 1)
        self.retries = int(retries)

    def map(self, fn, items, progress=None):
        from distributed import as_completed

        futures = self.client.map(fn, list(items), retries=self.retries, pure=False)
        if progress is not None:
            for k, _ in enumerate(as_completed(futures), start=1):
                progress(k, len(futures))
        return self.client.gather(futures)

    def close(self):
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()


def get_backend(name: str = "local", workers: int | None = None, scheduler: str | None = None):
    """A backend by name: ``"local"`` or ``"dask"`` (also chosen by ``workers``/``scheduler``)."""
    if scheduler is not None or workers is not None:
        name = "dask"
    if name == "local":
        return LocalBackend()
    if name == "dask":
        return DaskBackend(workers=workers or 2, scheduler=scheduler)
    raise InputError("--backend", name, "must be 'local' or 'dask'")
