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
    "provenance",
]  # fmt: skip


def read_toml(path, option: str) -> dict:
    """Parse a TOML input file named by a CLI option; InputError if missing or malformed."""
    import tomllib

    from .errors import InputError

    p = Path(path)
    if not p.is_file():
        raise InputError(option, str(path), "file not found")
    try:
        return tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(p.name, "TOML", f"is not valid TOML: {exc}") from None


def write_atomic(path, data: str | bytes, durable: bool = True) -> Path:
    """Write ``data`` to ``path`` atomically (temp file in the same folder + os.replace).

    ``durable=False`` skips the fsync: still atomic against a killed process (what checkpoints
    need, every generation), not against a power cut.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mode = "wb" if isinstance(data, bytes) else "w"
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, mode, **({} if mode == "wb" else {"encoding": "utf-8"})) as fh:
            fh.write(data)
            fh.flush()
            if durable:
                os.fsync(fh.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the usual permissions
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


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
    fig.savefig(buf, format=Path(path).suffix.lstrip("."), dpi=120, bbox_inches="tight")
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
            "platform": platform.platform()}  # fmt: skip
