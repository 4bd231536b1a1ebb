"""Test-suite settings shared by every test module."""

import os
import sys

# Keep compiled bytecode (and pytest's rewritten test modules) between runs even where the environment sets
# PYTHONDONTWRITEBYTECODE: without it every run re-parses and rewrites ~200 test files and the package, about
# 8 of the fast loop's seconds (measured with cProfile of --collect-only, 2026-12-22).
sys.dont_write_bytecode = False

from hypothesis import settings  # noqa: E402

# CI runs the property tests on a fixed sequence of examples so that a green run stays green; developers get
# fresh random examples each run (and hypothesis's example database replays any failure it found).
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("dev", deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")


def _cache_typer_commands() -> None:
    """Typer's test runner builds the whole click command tree from the functions' signatures on every invoke
    (2,000 signature parses, about a second of the quick loop); build each app's tree once per session, as a
    process does once per command line."""
    import weakref

    import typer.testing

    built: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
    build = typer.testing._get_command

    def get_command(app):
        if app not in built:
            built[app] = build(app)
        return built[app]

    typer.testing._get_command = get_command


_cache_typer_commands()
