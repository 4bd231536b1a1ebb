"""Logging set-up (one line per record, -v levels, --log-file) and the numba compile status."""

from __future__ import annotations

import io
import logging
import os

import pytest
from rich.console import Console

from dualmotor_cli.util import log as L


@pytest.fixture
def restore_logging():
    logger = logging.getLogger(L.LOGGER_NAME)
    handlers, level = list(logger.handlers), logger.level
    yield
    for h in list(logger.handlers):
        if h not in handlers:
            logger.removeHandler(h)
            h.close()
    logger.setLevel(level)


def _console() -> tuple[Console, io.StringIO]:
    buf = io.StringIO()
    return Console(file=buf, width=40, soft_wrap=True, highlight=False), buf


@pytest.mark.parametrize(
    ("verbosity", "shown"), [(0, {"WARNING"}), (1, {"INFO", "WARNING"}), (3, {"DEBUG", "INFO", "WARNING"})]
)
def test_verbosity_selects_the_stderr_level(restore_logging, verbosity, shown):
    console, buf = _console()
    L.setup_logging(verbosity, console=console)
    log = L.get_logger("runner")
    for level in ("DEBUG", "INFO", "WARNING"):
        log.log(getattr(logging, level), "message at %s", level)
    out = buf.getvalue()
    for level in ("DEBUG", "INFO", "WARNING"):
        assert (f"message at {level}" in out) == (level in shown)


def test_a_record_is_one_line_even_longer_than_the_console(restore_logging):
    console, buf = _console()
    L.setup_logging(0, console=console)
    L.get_logger("runner").warning("a warning much longer than the forty columns of this console [s] [um]")
    lines = buf.getvalue().splitlines()
    assert lines == ["warning: a warning much longer than the forty columns of this console [s] [um]"]


def test_log_file_gets_every_level_with_time_and_logger(restore_logging, tmp_path):
    console, buf = _console()
    path = tmp_path / "run.log"
    L.setup_logging(0, path, console=console)
    L.get_logger("cli").debug("detail %d", 42)
    L.get_logger("cli").warning("careful")
    for h in logging.getLogger(L.LOGGER_NAME).handlers:
        h.flush()
    text = path.read_text()
    assert "DEBUG dualmotor_cli.cli: detail 42" in text and "WARNING dualmotor_cli.cli: careful" in text
    assert "detail 42" not in buf.getvalue() and "careful" in buf.getvalue()


def test_setting_up_again_replaces_the_handlers(restore_logging):
    console, buf = _console()
    for _ in range(3):
        L.setup_logging(0, console=console)
    L.get_logger("x").warning("once")
    assert buf.getvalue().count("once") == 1


def test_get_logger_is_under_the_package_logger():
    assert L.get_logger("sweep").name == "dualmotor_cli.sweep"
    assert L.get_logger("dualmotor_cli.sim").name == "dualmotor_cli.sim"
    assert L.get_logger().name == "dualmotor_cli"


def _source(tmp_path, name="mod.py"):
    src = tmp_path / name
    src.write_text("def f(): pass\n")
    (tmp_path / "__pycache__").mkdir(exist_ok=True)
    return src


