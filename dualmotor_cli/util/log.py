"""Logging and feedback: one logging set-up for every command, and a status line while numba compiles.

Every module logs through ``logging.getLogger(__name__)`` (or :func:`get_logger`), under the ``dualmotor_cli``
logger.  The CLI calls :func:`setup_logging` once per invocation from its root callback (``-v``, ``-vv``,
``--log-file``):

- stderr gets WARNING and above, INFO with ``-v``, DEBUG with ``-vv``, each record on one line
  (``warning: ...``) through rich's handler, so log lines and rich progress bars share the terminal cleanly;
- ``--log-file PATH`` appends every record from DEBUG up, with time and logger name, whatever ``-v`` says.

Library use without :func:`setup_logging` (a notebook) still sees warnings: Python's last-resort handler prints
them on stderr.

:func:`core_compile_status` shows "compiling the simulation core, first run only ..." while the numba core is
compiled (a cold cache: no index written for the sources as they are, :func:`numba_cache_cold`): a spinner on a
terminal, one plain line on any other console (``make demo``, a pipe); on a warm cache it shows nothing.  Use it
around the first import of :mod:`dualmotor_cli.sim` (the explicit signature of ``simulate_core`` compiles or loads
the core at import time) and the first run of a strategy or of a rack mechanism's substeps.
"""

from __future__ import annotations

import hashlib
import logging
import os
import pickle
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from rich.console import Console

__all__ = [
    "LOGGER_NAME",
    "core_compile_status",
    "get_logger",
    "numba_cache_cold",
    "setup_logging",
    "verbosity_level",
]

#: The package's logger; every module's logger is a child of it.
LOGGER_NAME = "dualmotor_cli"

_FILE_FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"
_OURS = "_dualmotor_handler"  # attribute marking the handlers setup_logging installed


def get_logger(name: str = LOGGER_NAME) -> logging.Logger:
    """The logger ``name`` under the package logger (``"sweep"`` -> ``dualmotor_cli.studies.sweep``)."""
    if name == LOGGER_NAME or name.startswith(LOGGER_NAME + "."):
        return logging.getLogger(name)
    return logging.getLogger(f"{LOGGER_NAME}.{name}")


def verbosity_level(verbosity: int) -> int:
    """The stderr level of ``-v`` counted ``verbosity`` times: 0 WARNING, 1 INFO, 2+ DEBUG."""
    return logging.WARNING if verbosity <= 0 else logging.INFO if verbosity == 1 else logging.DEBUG


def _one_line_handler(console: Console | None, level: int, detailed: bool) -> logging.Handler:
    from rich.logging import RichHandler
    from rich.text import Text

    class OneLineRichHandler(RichHandler):
        """rich's handler, each record as one line ``level: message`` (no table that wraps it over lines)."""

        def render(self, *, record, traceback, message_renderable):
            head = f"{record.levelname.lower()}: "
            if detailed:
                head = f"{self.formatter.formatTime(record, '%H:%M:%S')} {record.name} {head}"
            style = {"WARNING": "yellow", "ERROR": "red", "CRITICAL": "bold red"}.get(record.levelname, "dim")
            line = Text.assemble((head, style), message_renderable)
            if traceback is None:
                return line
            from rich.console import Group

            return Group(line, traceback)

    handler = OneLineRichHandler(
        level=level,
        console=console,
        show_time=False,
        show_level=False,
        show_path=False,
        markup=False,
        rich_tracebacks=detailed,
    )
    handler.setFormatter(logging.Formatter("%(message)s"))
    return handler


def setup_logging(
    verbosity: int = 0, log_file: str | os.PathLike | None = None, *, console: Console | None = None
) -> logging.Logger:
    """Configure the package logger for one command; returns it.

    Parameters
    ----------
    verbosity : int
        How often ``-v`` was given (:func:`verbosity_level`).
    log_file : path, optional
        Append every record (DEBUG and up) to this file, with time and logger name.
    console : rich Console, optional
        Where the stderr records go (the CLI's error console, so that log lines and progress bars share it);
        a new stderr console by default.

    Calling it again replaces the handlers it installed before (one CLI process may run several commands, e.g.
    in tests).

    Raises
    ------
    OSError
        The log file cannot be opened.
    """
    logger = logging.getLogger(LOGGER_NAME)
    for h in [h for h in logger.handlers if getattr(h, _OURS, False)]:
        logger.removeHandler(h)
        h.close()
    level = verbosity_level(verbosity)
    handlers: list[logging.Handler] = [_one_line_handler(console, level, detailed=verbosity >= 2)]
    if log_file is not None:
        fh = logging.FileHandler(log_file, encoding="utf-8")
        fh.setLevel(logging.DEBUG)
        fh.setFormatter(logging.Formatter(_FILE_FORMAT))
        handlers.append(fh)
    for h in handlers:
        setattr(h, _OURS, True)
        logger.addHandler(h)
    logger.setLevel(logging.DEBUG if log_file is not None else level)
    return logger


