"""Run directories: the files of one run, written all or nothing, and its time series read back in any format.

A run directory (``<out>/<experiment>-<hash>/``, :func:`dualmotor_cli.run.run_dir`) holds

``config.yaml``
    the resolved configuration (always): enough to simulate the run again, bit for bit;
``metrics.json``
    its metrics (always);
``timeseries.csv`` or ``timeseries.parquet``
    its time series, unless it was written with ``timeseries="none"``;
``figure.png``, ``raw_log.csv``
    on request.

The time-series format is a choice (:data:`TIMESERIES_FORMATS`): CSV opens in a spreadsheet; Parquet (pyarrow,
zstd) is a seventh of the size and a tenth of the writing time, for sweeps; ``none`` keeps only the metrics and
the configuration, because a run is deterministic and :func:`read_timeseries` simulates it again when its time
series is asked for.  Everything that reads a time series goes through :func:`read_timeseries`, so every
reader handles every format::

    from dualmotor_cli.run import rundir
    ts = rundir.read_timeseries("results/step-0123456789", ["t_s", "p_mm"])  # CSV, Parquet or re-simulated
    rundir.rerun("results/step-0123456789", "parquet")                       # write it into the directory

Parquet layout: one row group, one column per time-series column.  Columns whose values are all whole numbers
(torque commands, contact flags, constant columns) are stored as ``int32`` with dictionary encoding (a few
hundred bytes); the others as ``float64`` with the byte-stream-split encoding, which lets zstd find the
slowly changing high bytes of smooth signals (a 10 s step: 0.52 MB instead of 0.87 MB plain, 3.9 MB as CSV).
The reader turns every column back into ``float64``: the values read are bit for bit the ones simulated,
whichever format they went through.
"""

from __future__ import annotations

import io
import json
import os
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..config import ConfigError, config_hash

if TYPE_CHECKING:  # runner imports this module: import it lazily at run time
    import pandas as pd

    from .config import RunConfig
    from .simulate import RunResult

__all__ = [
    "CONFIG_FILE",
    "METRICS_FILE",
    "TIMESERIES_FILES",
    "TIMESERIES_FORMATS",
    "RerunResult",
    "check_timeseries_format",
    "config_text",
    "load_config",
    "read_metrics",
    "read_timeseries",
    "regenerate",
    "rerun",
    "run_files",
    "timeseries_bytes",
    "timeseries_path",
    "write_files",
]

CONFIG_FILE = "config.yaml"
METRICS_FILE = "metrics.json"
FIGURE_FILE = "figure.png"
RAW_LOG_FILE = "raw_log.csv"
#: Time-series file of each format.
TIMESERIES_FILES = {"csv": "timeseries.csv", "parquet": "timeseries.parquet"}
#: The values of ``--timeseries``.
TIMESERIES_FORMATS = ("csv", "parquet", "none")

_PARQUET_ZSTD_LEVEL = 3  # level 6-12 saves 3-5 % more for 2-10x the time (measured on a 10 s step)
_INT32_MAX = 2**31 - 1


def check_timeseries_format(fmt: str, option: str = "--timeseries") -> str:
    """``fmt`` if it is one of :data:`TIMESERIES_FORMATS`; a one-line ConfigError naming ``option`` otherwise."""
    if fmt not in TIMESERIES_FORMATS:
        raise ConfigError(f"must be one of {', '.join(TIMESERIES_FORMATS)}, got {fmt!r}", key=option)
    return fmt


# ---------------------------------------------------------------------------------------------------------
# Writing
# ---------------------------------------------------------------------------------------------------------


def _whole_numbers(v) -> bool:
    """True if every value is a finite whole number that ``int32`` holds, with no ``-0.0`` (it would read as 0.0)."""
    import numpy as np

    if not np.isfinite(v).all():
        return False
    if np.abs(v).max(initial=0.0) > _INT32_MAX or (np.rint(v) != v).any():
        return False
    return not (np.signbit(v) & (v == 0)).any()


