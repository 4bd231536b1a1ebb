"""Running a sweep: plan runs as the executor asks for them, execute each in a worker, write what comes back.

The parent plans a run only when a worker needs one (a 10,000-run sweep starts at once and holds only what is in
flight), writes every finished run's directory (or lets a worker that shares its file system write it), appends
its record to the results log and rewrites ``summary.csv`` from the log every few seconds
(:mod:`.results`).  Every run is identified by the hash of its resolved configuration
(:func:`runner.run_dir`), so ``--resume`` runs only what the log and the run directories do not hold.

Two entry points for code: :func:`run_specs` (runs built in code, e.g. an ensemble's members, with their own
summary columns, into a sweep directory) and :func:`simulate_configs` (resolved configurations in, metrics out, nothing
written: an optimizer's inner loop)::

    from dualmotor_cli import sweep
    cfgs = [sweep.Resolver().resolve("step", [f"rack.gap_motor1_um={g}"]) for g in (150.0, 200.0)]
    with sweep.make_executor("process", jobs=2) as ex:
        for outcome in sweep.simulate_configs(cfgs, executor=ex):
            print(outcome.status, outcome.metrics["iae_mm_s"])
"""

from __future__ import annotations

import json
import logging
import math
import os
import shutil
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path

from ... import run as runner
from ...config import ConfigError
from ...run import rundir
from ...run.resolver import Resolver
from ...run.results import (
    LOG_FILE,
    STATUS_DIVERGED,
    STATUS_FAILED,
    STATUS_OK,
    SUMMARY_FILE,
    SWEEP_COPY_FILE,
    ResultsLog,
    RunRecord,
    Summary,
    flatten_metrics,
    read_results_log,
    read_summary,
    record_row,
)
from ...util import interrupt
from ...util.fileio import atomic_write_text, json_safe
from .executors import (
    DEFAULT_EXECUTION,
    Execution,
    Executor,
    ExecutorError,
    SchedulerLost,
    SerialExecutor,
    error_line,
    make_executor,
)
from .plan import PlannedRun, Planner, varied_columns
from .spec import RunSpec, Sweep, default_out_dir, expand, sweep_copy_text

logger = logging.getLogger("dualmotor_cli.sweep")

ENSEMBLE_FILE = "ensemble.csv"  # an ensemble's members: member + one column per drawn (and derived) key
LOGS_DIR = "logs"  # a failed run's traceback: logs/<run>.log


# ---------------------------------------------------------------------------------------------------------
# One run, in a worker
# ---------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Task:
    """What a worker needs for one run: the resolved configuration and what to write."""

    index: int
    cfg: runner.RunConfig
    run_dir: str  # where the directory goes (quoted in config.yaml; written here only if ``write``)
    timeseries: str = "parquet"
    figure: bool = False
    write: bool = True  # the worker writes the directory (it shares the client's file system)
    files: bool = True  # build the directory's files at all (False: metrics only, nothing written)


@dataclass
class TaskOutcome:
    """What came back from a run: status, one-line error and full traceback, metrics, timing, files."""

    index: int
    status: str
    error: str = ""
    traceback: str = ""
    metrics: dict | None = None  # json_safe, nested as metrics.json
    elapsed_s: float = 0.0
    files: dict[str, bytes] | None = None  # the run directory's files, when the worker did not write them


def execute_task(task: Task) -> TaskOutcome:
    """Simulate one run and build (or write) its directory; never raises."""
    from ...sim import SimulationDiverged

    t0 = time.perf_counter()
    out = TaskOutcome(task.index, STATUS_OK)
    try:
        ts, metrics = runner.simulate_record(task.cfg)
        out.metrics = json_safe(metrics)
        if task.files:
            files = rundir.run_files(
                runner.RunResult(task.cfg, ts, metrics), task.run_dir, timeseries=task.timeseries, figure=task.figure
            )
            if task.write:
                rundir.write_files(task.run_dir, files, durable=False)
            else:
                out.files = files
    except SimulationDiverged as exc:
        out.status, out.error, out.metrics = STATUS_DIVERGED, error_line(exc, typed=False), None
        out.traceback = traceback.format_exc()
    except Exception as exc:  # noqa: BLE001 - any failure of one run is reported, the others go on
        out.status, out.metrics, out.files = STATUS_FAILED, None, None
        out.error = error_line(exc, typed=not isinstance(exc, ConfigError))
        out.traceback = traceback.format_exc()
    out.elapsed_s = time.perf_counter() - t0
    return out


