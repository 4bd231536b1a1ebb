"""Sweeps: many runs (experiments x strategy combinations x variants x parameter grids x repetitions) in parallel.

A sweep file (YAML, format in ``docs/sweeps.md``) is loaded and validated by :func:`load_sweep`, expanded into
:class:`RunSpec`\\ s by :func:`expand` (each one experiment plus a list of ``--set`` overrides) and executed by
:func:`run_sweep`::

    from dualmotor_cli import sweep
    spec = sweep.load_sweep("experiments/sweeps/example.yaml")
    outcome = sweep.run_sweep(spec, "results/sweeps/example", jobs=2)
    outcome.summary_path  # summary.csv: one row per run, identifying columns + every metric

Every run is identified by the hash of its resolved configuration (:func:`runner.run_dir`): its results go to
``<out>/<experiment>-<hash>/`` exactly as ``dualmotor run`` writes them, so a sweep resumed after a kill runs
only the runs whose directory is missing (a directory is complete or absent, :func:`fileio.atomic_dir`).
``summary.csv`` is rewritten atomically whenever a run finishes, so at any moment it is a valid summary of what
has finished.  A run that fails (bad configuration, diverging simulation, any exception) becomes a row with its
status and error; the others go on.
"""

from __future__ import annotations

import concurrent.futures as cf
import csv
import io
import itertools
import json
import math
import multiprocessing
import os
import shutil
import signal
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from . import runner
from .config import ConfigError, load_yaml, parse_set
from .fileio import atomic_write_text, json_safe
from .sim import SimulationDiverged, run_prepared

__all__ = [
    "ID_COLUMNS",
    "RUN_COLUMNS",
    "Block",
    "PlannedRun",
    "RunSpec",
    "Sweep",
    "SweepOutcome",
    "default_out_dir",
    "expand",
    "flatten_metrics",
    "load_sweep",
    "plan",
    "run_sweep",
    "summary_columns",
]

#: Identifying columns of ``summary.csv`` (see :func:`identity_columns`).
ID_COLUMNS = ("experiment", "strategy", "lambda", "sign", "initial_sign", "repetition", "overrides")
#: Columns about the execution of a run; every metric of ``metrics.json`` follows them.
RUN_COLUMNS = ("status", "error", "run_dir", "elapsed_s")

STATUS_OK = "ok"
STATUS_FAILED = "failed"
STATUS_DIVERGED = "diverged"

SUMMARY_FILE = "summary.csv"
SWEEP_COPY_FILE = "sweep.yaml"
SWEEP_INFO_FILE = "sweep.json"

#: Placeholder in a variant's ``--set`` overrides for the name of the run's active strategy.
STRATEGY_PLACEHOLDER = "{strategy}"
DEFAULT_REPETITION_KEY = "scenario.seed"

_TOP_KEYS = ("name", "description", "experiments", "strategies", "variants", "grid", "sets", "repetitions")
_TOP_KEYS += ("repetition_key",)
_BLOCK_KEYS = ("experiment", "strategies", "variants", "grid", "sets", "repetitions")


# ---------------------------------------------------------------------------------------------------------
# The sweep file
# ---------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Block:
    """One entry of ``experiments``: an experiment with the strategies, variants, grid and repetitions to run.

    ``variants`` is ``((dimension, ((label, sets), ...)), ...)``, ``grid`` is ``((key, (value text, ...)), ...)``.
    """

    experiment: str
    strategies: tuple[str, ...]
    variants: tuple[tuple[str, tuple[tuple[str, tuple[str, ...]], ...]], ...] = ()
    grid: tuple[tuple[str, tuple[str, ...]], ...] = ()
    sets: tuple[str, ...] = ()
    repetitions: int = 1


@dataclass(frozen=True)
class Sweep:
    """A validated sweep file."""

    name: str
    blocks: tuple[Block, ...]
    strategies: Mapping[str, tuple[str, ...]]
    description: str = ""
    repetition_key: str = DEFAULT_REPETITION_KEY
    sets: tuple[str, ...] = ()  # common to every run, before the blocks' own
    path: Path | None = None


