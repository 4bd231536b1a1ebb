"""``dualmotor identify``: the identification experiments of thesis sections 2.2, 2.3, 4.3 and 4.4.

Each experiment runs on the simulated rack (configured like ``dualmotor run``: ``--config``, ``--set
rack.x=...``, ``--rack NAME``) or analyses a log of a rack: ``--from-log FILE`` (a raw log or a TwinCAT Scope View
export, ``--log-format``, ``--channels MAP.yaml``, ``--repair``) or ``--from-run RUN_DIR`` (a ``dualmotor run``
result).  Results go to one directory per experiment: ``raw_log.csv``, ``processed.csv``, ``identified.json``
and the figures.  ``identify all`` is the pipeline: the experiments (simulated, or ``--from-logs DIR``),
the checks against the thesis, ``report.md``/``report.html``, and with ``--write-rack``/``--write-controller``
a rack profile and the controller's feed-forward.  ``identify simulate-log`` writes the simulated rack's log of
one experiment.

Exit codes: 0 success, 1 a calibration target fails (``identify all`` on the simulated rack), 2 bad input
(configuration, a log that cannot be read or does not suit the experiment) -- nothing is written then, 3 the
simulation diverged.
"""

from __future__ import annotations

import dataclasses
import enum
import time
from pathlib import Path
from typing import Annotated

import typer

from ..identify import EXPERIMENTS
from ._common import (
    ConfigOpt,
    ExpDirOpt,
    RackOpt,
    SetOpt,
    check_out_dir,
    console,
    err_console,
    fail,
    interrupt_line,
    one_line_errors,
    trials_progress,
)
from ._logopts import ChannelsOpt, LogFormat, LogFormatOpt, RepairOpt, print_log_notes, rack_config_files

app = typer.Typer(
    help="Identify the rack's backlash, friction, static friction, dynamics and top speed (thesis 2.2-4.4) and its "
    "pre-sliding stiffness, on the simulated rack or from a rack's logs.",
    no_args_is_help=True,
)
RESULTS_ROOT = Path("results") / "identification"
NOTHING_WRITTEN = "nothing was written (identify writes its results at the end)"

Experiment = enum.StrEnum("Experiment", {e.replace("-", "_"): e for e in EXPERIMENTS})
Experiment.__doc__ = "An identification experiment (:data:`dualmotor_cli.identify.EXPERIMENTS`)."
ExperimentOrAll = enum.StrEnum("ExperimentOrAll", {**{e.replace("-", "_"): e for e in EXPERIMENTS}, "all": "all"})


class OutFormat(enum.StrEnum):
    """The file a log is written as."""

    raw = "raw"
    twincat_scope = "twincat-scope"


FromLogOpt = Annotated[
    Path | None,
    typer.Option("--from-log", exists=True, dir_okay=False, help="analyse this log of a rack instead of simulating"),
]
FromRunOpt = Annotated[
    Path | None,
    typer.Option("--from-run", exists=True, file_okay=False, help="analyse the raw log of a `dualmotor run` result"),
]
OutOpt = Annotated[Path | None, typer.Option("--out", "-o", help="result directory")]
FiguresOpt = Annotated[bool, typer.Option("--figures/--no-figures", help="write the PNG figures")]


def _config_files(config, rack, exp_dir) -> list[Path]:
    return [*rack_config_files(rack, exp_dir), *(config or [])]


def _fmt_value(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt_value(x) for x in v) + "]"
    return str(v)


def _values_table(title: str, values: dict):
    from rich.table import Table

    table = Table(title=title, show_header=True, header_style="bold")
    table.add_column("identified")
    table.add_column("value", justify="right")
    for k, v in values.items():
        table.add_row(k, _fmt_value(v))
    return table


