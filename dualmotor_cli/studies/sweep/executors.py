"""Executors: where a sweep's runs run.  One interface, three engines.

``serial``
    in this process (``--jobs 1``; a debugger sees the runs);
``process``
    a :class:`concurrent.futures.ProcessPoolExecutor` of ``jobs`` processes on this machine, forked after the
    parent has loaded the compiled core, so a worker starts in about 20 ms;
``dask``
    a Dask cluster (``pip install 'dualmotor[cluster]'``): a :class:`distributed.LocalCluster` of ``jobs``
    worker processes, or an existing scheduler (``scheduler="tcp://HOST:PORT"``) with workers on other machines.

:meth:`Executor.run` applies a function to items pulled lazily from an iterable, at most ``max_in_flight`` at a
time (what Ctrl-C has to cancel, and what memory holds), and calls ``on_done(item, result)`` in the caller's
thread as each one finishes.  A worker that dies (killed, out of memory) costs the items it was running a retry
on another worker: the process pool starts a fresh pool and runs them once more; Dask's scheduler reschedules
them itself (up to ``distributed.scheduler.allowed-failures`` times).  An item that fails that way for good gets
``on_fail(item, message)``.  The function must not raise (``engine.execute_task`` returns failures as results).

Library use (a calibration keeps one executor open over many batches)::

    from dualmotor_cli.studies.sweep import executors, engine
    with executors.make_executor("dask", jobs=4) as ex:
        outcomes = engine.simulate_configs(cfgs, executor=ex)
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
import multiprocessing
import os
import signal
import time
import uuid
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

__all__ = [
    "EXECUTORS",
    "DaskExecutor",
    "Executor",
    "ExecutorError",
    "ProcessExecutor",
    "SchedulerLost",
    "SerialExecutor",
    "make_executor",
]

logger = logging.getLogger(__name__)

#: The values of ``--executor``.
EXECUTORS = ("process", "dask")

#: How long to try to reach a Dask scheduler before giving up [s].
CONNECT_TIMEOUT_S = 10.0


def error_line(exc: BaseException, *, typed: bool = True) -> str:
    """A run's exception as the one line of its summary row: ``Type: message`` (the traceback goes to a log)."""
    text = f"{type(exc).__name__}: {exc}" if typed else str(exc)
    return " ".join(text.split())


class ExecutorError(Exception):
    """The executor cannot start: bad options, Dask missing, a scheduler that cannot be reached (bad input)."""


class SchedulerLost(ExecutorError):
    """The Dask scheduler went away while runs were in flight."""


OnDone = Callable[[Any, Any], None]
OnFail = Callable[[Any, str], None]


class Executor:
    """The interface (and the in-process implementation's base).

    Attributes
    ----------
    jobs : int
        Runs at a time.
    shares_filesystem : bool
        Workers see the client's file system, so they may write run directories themselves; otherwise they
        return the files' contents and the client writes them.
    """

    name = "serial"
    shares_filesystem = True

    def __init__(self, jobs: int = 1):
        self.jobs = max(1, int(jobs))

    @property
    def max_in_flight(self) -> int:
        return 2 * self.jobs

    def start(self) -> Executor:
        """Start the workers (idempotent); raises :class:`ExecutorError` if that is impossible."""
        return self

    def close(self) -> None:
        """Stop the workers this executor started."""

    def __enter__(self) -> Executor:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()

    def describe(self) -> str:
        return f"{self.name} ({self.jobs} job{'s' if self.jobs != 1 else ''})"

    def run(self, fn: Callable[[Any], Any], items: Iterable, on_done: OnDone, on_fail: OnFail) -> None:
        """``on_done(item, fn(item))`` for each item, as they finish (see the module docstring)."""
        for item in items:
            on_done(item, fn(item))


class SerialExecutor(Executor):
    """Every item in this process, one after the other."""