@dataclass(frozen=True)
class RunSpec:
    """One run before resolution: an experiment and its ``--set`` overrides, with what identifies it."""

    experiment: str
    strategy: str  # the label of the strategy combination in the sweep file
    sets: tuple[str, ...]  # in order: common, block, strategy, variants, grid, repetition
    variants: tuple[tuple[str, str], ...] = ()  # (dimension, label)
    overrides: tuple[str, ...] = ()  # the variant and grid overrides that tell this run from its siblings
    repetition: int = 0


def _err(path: Path | str | None, key: str | None, message: str) -> ConfigError:
    return ConfigError(message, key=key, source=None if path is None else str(path))


def _describe(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, Mapping):
        return "a mapping"
    if isinstance(value, list):
        return f"a list {value!r}"[:70]
    return f"{type(value).__name__} {value!r}"[:70]


def _check_keys(data: Mapping, valid: Sequence[str], prefix: str, path) -> None:
    import difflib

    for k in data:
        if k not in valid:
            close = difflib.get_close_matches(str(k), valid, n=2, cutoff=0.6)
            hint = (
                f" (did you mean {' or '.join(map(repr, close))}?)" if close else f" (valid keys: {', '.join(valid)})"
            )
            raise _err(path, f"{prefix}{k}", f"unknown key {k!r}{hint}")


def _as_str(value: Any, key: str, path) -> str:
    if not isinstance(value, str):
        raise _err(path, key, f"expected str, got {_describe(value)}")
    return value


def _as_label(value: Any, key: str, path) -> str:
    """A label: a string, or a number/bool written as YAML (``256.9``, ``true``)."""
    if isinstance(value, str) and value:
        return value
    if isinstance(value, (bool, int, float)):
        return _render_value(value)
    raise _err(path, key, f"expected a label (str or number), got {_describe(value)}")


def _as_sets(value: Any, key: str, path) -> tuple[str, ...]:
    """A list of ``key.path=value`` overrides (null: none), each checked by :func:`config.parse_set`."""
    if value is None:
        return ()
    if not isinstance(value, list):
        raise _err(path, key, f"expected a list of key.path=value overrides, got {_describe(value)}")
    out = []
    for i, item in enumerate(value):
        item_key = f"{key}[{i}]"
        text = _as_str(item, item_key, path)
        try:
            parse_set(text)
        except ConfigError as exc:
            raise _err(path, item_key, exc.message) from None
        out.append(text.strip())
    return tuple(out)


def _as_repetitions(value: Any, key: str, path) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise _err(path, key, f"expected an int >= 1, got {_describe(value)}")
    return value