#: Columns that a sum or difference of others gives back bit for bit (the core computes them so): ``(column, a,
#: sign, b)`` is ``column = a + sign * b``, in an order that rebuilds each from stored or rebuilt ones.  Each is left
#: out of the Parquet file only if the frame rebuilds it exactly (checked when it is written, listed in the file's
#: metadata), and rebuilt on reading; ``t_s`` likewise as ``k h``.  12-16 % of the file on a 10 s step.
_DERIVED = (
    ("p_error_mm", "p_traj_mm", -1.0, "p_mm"),
    ("tau_ff_permille", "tau_fric_permille", 1.0, "tau_dyn_permille"),
    ("tau_totref_permille", "tau_ref_permille", 1.0, "tau_ff_permille"),
)
_META_DERIVED = b"dualmotor.derived"
_META_H = b"dualmotor.h_s"


def _same_bits(a, b) -> bool:
    import numpy as np

    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


def _time_axis(n: int, h_s: float):
    import numpy as np

    return np.arange(n, dtype=np.float64) * h_s


def _derived_columns(cols: dict) -> tuple[list[str], dict[bytes, bytes]]:
    """Which columns of ``cols`` (name -> float64 array) the reader rebuilds exactly, and the metadata saying so."""
    left_out, meta = [], {}
    t = cols.get("t_s")
    if t is not None and len(t) >= 2 and _same_bits(_time_axis(len(t), float(t[1])), t):
        left_out.append("t_s")
        meta[_META_H] = repr(float(t[1])).encode()
    for name, a, sign, b in _DERIVED:
        if name in cols and a in cols and b in cols and _same_bits(cols[a] + sign * cols[b], cols[name]):
            left_out.append(name)
    if left_out:
        meta[_META_DERIVED] = ",".join(left_out).encode()
    return left_out, meta


def _arrow_array(pa, arrow_type, values):
    """An Arrow array over a copy of the numpy ``values`` (no nulls), built from its buffer: ``pa.array`` would
    first import pandas to ask whether ``values`` is a pandas object (0.3 s of CPU in each sweep worker)."""
    import numpy as np

    data = np.ascontiguousarray(values)
    return pa.Array.from_buffers(arrow_type, len(data), [None, pa.py_buffer(data)])


def parquet_bytes(ts: pd.DataFrame) -> bytes:
    """The time series as Parquet (zstd; whole-number columns as ``int32``, the others byte-stream-split;
    the columns :data:`_DERIVED` rebuilds bit for bit left out, see :func:`read_parquet_timeseries`).

    Deterministic: the same frame gives the same bytes (no timestamps; the writer's version is recorded).
    """
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    cols = {str(name): np.asarray(ts[name], dtype=float) for name in ts.columns}
    left_out, meta = _derived_columns(cols)
    order = ",".join(str(c) for c in ts.columns).encode()
    arrays, ints, names = [], [], []
    for name in ts.columns:
        if str(name) in left_out:
            continue
        names.append(str(name))
        v = cols[str(name)]
        if _whole_numbers(v):
            arrays.append(_arrow_array(pa, pa.int32(), v.astype(np.int32)))
            ints.append(str(name))
        else:
            arrays.append(_arrow_array(pa, pa.float64(), v))
    metadata = {b"dualmotor.format": b"timeseries-v1", **meta}
    if left_out:
        metadata[b"dualmotor.columns"] = order
    table = pa.Table.from_arrays(arrays, names=names, metadata=metadata)
    buf = io.BytesIO()
    pq.write_table(
        table,
        buf,
        compression="zstd",
        compression_level=_PARQUET_ZSTD_LEVEL,
        use_dictionary=ints,
        use_byte_stream_split=[c for c in names if c not in ints],
        write_statistics=False,
    )
    return buf.getvalue()