def _run_one(experiment, config, sets, from_log, from_run, out, figures, exp_dir, log_format, channels, repair,
             rack) -> None:  # fmt: skip
    from .. import run as runner
    from ..identify import analyse, simulate_log, write_identification
    from ..logs import read_log

    if from_log is not None and from_run is not None:
        raise fail("give --from-log or --from-run, not both")
    if channels is not None and from_log is None:
        raise fail("--channels maps the channels of a log given with --from-log")
    t0 = time.perf_counter()
    info = None
    with one_line_errors("; nothing was written"):
        cfg = runner.resolve("step", _config_files(config, rack, exp_dir), list(sets or []), exp_dir=exp_dir)
        if from_log is not None:
            log, info = read_log(from_log, log_format=str(log_format), channels=channels, repair=repair)
            source = str(from_log)
            out = out or RESULTS_ROOT / f"{experiment}-log-{from_log.stem}"
        elif from_run is not None:
            from ..run.runlog import read_run_rack, run_raw_log

            log = run_raw_log(from_run)
            cfg = dataclasses.replace(cfg, rack=read_run_rack(from_run))  # the rack the run was simulated with
            source = str(from_run)
            out = out or RESULTS_ROOT / f"{experiment}-run-{from_run.name}"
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
        result = analyse(experiment, log, controller=cfg.controller, source=source,
                         log_info=None if info is None else info.summary(), rack=cfg.rack)  # fmt: skip
        path = write_identification(result, out, figures=figures)
    console.print(_values_table(f"identify {experiment} ({source})", result.values))
    print_log_notes(info, result.warnings)
    console.print(f"results: [bold]{path}[/bold]  ({time.perf_counter() - t0:.1f} s)")


def _make(experiment: str, doc: str):
    def command(
        from_log: FromLogOpt = None,
        from_run: FromRunOpt = None,
        log_format: LogFormatOpt = LogFormat.auto,
        channels: ChannelsOpt = None,
        repair: RepairOpt = False,
        out: OutOpt = None,
        config: ConfigOpt = None,
        set_: SetOpt = None,
        rack: RackOpt = None,
        figures: FiguresOpt = True,
        experiments: ExpDirOpt = None,
    ) -> None:
        with interrupt_line(NOTHING_WRITTEN):
            _run_one(experiment, config, set_, from_log, from_run, out, figures, experiments, log_format,
                     channels, repair, rack)  # fmt: skip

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
    ("presliding", "Pre-sliding bristles (LuGre): σ_0, damping ratio and elastic fraction from both torques ramped "
                   "slowly up and down below breakaway, the cart's deflection against the force."),
):  # fmt: skip
    app.command(_name, short_help=_doc)(_make(_name, _doc))  # explicit: the default cuts at the "." of "eq."