def _worker_init() -> None:
    # Ctrl-C reaches the whole process group: the parent decides (it lets running runs finish).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _noop() -> int:
    return os.getpid()


def _mp_context():
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("fork") if "fork" in methods else None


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


class ProcessExecutor(Executor):
    """A pool of ``jobs`` processes on this machine (forked on Linux, after :meth:`start`'s caller warmed up)."""

    name = "process"

    def __init__(self, jobs: int | None = None):
        super().__init__(jobs or os.cpu_count() or 1)
        self._pool: cf.ProcessPoolExecutor | None = None

    def _new_pool(self) -> cf.ProcessPoolExecutor:
        pool = cf.ProcessPoolExecutor(max_workers=self.jobs, mp_context=_mp_context(), initializer=_worker_init)
        for f in [pool.submit(_noop) for _ in range(self.jobs)]:
            f.result()  # fork every worker now, before the caller's progress display starts its thread
        return pool

    def start(self) -> ProcessExecutor:
        if self._pool is None:
            self._pool = self._new_pool()
        return self

    def close(self) -> None:
        """Stop the workers now: the CLI leaves by ``os._exit``, which would kill the pool's manager thread before it
        told the workers to stop, and an orphaned worker would hold the sweep's stdout open forever."""
        if self._pool is not None:
            pool, self._pool = self._pool, None
            procs = list((getattr(pool, "_processes", None) or {}).values())
            pool.shutdown(wait=False, cancel_futures=True)
            for proc in procs:
                try:
                    proc.terminate()
                except Exception:  # noqa: BLE001, S110 - already gone
                    pass
            for proc in procs:
                proc.join(timeout=5)

    def _replace_pool(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = self._new_pool()

    #: A chunk of items goes to a worker in one message, sized to take about this long [s]: a run of a few ms
    #: otherwise waits on the parent's round trip (and under load on its scheduling) more than it computes.
    chunk_target_s = 0.05
    max_chunk = 32

    def run(self, fn, items, on_done, on_fail) -> None:
        """See :meth:`Executor.run`.  Items go to the workers in chunks (one at first, then as many as take
        about :attr:`chunk_target_s`); Ctrl-C stops submitting, lets the running chunks finish (reporting
        them), then re-raises; a second Ctrl-C terminates the workers."""
        self.start()
        it = iter(items)
        retry: list = []  # chunks of a broken pool, to run once more
        in_flight: dict[cf.Future, list] = {}
        tries: dict[int, int] = {}
        exhausted = False
        per_item_s = None  # measured in the workers

        def next_chunk() -> list:
            nonlocal exhausted
            size = 1 if per_item_s is None else max(1, min(self.max_chunk, int(self.chunk_target_s / per_item_s)))
            chunk = []
            while len(chunk) < size:
                item = next(it, _END)
                if item is _END:
                    exhausted = True
                    break
                chunk.append(item)
            return chunk

        try:
            while True:
                while len(in_flight) < self.max_in_flight and (retry or not exhausted):
                    chunk = retry.pop() if retry else next_chunk()
                    if not chunk:
                        break
                    try:
                        in_flight[self._pool.submit(_run_chunk, fn, chunk)] = chunk
                    except cf.process.BrokenProcessPool:
                        retry.append(chunk)
                        self._replace_pool()
                if not in_flight:
                    break
                finished, _ = cf.wait(in_flight, return_when=cf.FIRST_COMPLETED)
                died = []
                for fut in finished:
                    chunk = in_flight.pop(fut)
                    try:
                        results, elapsed = fut.result()
                    except cf.process.BrokenProcessPool:
                        died.append(chunk)
                        continue
                    except Exception as exc:  # noqa: BLE001 - e.g. a result that cannot be sent back
                        for item in chunk:
                            on_fail(item, error_line(exc))
                        continue
                    per_item_s = (
                        elapsed / len(chunk) if per_item_s is None else 0.8 * per_item_s + 0.2 * elapsed / len(chunk)
                    )
                    for item, result in zip(chunk, results, strict=True):
                        on_done(item, result)
                if died:
                    # A worker died: every chunk in flight is lost with the pool. Each gets one more try in a fresh
                    # pool, one item a chunk (so the item that kills its worker is found); an item that was in
                    # flight when a pool broke twice fails.
                    died.extend(in_flight.values())
                    in_flight.clear()
                    for item in (item for chunk in died for item in chunk):
                        key = id(item)
                        tries[key] = tries.get(key, 0) + 1
                        if tries[key] >= 2:
                            on_fail(item, "worker process died (twice; killed or out of memory?)")
                        else:
                            retry.append([item])
                    logger.info("a worker process died; %d runs get another try in a fresh pool", len(retry))
                    self._replace_pool()
        except KeyboardInterrupt:
            for fut in in_flight:
                fut.cancel()
            try:
                for fut, chunk in in_flight.items():
                    if not fut.cancelled():
                        try:
                            results, _ = fut.result()
                        except (cf.CancelledError, cf.process.BrokenProcessPool):
                            continue
                        for item, result in zip(chunk, results, strict=True):
                            on_done(item, result)
            except KeyboardInterrupt:
                if self._pool is not None:
                    _terminate(self._pool)
            raise


def _run_chunk(fn, chunk: list) -> tuple[list, float]:
    """In a worker: ``fn`` over a chunk of items, and the time it took."""
    t0 = time.perf_counter()
    results = [fn(item) for item in chunk]
    return results, time.perf_counter() - t0


_END = object()


class DaskExecutor(Executor):
    """A Dask cluster: a LocalCluster of ``jobs`` single-threaded worker processes, or ``scheduler``'s workers.

    Workers need ``dualmotor`` installed (the same version); they need neither the experiments' YAML files nor
    the results' file system: runs travel resolved and come back as file contents.
    """

    name = "dask"
    shares_filesystem = False

    def __init__(
        self, jobs: int | None = None, scheduler: str | None = None, *, connect_timeout_s: float | None = None
    ):
        super().__init__(jobs or os.cpu_count() or 1)
        self.scheduler = scheduler
        self.connect_timeout_s = CONNECT_TIMEOUT_S if connect_timeout_s is None else connect_timeout_s
        self.client = None
        self._cluster = None
        self._token = uuid.uuid4().hex[:8]
        self._count = 0

    def describe(self) -> str:
        if self.scheduler:
            return f"dask at {self.scheduler} ({self.jobs} runs at a time)"
        return f"dask LocalCluster ({self.jobs} workers)"

    @property
    def max_in_flight(self) -> int:
        return 2 * self.jobs

    def start(self) -> DaskExecutor:
        if self.client is not None:
            return self
        try:
            import distributed
        except ImportError:
            raise ExecutorError("--executor dask needs Dask: pip install 'dualmotor[cluster]'") from None
        if self.scheduler:
            try:
                self.client = distributed.Client(self.scheduler, timeout=self.connect_timeout_s, set_as_default=False)
            except (OSError, TimeoutError, ValueError, TypeError) as exc:
                raise ExecutorError(
                    f"cannot reach the Dask scheduler at {self.scheduler}: {error_line(exc, typed=False)}"
                ) from None
            n = sum(w.get("nthreads", 1) for w in self.client.scheduler_info().get("workers", {}).values())
            self.jobs = max(self.jobs, n)  # keep every worker thread busy
        else:
            self._cluster = distributed.LocalCluster(
                n_workers=self.jobs,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
            self.client = distributed.Client(self._cluster, set_as_default=False)
        return self

    def close(self) -> None:
        for obj in (self.client, self._cluster):
            if obj is not None:
                try:
                    obj.close()
                except Exception:  # noqa: BLE001, S110 - closing a cluster that is gone
                    pass
        self.client = self._cluster = None

    def _lost(self, done: int) -> SchedulerLost:
        where = self.scheduler or "the LocalCluster"
        return SchedulerLost(f"lost the Dask scheduler at {where} (status {getattr(self.client, 'status', '?')})")

    def run(self, fn, items, on_done, on_fail) -> None:
        """See :meth:`Executor.run`.  Raises :class:`SchedulerLost` if the scheduler goes away; Ctrl-C cancels
        what is in flight and re-raises."""
        import distributed

        self.start()
        client = self.client
        it = iter(items)
        in_flight: dict[Any, Any] = {}
        exhausted = False

        def fill() -> None:
            nonlocal exhausted
            while not exhausted and len(in_flight) < self.max_in_flight:
                item = next(it, _END)
                if item is _END:
                    exhausted = True
                    return
                self._count += 1
                fut = client.submit(fn, item, key=f"dualmotor-{self._token}-{self._count}", pure=False, retries=0)
                in_flight[fut] = item

        done = 0
        try:
            fill()
            while in_flight:
                if client.status not in ("running", "connecting"):
                    raise self._lost(done)
                try:
                    with client.as_current():
                        finished, _ = distributed.wait(list(in_flight), timeout=2.0, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    continue
                except (distributed.client.FuturesCancelledError, cf.CancelledError):
                    raise self._lost(done) from None
                for fut in finished:
                    if fut.status in ("lost", "pending"):
                        # finished, then its result went with a dead worker: the scheduler computes it again, so
                        # it stays in flight (read as an error, it was a run recorded failed: "NoneType: None")
                        continue
                    item = in_flight.pop(fut)
                    if fut.status == "finished":
                        try:
                            result = fut.result()
                        except (OSError, cf.CancelledError):
                            raise self._lost(done) from None
                        on_done(item, result)
                        done += 1
                    elif fut.status == "cancelled":
                        raise self._lost(done)
                    else:
                        exc = fut.exception()
                        if type(exc).__name__ == "KilledWorker":
                            on_fail(item, "the Dask workers running it died (killed or out of memory?), every try")
                        else:
                            on_fail(item, error_line(exc))
                    fut.release()
                fill()
        except KeyboardInterrupt:
            client.cancel(list(in_flight), force=True)
            raise


@dataclass(frozen=True)
class Execution:
    """How a study's runs execute, in one object for every entry point (sweeps, tuning, calibration, sensitivity).

    Attributes
    ----------
    executor : str or Executor
        ``"process"``, ``"dask"`` or an open :class:`Executor` (left open by whoever runs on it).
    jobs : int or None
        Runs at a time (default: all cores); 1 with the process executor runs in this process.
    scheduler : str or None
        Dask: ``tcp://HOST:PORT`` of a running cluster, else a LocalCluster of ``jobs`` workers.
    timeseries : str
        What each run directory keeps of its time series: ``parquet``, ``csv`` or ``none``.
    resume : bool
        Skip runs the results log (or the run directory) holds as complete; failed runs run again.
    """

    executor: Executor | str = "process"
    jobs: int | None = None
    scheduler: str | None = None
    timeseries: str = "parquet"
    resume: bool = False


#: The default: a process pool of all cores, Parquet time series, a fresh start.
DEFAULT_EXECUTION = Execution()


def make_executor(name: str = "process", *, jobs: int | None = None, scheduler: str | None = None) -> Executor:
    """The executor ``name`` (``process`` or ``dask``; ``jobs=1`` with ``process`` runs in this process).

    Raises
    ------
    ExecutorError
        An unknown name, or ``scheduler`` without ``dask``.
    """
    if name not in EXECUTORS:
        raise ExecutorError(f"--executor must be one of {', '.join(EXECUTORS)}, got {name!r}")
    if scheduler and name != "dask":
        raise ExecutorError("--scheduler needs --executor dask")
    if name == "dask":
        return DaskExecutor(jobs, scheduler)
    n = jobs or os.cpu_count() or 1
    return SerialExecutor(1) if n == 1 else ProcessExecutor(n)