def _render_value(value: Any) -> str:
    """A grid value as the text after ``=`` of a ``--set`` (YAML flow; floats exactly, by ``repr``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "null"
    if isinstance(value, float):
        text = repr(value)
        return text if math.isfinite(value) else {"nan": ".nan", "inf": ".inf", "-inf": "-.inf"}[text]
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        parsed = parse_set(f"x={value}")[1]
        return value if parsed == value else json.dumps(value)
    return json.dumps(value, separators=(", ", ": "))


def _parse_grid(value: Any, key: str, path) -> tuple[tuple[str, tuple[str, ...]], ...]:
    if value is None:
        return ()
    if not isinstance(value, Mapping):
        raise _err(path, key, f"expected a mapping key.path -> list of values, got {_describe(value)}")
    out = []
    for gkey, values in value.items():
        item_key = f"{key}.{gkey}"
        if not isinstance(gkey, str):
            raise _err(path, key, f"grid keys are dotted configuration keys (str), got {_describe(gkey)}")
        try:
            parse_set(f"{gkey}=0")
        except ConfigError as exc:
            raise _err(path, item_key, exc.message) from None
        if not isinstance(values, list) or not values:
            raise _err(path, item_key, f"expected a non-empty list of values, got {_describe(values)}")
        try:
            rendered = tuple(_render_value(v) for v in values)
        except (TypeError, ValueError) as exc:
            raise _err(path, item_key, f"cannot write a value as YAML: {exc}") from None
        out.append((gkey.strip(), rendered))
    return tuple(out)


def _parse_variants(value: Any, key: str, path) -> tuple[tuple[str, tuple[tuple[str, tuple[str, ...]], ...]], ...]:
    if value is None:
        return ()
    if not isinstance(value, Mapping):
        raise _err(path, key, f"expected a mapping dimension -> values, got {_describe(value)}")
    out = []
    for dim, values in value.items():
        dim_key = f"{key}.{dim}"
        if not isinstance(dim, str) or not dim:
            raise _err(path, key, f"variant dimensions are names (str), got {_describe(dim)}")
        if isinstance(values, Mapping):
            if not values:
                raise _err(path, dim_key, "expected at least one label")
            items = [
                (_as_label(label, dim_key, path), _as_sets(sets, f"{dim_key}.{label}", path))
                for label, sets in values.items()
            ]
        else:
            raise _err(
                path,
                dim_key,
                f"expected a mapping label -> list of key.path=value overrides, got {_describe(values)} (for one "
                "key's values use grid)",
            )
        labels = [lab for lab, _ in items]
        if len(set(labels)) != len(labels):
            raise _err(path, dim_key, f"duplicate label in {labels}")
        out.append((dim, tuple(items)))
    return tuple(out)


def _parse_strategies(value: Any, key: str, path) -> dict[str, tuple[str, ...]]:
    if value is None:
        return {"default": ()}
    if not isinstance(value, Mapping) or not value:
        raise _err(path, key, f"expected a mapping name -> list of key.path=value overrides, got {_describe(value)}")
    out = {}
    for name, sets in value.items():
        out[_as_label(name, key, path)] = _as_sets(sets, f"{key}.{name}", path)
    return out


def _strategy_refs(value: Any, key: str, path, table: Mapping[str, tuple[str, ...]]) -> tuple[str, ...]:
    if not isinstance(value, list) or not value:
        raise _err(path, key, f"expected a non-empty list of strategy names, got {_describe(value)}")
    names = []
    for i, item in enumerate(value):
        name = _as_label(item, f"{key}[{i}]", path)
        if name not in table:
            raise _err(path, f"{key}[{i}]", f"unknown strategy combination {name!r}; the sweep has {', '.join(table)}")
        names.append(name)
    return tuple(names)


def parse_sweep(
    data: Mapping, *, path: str | os.PathLike | None = None, name: str | None = None, exp_dir=None
) -> Sweep:
    """Validate the mapping of a sweep file (see ``docs/sweeps.md``); errors name the key and ``path``.

    Raises
    ------
    ConfigError
        An unknown key, a wrong type, an unknown experiment or strategy combination, a malformed override.
    """
    if not isinstance(data, Mapping):
        raise _err(path, None, f"a sweep file is a mapping, got {_describe(data)}")
    _check_keys(data, _TOP_KEYS, "", path)
    sweep_name = _as_label(data["name"], "name", path) if data.get("name") is not None else name
    if not sweep_name:
        raise _err(path, "name", "missing required key (the sweep's name)")
    if "/" in sweep_name or sweep_name in (".", ".."):
        raise _err(path, "name", f"must be usable as a directory name, got {sweep_name!r}")
    description = _as_str(data.get("description") or "", "description", path)
    strategies = _parse_strategies(data.get("strategies"), "strategies", path)
    common_sets = _as_sets(data.get("sets"), "sets", path)
    variants = _parse_variants(data.get("variants"), "variants", path)
    grid = _parse_grid(data.get("grid"), "grid", path)
    repetitions = _as_repetitions(data.get("repetitions", 1), "repetitions", path)
    repetition_key = _as_str(data.get("repetition_key", DEFAULT_REPETITION_KEY), "repetition_key", path)
    try:
        parse_set(f"{repetition_key}=0")
    except ConfigError as exc:
        raise _err(path, "repetition_key", exc.message) from None

    if "experiments" not in data:
        raise _err(path, "experiments", "missing required key (a list of experiments or a mapping)")
    raw = data["experiments"]
    entries: list[tuple[str, Any]] = []  # (key for messages, entry)
    if isinstance(raw, list) and raw:
        entries = [(f"experiments[{i}]", e) for i, e in enumerate(raw)]
    elif isinstance(raw, Mapping) and raw:
        entries = [(f"experiments.{k}", {**(v or {}), "experiment": k} if isinstance(v, Mapping) or v is None else v)
                   for k, v in raw.items()]  # fmt: skip
    else:
        raise _err(path, "experiments", f"expected a non-empty list or mapping of experiments, got {_describe(raw)}")

    try:
        known = runner.experiment_names(exp_dir)
    except ConfigError as exc:
        raise _err(path, "experiments", exc.message) from None
    blocks = []
    for key, entry in entries:
        if isinstance(entry, str):
            entry = {"experiment": entry}
        if not isinstance(entry, Mapping):
            raise _err(path, key, f"expected an experiment name or a mapping, got {_describe(entry)}")
        _check_keys(entry, _BLOCK_KEYS, f"{key}.", path)
        if "experiment" not in entry:
            raise _err(path, f"{key}.experiment", "missing required key (the experiment's name)")
        exp = _as_str(entry["experiment"], f"{key}.experiment", path)
        if exp not in known:
            raise _err(path, key, f"unknown experiment {exp!r}; known: {', '.join(known)}")
        blocks.append(
            Block(
                experiment=exp,
                strategies=(
                    _strategy_refs(entry["strategies"], f"{key}.strategies", path, strategies)
                    if "strategies" in entry
                    else tuple(strategies)
                ),
                variants=_parse_variants(entry["variants"], f"{key}.variants", path)
                if "variants" in entry
                else variants,
                grid=_parse_grid(entry["grid"], f"{key}.grid", path) if "grid" in entry else grid,
                sets=_as_sets(entry.get("sets"), f"{key}.sets", path),
                repetitions=(
                    _as_repetitions(entry["repetitions"], f"{key}.repetitions", path)
                    if "repetitions" in entry
                    else repetitions
                ),
            )
        )
    return Sweep(
        name=sweep_name,
        blocks=tuple(blocks),
        strategies=strategies,
        description=description,
        repetition_key=repetition_key,
        sets=common_sets,
        path=None if path is None else Path(path),
    )


def load_sweep(path: str | os.PathLike, *, exp_dir=None) -> Sweep:
    """Read and validate a sweep file; its name defaults to the file's stem."""
    return parse_sweep(load_yaml(path), path=path, name=Path(path).stem, exp_dir=exp_dir)


