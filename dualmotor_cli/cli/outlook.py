"""``dualmotor outlook``: the velocity-loop and feed-forward structures beyond the thesis on an ensemble.

Exit codes: 0 the table written; 2 bad input (nothing written); 130 interrupted (the runs that finished are kept,
and the same command continues them).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ._common import console, continue_command, err_console, fail, interrupted, trials_progress

app = typer.Typer(context_settings={"allow_interspersed_args": True}, subcommand_metavar="", no_args_is_help=True)


@app.callback(invoke_without_command=True)
def outlook(
    out: Annotated[Path, typer.Argument(help="output directory (its runs are resumed)")],
    members: Annotated[int, typer.Option("--members", min=1, help="ensemble members (paired across structures)")] = 32,
    seed: Annotated[int, typer.Option("--seed", min=0, help="the ensemble's seed (choose one nobody tuned on)")] = 7,
    structures: Annotated[
        str | None, typer.Option("--structures", help="comma-separated structures (default: all)")
    ] = None,
    jobs: Annotated[int | None, typer.Option("--jobs", "-j", min=1, help="workers (default: all cores)")] = None,
) -> None:
    """The velocity-loop and feed-forward structures beyond the thesis (its outlook items 3 and 4) on an ensemble.

    Each structure is judged against its baseline (the PI of table 4.4 with eqs. 4.7/4.12, or λ_s with sign/av)
    on the same ensemble members.

    Runs the velocity steps, the step, the cosine and the four weight cases for every structure and writes
    OUT/outlook.md: the targets as fractions of members with their Wilson intervals (docs/control-structures.md).
    """
    from ..studies import outlook as study
    from ..studies.sweep import Execution

    names = list(study.STRUCTURES) if structures is None else [s.strip() for s in structures.split(",") if s.strip()]
    unknown = [s for s in names if s not in study.STRUCTURES]
    if unknown or not names:
        raise fail(f"--structures: unknown structure {unknown[0] if unknown else structures!r} "
                   f"(choose from {', '.join(study.STRUCTURES)})")  # fmt: skip
    progress = trials_progress("outlook")
    task = progress.add_task("structures", total=None, note="")

    def on_structure(label: str, done: int, total: int) -> None:
        progress.update(task, completed=done, total=total, note=label)
        (progress.console if err_console.is_terminal else console).print(
            f"[{done}/{total}] {label}: {members} members", highlight=False, markup=False
        )

    try:
        with progress:
            study.evaluate(out, members=members, seed=seed, structures=names, execution=Execution(jobs=jobs),
                           on_structure=on_structure)  # fmt: skip
    except KeyboardInterrupt:
        # the study always resumes its runs: the same command goes on, with no --resume to add
        raise interrupted(f"the runs that finished are kept in {out}", again=continue_command(add=())) from None
    err_console.print(f"outlook: {len(names)} structures on {members} members (seed {seed}) -> {out / 'outlook.md'}",
                      markup=False)  # fmt: skip
