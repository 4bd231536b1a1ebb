"""``dualmotor identify``: the identification experiments of thesis sections 2.3, 4.3 and 4.4.

Each experiment runs on the simulated rack (configured like ``dualmotor run``: ``--config``, ``--set
rack.x=...``) or, with ``--from-log CSV``, analyses a raw log of a real rack (format: ``dualmotor_cli.rawlog``
and the README).  Results go to one directory per experiment: ``raw_log.csv``, ``processed.csv``,
``identified.json`` and the figures.  ``identify all`` runs the five, checks them against the thesis and writes
``report.md``.  ``identify simulate-log`` writes the simulated rack's log of one experiment in the raw format.

Exit codes: 0 success, 2 bad input (configuration, a log that is missing columns, has wrong units or gaps, or
holds no usable experiment) -- nothing is written then, 3 the simulation diverged.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from ..config import ConfigError
from ._common import ConfigOpt, ExpDirOpt, SetOpt, console, fail, one_line_errors

app = typer.Typer(
    help="Identify the rack's backlash, friction, static friction, dynamics and top speed (thesis 2.3, 4.3, 4.4).",
    no_args_is_help=True,
)
RESULTS_ROOT = Path("results") / "identification"

FromLogOpt = Annotated[
    Path | None, typer.Option("--from-log", help="analyse this raw log (table 2.1 units) instead of simulating")
]
OutOpt = Annotated[Path | None, typer.Option("--out", "-o", help="result directory")]
FiguresOpt = Annotated[bool, typer.Option("--figures/--no-figures", help="write the PNG figures")]


_fail = fail


def _resolve(config, sets, exp_dir):
    """Rack, controller and substeps from the same configuration files as ``dualmotor run``."""
    from .. import runner

    cfg = runner.resolve("step", config or [], list(sets or []), exp_dir=exp_dir)
    return cfg


def _values_table(title: str, values: dict) -> Table:
    table = Table(title=title, show_header=True, header_style="bold")
    table.add_column("identified")
    table.add_column("value", justify="right")
    for k, v in values.items():
        if isinstance(v, float):
            text = f"{v:.6g}"
        elif isinstance(v, list):
            text = "[" + ", ".join(f"{x:.6g}" if isinstance(x, float) else str(x) for x in v) + "]"
        else:
            text = str(v)
        table.add_row(k, text)
    return table


def _run_one(experiment: str, config, sets, from_log, out, figures, exp_dir) -> None:
    from ..identify import analyse, simulate_log, write_identification
    from ..rawlog import read_raw_log

    t0 = time.perf_counter()
    with one_line_errors("; nothing was written"):
        cfg = _resolve(config, sets, exp_dir)
        if from_log is not None:
            log = read_raw_log(from_log)
            source = str(from_log)
            out = out or RESULTS_ROOT / f"{experiment}-log-{from_log.stem}"
        else:
            fm = None
            if experiment == "dynamic":
                c = cfg.controller
                fm = {
                    "friction_poly1": list(c.friction_poly1_permille),
                    "friction_poly2": list(c.friction_poly2_permille),
                    "friction_breakpoint_mm_s": c.friction_breakpoint_mm_s,
                }
            log = simulate_log(
                experiment, cfg.rack, cfg.controller, substeps=cfg.simulation.substeps, friction_model=fm
            )
            source = "simulated rack"
            out = out or RESULTS_ROOT / experiment
        result = analyse(experiment, log, controller=cfg.controller, source=source)
        path = write_identification(result, out, figures=figures)
    console.print(_values_table(f"identify {experiment} ({source})", result.values))
    console.print(f"results: [bold]{path}[/bold]  ({time.perf_counter() - t0:.1f} s)")


def _make(experiment: str, doc: str):
    def command(
        from_log: FromLogOpt = None,
        out: OutOpt = None,
        config: ConfigOpt = None,
        set_: SetOpt = None,
        figures: FiguresOpt = True,
        experiments: ExpDirOpt = None,
    ) -> None:
        _run_one(experiment, config, set_, from_log, out, figures, experiments)

    command.__doc__ = doc
    return command


for _name, _doc in (
    ("backlash", "Gap widths Δp_1, Δp_2 and angles α_1, α_2 (section 2.3, fig. 2.4, eq. 2.1): torques zero, the cart "
                 "pushed back and forth."),
    ("friction", "Friction model of eq. 4.7 from velocity steps over a grid of speeds (figs. 4.3-4.4)."),
    ("static-friction", "Single-motor static friction (section 4.4): motor 1's torque ramped, motor 2 at zero, "
                        "five repetitions."),
    ("dynamic", "Dynamic model b1, b2, b3 of eqs. 4.10-4.12 by least squares (figs. 4.7-4.12)."),
    ("top-speed", "Steady speed with both motors at full torque (section 2.2)."),
):  # fmt: skip
    app.command(_name)(_make(_name, _doc))


@app.command("all")
def identify_all(
    out: OutOpt = None,
    config: ConfigOpt = None,
    set_: SetOpt = None,
    figures: FiguresOpt = True,
    quick: Annotated[bool, typer.Option("--quick", help="shorter experiments (for tests)")] = False,
    experiments: ExpDirOpt = None,
) -> None:
    """Run the five experiments on the simulated rack; write report.md and identified.json (exit 1: a target fails)."""
    from .. import runner
    from ..identify import report

    t0 = time.perf_counter()
    out = out or RESULTS_ROOT
    with one_line_errors("; nothing was written"):
        cfg = _resolve(config, set_, experiments)
        results = report.run_all(cfg.rack, cfg.controller, substeps=cfg.simulation.substeps, quick=quick)
        identified = report.identified_values(results)
        checks = report.calibration_checks(identified)
        behaviour, runs = report.behaviour_targets(config or [], list(set_ or []), exp_dir=experiments)
        res = report.AllResult(results, identified, checks, behaviour, runs, command=runner.command_line())
        path = report.write_all(res, out, figures=figures)
    table = Table(title="identify all: calibration against the thesis", header_style="bold")
    for col in ("quantity", "identified", "thesis", "tolerance", "result"):
        table.add_column(col, justify="left" if col == "quantity" else "right")
    for r in checks:
        tol = "" if r["tolerance_pct"] is None else f"{r['tolerance_pct']:g} %"
        result = "" if r["pass"] is None else ("PASS" if r["pass"] else "FAIL")
        table.add_row(r["quantity"], f"{r['identified']:.5g}", f"{r['thesis']:.5g}", tol, result)
    console.print(table)
    for b in behaviour:
        console.print(f"{'PASS' if b.passed else 'FAIL'}  {b.target}")
    console.print(f"report: [bold]{path / 'report.md'}[/bold]  ({time.perf_counter() - t0:.1f} s)")
    if not res.all_pass:
        raise typer.Exit(1)


@app.command("simulate-log")
def simulate_log_cmd(
    experiment: Annotated[str, typer.Argument(help="backlash, friction, static-friction, dynamic or top-speed")],
    out: Annotated[Path, typer.Option("--out", "-o", help="CSV file to write")],
    config: ConfigOpt = None,
    set_: SetOpt = None,
    extras: Annotated[
        bool, typer.Option("--extras/--no-extras", help="also write the optional controller columns")
    ] = True,
    experiments: ExpDirOpt = None,
) -> None:
    """Write the simulated rack's raw log of one experiment (the format --from-log reads)."""
    from ..identify import EXPERIMENTS, simulate_log
    from ..rawlog import OPTIONAL_COLUMNS, write_raw_log

    if experiment not in EXPERIMENTS:
        raise _fail(f"unknown experiment {experiment!r}; known: {', '.join(EXPERIMENTS)}")
    with one_line_errors("; nothing was written"):
        cfg = _resolve(config, set_, experiments)
        log = simulate_log(experiment, cfg.rack, cfg.controller, substeps=cfg.simulation.substeps)
        if not extras:
            log = log.drop(columns=[c for c in OPTIONAL_COLUMNS if c in log.columns])
        write_raw_log(log, out)
    console.print(f"raw log ({len(log)} samples): [bold]{out}[/bold]")