def expand(sweep: Sweep, extra_sets: Sequence[str] = ()) -> list[RunSpec]:
    """Every run of the sweep, in file order: block x strategy x variants x grid x repetition.

    ``extra_sets`` (the command line's ``--set``) come last in every run, so they win.
    """
    runs = []
    for b in sweep.blocks:
        variant_axes = [[(dim, label, sets) for label, sets in items] for dim, items in b.variants]
        grid_axes = [[f"{key}={value}" for value in values] for key, values in b.grid]
        for strat, vcombo, gsets, rep in itertools.product(
            b.strategies, itertools.product(*variant_axes), itertools.product(*grid_axes), range(b.repetitions)
        ):
            vsets = [s for _, _, sets in vcombo for s in sets]
            rsets = [f"{sweep.repetition_key}={rep}"] if b.repetitions > 1 else []
            sets = (*sweep.sets, *b.sets, *sweep.strategies[strat], *vsets, *gsets, *rsets, *extra_sets)
            runs.append(
                RunSpec(
                    experiment=b.experiment,
                    strategy=strat,
                    sets=sets,
                    variants=tuple((dim, label) for dim, label, _ in vcombo),
                    overrides=(*(f"{dim}={label}" for dim, label, _ in vcombo if dim not in ID_COLUMNS), *gsets),
                    repetition=rep,
                )
            )
    return runs


def default_out_dir(sweep: Sweep, root: str | os.PathLike = "results/sweeps") -> Path:
    """``results/sweeps/<sweep name>``."""
    return Path(root) / sweep.name


# ---------------------------------------------------------------------------------------------------------
# Planning: resolve every run, identify it by its configuration's hash
# ---------------------------------------------------------------------------------------------------------