def timeseries_bytes(ts: pd.DataFrame, fmt: str) -> bytes | None:
    """The content of the time-series file in format ``fmt`` (None for ``none``)."""
    check_timeseries_format(fmt, "timeseries")
    if fmt == "none":
        return None
    if fmt == "csv":
        from ..util.fileio import float_frame_csv_text

        return float_frame_csv_text(ts).encode("utf-8")
    return parquet_bytes(ts)


_SCALARS = frozenset({float, int, bool, str, type(None)})
_ENTRY_YAML: dict[tuple[str, str, type, str], str] = {}  # (section, key, type, repr or JSON) -> its YAML
_ENTRY_YAML_SIZE = 8192


def _config_yaml(plain: Mapping) -> str:
    """``config.dump_yaml(plain)``, assembled from the YAML of each section's entries, each cached.

    A block mapping's YAML is its entries' YAML one after the other at the same indentation (checked on every
    run of the thesis suite and on extreme values in the tests).  PyYAML's emitter took 5 ms a run, most of a
    sweep run's cost outside the core, and the runs of a sweep share most entries.  A scalar entry is found by
    its type and ``repr`` (which fix its YAML: PyYAML writes a float from its repr, and -0.0 and 0.0 differ
    there), not by the identity of its value: a sweep's worker receives each configuration pickled, as new
    objects, and an identity cache never hit there (4 ms a run of PyYAML in the workers against 0.4 in-process).
    """
    from .. import config as cfgmod

    parts = []
    for section, value in plain.items():
        if not isinstance(value, dict) or not value:
            parts.append(cfgmod.dump_yaml({section: value}))
            continue
        parts.append(f"{section}:\n")
        for k, v in value.items():
            t = type(v)
            if t in _SCALARS:
                ident = (section, k, t, repr(v))
            else:  # lists and mappings: by content
                try:
                    ident = (section, k, t, json.dumps(v, allow_nan=True))
                except (TypeError, ValueError):
                    parts.append(cfgmod.dump_yaml({section: {k: v}}).split("\n", 1)[1])
                    continue
            hit = _ENTRY_YAML.get(ident)
            if hit is None:
                if len(_ENTRY_YAML) >= _ENTRY_YAML_SIZE:
                    _ENTRY_YAML.clear()  # a sweep's entries come back by the thousand: start over, rarely
                hit = _ENTRY_YAML[ident] = cfgmod.dump_yaml({section: {k: v}}).split("\n", 1)[1]
            parts.append(hit)
    return "".join(parts)


def config_text(cfg: RunConfig, final_dir: str | os.PathLike) -> str:
    """``config.yaml`` of a run: a header naming the experiment and how to reproduce it, then the resolved YAML."""
    return (
        f"# dualmotor resolved configuration of experiment {cfg.experiment!r}\n"
        f"# reproduce: dualmotor run {cfg.experiment} --config {Path(final_dir) / CONFIG_FILE}\n"
        + _config_yaml(cfg.plain())  # plain data already
    )


def metrics_text(metrics: Mapping) -> str:
    """``metrics.json`` of a run (NaN and infinities as null)."""
    from ..util.fileio import json_safe

    return json.dumps(json_safe(metrics), indent=2) + "\n"


def run_files(
    result: RunResult, final_dir: str | os.PathLike, *, timeseries: str = "csv", figure: bool = False
) -> dict[str, bytes]:
    """What the directory ``final_dir`` of ``result`` holds: file name -> content.

    A pure function of the result (and the directory's name, which ``config.yaml`` quotes), so a worker
    without access to the results' file system can build it and the client write it (:func:`write_files`).
    """
    files = {
        CONFIG_FILE: config_text(result.config, final_dir).encode("utf-8"),
        METRICS_FILE: metrics_text(result.metrics).encode("utf-8"),
    }
    data = timeseries_bytes(result.record, timeseries)
    if data is not None:
        files[TIMESERIES_FILES[timeseries]] = data
    if figure:
        from ..analysis.plotting import figure_run, run_figure_title

        cfg = result.config
        fig = figure_run(
            result.record,
            run_figure_title(cfg.experiment, cfg.strategy.name, cfg),
            settling_band_mm=cfg.analysis.settling_band_mm,
        )
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
        files[FIGURE_FILE] = buf.getvalue()
    return files


