"""``dualmotor list ...``: what can be configured, with the values in effect after the YAML is composed.

Every line is printed literally (no rich markup, so ``[um]`` and ``[b1, b2, b3]`` survive) and every value as
YAML (``null``, ``false``), so that a listed line pastes into ``--set KEY=VALUE``.  A lazy sub-app of
:mod:`dualmotor_cli.cli` (``LAZY_SUBAPPS``): imported only when ``dualmotor list`` runs.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated

import typer

from ._common import ConfigOpt, ExpDirOpt, RackOpt, SetOpt, complete_experiments, console, err_console, one_line_errors

app = typer.Typer(
    help="List what can be configured: experiments, rack profiles, strategies, parameters.", no_args_is_help=True
)


class Section(StrEnum):
    """The sections of a run's configuration (:data:`dualmotor_cli.run.config.SCHEMA`)."""

    rack = "rack"
    controller = "controller"
    trajectory = "trajectory"
    strategy = "strategy"
    scenario = "scenario"
    open_loop = "open_loop"
    simulation = "simulation"
    analysis = "analysis"


ExperimentOpt = Annotated[
    str | None,
    typer.Option(
        "--experiment",
        "-e",
        metavar="NAME",
        help="compose this experiment's YAML too (default: the base files only)",
        autocompletion=complete_experiments,
    ),
]


def _yaml(value) -> str:
    """``value`` as YAML, as ``--set key=VALUE`` reads it back: null, false, 1.0e-10, [1.0, 2.0]."""
    from ..config import dump_yaml

    text = dump_yaml({"v": value})
    return text[len("v: ") :].rstrip("\n") if text.startswith("v: ") else text.strip()


def _print_fields(prefix: str, params, cls=None) -> None:
    """One line per field: ``prefix.key = value [unit]  doc``, value in effect as YAML, printed literally."""
    from ..config import field_docs

    for fd in field_docs(cls or type(params)):
        value = params
        for part in fd.key.split("."):
            value = getattr(value, part)
        unit = f" [{fd.unit}]" if fd.unit else ""
        doc = f"  {fd.doc}" if fd.doc else ""
        console.print(f"{prefix}.{fd.key} = {_yaml(value)}{unit}{doc}", markup=False, highlight=False, soft_wrap=True)


def _print_strategies(active: str, params: dict) -> None:
    from ..strategies import REGISTRY

    for name, s in REGISTRY.items():
        mark = "  (active)" if name == active else ""
        source = f"  ({s.source})" if s.source else ""
        console.print(f"{name}: {s.doc}{source}{mark}", markup=False, highlight=False, soft_wrap=True, style="bold")
        _print_fields(f"strategy.{name}", params[name])
        tunable = _tunable_ranges(name)
        if tunable:
            ranges = ", ".join(f"{k} [{lo:g}, {hi:g}]" for k, (lo, hi) in tunable.items())
            console.print(f"strategy.{name}.tunable: {ranges}  (dualmotor tune {name})", markup=False,
                          highlight=False, soft_wrap=True)  # fmt: skip


def _tunable_ranges(name: str) -> dict:
    """The ranges the base YAML declares tunable for strategy ``name`` (validated: config.validate_tunable)."""
    from .. import config, defaults
    from ..strategies import REGISTRY

    data = config.split_tunable(defaults.section(f"strategy.{name}"))[1]
    return config.validate_tunable(data, REGISTRY[name].params_cls, prefix=f"strategy.{name}.tunable")


@app.command("experiments")
def list_experiments(experiments: ExpDirOpt = None) -> None:
    """The experiments `dualmotor run` knows, with their docs.

    Every experiments/NAME.yaml other than the base files is one (or in --experiments DIR); its doc is the
    first comment line of its file.
    """
    from ..experiments import registry

    with one_line_errors():
        reg = registry(experiments)
    width = max((len(n) for n in reg), default=0)
    for name, rec in reg.items():
        console.print(f"{name:<{width}}  {rec.doc}", markup=False, highlight=False, soft_wrap=True)


@app.command("racks")
def list_racks(experiments: ExpDirOpt = None) -> None:
    """The rack profiles that --rack NAME selects.

    A profile is experiments/racks/NAME.yaml, composed right after the base files; its doc is the first comment
    line of its file.
    """
    from ..experiments import RACKS_SUBDIR, experiments_dir, racks

    with one_line_errors():
        profiles = racks(experiments)
        where = experiments_dir(experiments) / RACKS_SUBDIR
    if not profiles:
        err_console.print(f"no rack profiles in {where}", markup=False)
        return
    width = max(len(n) for n in profiles)
    for name, prof in profiles.items():
        console.print(f"{name:<{width}}  {prof.doc}", markup=False, highlight=False, soft_wrap=True)


@app.command("strategies")
def list_strategies(
    experiment: ExperimentOpt = None,
    config: ConfigOpt = None,
    set_: SetOpt = None,
    rack: RackOpt = None,
    experiments: ExpDirOpt = None,
) -> None:
    """The strategies and their parameters in effect.

    Values are those of the composed YAML (the base files, --rack, --experiment, --config, --set), as YAML.
    """
    with one_line_errors():
        from .. import run as runner

        active, params = runner.strategies_in_effect(
            experiment, config or [], list(set_ or []), rack=rack, exp_dir=experiments
        )
    _print_strategies(active, params)


@app.command("parameters")
def list_parameters(
    section: Annotated[
        Section, typer.Argument(help="the configuration section", show_default=False, metavar="SECTION")
    ],
    experiment: ExperimentOpt = None,
    config: ConfigOpt = None,
    set_: SetOpt = None,
    rack: RackOpt = None,
    experiments: ExpDirOpt = None,
) -> None:
    """One section's parameters: value in effect, unit, meaning.

    The value is the one the composed YAML gives (the base files, --rack, --experiment, --config, --set), not a
    built-in default, written as YAML so that a line pastes into --set KEY=VALUE.
    """
    with one_line_errors():
        from .. import run as runner

        args = (experiment, config or [], list(set_ or []))
        if section is Section.strategy:
            active, params = runner.strategies_in_effect(*args, rack=rack, exp_dir=experiments)
        else:
            values = runner.resolve_section(section.value, *args, rack=rack, exp_dir=experiments)
    if section is Section.strategy:
        console.print(f"strategy.name = {_yaml(active)}", markup=False, highlight=False, soft_wrap=True)
        _print_strategies(active, params)
    else:
        _print_fields(section.value, values)