@dataclass
class PlannedRun:
    """A run resolved (or not: ``error``) and placed: its identifying columns and its result directory."""

    index: int
    spec: RunSpec
    ids: dict
    cfg: runner.RunConfig | None = None
    run_dir: Path | None = None
    error: str | None = None


def identity_columns(spec: RunSpec, cfg: runner.RunConfig | None) -> dict:
    """The identifying columns of a run.

    ``lambda``/``sign`` are the thesis strategy's ``switching``/``sign`` (``lambda`` is ``none`` for strategy
    ``none``, empty for the other strategies).  ``initial_sign`` (sign(τ_m2(0)) relative to the disturbance,
    thesis section 6.2) is the case the configuration sets: ``scenario.force_sign_relative_to_motor2`` if
    same/opposite, else the active strategy's ``initial_sign`` if same/opposite, else empty.  A variant named
    like one of these columns gives the column its label instead.  ``overrides`` are the variant and grid
    overrides (space-separated ``key=value``, variants as ``dimension=label``) that tell the run from its
    siblings.
    """
    lam = sign = init = ""
    if cfg is not None:
        params = cfg.strategy.params
        if cfg.strategy.name == "thesis":
            lam, sign = params.switching, params.sign
        elif cfg.strategy.name == "none":
            lam = "none"
        for case in (getattr(cfg.scenario, "force_sign_relative_to_motor2", ""), getattr(params, "initial_sign", "")):
            if case in ("same", "opposite"):
                init = case
                break
    labels = dict(spec.variants)  # a variant named like a column labels it
    lam, sign, init = labels.get("lambda", lam), labels.get("sign", sign), labels.get("initial_sign", init)
    return {
        "experiment": spec.experiment,
        "strategy": spec.strategy,
        "lambda": lam,
        "sign": sign,
        "initial_sign": init,
        "repetition": spec.repetition,
        "overrides": " ".join(spec.overrides),
    }


def plan(
    specs: Sequence[RunSpec], out_dir: str | os.PathLike, *, exp_dir=None
) -> tuple[list[PlannedRun], list[RunSpec]]:
    """Resolve every run; returns the planned runs and the specs dropped as duplicates of an earlier run.

    A run whose configuration does not resolve keeps its :class:`ConfigError` as ``error`` (it becomes a
    failed row).  ``{strategy}`` in a run's overrides is replaced by its active strategy's name, found by
    resolving the run without the overrides that contain it.
    """
    planned: list[PlannedRun] = []
    duplicates: list[RunSpec] = []
    seen: set[str] = set()
    active: dict[tuple, str] = {}
    for spec in specs:
        cfg = error = None
        try:
            sets = list(spec.sets)
            if any(STRATEGY_PLACEHOLDER in s for s in sets):
                base = tuple(s for s in sets if STRATEGY_PLACEHOLDER not in s)
                key = (spec.experiment, base)
                if key not in active:
                    active[key] = runner.resolve(spec.experiment, sets=list(base), exp_dir=exp_dir).strategy.name
                sets = [s.replace(STRATEGY_PLACEHOLDER, active[key]) for s in sets]
                spec = replace(spec, sets=tuple(sets))
            cfg = runner.resolve(spec.experiment, sets=sets, exp_dir=exp_dir)
        except ConfigError as exc:
            error = str(exc)
        except (ValueError, TypeError, OSError) as exc:
            error = _one_line(f"{type(exc).__name__}: {exc}")
        run = PlannedRun(len(planned), spec, identity_columns(spec, cfg), cfg, error=error)
        if cfg is not None:
            run.run_dir = runner.run_dir(cfg, out_dir)
            if run.run_dir.name in seen:
                duplicates.append(spec)
                continue
            seen.add(run.run_dir.name)
        planned.append(run)
    return planned, duplicates


