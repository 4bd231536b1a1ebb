"""A result directory of ``dualmotor run`` as a log of the rack: its time series, its rack, its raw log.

``identify --from-run``, ``export-log`` and ``replay`` read a run's time series through
:func:`read_run_timeseries` only, so the format a run directory keeps its time series in is known in one place.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

__all__ = ["read_run_rack", "read_run_timeseries", "run_raw_log"]


def read_run_timeseries(run_dir: str | os.PathLike, columns: Sequence[str] | None = None):
    """The time series of a run directory (all columns, or ``columns`` in that order) as float columns.

    Raises
    ------
    ConfigError
        No time series in the directory, or a column it does not have (one line naming the file).
    """
    import pandas as pd

    from .config import ConfigError

    path = Path(run_dir) / "timeseries.csv"
    if not path.is_file():
        raise ConfigError("no such file (expected a result directory of `dualmotor run`)", source=os.fspath(path))
    head = pd.read_csv(path, nrows=0).columns
    missing = [c for c in (columns or ()) if c not in head]
    if missing:
        raise ConfigError(f"no column {', '.join(missing)} in the time series", source=os.fspath(path))
    df = pd.read_csv(path, usecols=None if columns is None else list(columns))
    return (df if columns is None else df[list(columns)]).astype(float)


def read_run_rack(run_dir: str | os.PathLike):
    """The rack a run was simulated with (the ``rack`` section of its ``config.yaml``)."""
    from . import config as cfgmod
    from .config import ConfigError
    from .rack.params import RackParams

    path = Path(run_dir) / "config.yaml"
    if not path.is_file():
        raise ConfigError("no such file (expected a result directory of `dualmotor run`)", source=os.fspath(path))
    plain = cfgmod.load_yaml(path)
    provenance = {"rack": os.fspath(path)}
    return cfgmod.validate_section(plain.get("rack") or {}, RackParams, prefix="rack", provenance=provenance)


def run_raw_log(run_dir: str | os.PathLike, *, extras: bool = True):
    """The raw log (table 2.1 units, :mod:`dualmotor_cli.rawlog`) of a run directory, validated."""
    from .rawlog import raw_log_from_timeseries, validate_raw_log

    rack = read_run_rack(run_dir)
    ts = read_run_timeseries(run_dir)
    return validate_raw_log(raw_log_from_timeseries(ts, rack, extras=extras), Path(run_dir) / "timeseries.csv")