@app.command("all")
def identify_all(
    out: OutOpt = None,
    from_logs: Annotated[
        Path | None,
        typer.Option(
            "--from-logs",
            exists=True,
            file_okay=False,
            help="a directory with one log per experiment, named after it (backlash*.csv, ...)",
        ),
    ] = None,  # fmt: skip
    write_rack: Annotated[
        Path | None,
        typer.Option(
            "--write-rack",
            dir_okay=False,
            help="with --from-logs: write the identified rack profile here (experiments/racks/NAME.yaml)",
        ),
    ] = None,  # fmt: skip
    write_controller: Annotated[
        Path | None,
        typer.Option(
            "--write-controller",
            dir_okay=False,
            help="with --from-logs: write the identified feed-forward (friction model, b, τ_trqctrl) here",
        ),
    ] = None,  # fmt: skip
    log_format: LogFormatOpt = LogFormat.auto,
    channels: ChannelsOpt = None,
    repair: RepairOpt = False,
    config: ConfigOpt = None,
    set_: SetOpt = None,
    rack: RackOpt = None,
    figures: FiguresOpt = True,
    quick: Annotated[bool, typer.Option("--quick", help="shorter simulated experiments (for tests)")] = False,
    experiments: ExpDirOpt = None,
) -> None:
    """The identification pipeline: the six experiments (simulated, or --from-logs DIR), the checks against the
    thesis, report.md/.html and identified.json; exit 1 if a calibration target of the simulated rack fails."""
    from .. import run as runner
    from ..identify import document, pipeline

    if (write_rack or write_controller) and from_logs is None:
        raise fail("--write-rack and --write-controller turn the identification of a rack's logs into a profile: "
                   "give --from-logs DIR")  # fmt: skip
    if from_logs is None and (channels is not None or repair or log_format != LogFormat.auto):
        raise fail("--log-format, --channels and --repair read logs: give --from-logs DIR")
    if write_controller is not None:
        from ..experiments import experiments_dir

        exp_dir = experiments_dir(experiments).resolve()
        if write_controller.resolve().parent == exp_dir:
            raise fail(
                f"--write-controller {write_controller}: a YAML file in {exp_dir} is an experiment (it would show in "
                f"`list experiments` and run); write the controller file elsewhere, e.g. "
                f"experiments/controllers/{write_controller.stem}.yaml, and use it with --config; nothing was written"
            )
    check_out_dir(out)
    t0 = time.perf_counter()
    files = _config_files(config, rack, experiments)
    with interrupt_line(NOTHING_WRITTEN), one_line_errors("; nothing was written"):
        if from_logs is None:
            out = out or RESULTS_ROOT
            with _StepProgress(pipeline.SIMULATED_STEPS) as step:
                res = pipeline.identify_simulated(files, list(set_ or []), exp_dir=experiments, quick=quick,
                                                command=runner.command_line(), on_step=step)  # fmt: skip
        else:
            out = out or RESULTS_ROOT / f"logs-{from_logs.resolve().name}"
            res = pipeline.identify_logs(
                from_logs, files, list(set_ or []), exp_dir=experiments, log_format=str(log_format),
                channels=channels, repair=repair, write_rack=write_rack, write_controller=write_controller,
                command=runner.command_line(),
            )  # fmt: skip
        path = document.write_all(res, out, figures=figures)
    _print_checks(res)
    for exp, r in res.results.items():
        print_log_notes(r.log_info, r.warnings, prefix=f"{exp}: ", limit=1)
    if from_logs is not None:
        for note in pipeline.unmatched_logs(from_logs):  # a file that matched nothing is never silent
            err_console.print(f"warning: {note}", markup=False)
    if res.profiles:
        from ..identify.profile import kept_defaults

        kept = kept_defaults(res.results, runner.resolve("step", files, list(set_ or []), exp_dir=experiments).rack)
        for kind, p in res.profiles.items():
            what = "profile" if kind == "rack" else "feed-forward"
            rest = (
                f"; kept at the defaults for want of a log: {', '.join(kept[kind])}"
                if kept[kind]
                else "; every value the experiments determine was identified"
            )
            console.print(f"{kind} {what}: [bold]{p}[/bold]{rest}", soft_wrap=True)
    console.print(f"report: [bold]{path / 'report.md'}[/bold], [bold]{path / 'report.html'}[/bold]  "
                  f"({time.perf_counter() - t0:.1f} s)")  # fmt: skip
    if res.mode == "simulated" and not res.all_pass:
        raise typer.Exit(1)


def _print_checks(res) -> None:
    from rich.table import Table

    what = "calibration against the thesis" if res.mode == "simulated" else "compared with the thesis's rack"
    judged = any(r["pass"] is not None for r in res.checks)  # logs of another rack: no pass/fail column
    table = Table(title=f"identify all: {what}", header_style="bold")
    cols = ("quantity", "unit", "identified", "thesis", "tolerance") + (("result",) if judged else ())
    for col in cols:
        table.add_column(col, justify="left" if col in ("quantity", "unit") else "right")
    for r in res.checks:
        tol = "" if r["tolerance_pct"] is None else f"{r['tolerance_pct']:g} %"
        row = [r["quantity"], r.get("unit") or "", f"{r['identified']:.5g}", f"{r['thesis']:.5g}", tol]
        if judged:
            row.append("" if r["pass"] is None else ("PASS" if r["pass"] else "FAIL"))
        table.add_row(*row)
    console.print(table)
    for b in res.behaviour:
        console.print(f"{'PASS' if b.passed else 'FAIL'}  {b.target}")