# ---------------------------------------------------------------------------------------------------------
# Execution
# ---------------------------------------------------------------------------------------------------------


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def execute_run(cfg: runner.RunConfig, out_dir: str, figure: bool) -> tuple[str, str, dict | None, float]:
    """Simulate one run and write its directory; never raises. Returns ``(status, error, metrics, elapsed_s)``."""
    t0 = time.perf_counter()
    try:
        ts, metrics = runner.simulate_run(cfg)
        runner.write_run(runner.RunResult(cfg, ts, metrics), out_dir, figure=figure)
    except SimulationDiverged as exc:
        return STATUS_DIVERGED, _one_line(exc), None, time.perf_counter() - t0
    except ConfigError as exc:
        return STATUS_FAILED, _one_line(exc), None, time.perf_counter() - t0
    except Exception as exc:  # noqa: BLE001 - any failure of one run is reported, the others go on
        return STATUS_FAILED, _one_line(f"{type(exc).__name__}: {exc}"), None, time.perf_counter() - t0
    return STATUS_OK, "", json_safe(metrics), time.perf_counter() - t0


def _worker_init() -> None:
    # Ctrl-C reaches the whole process group: the parent decides (it lets running runs finish).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _noop() -> int:
    return os.getpid()


def flatten_metrics(metrics: Mapping, prefix: str = "") -> dict:
    """Nested mappings flattened with ``.``; lists become JSON text."""
    out: dict[str, Any] = {}
    for k, v in metrics.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten_metrics(v, f"{key}."))
        elif isinstance(v, (list, tuple)):
            out[key] = json.dumps(json_safe(v))
        else:
            out[key] = v
    return out


def summary_columns(rows: Iterable[Mapping]) -> list[str]:
    """Identifying and run columns, then every metric column in the order first met."""
    cols = [*ID_COLUMNS, *RUN_COLUMNS]
    seen = set(cols)
    for row in rows:
        for k in row:
            if k not in seen:
                seen.add(k)
                cols.append(k)
    return cols


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ""
    return str(value)


def write_summary(rows: Sequence[Mapping], path: str | os.PathLike) -> Path:
    """Write ``summary.csv`` atomically: one row per run, floats at full precision, None as an empty cell."""
    buf = io.StringIO()
    cols = summary_columns(rows)
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(cols)
    for row in rows:
        writer.writerow([_cell(row.get(c)) for c in cols])
    atomic_write_text(path, buf.getvalue())
    return Path(path)


def read_summary(path: str | os.PathLike) -> list[dict]:
    """The rows of a ``summary.csv`` as dicts of strings ([] if there is none)."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            return list(csv.DictReader(f))
    except FileNotFoundError:
        return []


@dataclass
class SweepOutcome:
    """What a sweep did: its rows (one per planned run that finished), counts and files."""

    out_dir: Path
    summary_path: Path
    rows: list[dict]
    total: int
    skipped: int = 0  # complete from an earlier session (--resume)
    executed: int = 0
    duplicates: list[RunSpec] = field(default_factory=list)
    interrupted: bool = False
    wall_s: float = 0.0

    def count(self, status: str) -> int:
        return sum(1 for r in self.rows if r["status"] == status)

    @property
    def failed_rows(self) -> list[dict]:
        return [r for r in self.rows if r["status"] != STATUS_OK]


class SweepExistsError(Exception):
    """The output directory already holds a sweep and neither resume nor force was asked for."""


#: ``on_result(row, done, total)`` after each run (and for each run that did not resolve).
ResultCallback = Callable[[dict, int, int], None]


def _clean_stale_temporaries(out_dir: Path) -> None:
    """Temporary run directories a killed session left behind (``fileio.atomic_dir`` names them ``.X.tmp-*``)."""
    for p in out_dir.glob(".*.tmp-*"):
        if p.is_dir():
            shutil.rmtree(p, ignore_errors=True)


def _warm_up(planned: Sequence[PlannedRun]) -> None:
    """Load the compiled core and each strategy's step in this process (before forking the workers)."""
    from . import plotting  # noqa: F401 - write_run imports it; once here instead of in every worker

    done = set()
    for run in planned:
        if run.cfg is None or run.cfg.strategy.name in done:
            continue
        done.add(run.cfg.strategy.name)
        tiny = replace(run.cfg, simulation=replace(run.cfg.simulation, duration_s=0.003))
        try:
            run_prepared(runner.prepare_run(tiny))
        except Exception:  # noqa: BLE001, S110 - the real run reports any problem
            pass


def _mp_context():
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("fork") if "fork" in methods else None


