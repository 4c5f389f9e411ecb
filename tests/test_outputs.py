"""Output folders: one writer at a time (lock file, stale locks taken over), and a file system
that refuses (read-only, full) gives one clean error line and leaves no partial file. The
failures are simulated (CI runs as root, for whom a read-only mode bit means nothing)."""

from __future__ import annotations

import errno
import json
import os
import socket
import subprocess
import sys

import pytest

import rollmatch.core.io as rio
from rollmatch.cli import main
from rollmatch.core.errors import InputError

OPTIMIZE = ["optimize", "--pop", "8", "--gen", "2", "--model", "linear", "--quiet"]


def run(args, capsys):
    with pytest.raises(SystemExit) as info:
        main([str(a) for a in args])
    out, err = capsys.readouterr()
    return int(info.value.code or 0), out, err


def _lock(folder, pid, host=None):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / rio.LOCK_NAME).write_text(json.dumps({
        "pid": pid, "host": host or socket.gethostname(), "command": "run",
        "started": "2026-12-14 10:00:00"}))


def _dead_pid():
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_a_second_writer_is_refused(tmp_path, capsys):
    out = tmp_path / "o"
    _lock(out, os.getpid())  # this test's process is alive: the folder is in use
    code, _, err = run([*OPTIMIZE, "--out", out], capsys)
    assert code == 2
    assert err.count("\n") == 1 and "is in use by another rollmatch run" in err
    assert f"pid {os.getpid()}" in err
    assert sorted(p.name for p in out.iterdir()) == [rio.LOCK_NAME]  # nothing written
    _lock(out, 1, host="another-machine")  # another host's lock cannot be checked: respected
    code, _, err = run([*OPTIMIZE, "--out", out], capsys)
    assert code == 2 and "another-machine" in err


def test_a_stale_lock_is_taken_over(tmp_path, capsys):
    out = tmp_path / "o"
    _lock(out, _dead_pid())  # a killed run left its lock
    code, _, err = run([*OPTIMIZE, "--out", out], capsys)
    assert code == 0, err
    assert (out / "pareto.csv").is_file()
    assert not (out / rio.LOCK_NAME).exists()  # released at the end


def test_lock_is_exclusive_in_process(tmp_path):
    with rio.output_lock(tmp_path / "x", "explore"):
        with pytest.raises(InputError, match="in use by another rollmatch explore"):
            with rio.output_lock(tmp_path / "x", "run"):
                pass
    assert not (tmp_path / "x").exists()  # created by the lock, left empty: removed


def test_explore_takes_the_lock(tmp_path, capsys):
    out = tmp_path / "e"
    _lock(out, os.getpid())
    code, _, err = run(["explore", "--n", "16", "--model", "linear", "--sensitivity-n", "0",
                        "--quiet", "--out", out], capsys)
    assert code == 2 and "in use" in err


@pytest.mark.parametrize("err_no", [errno.EROFS, errno.EACCES])
def test_read_only_folder_gives_a_clean_error(tmp_path, capsys, monkeypatch, err_no):
    def refuse(*a, **k):
        raise OSError(err_no, os.strerror(err_no))

    monkeypatch.setattr(rio.tempfile, "mkstemp", refuse)
    out = tmp_path / "frf"
    code, stdout, err = run(["frf", "--model", "linear", "--out", out], capsys)
    assert code == 2 and stdout == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "frf.csv" in lines[0]
    assert os.strerror(err_no) in lines[0] and "Traceback" not in err
    assert not out.exists() or not [p for p in out.iterdir()]


def test_full_disk_keeps_the_previous_file_and_leaves_no_temp(tmp_path, capsys, monkeypatch):
    out = tmp_path / "frf"
    code, _, err = run(["frf", "--model", "linear", "--out", out], capsys)
    assert code == 0, err
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    real_fdopen = os.fdopen

    class Full:
        def __init__(self, fh):
            self.fh, self.n = fh, 0

        def write(self, data):
            self.fh.write(data[:100])  # part of the file reaches the disk, then it is full
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        def __getattr__(self, name):
            return getattr(self.fh, name)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.fh.close()
            return False

    monkeypatch.setattr(rio.os, "fdopen", lambda *a, **k: Full(real_fdopen(*a, **k)))
    code, _, err = run(["frf", "--model", "quasi-linear", "--out", out], capsys)
    assert code == 2
    assert "No space left on device" in err and err.count("\n") == 1
    after = {p.name: p.read_bytes() for p in out.iterdir()}
    assert after == before  # the complete files of the first run, no temporary file


def test_write_atomic_error_names_the_file(tmp_path, monkeypatch):
    def refuse(*a, **k):
        raise PermissionError(errno.EACCES, "Permission denied")

    monkeypatch.setattr(rio.tempfile, "mkstemp", refuse)
    with pytest.raises(InputError) as info:
        rio.write_atomic(tmp_path / "a.csv", "x")
    assert info.value.field.endswith("a.csv") and "Permission denied" in info.value.rule


def test_a_lock_that_is_no_longer_ours_is_not_removed(tmp_path):
    folder = tmp_path / "x"
    lock = rio.output_lock(folder, "run")
    with lock:
        # a stale-lock takeover by another writer replaced our lock (simulated)
        _lock(folder, os.getpid())
    assert (folder / rio.LOCK_NAME).is_file()  # the other writer's lock stays
    assert [p.name for p in folder.iterdir()] == [rio.LOCK_NAME]  # and no temporary file


def test_lock_appears_whole(tmp_path):
    with rio.output_lock(tmp_path / "y", "explore"):
        text = (tmp_path / "y" / rio.LOCK_NAME).read_text()
        assert json.loads(text)["pid"] == os.getpid()
        assert not [p for p in (tmp_path / "y").iterdir() if p.name != rio.LOCK_NAME]