@app.command("simulate-log")
def simulate_log_cmd(
    experiment: Annotated[
        ExperimentOrAll, typer.Argument(metavar="EXPERIMENT", help="the experiment whose log to simulate, or all")
    ],
    out: Annotated[
        Path, typer.Option("--out", "-o", help="file to write (a directory for all: one <experiment>.csv each)")
    ],
    log_format: Annotated[OutFormat, typer.Option("--format", help="raw log CSV or TwinCAT Scope View export")] = (
        OutFormat.raw
    ),
    config: ConfigOpt = None,
    set_: SetOpt = None,
    rack: RackOpt = None,
    extras: Annotated[
        bool, typer.Option("--extras/--no-extras", help="also write the optional controller columns")
    ] = True,
    defects: Annotated[
        int | None,
        typer.Option(
            "--recording-defects",
            metavar="SEED",
            min=0,
            help="add what a real recording has (encoder jitter, torque noise, lost and repeated frames)",
        ),
    ] = None,  # fmt: skip
    experiments: ExpDirOpt = None,
) -> None:
    """Write the simulated rack's log of one experiment (what --from-log reads), or of all six into a directory
    (what identify all --from-logs reads)."""
    from .. import run as runner
    from ..identify import simulate_log
    from ..logs import OPTIONAL_COLUMNS, write_raw_log

    names = EXPERIMENTS if experiment == "all" else (str(experiment),)
    written = []
    with interrupt_line("the logs written so far are kept"), one_line_errors("; nothing was written"):
        cfg = runner.resolve("step", _config_files(config, rack, experiments), list(set_ or []), exp_dir=experiments)
        logs = {e: simulate_log(e, cfg.rack, cfg.controller, substeps=cfg.simulation.substeps) for e in names}
        for exp, log in logs.items():
            if not extras:
                log = log.drop(columns=[c for c in OPTIONAL_COLUMNS if c in log.columns])
            if defects is not None:
                from ..identify.noise import add_recording_defects

                log = add_recording_defects(log, defects, closed_loop=exp in ("friction", "dynamic"))
            path = out / f"{exp}.csv" if experiment == "all" else out
            path.parent.mkdir(parents=True, exist_ok=True)
            if log_format == OutFormat.twincat_scope:
                from ..logs.twincat import write_scope_export

                write_scope_export(log, path, name=f"dualmotor {exp}")
            else:
                write_raw_log(log, path)
            written.append((path, len(log)))
    for path, n in written:
        console.print(f"{log_format} log ({n} samples): [bold]{path}[/bold]")


class _StepProgress:
    """identify all's progress over its steps: a rich bar with the count and an ETA on a terminal, one plain
    line per step otherwise (stderr, so the results table on stdout stays clean)."""

    def __init__(self, steps):
        self.steps = tuple(steps)
        self.done = 0
        self.progress = None
        self.task = None

    def __enter__(self):
        if err_console.is_terminal:
            self.progress = trials_progress("identify all")
            self.progress.start()
            self.task = self.progress.add_task("steps", total=len(self.steps), note="")
        return self

    def __call__(self, name: str) -> None:
        if self.progress is not None:
            self.progress.update(self.task, completed=self.done, note=name)
        else:
            err_console.print(f"[{self.done + 1}/{len(self.steps)}] {name}", markup=False, highlight=False)
        self.done += 1

    def __exit__(self, *exc) -> None:
        if self.progress is not None:
            if exc[0] is None:
                self.progress.update(self.task, completed=len(self.steps), note="done")
            self.progress.stop()