def run_sweep(
    sweep: Sweep,
    out_dir: str | os.PathLike | None = None,
    *,
    jobs: int | None = None,
    resume: bool = False,
    force: bool = False,
    figures: bool = False,
    exp_dir=None,
    extra_sets: Sequence[str] = (),
    on_start: Callable[[int, int, int], None] | None = None,
    on_result: ResultCallback | None = None,
) -> SweepOutcome:
    """Run every run of ``sweep`` that is not complete yet on ``jobs`` processes; write ``summary.csv``.

    Parameters
    ----------
    out_dir
        Where the run directories and ``summary.csv`` go (default ``results/sweeps/<name>``).
    jobs
        Worker processes (default: all cores); 1 runs in this process.
    resume
        Skip runs whose directory is complete (``metrics.json``); failed runs are run again.
    force
        Run everything again in a directory that already holds a sweep.
    figures
        Write each run's ``figure.png`` (off by default: it triples the cost of a run).
    on_start, on_result
        Progress callbacks: ``on_start(total, skipped, unresolved)`` once the runs are planned, then
        ``on_result(row, done, total)`` for each run that did not resolve and after each run that finished.

    Raises
    ------
    SweepExistsError
        ``out_dir`` holds a ``summary.csv`` and neither ``resume`` nor ``force`` is set.

    A KeyboardInterrupt stops submitting new runs, lets the running ones finish (a second one terminates them),
    writes the summary of what finished and returns with ``interrupted`` set.
    """
    t_start = time.perf_counter()
    out = Path(out_dir) if out_dir is not None else default_out_dir(sweep)
    summary_path = out / SUMMARY_FILE
    if summary_path.exists() and not (resume or force):
        raise SweepExistsError(str(out))
    specs = expand(sweep, extra_sets)
    planned, duplicates = plan(specs, out, exp_dir=exp_dir)
    out.mkdir(parents=True, exist_ok=True)
    _clean_stale_temporaries(out)
    if sweep.path is not None and sweep.path.is_file():
        atomic_write_text(out / SWEEP_COPY_FILE, sweep.path.read_text(encoding="utf-8"))

    previous = {r.get("run_dir"): r for r in read_summary(summary_path)} if resume else {}
    results: dict[int, dict] = {}

    def row_for(run: PlannedRun, status: str, error: str, metrics: Mapping | None, elapsed: float | None) -> dict:
        rel = run.run_dir.name if run.run_dir is not None else ""
        return {
            **run.ids,
            "status": status,
            "error": error,
            "run_dir": rel if status == STATUS_OK else "",
            "elapsed_s": None if elapsed is None else round(elapsed, 4),
            **flatten_metrics(metrics or {}),
        }

    def flush() -> None:
        write_summary([results[i] for i in sorted(results)], summary_path)

    todo: list[PlannedRun] = []
    skipped = 0
    for run in planned:
        if run.error is not None:
            results[run.index] = row_for(run, STATUS_FAILED, run.error, None, None)
        elif resume and (run.run_dir / "metrics.json").is_file():
            try:
                metrics = json.loads((run.run_dir / "metrics.json").read_text(encoding="utf-8"))
            except (OSError, ValueError):
                todo.append(run)  # unreadable: run it again
                continue
            old = previous.get(run.run_dir.name) or {}
            try:
                elapsed = float(old.get("elapsed_s") or "nan")
            except ValueError:
                elapsed = math.nan
            results[run.index] = row_for(run, STATUS_OK, "", metrics, None if math.isnan(elapsed) else elapsed)
            skipped += 1
        else:
            todo.append(run)
    flush()
    total = len(planned)
    done = len(results)
    outcome = SweepOutcome(out, summary_path, [], total, skipped=skipped, duplicates=duplicates)

    def finish(run: PlannedRun, status, error, metrics, elapsed) -> None:
        nonlocal done
        results[run.index] = row_for(run, status, error, metrics, elapsed)
        done += 1
        outcome.executed += 1
        flush()
        if on_result is not None:
            on_result(results[run.index], done, total)

    jobs = max(1, jobs or os.cpu_count() or 1)
    jobs = min(jobs, max(1, len(todo)))
    pool = None
    try:
        if todo:
            _warm_up(todo)
        if todo and jobs > 1:
            pool = _new_pool(jobs)  # fork now, before the caller's progress display starts its thread
        if on_start is not None:
            on_start(total, skipped, done - skipped)
        for i in sorted(results):
            if results[i]["status"] != STATUS_OK and on_result is not None:
                on_result(results[i], done, total)
        if pool is None:
            for run in todo:
                finish(run, *execute_run(run.cfg, str(out), figures))
        else:
            _run_pool(pool, todo, out, jobs, figures, finish)
    except KeyboardInterrupt:
        outcome.interrupted = True
    finally:
        if pool is not None:
            pool.shutdown(wait=False, cancel_futures=True)
    flush()
    outcome.rows = [results[i] for i in sorted(results)]
    outcome.wall_s = time.perf_counter() - t_start
    return outcome