# ---------------------------------------------------------------------------------------------------------
# numba compilation feedback
# ---------------------------------------------------------------------------------------------------------

#: The numba core: compiled (or loaded from the cache) when :mod:`dualmotor_cli.sim` is imported.
CORE_FUNCTION = (Path(__file__).resolve().parents[1] / "sim.py", "simulate_core")


def _cache_dirs(py_file: Path) -> list[tuple[Path, bool]]:
    """Where numba keeps the cache of functions in ``py_file``: (directory, search it recursively).

    As numba's locators choose: ``$NUMBA_CACHE_DIR`` if set, else ``__pycache__`` beside the source if that is
    writable, else the user-wide cache directory.
    """
    user_dir = os.environ.get("NUMBA_CACHE_DIR")
    if user_dir:
        return [(Path(user_dir), True)]
    in_tree = py_file.parent / "__pycache__"
    if os.access(in_tree if in_tree.is_dir() else py_file.parent, os.W_OK):
        return [(in_tree, False)]
    xdg = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return [(Path(xdg) / "numba", True)]


def numba_cache_cold(py_file: str | os.PathLike, qualname: str) -> bool:
    """True if numba has no usable cache index of ``qualname`` in ``py_file``, i.e. it will compile it.

    An index (``<module>.<qualname>-<line>.pyXY.nbi``) counts if it was written for the source as it is: numba
    stamps it with the SHA-256 of the source file and recompiles when that differs, whatever the file's mtime
    (a ``git checkout`` that rewrites a file unchanged leaves the cache warm).  An index that cannot be read so
    counts if it is not older than the source.  Edits to functions the core inlines from other files are not
    seen (numba does not see them either; ``make clean-cache``).
    """
    py_file = Path(py_file)
    try:
        src_mtime = py_file.stat().st_mtime
        src_hash = hashlib.sha256(py_file.read_bytes()).digest()
    except OSError:
        return False
    pattern = f"{py_file.stem}.{qualname}-*.nbi"
    for d, recursive in _cache_dirs(py_file):
        if not d.is_dir():
            continue
        found = d.rglob(pattern) if recursive else d.glob(pattern)
        if any(_index_usable(p, src_hash, src_mtime) for p in found):
            return False
    return True


def _index_usable(index: Path, src_hash: bytes, src_mtime: float) -> bool:
    """Whether numba would load ``index`` for a source whose SHA-256 is ``src_hash`` (its own stamp, read as
    numba's ``IndexDataCacheFile`` writes it: a pickled version, then the pickled ``(stamp, overloads)``).  A stamp
    that is not a digest (a numba that stamps with the file's mtime and size) or an index that cannot be read is
    judged by its age."""
    try:
        with open(index, "rb") as f:
            pickle.load(f)  # numba's version string
            stamp, _ = pickle.loads(f.read())
        if isinstance(stamp, bytes):
            return stamp == src_hash
    except Exception:  # noqa: BLE001 - another numba's format, or a file being written: judge by its age
        pass
    try:
        return index.stat().st_mtime >= src_mtime
    except OSError:
        return False


def _dispatcher_source(fn: Any) -> tuple[Path, str] | None:
    py = getattr(fn, "py_func", None)
    if py is None:
        return None
    return Path(py.__code__.co_filename), py.__qualname__


@contextmanager
def core_compile_status(
    console: Console | None = None, functions: Iterable[Any] = (), *, core: bool = True
) -> Iterator[bool]:
    """While the block runs, show a status line on ``console`` if numba will compile; yields whether it will.

    ``core`` checks the simulation core (:data:`CORE_FUNCTION`); ``functions`` are more numba dispatchers (e.g. a
    strategy's step function, compiled at its first run).  On a terminal the status is a rich spinner that
    disappears when the block ends; on a console that is not a terminal it is one plain line; without a console
    it is one INFO log record.
    """
    log = get_logger("log")
    targets = [CORE_FUNCTION] if core else []
    targets += [src for src in map(_dispatcher_source, functions) if src is not None]
    cold = [f"{p.stem}.{q}" for p, q in targets if numba_cache_cold(p, q)]
    if not cold:
        yield False
        return
    # the first run step took 20.3 s on this project's 2-core machine at a load of 4 (2026-12-22, docs/sweeps.md)
    message = "compiling the simulation core, first run only (about 15 s) ..."
    log.info("%s numba cache cold for %s", message, ", ".join(cold))
    if console is not None and console.is_terminal:
        with console.status(message, spinner="dots"):
            yield True
    elif console is not None:
        # Not a terminal (make demo, a pipe, a CI log): no spinner, but the wait is still explained, once.
        console.print(message, markup=False, highlight=False, soft_wrap=True)
        yield True
    else:
        yield True