def simulate_configs(
    cfgs: Iterable[runner.RunConfig], *, executor: Executor | str = "process", jobs: int | None = None
) -> list[TaskOutcome]:
    """Simulate resolved configurations on ``executor`` and return their outcomes in input order; nothing is
    written.  ``executor`` is an open :class:`Executor` (kept open by the caller over many calls) or a name."""
    tasks = [Task(i, cfg, "", files=False) for i, cfg in enumerate(cfgs)]
    results: list[TaskOutcome | None] = [None] * len(tasks)

    def done(task: Task, outcome: TaskOutcome) -> None:
        results[task.index] = outcome

    def fail(task: Task, message: str) -> None:
        results[task.index] = TaskOutcome(task.index, STATUS_FAILED, message)

    ex = make_executor(executor, jobs=jobs) if isinstance(executor, str) else executor
    owned = isinstance(executor, str)
    try:
        if owned and tasks:
            warm_up(t.cfg for t in tasks)
        ex.start()
        ex.run(execute_task, tasks, done, fail)
    finally:
        if owned:
            ex.close()
    return [r if r is not None else TaskOutcome(i, STATUS_FAILED, "not run") for i, r in enumerate(results)]


# ---------------------------------------------------------------------------------------------------------
# A sweep
# ---------------------------------------------------------------------------------------------------------


class SweepExistsError(Exception):
    """The output directory already holds a sweep and neither resume nor force was asked for."""


@dataclass
class SweepOutcome:
    """What a sweep did: counts, files, and how it ended (``rows`` reads the summary back)."""

    out_dir: Path
    summary_path: Path
    total: int  # planned runs (duplicates dropped)
    counts: dict[str, int] = field(default_factory=dict)  # status -> rows in the summary
    skipped: int = 0  # complete from an earlier session (--resume)
    executed: int = 0
    duplicates: list[RunSpec] = field(default_factory=list)
    interrupted: bool = False
    lost: str | None = None  # why the executor went away mid-sweep (SchedulerLost)
    executor: str = ""
    wall_s: float = 0.0

    def count(self, status: str) -> int:
        return self.counts.get(status, 0)

    @cached_property
    def rows(self) -> list[dict]:
        """The summary's rows (as written: strings)."""
        return read_summary(self.summary_path)

    @property
    def failed_rows(self) -> list[dict]:
        return [r for r in self.rows if r["status"] != STATUS_OK]


#: ``on_result(row, done, total)`` after each row that enters the summary (``total`` shrinks by duplicates).
ResultCallback = Callable[[dict, int, int], None]


def _clean_stale_temporaries(out_dir: Path) -> None:
    """Temporary run directories a killed session left behind (``fileio.atomic_dir`` names them ``.X.tmp-*``)."""
    for p in out_dir.glob(".*.tmp-*"):
        if p.is_dir():
            shutil.rmtree(p, ignore_errors=True)


def warm_up(cfgs: Iterable[runner.RunConfig]) -> None:
    """Load the compiled core, each strategy's step and each rack mechanism's substeps in this process (before
    forking the workers).

    If numba must compile (first use after an install), a status line says so on a terminal (an INFO record
    elsewhere) until the compiled code is cached: the sweep's progress display starts only after this.
    """
    from rich.console import Console

    from ...rack.dynamics import advance_for
    from ...rack.params import rack_numeric
    from ...sim import run_prepared
    from ...strategies import REGISTRY
    from ...util.log import core_compile_status

    first: dict[tuple[str, object], runner.RunConfig] = {}
    for cfg in cfgs:
        first.setdefault((cfg.strategy.name, advance_for(rack_numeric(cfg.rack))), cfg)
    compiled = [REGISTRY[name].step for name, _ in first if name in REGISTRY]
    compiled += list(dict.fromkeys(advance for _, advance in first))
    with core_compile_status(Console(stderr=True), compiled):
        for cfg in first.values():
            tiny = replace(cfg, simulation=replace(cfg.simulation, duration_s=0.003))
            try:
                run_prepared(runner.prepare_run(tiny))
            except Exception:  # noqa: BLE001, S110 - the real run reports any problem
                pass