def _terminate(pool: cf.ProcessPoolExecutor) -> None:
    terminate = getattr(pool, "terminate_workers", None)  # Python >= 3.14
    if terminate is not None:
        terminate()
        return
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        try:
            proc.terminate()
        except Exception:  # noqa: BLE001, S110 - already gone
            pass


def _new_pool(jobs: int) -> cf.ProcessPoolExecutor:
    """A process pool whose ``jobs`` workers are already started (forked from this process on Linux)."""
    pool = cf.ProcessPoolExecutor(max_workers=jobs, mp_context=_mp_context(), initializer=_worker_init)
    for f in [pool.submit(_noop) for _ in range(jobs)]:
        f.result()
    return pool


def _run_pool(pool: cf.ProcessPoolExecutor, todo: list[PlannedRun], out: Path, jobs: int, figures: bool, finish):
    """Run ``todo`` on ``pool``, at most ``2 jobs`` submitted at a time (few to cancel on Ctrl-C).

    If the pool breaks (a worker died), a fresh pool runs the rest and the runs that were in flight once more.
    """
    pending = list(reversed(todo))
    in_flight: dict[cf.Future, PlannedRun] = {}
    tries: dict[int, int] = {}
    try:
        while pending or in_flight:
            while pending and len(in_flight) < 2 * jobs:
                run = pending.pop()
                try:
                    in_flight[pool.submit(execute_run, run.cfg, str(out), figures)] = run
                except cf.process.BrokenProcessPool:
                    pending.append(run)
                    pool.shutdown(wait=False, cancel_futures=True)
                    pool = _new_pool(jobs)
            finished, _ = cf.wait(in_flight, return_when=cf.FIRST_COMPLETED)
            died: list[PlannedRun] = []
            for fut in finished:
                run = in_flight.pop(fut)
                try:
                    finish(run, *fut.result())
                except cf.process.BrokenProcessPool:
                    died.append(run)
                except Exception as exc:  # noqa: BLE001 - e.g. a result that cannot be sent back
                    finish(run, STATUS_FAILED, _one_line(f"{type(exc).__name__}: {exc}"), None, None)
            if died:
                # A worker died (killed, out of memory): every run in flight is lost with the pool. Each gets one
                # more try in a fresh pool; a run that was in flight when a pool broke twice fails.
                died.extend(in_flight.values())
                in_flight.clear()
                for run in died:
                    tries[run.index] = tries.get(run.index, 0) + 1
                    if tries[run.index] >= 2:
                        finish(run, STATUS_FAILED, "worker process died (twice; killed or out of memory?)", None, None)
                    else:
                        pending.append(run)
                pool.shutdown(wait=False, cancel_futures=True)
                pool = _new_pool(jobs)
    except KeyboardInterrupt:
        # Stop submitting; let the running runs finish (their directories are written atomically anyway).
        for fut in in_flight:
            fut.cancel()
        try:
            for fut, run in in_flight.items():
                if not fut.cancelled():
                    try:
                        finish(run, *fut.result())
                    except (cf.CancelledError, cf.process.BrokenProcessPool):
                        pass
        except KeyboardInterrupt:
            _terminate(pool)
        raise
    finally:
        pool.shutdown(wait=False, cancel_futures=True)
