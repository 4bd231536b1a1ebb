"""Command-line interface: a thin Typer layer over :mod:`dualmotor_cli.runner` and friends.

Exit codes: 0 success, 2 bad input (configuration, files, options), 3 the simulation diverged.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from . import runner
from .commands import identify as identify_cmd
from .commands import logs as logs_cmd
from .commands import report as report_cmd
from .commands import rerun as rerun_cmd
from .commands import sweep
from .commands import trajectory as trajectory_cmd
from .commands._common import (
    ConfigOpt,
    ExpDirOpt,
    SetOpt,
    TimeseriesOpt,
    console,
    err_console,
    fail,
    one_line_errors,
)
from .config import ConfigError
from .rundir import check_timeseries_format
from .strategies import REGISTRY
from .strategies.base import param_index

app = typer.Typer(
    help="dualmotor: simulate and compare dual-motor backlash compensation on a rack-and-pinion joint.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
run_app = typer.Typer(help="Run an experiment on the simulated rack and write its results.", no_args_is_help=True)
list_app = typer.Typer(help="List what can be configured.", no_args_is_help=True)
app.add_typer(run_app, name="run")
app.add_typer(list_app, name="list")
app.add_typer(trajectory_cmd.app, name="trajectory")
app.add_typer(report_cmd.app, name="report")
app.add_typer(sweep.app, name="sweep")
app.add_typer(identify_cmd.app, name="identify")
app.add_typer(rerun_cmd.app, name="rerun")
app.command("export-log")(logs_cmd.export_log)
app.command("replay")(logs_cmd.replay)

OutOpt = Annotated[Path, typer.Option("--out", "-o", help="results root; the run goes to OUT/<experiment>-<hash>")]
DurationOpt = Annotated[float | None, typer.Option("--duration", help="simulated time [s]")]
SubstepsOpt = Annotated[int | None, typer.Option("--substeps", help="rack substeps per 1 ms sample")]
StrategyOpt = Annotated[
    str | None, typer.Option("--strategy", help="compensation strategy (dualmotor list strategies)")
]
LambdaOpt = Annotated[
    str | None,
    typer.Option(
        "--lambda",
        metavar="none|v|s",
        help="thesis switching variable λ: v (eq. 5.3), s (eq. 5.4); none = no compensation (strategy none)",
    ),
]
SignOpt = Annotated[
    str | None,
    typer.Option("--sign", metavar="av|s", help="thesis torque-control sign: av (eq. 5.5) or s (eq. 5.6)"),
]
InitialSignOpt = Annotated[
    str | None,
    typer.Option(
        "--initial-sign",
        metavar="same|opposite",
        help="sign(τ_m2(0)) relative to the disturbance (chapter 6 weight tests)",
    ),
]

LAMBDA_CHOICES = ("none", "v", "s")
SIGN_CHOICES = ("av", "s")
INITIAL_SIGN_CHOICES = ("same", "opposite")


#: Metrics the run table shows when a run has them (experiment-specific ones only appear for their experiment).
TABLE_METRICS = (
    "iae_mm_s",
    "region_iae_mm_s",
    "max_abs_error_mm",
    "overshoot_mm",
    "settling_time_s",
    "final_error_mm",
    "applied_max_abs_error_mm",
    "applied_settling_time_s",
    "removed_max_abs_error_mm",
    "removed_settling_time_s",
    "lc_p_peak_to_peak_mm",
    "lc_dominant_frequency_hz",
    "stiffness_n_per_um",
    "max_abs_torque_permille",
    "gap_crossings_m1",
    "gap_crossings_m2",
    "copper_loss_proxy",
    "mechanical_work_m1_j",
    "mechanical_work_m2_j",
)


def metrics_table(metrics: dict, title: str) -> Table:
    table = Table(title=title, show_header=True, header_style="bold")
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key in TABLE_METRICS:
        if key in metrics:
            v = metrics[key]
            if v is None:
                text = "n/a (not settled)" if "settling" in key else "n/a"
            else:
                text = f"{v:.6g}"
            table.add_row(key, text)
    return table


def _check_choice(option: str, value: str | None, choices: tuple[str, ...]) -> None:
    if value is not None and value not in choices:
        raise fail(f"{option} must be one of {', '.join(choices)}, got {value!r}")


def _strategy_sets(strategy, lambda_, sign) -> list[str]:
    """``--set`` overrides for ``--strategy``, ``--lambda``, ``--sign``.

    ``--lambda v|s`` and ``--sign`` select the thesis strategy (chapter 5) and configure it; ``--lambda none``
    is no compensation (strategy ``none``) unless ``--strategy`` names another strategy.
    """
    _check_choice("--lambda", lambda_, LAMBDA_CHOICES)
    _check_choice("--sign", sign, SIGN_CHOICES)
    thesis_opts = lambda_ in ("v", "s") or sign is not None
    if strategy is not None and strategy != "thesis" and thesis_opts:
        raise fail(f"--lambda v|s and --sign configure the thesis strategy, not --strategy {strategy}")
    if strategy is None and lambda_ == "none":
        if sign is not None:
            raise fail("--sign needs --lambda v|s: --lambda none is no compensation")
        return ["strategy.name=none"]
    sets = []
    if strategy is not None:
        sets.append(f"strategy.name={strategy}")
    elif thesis_opts:
        sets.append("strategy.name=thesis")
    if lambda_ is not None and (strategy in (None, "thesis")):
        sets.append(f"strategy.thesis.switching={lambda_}")
    if sign is not None:
        sets.append(f"strategy.thesis.sign={sign}")
    return sets


def _initial_sign_set(experiment, config, sets, exp_dir, initial_sign) -> str:
    """``strategy.<active>.initial_sign=...`` for ``--initial-sign``, after checking it can take effect."""
    _check_choice("--initial-sign", initial_sign, INITIAL_SIGN_CHOICES)
    cfg = runner.resolve(experiment, config or [], sets, exp_dir=exp_dir)
    name = cfg.strategy.name
    if not hasattr(cfg.strategy.params, "initial_sign"):
        takes = ", ".join(n for n, s in REGISTRY.items() if "initial_sign" in param_index(s.params_cls))
        raise fail(
            f"--initial-sign sets the initial sign of motor 2's torque control ({takes}); strategy {name} has "
            "none (its pinions start on rack.initial_flank_m1/m2)"
        )
    if cfg.scenario.force_n == 0:
        raise fail("--initial-sign is relative to the disturbance, but scenario.force_n is 0")
    return f"strategy.{name}.initial_sign={initial_sign}"


RawLogOpt = Annotated[
    bool,
    typer.Option("--raw-log", help="also write raw_log.csv: the rack's I/O in table 2.1 units (identify --from-log)"),
]


def _run(
    experiment: str,
    config,
    sets,
    out,
    duration,
    substeps,
    strategy,
    exp_dir,
    lambda_=None,
    sign=None,
    initial_sign=None,
    raw_log=False,
    timeseries="csv",
) -> None:
    sets = list(sets or [])
    if duration is not None:
        sets.append(f"simulation.duration_s={duration}")
    if substeps is not None:
        sets.append(f"simulation.substeps={substeps}")
    sets.extend(_strategy_sets(strategy, lambda_, sign))
    with one_line_errors():
        check_timeseries_format(timeseries)
        if initial_sign is not None:
            sets.append(_initial_sign_set(experiment, config, sets, exp_dir, initial_sign))
        result = runner.run_experiment(
            experiment, config or [], sets, out_root=out, exp_dir=exp_dir, raw_log=raw_log, timeseries=timeseries
        )
    console.print(metrics_table(result.metrics, f"{experiment} ({result.config.strategy.name})"))
    console.print(f"results: [bold]{result.path}[/bold]")


def _make_run_command(experiment: str, doc: str):
    def command(
        config: ConfigOpt = None,
        set_: SetOpt = None,
        out: OutOpt = Path("results"),
        duration: DurationOpt = None,
        substeps: SubstepsOpt = None,
        strategy: StrategyOpt = None,
        lambda_: LambdaOpt = None,
        sign: SignOpt = None,
        initial_sign: InitialSignOpt = None,
        experiments: ExpDirOpt = None,
        raw_log: RawLogOpt = False,
        timeseries: TimeseriesOpt = "csv",
    ) -> None:
        _run(
            experiment, config, set_, out, duration, substeps, strategy, experiments, lambda_, sign, initial_sign,
            raw_log, timeseries,
        )  # fmt: skip

    command.__doc__ = doc
    return command


for _name, _doc in (
    ("step", "Finite-jerk step of figure 6.2 (j 300, a 200, v 200 mm/s, 300 mm)."),
    ("step-infinite-jerk", "Infinite-jerk step (eqs. 3.1-3.9) with the figure 6.2 limits."),
    ("cosine", "Cosine trajectory of figure 6.4 (A = 90 mm, T = 3 s)."),
    ("limit-cycle", "p_ref = 0 held after a short push (figure 6.1); --lambda v --sign av: full torque control."),
    (
        "weight",
        "140 N weight applied and removed after a step (figures 6.6-6.15); cases: --initial-sign or "
        "--set scenario.force_sign_relative_to_motor2=same|opposite; repetition k: --set scenario.seed=k.",
    ),
    (
        "weight-sweep",
        "Smooth force pulse (half-sine; --set scenario.profile=trapezoid: ramps) of any magnitude "
        "(--set scenario.force_n=F), section 8.1.",
    ),
    ("stiffness", "Slow force ramp at standstill: deflection against force, stiffness in N/um (section 8.1)."),
):
    run_app.command(_name)(_make_run_command(_name, _doc))


@list_app.command("strategies")
def list_strategies() -> None:
    """Print the registered compensation strategies and their parameters."""
    from .config import field_docs
    from .strategies import REGISTRY

    for s in REGISTRY.values():
        console.print(f"[bold]{s.name}[/bold]: {s.doc}" + (f"  [dim]({s.source})[/dim]" if s.source else ""))
        for fd in field_docs(s.params_cls):
            unit = f" [{fd.unit}]" if fd.unit else ""
            console.print(f"    strategy.{s.name}.{fd.key} = {fd.default!r}{unit}  {fd.doc}")


@list_app.command("parameters")
def list_parameters(section: Annotated[str, typer.Argument(help="rack, controller, trajectory, scenario, simulation")]):
    """Print the keys of one configuration section with units, defaults and meaning."""
    from .config import field_docs

    classes = {k: v for k, v in runner.SCHEMA.items() if isinstance(v, type)}
    classes["controller"] = runner.ControllerParams
    if section not in classes:
        raise fail(f"unknown section {section!r}; known: {', '.join(classes)}")
    for fd in field_docs(classes[section]):
        unit = f" [{fd.unit}]" if fd.unit else ""
        console.print(f"{section}.{fd.key} = {fd.default!r}{unit}  {fd.doc}")


@list_app.command("experiments")
def list_experiments(experiments: ExpDirOpt = None) -> None:
    """Print the experiments that `dualmotor run` knows."""
    try:
        for name in runner.experiment_names(experiments):
            console.print(name)
    except ConfigError as exc:
        raise fail(str(exc)) from None


def main() -> None:
    """Console-script entry point."""
    try:
        app()
    except KeyboardInterrupt:
        err_console.print("interrupted")
        sys.exit(130)


if __name__ == "__main__":
    main()