def _first_of_each_strategy(specs: Sequence[RunSpec], planner: Planner) -> Iterator[runner.RunConfig]:
    seen = set()
    for spec in specs:
        key = (spec.experiment, spec.strategy)
        if key in seen:
            continue
        seen.add(key)
        try:
            yield planner.resolve(spec)[1]
        except (ConfigError, ValueError, TypeError, OSError):
            continue


def run_sweep(
    sweep: Sweep,
    out_dir: str | os.PathLike | None = None,
    *,
    extra_sets: Sequence[str] = (),
    **kwargs,
) -> SweepOutcome:
    """Run every run of ``sweep`` that is not complete yet (:func:`run_specs` on :func:`expand`'s runs).

    ``out_dir`` defaults to ``results/sweeps/<name>``; ``extra_sets`` (``--set``) apply to every run; the
    other keyword arguments are :func:`run_specs`'s.  The sweep file is copied to ``sweep.yaml``; with an
    ensemble, ``sweep.yaml`` is the file's mapping with the ensemble expanded (parameters listed, the seed it
    ran with) and ``ensemble.csv`` the members' values.
    """
    from .. import ensemble as ensmod

    out = Path(out_dir) if out_dir is not None else default_out_dir(sweep)
    copy = sweep_copy_text(sweep)
    if copy is None:
        return run_specs(expand(sweep, extra_sets), out, sweep_file=sweep.path, **kwargs)
    files = {SWEEP_COPY_FILE: copy, ENSEMBLE_FILE: ensmod.table_csv(sweep.draws, sweep.ensemble.keys)}
    return run_specs(expand(sweep, extra_sets), out, files=files, **kwargs)


def run_specs(
    specs: Sequence[RunSpec],
    out_dir: str | os.PathLike,
    *,
    execution: Execution = DEFAULT_EXECUTION,
    force: bool = False,
    figures: bool = False,
    exp_dir=None,
    sweep_file: Path | None = None,
    files: dict[str, str] | None = None,
    on_start: Callable[[int], None] | None = None,
    on_result: ResultCallback | None = None,
    summary_interval_s: float = 5.0,
) -> SweepOutcome:
    """Run ``specs`` into the sweep directory ``out_dir``: run directories, ``results.jsonl``, ``summary.csv``.

    Parameters
    ----------
    execution
        Where and how the runs execute (:class:`.executors.Execution`: executor, jobs, scheduler, the time series
        kept, resume).
    force
        Run everything again in a directory that already holds a sweep.
    figures
        Write each run's ``figure.png`` (off by default: it triples the cost of a run).
    sweep_file, files
        A file copied to ``sweep.yaml``; ``{name: text}`` written into ``out_dir`` (both before any run).
    on_start, on_result
        Progress: ``on_start(total)`` once the workers are up, ``on_result(row, done, total)`` per summary row.

    Raises
    ------
    ConfigError
        A bad ``timeseries``.
    ExecutorError
        A bad executor or a scheduler that cannot be reached; nothing has been written.
    SweepExistsError
        ``out_dir`` holds a sweep and neither ``execution.resume`` nor ``force`` is set.

    A KeyboardInterrupt stops planning new runs, lets the running ones finish (a second one terminates them),
    writes the summary of what finished and returns with ``interrupted`` set; a lost Dask scheduler returns
    with ``lost`` set.  Either way ``resume=True`` finishes the sweep.
    """
    t_start = time.perf_counter()
    executor, jobs, scheduler = execution.executor, execution.jobs, execution.scheduler
    timeseries, resume = execution.timeseries, execution.resume
    rundir.check_timeseries_format(timeseries)
    out = Path(out_dir)
    summary_path, log_path = out / SUMMARY_FILE, out / LOG_FILE
    if (summary_path.exists() or log_path.exists()) and not (resume or force):
        raise SweepExistsError(str(out))
    specs = list(specs)
    columns = varied_columns(specs)
    planner = Planner(out, exp_dir=exp_dir, columns=columns, resolver=Resolver(exp_dir))

    owned = isinstance(executor, str)
    if owned:
        n = jobs or os.cpu_count() or 1
        ex = make_executor(executor, jobs=max(1, min(n, len(specs))), scheduler=scheduler)
    else:
        ex = executor
    if owned and ex.shares_filesystem:
        warm_up(_first_of_each_strategy(specs, planner))  # before forking: the workers inherit the compiled core
    ex.start()  # ExecutorError: nothing written yet
    try:
        sweep = _SweepRun(specs, out, planner, ex, timeseries=timeseries, resume=resume, figures=figures,
                          on_result=on_result, summary_interval_s=summary_interval_s)  # fmt: skip
        sweep.prepare(sweep_file, files or {})
        return sweep.execute(on_start, t_start)
    finally:
        if owned:
            ex.close()


