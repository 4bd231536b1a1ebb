"""``dualmotor report RESULTS_DIR``: write ``report.md`` and ``report.html`` of a results directory (chapter 6).

Exit codes: 0 written; 2 bad input (no such directory, no ``summary.csv`` in it), one line on stderr.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ._common import console, err_console

app = typer.Typer(
    help="Write report.md and report.html (figures embedded) of a results directory: thesis chapter 6 reproduced.",
    invoke_without_command=True,
)


@app.callback(invoke_without_command=True)
def report(
    results_dir: Annotated[
        Path, typer.Argument(help="results directory with summary.csv and the run directories (dualmotor sweep --out)")
    ],
) -> None:
    """Regenerate the chapter-6 figures and tables from the runs and compare each thesis finding with ours."""
    from dualmotor_cli.report import write_report

    if not results_dir.is_dir():
        err_console.print(f"error: {results_dir}: no such directory", markup=False)
        raise typer.Exit(2)
    if not (results_dir / "summary.csv").is_file():
        err_console.print(
            f"error: {results_dir}: no summary.csv (a results directory comes from `dualmotor sweep`)", markup=False
        )
        raise typer.Exit(2)
    try:
        md, html = write_report(results_dir)
    except (OSError, ValueError) as exc:
        err_console.print(f"error: {' '.join(str(exc).split())}", markup=False)
        raise typer.Exit(2) from None
    console.print(f"report: [bold]{md}[/bold], [bold]{html}[/bold]")
