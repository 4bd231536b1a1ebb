"""Options shared by the commands that read a rack's logs (identify, replay): format, channel map, repair, rack.

No heavy imports here: ``dualmotor --help`` loads this module.
"""

from __future__ import annotations

import enum
from pathlib import Path
from typing import Annotated

import typer


class LogFormat(enum.StrEnum):
    """``--log-format``: how a log file is read (:data:`dualmotor_cli.rawlog.LOG_FORMATS`)."""

    auto = "auto"
    raw = "raw"
    twincat_scope = "twincat-scope"


LogFormatOpt = Annotated[
    LogFormat,
    typer.Option("--log-format", help="raw log CSV or TwinCAT Scope View CSV export; auto: detected by content"),
]
ChannelsOpt = Annotated[
    Path | None,
    typer.Option(
        "--channels",
        exists=True,
        dir_okay=False,
        help="YAML map of raw-log columns to the Scope export's channel Name or SymbolName",
    ),
]
RepairOpt = Annotated[
    bool,
    typer.Option("--repair", help="interpolate isolated missing samples and drop repeated ones (listed in the result)"),
]
RackOpt = Annotated[
    str | None,
    typer.Option("--rack", help="rack profile experiments/racks/NAME.yaml (e.g. written by identify all --write-rack)"),
]


def rack_config_files(rack: str | None, exp_dir: Path | None) -> list[Path]:
    """The rack profile ``--rack NAME`` names, as a configuration file (composed after the base files).

    Raises
    ------
    ConfigError
        No such profile; the message lists the known ones.
    """
    if rack is None:
        return []
    from .. import experiments as expmod
    from ..config import ConfigError

    d = expmod.experiments_dir(exp_dir) / "racks"
    path = d / f"{rack}.yaml"
    if not path.is_file():
        known = sorted(p.stem for p in d.glob("*.yaml")) if d.is_dir() else []
        raise ConfigError(f"unknown rack {rack!r}; known: {', '.join(known) or f'none in {d}'}", source="--rack")
    return [path]


def print_log_notes(info, warnings=(), console=None) -> None:
    """The warnings and repairs of reading a log, then the analysis's warnings, one line each on stderr."""
    from ._common import err_console

    out = console or err_console
    for w in getattr(info, "warnings", []) if info is not None else []:
        out.print(f"warning: {info.source}: {w}", markup=False, style="yellow")
    for r in getattr(info, "repairs", []) if info is not None else []:
        out.print(f"repaired: {info.source}: {r.text()}", markup=False, style="yellow")
    for w in warnings:
        out.print(f"warning: {w}", markup=False, style="yellow")