def test_cache_cold_without_an_index(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    src = _source(tmp_path)
    assert L.numba_cache_cold(src, "f")
    (tmp_path / "__pycache__" / "mod.f-1.py311.nbi").write_bytes(b"")
    assert not L.numba_cache_cold(src, "f")
    assert L.numba_cache_cold(src, "g")  # another function of the same module


def test_cache_cold_when_the_index_is_older_than_the_source(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    src = _source(tmp_path)
    index = tmp_path / "__pycache__" / "mod.f-1.py311.nbi"
    index.write_bytes(b"")
    t = src.stat().st_mtime
    os.utime(index, (t - 10, t - 10))
    assert L.numba_cache_cold(src, "f")


def test_cache_in_numba_cache_dir(tmp_path, monkeypatch):
    src = _source(tmp_path)
    (tmp_path / "__pycache__" / "mod.f-1.py311.nbi").write_bytes(b"")  # ignored: numba uses NUMBA_CACHE_DIR
    cache = tmp_path / "cache"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(cache))
    assert L.numba_cache_cold(src, "f")
    (cache / "deep" / "dir").mkdir(parents=True)
    (cache / "deep" / "dir" / "mod.f-1.py311.nbi").write_bytes(b"")
    assert not L.numba_cache_cold(src, "f")


def test_a_real_index_is_judged_by_the_sources_content_as_numba_judges_it(tmp_path, monkeypatch):
    """numba stamps an index with the source's SHA-256: a file rewritten unchanged (git checkout) stays warm, a
    changed one is cold, whatever the mtimes say."""
    import importlib.util

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    src = tmp_path / "jitmod.py"
    text = "from numba import njit\n\n\n@njit(cache=True)\ndef f(x):\n    return x + 1.0\n"
    src.write_text(text)
    spec = importlib.util.spec_from_file_location("jitmod", src)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert L.numba_cache_cold(src, "f")
    assert mod.f(1.0) == 2.0  # compiles and writes the index
    assert not L.numba_cache_cold(src, "f")
    (index,) = (tmp_path / "__pycache__").glob("jitmod.f-*.nbi")
    later = index.stat().st_mtime + 10.0
    src.write_text(text)  # the same content, newer than the index
    os.utime(src, (later, later))
    assert not L.numba_cache_cold(src, "f")
    src.write_text(text.replace("1.0", "2.0"))  # an edit
    os.utime(src, (later, later))
    assert L.numba_cache_cold(src, "f")


def test_an_index_stamped_with_mtime_and_size_is_judged_by_its_age(tmp_path, monkeypatch):
    """A numba whose stamp is the source's (mtime, size), not its digest: the index counts while it is not older
    than the source, as before numba hashed its sources."""
    import pickle

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    src = tmp_path / "jitmod.py"
    src.write_text("x = 1\n")
    st = src.stat()
    (tmp_path / "__pycache__").mkdir()
    index = tmp_path / "__pycache__" / "jitmod.f-4.py311.nbi"
    index.write_bytes(pickle.dumps("0.58.0") + pickle.dumps(((st.st_mtime, st.st_size), {})))
    os.utime(index, (st.st_mtime + 5.0, st.st_mtime + 5.0))
    assert not L.numba_cache_cold(src, "f")
    os.utime(src, (st.st_mtime + 10.0, st.st_mtime + 10.0))  # the source edited after the index
    assert L.numba_cache_cold(src, "f")


def test_the_real_core_is_warm_once_imported():
    import dualmotor_cli.sim  # noqa: F401 - compiles or loads the core, writing its index

    assert not L.numba_cache_cold(*L.CORE_FUNCTION)


@pytest.mark.parametrize("cold", [True, False])
def test_compile_status_shows_only_on_a_cold_cache(monkeypatch, cold):
    monkeypatch.setattr(L, "numba_cache_cold", lambda py_file, qualname: cold)
    buf = io.StringIO()
    console = Console(file=buf, force_terminal=True, width=100)
    with L.core_compile_status(console) as compiling:
        console.print("inside")
    assert compiling is cold
    assert ("compiling the simulation core" in buf.getvalue()) is cold


@pytest.mark.parametrize("cold", [True, False])
def test_compile_status_is_said_off_a_terminal_too(monkeypatch, cold):
    # make demo pipes its output: no spinner there, but the minute-long wait must still be explained, once
    monkeypatch.setattr(L, "numba_cache_cold", lambda py_file, qualname: cold)
    buf = io.StringIO()
    console = Console(file=buf, force_terminal=False, width=100)
    with L.core_compile_status(console):
        console.print("inside")
    text = buf.getvalue()
    assert text.count("compiling the simulation core") == (1 if cold else 0)
    assert "\x1b[" not in text  # plain text: no spinner's control sequences in a log file
    if cold:
        assert text.index("compiling the simulation core") < text.index("inside")


def test_compile_status_checks_the_given_dispatchers(monkeypatch):
    from dualmotor_cli.strategies import REGISTRY

    seen = []
    monkeypatch.setattr(L, "numba_cache_cold", lambda py_file, qualname: seen.append(qualname) or False)
    with L.core_compile_status(None, [REGISTRY["thesis"].step]) as compiling:
        pass
    assert not compiling and seen == ["simulate_core", "thesis_step"]


def test_the_core_whose_cache_is_checked_is_the_simulation_core_file():
    from dualmotor_cli.util.log import CORE_FUNCTION

    path, name = CORE_FUNCTION
    assert path.is_file() and path.name == "sim.py" and f"def {name}(" in path.read_text(encoding="utf-8")