def write_files(
    final_dir: str | os.PathLike,
    files: Mapping[str, bytes],
    extra: Callable[[Path], None] | None = None,
    *,
    durable: bool = True,
) -> Path:
    """Write a run directory all or nothing (:func:`fileio.atomic_dir`): ``files`` and whatever ``extra(tmp)`` adds.

    The files are not fsync'ed one by one (9 ms a run on this disk, more than the simulation): a killed writer
    leaves the complete directory or none, and a sweep's ``--resume`` checks each directory it relies on.  A
    sweep also skips the fsync of the rename (``durable=False``, see :func:`fileio.atomic_dir`).
    """
    from ..util.fileio import atomic_dir

    final = Path(final_dir)
    with atomic_dir(final, durable=durable) as tmp:
        for name, data in files.items():
            with open(tmp / name, "wb") as f:
                f.write(data)
        if extra is not None:
            extra(tmp)
    return final


# ---------------------------------------------------------------------------------------------------------
# Reading
# ---------------------------------------------------------------------------------------------------------


def timeseries_path(run_dir: str | os.PathLike) -> Path | None:
    """The time-series file of a run directory (Parquet first, then CSV), None if it keeps none."""
    d = Path(run_dir)
    for fmt in ("parquet", "csv"):
        p = d / TIMESERIES_FILES[fmt]
        if p.is_file():
            return p
    return None


def _all_float(df: pd.DataFrame) -> pd.DataFrame:
    """``float64`` columns under plain-string labels, as the simulation gives them (:func:`..sim.record_frame`)."""
    import numpy as np
    import pandas as pd

    df = df if all(dt == np.float64 for dt in df.dtypes) else df.astype(float)
    if df.columns.dtype != object:
        df.columns = pd.Index(list(df.columns), dtype=object)
    return df


def read_parquet_timeseries(path: Path, columns: Sequence[str] | None) -> pd.DataFrame:
    """A ``timeseries.parquet`` file as float columns (``columns``: those only), rebuilding the columns its
    writer left out (:func:`parquet_bytes`)."""
    import pyarrow.parquet as pq

    meta = pq.read_schema(path).metadata or {}
    derived = meta.get(_META_DERIVED, b"").decode().split(",") if _META_DERIVED in meta else []
    if not derived:
        table = pq.read_table(path, columns=None if columns is None else list(columns))
        return _all_float(table.to_pandas())
    order = meta[b"dualmotor.columns"].decode().split(",")
    wanted = order if columns is None else list(columns)
    missing = [c for c in wanted if c not in order]
    if missing:
        raise KeyError(f"{path}: no column {', '.join(missing)}")
    rules = {name: (a, sign, b) for name, a, sign, b in _DERIVED}
    need, todo = set(), list(wanted)
    while todo:  # the stored columns the wanted ones come from
        c = todo.pop()
        if c in derived and c != "t_s":
            todo.extend(x for x in (rules[c][0], rules[c][2]) if x not in need)
        need.add(c)
    stored = [c for c in order if c in need and c not in derived]
    table = pq.read_table(path, columns=stored)
    cols = {name: table.column(name).to_numpy().astype(float) for name in stored}
    n = table.num_rows
    if "t_s" in need and "t_s" in derived:
        cols["t_s"] = _time_axis(n, float(meta[_META_H].decode()))
    for name, a, sign, b in _DERIVED:
        if name in need and name in derived:
            cols[name] = cols[a] + sign * cols[b]
    import pandas as pd

    return _all_float(pd.DataFrame({c: cols[c] for c in wanted}, columns=wanted))


