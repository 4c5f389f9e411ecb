"""Interrupts that end a command at a safe point, never inside compiled code.

The default SIGINT handler raises ``KeyboardInterrupt`` at the next Python bytecode, which may
be the return of a numba kernel: numba then reports ``SystemError: ... returned a result with
an exception set`` with a long traceback instead of the command's one-line message.
:func:`install` (the CLI's) replaces the SIGINT and SIGTERM handlers by one that only records
the request; the long loops call :func:`check` at their safe points (between generations of
an optimisation, between chunks of an exploration, between a study's output files), which
raises :class:`Interrupted` there, and the CLI at the latest when the command ends. A second signal raises at once
(the user insists).
"""

from __future__ import annotations

import signal

__all__ = ["Interrupted", "install", "uninstall", "check", "requested", "reset"]

_STATE = {"signal": None, "installed": False}


class Interrupted(BaseException):
    """An interrupt honoured at a safe point (a BaseException, as KeyboardInterrupt, so that
    no ``except Exception`` swallows it; not a KeyboardInterrupt, which click would answer with
    a blank line of its own)."""


def _handler(signum, frame):
    if _STATE["signal"] is not None:  # the second one: now
        raise KeyboardInterrupt
    _STATE["signal"] = signum


def install() -> bool:
    """Record SIGINT and SIGTERM instead of raising; False where handlers cannot be set (not
    the main thread)."""
    try:
        signal.signal(signal.SIGINT, _handler)
        signal.signal(signal.SIGTERM, _handler)
    except ValueError:
        return False
    _STATE["installed"] = True
    return True


def uninstall() -> None:
    """Back to Python's own handlers (a server that blocks until Ctrl-C: ``rollmatch app``)."""
    try:
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    except ValueError:
        return
    _STATE["installed"] = False


def requested():
    """The signal number received since :func:`install` (None: none)."""
    return _STATE["signal"]


def check() -> None:
    """A safe point: raise :class:`Interrupted` if an interrupt was requested."""
    if _STATE["signal"] is not None:
        raise Interrupted(_STATE["signal"])


def reset() -> None:
    """Forget a request (tests)."""
    _STATE["signal"] = None
