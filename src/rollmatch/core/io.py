"""Atomic output files: every file is written to a temporary name in its folder and renamed into
place, so an interrupted run leaves the previous complete file or none, never half a file."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = [
    "read_toml", "write_atomic", "write_json", "write_csv", "save_figure", "json_ready",
    "provenance", "output_lock", "LOCK_NAME",
]


def read_toml(path, option: str) -> dict:
    """Parse a TOML input file named by a CLI option; InputError if missing or malformed."""
    import tomllib

    from rollmatch.core.errors import InputError

    p = Path(path)
    if not p.is_file():
        raise InputError(option, str(path), "file not found")
    try:
        return tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(p.name, "TOML", f"is not valid TOML: {exc}") from None


def write_atomic(path, data: str | bytes, durable: bool = True) -> Path:
    """Write ``data`` to ``path`` atomically (temp file in the same folder + os.replace).

    A failure of the file system (read-only, full, no permission) leaves the previous file
    intact and no temporary file, and is raised as :class:`~rollmatch.core.errors.InputError`
    naming the file and the reason.

    Parameters
    ----------
    path : str or Path
        The file to write.
    data : str or bytes
        Its whole content.
    durable : bool
        ``False`` skips the fsync: still atomic against a killed process (what checkpoints
        need, every generation), not against a power cut.
    """
    from rollmatch.core.errors import InputError

    path = Path(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        mode = "wb" if isinstance(data, bytes) else "w"
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        with os.fdopen(fd, mode, **({} if mode == "wb" else {"encoding": "utf-8"})) as fh:
            fh.write(data)
            fh.flush()
            if durable:
                os.fsync(fh.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the usual permissions
        os.replace(tmp, path)
    except OSError as exc:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
        reason = exc.strerror or str(exc)
        raise InputError(str(path), type(exc).__name__,
                         f"cannot be written ({reason}); the previous file, if any, is "
                         "unchanged") from None
    except BaseException:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
        raise
    return path


#: the lock file of an output folder in use
LOCK_NAME = ".rollmatch.lock"


class output_lock:  # noqa: N801 - used as a context manager, like open()
    """One writer per output folder: ``with output_lock(folder, "run"): ...``.

    Creates ``folder/.rollmatch.lock`` exclusively (pid, host, command, start time). A second
    writer is refused with an :class:`~rollmatch.core.errors.InputError` naming the holder; a lock
    whose process no longer runs on this host (a killed run) is stale and taken over. The lock
    is removed on exit, and the folder too if this writer created it and left it empty.

    Parameters
    ----------
    folder : str or Path
        The output folder.
    command : str
        What holds the lock (for the message).
    """

    def __init__(self, folder, command: str = "rollmatch"):
        self.folder = Path(folder)
        self.command = command
        self.path = self.folder / LOCK_NAME
        self._created = False

    def __enter__(self):
        import socket
        import time
        import uuid

        from rollmatch.core.errors import InputError

        existed = self.folder.exists()
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError("--out", str(self.folder),
                             f"cannot be created ({exc.strerror or exc})") from None
        self._created = not existed
        self._token = uuid.uuid4().hex
        me = {"pid": os.getpid(), "host": socket.gethostname(), "command": self.command,
              "started": time.strftime("%Y-%m-%d %H:%M:%S"), "token": self._token}
        try:
            # the lock appears with its content at once: written aside, then hard-linked into
            # place (the link fails if a lock is there), so no reader sees a half-written lock
            fd, tmp = tempfile.mkstemp(prefix=".rollmatch.lock.", dir=self.folder)
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(json.dumps(me))
            try:
                for _ in range(3):
                    try:
                        os.link(tmp, self.path)
                        return self
                    except FileExistsError:
                        holder = self._holder()
                        if holder is not None:
                            raise InputError(
                                "--out", str(self.folder),
                                f"is in use by another rollmatch {holder.get('command')} (pid "
                                f"{holder.get('pid')} on {holder.get('host')}, started "
                                f"{holder.get('started')}); wait for it to finish or choose "
                                "another --out") from None
                        # stale: its process is gone. Move it aside (atomic: of two writers
                        # that both found it stale, one moves it, the other retries the link);
                        # if what was moved is not the stale lock read above but a new live
                        # one, put it back
                        stale = self._text
                        aside = f"{tmp}.stale"
                        try:
                            os.rename(self.path, aside)
                        except FileNotFoundError:
                            continue
                        if Path(aside).read_text(encoding="utf-8") != stale:
                            try:
                                os.link(aside, self.path)
                            except FileExistsError:
                                pass
                            Path(aside).unlink(missing_ok=True)
                            continue
                        Path(aside).unlink(missing_ok=True)
            finally:
                Path(tmp).unlink(missing_ok=True)
        except InputError:
            self._remove_folder()
            raise
        except OSError as exc:
            self._remove_folder()
            raise InputError("--out", str(self.folder),
                             f"cannot be written ({exc.strerror or exc})") from None
        self._remove_folder()
        raise InputError("--out", str(self.folder), "could not take the folder's lock")

    def _remove_folder(self):
        if self._created:
            try:
                self.folder.rmdir()  # only if empty
            except OSError:
                pass

    def _holder(self):
        """The lock's content if its process still runs (None: stale or unreadable)."""
        import socket

        try:
            self._text = self.path.read_text(encoding="utf-8")
        except OSError:
            self._text = None
            return None
        try:
            holder = json.loads(self._text)
            pid = int(holder["pid"])
        except (OSError, ValueError, KeyError, TypeError):
            return None  # a half-written or foreign file: treat as stale
        if holder.get("host") != socket.gethostname():
            return holder  # another machine's process: cannot check, assume it runs
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return None
        except PermissionError:
            return holder
        return holder

    def __exit__(self, *exc):

        try:  # remove the lock only if it is still ours
            if json.loads(self.path.read_text(encoding="utf-8")).get("token") == self._token:
                self.path.unlink(missing_ok=True)
        except (OSError, ValueError):
            pass
        self._remove_folder()
        return False



def json_ready(obj):
    """Convert numpy scalars/arrays and non-finite floats (→ None) for JSON."""
    if isinstance(obj, dict):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_ready(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


def write_json(path, obj) -> Path:
    """Atomic JSON (NaN written as null)."""
    return write_atomic(path, json.dumps(json_ready(obj), indent=2) + "\n")


def write_csv(path, frame) -> Path:
    """Atomic CSV of a pandas DataFrame (no index)."""
    return write_atomic(path, frame.to_csv(index=False))


def save_figure(fig, path) -> Path:
    """Atomic PNG/SVG of a matplotlib figure (format from the suffix)."""
    import io as _io

    buf = _io.BytesIO()
    # every figure is laid out by its maker (tight_layout): no second, cropping draw
    fig.savefig(buf, format=Path(path).suffix.lstrip("."), dpi=120)
    return write_atomic(path, buf.getvalue())


#: packages whose versions go into every run record
PROVENANCE_PACKAGES = ("rollmatch", "numpy", "scipy", "pandas", "matplotlib", "pymoo", "moocore")


def provenance() -> dict:
    """Where a result comes from, for every ``*.json`` run record: package versions, Python,
    platform.

    Returns
    -------
    dict
        ``{"versions": {package: version}, "python": ..., "platform": ...}``.
    """
    import platform
    from importlib.metadata import PackageNotFoundError, version

    versions = {}
    for p in PROVENANCE_PACKAGES:
        try:
            versions[p] = version(p)
        except PackageNotFoundError:
            versions[p] = None
    return {"versions": versions, "python": platform.python_version(),
            "platform": platform.platform()}