def read_csv_timeseries(path: Path, columns: Sequence[str] | None) -> pd.DataFrame:
    """A ``timeseries.csv`` file as float columns (``columns``: those only)."""
    import pandas as pd

    exact = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}  # 3: the default
    df = pd.read_csv(path, usecols=None if columns is None else list(columns), **exact)
    if columns is not None:
        df = df[list(columns)]
    return _all_float(df)


def read_timeseries(
    run_dir: str | os.PathLike, columns: Sequence[str] | None = None, *, regenerate: bool = True
) -> pd.DataFrame:
    """The time series of a run directory as ``float64`` columns, from whichever file it keeps.

    Parameters
    ----------
    run_dir
        A directory written by ``dualmotor run`` or ``dualmotor sweep``.
    columns
        The columns wanted, in this order (default: all).
    regenerate
        If the directory keeps no time series (``--timeseries none``), simulate the run again from its
        ``config.yaml`` (a few ms to a few tens of ms; the result is not written, see :func:`rerun`).

    Raises
    ------
    FileNotFoundError
        No time series and ``regenerate`` is False, or no ``config.yaml`` to regenerate it from.
    KeyError
        A column the time series does not have.
    ConfigError
        A ``config.yaml`` that does not validate.
    """
    path = timeseries_path(run_dir)
    if path is None:
        if not regenerate:
            raise FileNotFoundError(f"{run_dir}: no time series ({', '.join(TIMESERIES_FILES.values())})")
        ts = regenerate_timeseries(run_dir)
        if columns is None:
            return ts
        missing = [c for c in columns if c not in ts.columns]
        if missing:
            raise KeyError(f"{run_dir}: no column {', '.join(missing)} in the time series")
        return ts[list(columns)]
    try:
        return (
            read_parquet_timeseries(path, columns) if path.suffix == ".parquet" else read_csv_timeseries(path, columns)
        )
    except (KeyError, ValueError) as exc:
        if columns is not None:
            import pandas as pd

            head = read_parquet_timeseries(path, None) if path.suffix == ".parquet" else pd.read_csv(path, nrows=0)
            missing = [c for c in columns if c not in head.columns]
            if missing:
                raise KeyError(f"{path}: no column {', '.join(missing)}") from None
        raise exc


def read_metrics(run_dir: str | os.PathLike) -> dict:
    """The run's ``metrics.json``."""
    return json.loads((Path(run_dir) / METRICS_FILE).read_text(encoding="utf-8"))


_HEADER = re.compile(r"^# dualmotor resolved configuration of experiment '([^']+)'")
#: ``<experiment>-<hash>``: a run directory's name (:func:`dualmotor_cli.run.run_dir`), the hash as long as
#: :func:`dualmotor_cli.config.config_hash` makes it.
_RUN_DIR_NAME = re.compile(rf"^(?P<experiment>.+)-[0-9a-f]{{{len(config_hash({}))}}}$")


def is_run_dir(path: str | os.PathLike) -> bool:
    """A directory with the ``config.yaml`` and ``metrics.json`` of a run."""
    p = Path(path)
    return p.is_dir() and (p / METRICS_FILE).is_file() and (p / CONFIG_FILE).is_file()


def experiment_of(run_dir: str | os.PathLike) -> str:
    """A run directory's experiment: its ``config.yaml`` header's, else its name's ``<experiment>-<hash>``, else
    its name."""
    d = Path(run_dir)
    try:
        with open(d / CONFIG_FILE, encoding="utf-8") as f:
            m = _HEADER.match(f.readline())
        if m:
            return m.group(1)
    except OSError:
        pass
    m = _RUN_DIR_NAME.match(d.name)
    return m["experiment"] if m else d.name


