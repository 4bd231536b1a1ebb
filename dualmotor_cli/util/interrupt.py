"""Ctrl-C that is never lost: the interrupt is remembered as well as raised.

Python raises ``KeyboardInterrupt`` wherever the main thread happens to be when SIGINT arrives.  Where that is a
weakref callback or a ``__del__`` run by the garbage collector (optuna and SQLAlchemy make many), the interpreter
prints "Exception ignored in ..." and carries on, and a long study then ran to its end as if nothing had happened.
:func:`install` puts a handler in place that records the signal before raising, and the long loops call
:func:`check` at their safe points (before planning the next run, between trials), which raises again if an
interrupt was swallowed.  Without :func:`install` (a notebook), :func:`check` never raises.

A burst of SIGINTs is one Ctrl-C: a second signal within :data:`BURST_S` of the first only stays recorded.
``timeout -s INT`` signals the command and then its process group, so the command receives the signal twice
within microseconds, and a terminal user may press twice. A second ``KeyboardInterrupt`` raised while the
first was being handled (a recording's last write, the one line that says how to go on) would lose what the
first one saved.
"""

from __future__ import annotations

import signal
import threading
import time

__all__ = ["check", "install", "pending"]

#: A SIGINT within this many seconds of the first is the same Ctrl-C.
BURST_S = 0.5

_pending = False
_first_s: float | None = None


def _handler(signum, frame) -> None:
    global _pending, _first_s
    now = time.monotonic()
    if _first_s is not None and now - _first_s < BURST_S:
        return  # the same Ctrl-C, delivered again: the first is being handled
    _pending, _first_s = True, now
    raise KeyboardInterrupt


def install() -> None:
    """Record every SIGINT before raising ``KeyboardInterrupt`` (the main thread only, as Python requires)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _handler)


def pending() -> bool:
    """Whether a SIGINT arrived since :func:`install` (it stays set: the command is stopping)."""
    return _pending


def check() -> None:
    """Raise ``KeyboardInterrupt`` if a SIGINT arrived, even one that was raised where it got swallowed."""
    if _pending:
        raise KeyboardInterrupt