@app.command("export-raw")
def export_raw(
    run_dir: Annotated[
        Path, typer.Argument(help="a result directory of `dualmotor run` (timeseries.csv, config.yaml)")
    ],
    out: Annotated[Path, typer.Option("--out", "-o", help="CSV file to write")],
    extras: Annotated[
        bool, typer.Option("--extras/--no-extras", help="also write the optional controller columns")
    ] = True,
) -> None:
    """Convert a `dualmotor run` result to a raw log (table 2.1 units), e.g. to try --from-log on it."""
    import pandas as pd

    from .. import config as cfgmod
    from ..rack.params import RackParams
    from ..rawlog import raw_log_from_timeseries, validate_raw_log, write_raw_log

    ts_path, cfg_path = run_dir / "timeseries.csv", run_dir / "config.yaml"
    try:
        for p in (ts_path, cfg_path):
            if not p.is_file():
                raise ConfigError(f"{p}: no such file (expected a result directory of `dualmotor run`)")
        plain = cfgmod.load_yaml(cfg_path)
        rack = cfgmod.validate_section(plain.get("rack"), RackParams, prefix="rack", provenance=None)
        ts = pd.read_csv(ts_path)
        log = validate_raw_log(raw_log_from_timeseries(ts, rack, extras=extras), ts_path)
        write_raw_log(log, out)
    except ConfigError as exc:
        raise _fail(f"{exc}; nothing was written") from None
    except (OSError, ValueError, KeyError) as exc:
        raise _fail(f"{ts_path}: {exc}; nothing was written") from None
    console.print(f"raw log ({len(log)} samples): [bold]{out}[/bold]")
