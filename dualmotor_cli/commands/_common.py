"""What every command shares: the consoles, the exit codes, the one-line failure, the common options."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

console = Console()
err_console = Console(stderr=True, highlight=False, soft_wrap=True)

EXIT_RUN_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143


def fail(message: str, code: int = EXIT_BAD_INPUT) -> typer.Exit:
    """Print one line on stderr (no traceback) and return the Exit to raise."""
    err_console.print(f"error: {message}", markup=False)
    return typer.Exit(code)


@contextmanager
def one_line_errors(suffix: str = "") -> Iterator[None]:
    """Turn the errors a user can cause into one line and an exit code (2 bad input, 3 diverged).

    ``suffix`` is appended to the message, e.g. ``"; nothing was written"``.
    """
    from ..config import ConfigError
    from ..sim import SimulationDiverged

    try:
        yield
    except SimulationDiverged as exc:
        raise fail(f"{exc}; nothing was written", EXIT_DIVERGED) from None
    except (ConfigError, OSError, ValueError) as exc:
        raise fail(f"{exc}{suffix}") from None


ConfigOpt = Annotated[
    list[Path] | None, typer.Option("--config", "-c", help="extra YAML file (repeatable; later ones override)")
]
SetOpt = Annotated[list[str] | None, typer.Option("--set", "-s", help="override a key: key.path=value (repeatable)")]
ExpDirOpt = Annotated[Path | None, typer.Option("--experiments", help="directory with the experiment YAML files")]
TimeseriesOpt = Annotated[
    str,
    typer.Option(
        "--timeseries",
        metavar="csv|parquet|none",
        help="time-series file: csv, parquet (zstd, a seventh of the size) or none (metrics and config only; "
        "`dualmotor rerun DIR` writes it later, bit for bit)",
    ),
]