class _SweepRun:
    """One sweep's state while it runs: its results log and summary, its outcome, the runs in flight and those a
    resumed sweep finished before.  :meth:`execute` feeds the planned runs to the executor and books each result
    (:meth:`add`: one :class:`RunRecord` in the log and the summary)."""

    def __init__(self, specs, out: Path, planner: Planner, ex: Executor, *, timeseries: str, resume: bool,
                 figures: bool, on_result: ResultCallback | None, summary_interval_s: float) -> None:  # fmt: skip
        self.specs, self.out, self.planner, self.ex = specs, out, planner, ex
        self.timeseries, self.resume, self.figures = timeseries, resume, figures
        self.on_result, self.summary_interval_s = on_result, summary_interval_s
        self.summary_path, self.log_path = out / SUMMARY_FILE, out / LOG_FILE
        self.previous: dict[str, int] = {}  # run name -> offset of its last record, if that one is ok
        self.old_summary: dict[str, dict] | None = None  # a sweep written before the results log: elapsed_s
        self.runs: dict[int, PlannedRun] = {}  # in flight only
        self.done_count = 0

    def prepare(self, sweep_file: Path | None, files: dict[str, str]) -> None:
        """The directory, the sweep's own files, and (resuming) which runs the log holds as complete."""
        out = self.out
        out.mkdir(parents=True, exist_ok=True)
        _clean_stale_temporaries(out)
        if sweep_file is not None and Path(sweep_file).is_file():
            atomic_write_text(out / SWEEP_COPY_FILE, Path(sweep_file).read_text(encoding="utf-8"))
        for name, text in files.items():
            atomic_write_text(out / name, text)
        if self.resume:  # offsets only, not records: memory stays flat; a record is read again when planned
            for offset, rec in read_results_log(self.log_path):
                if rec.get("run"):
                    if rec["status"] == STATUS_OK:
                        self.previous[rec["run"]] = offset
                    else:
                        self.previous.pop(rec["run"], None)
        self.log = ResultsLog(self.log_path, truncate=not self.resume)
        self.summary = Summary(self.summary_path, self.log_path, self.planner.columns)
        self.outcome = SweepOutcome(out, self.summary_path, len(self.specs), duplicates=self.planner.duplicates,
                                    executor=self.ex.describe())  # fmt: skip
        self.next_summary = time.monotonic() + self.summary_interval_s

    def add(self, run: PlannedRun, record: RunRecord, offset: int | None = None) -> None:
        """Book a run's record: appended to the log (unless it is there at ``offset``), into the summary."""
        line = record.to_json()
        if offset is None:
            offset = self.log.append(line)
        self.summary.add(run.index, offset, line)
        self.outcome.counts[record.status] = self.outcome.counts.get(record.status, 0) + 1
        self.done_count += 1
        now = time.monotonic()
        if now >= self.next_summary:
            self.summary.write()  # at most ~5 % of the parent's time however long the summary grows
            self.next_summary = now + max(self.summary_interval_s, 20 * self.summary.last_write_s)
        if self.on_result is not None:
            self.on_result(record_row(line), self.done_count, self.outcome.total - len(self.planner.duplicates))

    @staticmethod
    def record(run: PlannedRun, status: str, **fields) -> RunRecord:
        """A record of ``run`` (its index, directory name, identifying and varied columns)."""
        name = run.run_dir.name if run.run_dir else None
        return RunRecord(run.index, name, run.ids, run.columns, status, **fields)

    def failure_log(self, run: PlannedRun, text: str) -> str:
        """Write a failed run's traceback to ``logs/<run>.log``; its path relative to the sweep directory."""
        name = run.run_dir.name if run.run_dir is not None else f"run-{run.index}"
        rel = f"{LOGS_DIR}/{name}.log"
        what = f"{run.spec.experiment} {run.spec.strategy} {' '.join(run.spec.overrides)}".strip()
        atomic_write_text(
            self.out / rel, f"# {what} (repetition {run.spec.repetition})\n# sets: {' '.join(run.spec.sets)}\n{text}"
        )
        return rel

    def reuse(self, run: PlannedRun) -> bool:
        """Book a run that is complete on disk (resuming) instead of running it; False if it is not."""
        if not (run.run_dir / rundir.METRICS_FILE).is_file():
            return False
        name = run.run_dir.name
        if name in self.previous:
            offset = self.previous[name]
            with open(self.log_path, "rb") as f:
                f.seek(offset)
                old = RunRecord.from_json(json.loads(f.readline()))
            new = replace(old, **{k: v for k, v in vars(self.record(run, old.status)).items() if k in _IDENTITY})
            self.add(run, new, offset if new == replace(old, index=run.index) else None)
            return True
        try:  # complete on disk but not in the log (killed between the two, or an older sweep)
            metrics = rundir.read_metrics(run.run_dir)
        except (OSError, ValueError):
            return False
        if self.old_summary is None:
            self.old_summary = {r.get("run_dir"): r for r in read_summary(self.summary_path)}
        try:
            elapsed = float((self.old_summary.get(name) or {}).get("elapsed_s") or "nan")
        except ValueError:
            elapsed = math.nan
        self.add(run, self.record(run, STATUS_OK, elapsed_s=None if math.isnan(elapsed) else elapsed,
                                  metrics=flatten_metrics(metrics)))  # fmt: skip
        return True

    def tasks(self) -> Iterator[Task]:
        """The runs to execute, planned lazily; duplicates, unresolvable and (resuming) complete runs are booked.

        A Ctrl-C that was swallowed where it landed (:mod:`...util.interrupt`) stops the planning here.
        """
        for spec in self.specs:
            interrupt.check()
            run = self.planner.plan(spec)
            if run is None:
                continue  # a duplicate
            if run.error is not None:
                log = self.failure_log(run, f"{run.error}\n")
                self.add(run, self.record(run, STATUS_FAILED, error=run.error, log=log))
                continue
            if self.resume and self.reuse(run):
                self.outcome.skipped += 1
                continue
            self.runs[run.index] = run
            yield Task(run.index, run.cfg, str(run.run_dir), self.timeseries, self.figures,
                       write=self.ex.shares_filesystem)  # fmt: skip

    def done(self, task: Task, res: TaskOutcome) -> None:
        """Book a finished task: its files (when the worker did not write them) or its failure log."""
        run = self.runs.pop(task.index)
        rec = self.record(run, res.status, error=res.error, elapsed_s=round(res.elapsed_s, 4),
                          metrics=flatten_metrics(res.metrics or {}))  # fmt: skip
        if res.status == STATUS_OK:
            if res.files is not None:
                rundir.write_files(run.run_dir, res.files, durable=False)
            stale = self.out / LOGS_DIR / f"{run.run_dir.name}.log"
            if stale.exists():
                stale.unlink()
        else:
            rec.log = self.failure_log(run, res.traceback or f"{res.error}\n")
            logger.info("%s: %s (traceback: %s)", res.status, res.error, rec.log)
        self.outcome.executed += 1
        self.add(run, rec)

    def fail(self, task: Task, message: str) -> None:
        """A task the executor lost: booked as failed."""
        self.done(task, TaskOutcome(task.index, STATUS_FAILED, message, traceback=f"{message}\n"))

    def execute(self, on_start: Callable[[int], None] | None, t_start: float) -> SweepOutcome:
        """Run every task; an interrupt or a lost scheduler ends it early, the summary written either way."""
        if on_start is not None:
            on_start(len(self.specs))
        try:
            self.ex.run(execute_task, self.tasks(), self.done, self.fail)
        except KeyboardInterrupt:
            self.outcome.interrupted = True
        except SchedulerLost as exc:
            self.outcome.lost = str(exc)
        finally:
            self.log.close()
            self.summary.write()
        self.outcome.total = len(self.specs) - len(self.planner.duplicates)
        self.outcome.wall_s = time.perf_counter() - t_start
        return self.outcome


#: The fields of a record that say which run it is (replaced when a resumed sweep reuses an earlier record).
_IDENTITY = ("index", "run", "ids", "columns")


__all__ = [
    "ENSEMBLE_FILE",
    "LOGS_DIR",
    "SWEEP_COPY_FILE",
    "ExecutorError",
    "TaskOutcome",
    "SerialExecutor",
    "SweepExistsError",
    "SweepOutcome",
    "Task",
    "simulate_configs",
    "execute_task",
    "run_specs",
    "run_sweep",
]