def read_run_files(run_dir: str | os.PathLike) -> tuple[dict, dict]:
    """``(metrics, config)`` of a run directory as plain mappings, empty for a missing or unreadable file (a
    report lists what it can read; :func:`read_metrics` and :func:`load_config` raise instead)."""
    import yaml

    d = Path(run_dir)
    metrics: Any = {}
    config: Any = {}
    try:
        metrics = json.loads((d / METRICS_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        pass
    try:
        text = (d / CONFIG_FILE).read_text(encoding="utf-8")
        config = yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader)) or {}  # noqa: S506
    except (OSError, yaml.YAMLError):
        config = {}
    return (metrics if isinstance(metrics, dict) else {}), (config if isinstance(config, dict) else {})


def load_config(run_dir: str | os.PathLike) -> RunConfig:
    """The resolved configuration of a run directory, validated (its ``config.yaml`` is complete by itself).

    The experiment's name is :func:`experiment_of`.

    Raises
    ------
    ConfigError
        A missing or invalid ``config.yaml`` (one line naming the key and the file).
    """
    from .. import config as cfgmod
    from .config import SCHEMA, RunConfig

    d = Path(run_dir)
    path = d / CONFIG_FILE
    plain = cfgmod.load_yaml(path)
    experiment = experiment_of(d)
    provenance = {k: str(path) for k in plain}
    sections = cfgmod.validate(plain, SCHEMA, provenance)
    return RunConfig(experiment=experiment, **sections)


def regenerate(run_dir: str | os.PathLike) -> RunResult:
    """Simulate a run directory's run again from its ``config.yaml``; nothing is written.

    Raises
    ------
    ConfigError
        As :func:`load_config`.
    SimulationDiverged
        If the run diverges (it did then, too).
    """
    from .simulate import RunResult, simulate_record

    cfg = load_config(run_dir)
    ts, metrics = simulate_record(cfg)
    return RunResult(cfg, ts, metrics, Path(run_dir))


def regenerate_timeseries(run_dir: str | os.PathLike) -> pd.DataFrame:
    """The time series of :func:`regenerate`."""
    return regenerate(run_dir).timeseries


@dataclass(frozen=True)
class RerunResult:
    """What :func:`rerun` wrote and whether the run reproduced its recorded metrics."""

    path: Path  # the time-series file written
    timeseries: str  # its format
    metrics_identical: bool  # the metrics of the new simulation equal metrics.json, value for value


def rerun(run_dir: str | os.PathLike, timeseries: str | None = None) -> RerunResult:
    """Simulate a run directory's run again and write its time series into the directory.

    ``timeseries`` is the format (default: the one the directory already has, else ``csv``).  The run is
    deterministic, so the file is byte for byte the one ``dualmotor run``/``sweep`` wrote (or would have
    written) in that format; the other files are left as they are.  The new metrics are compared with
    ``metrics.json`` (``metrics_identical``): a difference means the code changed since the run.

    Raises
    ------
    ConfigError
        A missing or invalid ``config.yaml``, or an unknown format.
    SimulationDiverged
        The run diverges.
    """
    d = Path(run_dir)
    if not (d / CONFIG_FILE).is_file():
        raise ConfigError(f"no {CONFIG_FILE} (expected a result directory of `dualmotor run` or `sweep`)", source=d)
    if timeseries is None:
        existing = timeseries_path(d)
        timeseries = "parquet" if existing is not None and existing.suffix == ".parquet" else "csv"
    check_timeseries_format(timeseries)
    if timeseries == "none":
        raise ConfigError("rerun writes a time series: csv or parquet", key="--timeseries")
    from ..util.fileio import atomic_write_bytes

    result = regenerate(d)
    target = d / TIMESERIES_FILES[timeseries]
    atomic_write_bytes(target, timeseries_bytes(result.record, timeseries))
    try:
        recorded: Any = read_metrics(d)
    except (OSError, ValueError):
        recorded = None
    same = recorded == json.loads(metrics_text(result.metrics))
    return RerunResult(target, timeseries, same)
