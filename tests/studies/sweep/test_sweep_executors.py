"""Executors: the Dask LocalCluster gives the process pool's summary and files; a killed worker costs a retry;
bad executor options are one line, exit 2, nothing written; a lost scheduler stops the sweep and --resume ends it."""

from __future__ import annotations

import importlib.util
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from sweep_helpers import KillOnce, invoke, read_rows, with_fn, write_sweep

from dualmotor_cli.studies import sweep as sw

# find_spec, not importorskip: importing distributed (0.9 s) at collection would cost the fast loop, whose tests
# of this module need no Dask
pytestmark = pytest.mark.skipif(importlib.util.find_spec("distributed") is None, reason="needs the cluster extra")

MIXED = {
    "name": "mixed",
    "experiments": [
        "step",
        {
            "experiment": "weight",
            "variants": {
                "initial_sign": {
                    "same": ["scenario.force_sign_relative_to_motor2=same"],
                    "opposite": ["scenario.force_sign_relative_to_motor2=opposite"],
                }
            },
        },  # fmt: skip
        {"experiment": "step", "strategies": ["none"], "grid": {"rack.gap_motor1_um": [150.0, -3.0]}},
        {
            "experiment": "step",
            "strategies": ["none"],
            "sets": ["rack.mesh_stiffness_n_per_um=1e5", "simulation.substeps=1"],
        },  # fmt: skip
    ],
    "strategies": {"none": ["strategy.name=none"], "ls": ["strategy.name=thesis", "strategy.thesis.switching=s"]},
    "sets": ["simulation.duration_s=1.5", "scenario.t_on_s=0.3", "scenario.t_off_s=1.0", "scenario.rise_s=0.2"],
}


def _files(run_dir: Path) -> dict[str, bytes]:
    out = {}
    for p in sorted(run_dir.iterdir()):
        data = p.read_bytes()
        if p.name == "config.yaml":  # its second line quotes the directory's path
            data = b"\n".join(line for line in data.split(b"\n") if not line.startswith(b"# reproduce:"))
        out[p.name] = data
    return out


def _without_timings(rows):
    return [{k: v for k, v in r.items() if k != "elapsed_s"} for r in rows]


@pytest.mark.slow
def test_dask_local_cluster_gives_the_process_pools_summary_and_files_though_a_worker_is_killed(tmp_path):
    # One LocalCluster (its start dominates the test's time) checks both: the same summary and files as the
    # process pool, and a worker killed mid-run costing that run a retry on another worker.
    spec = sw.load_sweep(write_sweep(tmp_path, MIXED))
    marker = tmp_path / "killed"
    runs = {"process": tmp_path / "process", "dask": tmp_path / "dask"}
    sw.run_sweep(spec, runs["process"], execution=sw.Execution("process", jobs=2))
    with with_fn(sw.DaskExecutor, KillOnce(marker, index=2))(2) as ex:
        outcome = sw.run_sweep(spec, runs["dask"], execution=sw.Execution(ex))
    assert marker.exists() and outcome.executed == 8 and outcome.count("ok") == 7
    a, b = (read_rows(runs[e] / "summary.csv") for e in ("process", "dask"))
    assert len(a) == 9 and {r["status"] for r in a} == {"ok", "failed", "diverged"}
    assert list(a[0]) == list(b[0]) and _without_timings(a) == _without_timings(b)
    assert sorted(rec["i"] for _, rec in sw.read_results_log(runs["dask"] / sw.LOG_FILE)) == list(range(9))
    for row in a:
        if row["run_dir"]:
            assert _files(runs["process"] / row["run_dir"]) == _files(runs["dask"] / row["run_dir"])
        if row["log"]:  # both keep the failures' tracebacks
            first = [(runs[e] / row["log"]).read_text().splitlines()[:2] for e in runs]
            assert first[0] == first[1]
            if row["status"] == "diverged":  # raised in a worker: the full traceback came back
                assert "Traceback (most recent call last)" in (runs["dask"] / row["log"]).read_text()


SMALL = {
    "experiments": ["step"],
    "grid": {"rack.gap_motor1_um": [150.0, 200.0, 256.9, 300.0]},
    "sets": ["simulation.duration_s=1"],
}


def _check_once_each(out: Path, n: int) -> None:
    rows = read_rows(out / "summary.csv")
    assert len(rows) == n and {r["status"] for r in rows} == {"ok"}
    assert len({r["run_dir"] for r in rows}) == n
    records = list(sw.read_results_log(out / sw.LOG_FILE))
    assert sorted(rec["i"] for _, rec in records) == list(range(n))  # logged once each: nothing duplicated


@pytest.mark.slow
def test_a_killed_pool_worker_costs_its_run_a_retry(tmp_path):
    spec = sw.load_sweep(write_sweep(tmp_path, SMALL))
    marker = tmp_path / "killed"
    ex = with_fn(sw.ProcessExecutor, KillOnce(marker))(2)
    with ex:
        outcome = sw.run_sweep(spec, tmp_path / "out", execution=sw.Execution(ex, timeseries="none"))
    assert marker.exists() and outcome.count("ok") == 4
    _check_once_each(tmp_path / "out", 4)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--executor", "ray"], "'ray' is not one of 'process', 'dask'"),
        (["--scheduler", "tcp://127.0.0.1:1"], "--scheduler: needs --executor dask"),
        (["--timeseries", "hdf5"], "'hdf5' is not one of 'csv', 'parquet', 'none'"),
        pytest.param(
            ["--executor", "dask", "--scheduler", "tcp://127.0.0.1:{port}"],
            "cannot reach the Dask scheduler",
            marks=pytest.mark.slow,  # imports distributed and waits for the connection to fail
        ),
    ],
)
def test_bad_executor_options_are_one_line_exit_2_and_nothing_written(tmp_path, monkeypatch, args, needle):
    from dualmotor_cli.studies.sweep import executors

    monkeypatch.setattr(executors, "CONNECT_TIMEOUT_S", 1.0)
    args = [a.format(port=_free_port()) for a in args]
    out = tmp_path / "out"
    res = invoke(write_sweep(tmp_path, SMALL), "--out", out, *args)
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert res.exit_code == 2 and len(lines) == 1 and needle in lines[0], res.output
    assert not out.exists()


def _dask(*args: str) -> subprocess.Popen:
    exe = Path(sys.executable).parent / "dask"
    return subprocess.Popen([str(exe), *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


@pytest.mark.slow
def test_a_scheduler_that_vanishes_stops_the_sweep_and_resume_finishes_it(tmp_path):
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    data = {"experiments": ["step"], "grid": {"rack.gap_motor1_um": [150.0 + i for i in range(40)]}}
    path, out = write_sweep(tmp_path, {**data, "sets": ["simulation.duration_s=20"]}), tmp_path / "out"
    scheduler = _dask("scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard")
    worker = None
    try:
        time.sleep(2)
        worker = _dask("worker", address, "--nworkers", "1", "--nthreads", "1", "--no-dashboard")
        sweep = subprocess.Popen(
            [sys.executable, "-m", "dualmotor_cli.cli", "sweep", str(path), "--out", str(out), "--executor", "dask",
             "--scheduler", address, "--timeseries", "none", "--no-report", "-q"],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        )  # fmt: skip
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and len(list(sw.read_results_log(out / sw.LOG_FILE))) < 3:
            time.sleep(0.2)
        scheduler.kill()
        output, _ = sweep.communicate(timeout=120)
    finally:
        for p in (scheduler, worker):
            if p is not None:
                p.kill()
                p.wait()
    assert sweep.returncode == 1, output
    assert "lost the Dask scheduler" in output and "--resume" in output
    done = read_rows(out / "summary.csv")
    assert 3 <= len(done) < 40
    res = invoke(path, "--out", out, "--resume", "--timeseries", "none", "--no-report", "-q", "-j", "2")
    assert res.exit_code == 0, res.output
    _check_once_each(out, 40)


@pytest.mark.slow
def test_the_cli_leaves_no_pool_worker_behind_holding_its_output(tmp_path):
    """``dualmotor`` exits by ``os._exit``: the pool's workers must be stopped before, or an orphaned worker keeps
    the sweep's stdout open and whoever reads it (a pipe, ``make bench``) waits forever."""
    spec = write_sweep(tmp_path, SMALL)
    cmd = [sys.executable, "-m", "dualmotor_cli.cli", "sweep", str(spec), "--jobs", "2", "--no-report", "-q"]
    res = subprocess.run([*cmd, "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    _check_once_each(tmp_path / "out", 4)


def test_the_executor_choice_of_every_command_is_the_sweeps_executors():
    from dualmotor_cli.cli._common import Executor

    assert tuple(Executor) == sw.EXECUTORS


class _Future:
    """A Dask future whose status goes through the given states, one per look after a wait."""

    def __init__(self, item, states):
        self.item, self.states = item, list(states)
        self.status = self.states[0]

    def advance(self):
        if len(self.states) > 1:
            self.states.pop(0)
        self.status = self.states[0]

    def result(self):
        return self.item * 10

    def exception(self):
        return None

    def release(self):
        pass


def test_a_dask_result_lost_with_its_worker_is_waited_for_again_not_recorded_failed(monkeypatch):
    """A finished future whose worker dies before its result is read turns "lost" and is computed again by the
    scheduler; read as an error it was recorded failed ("NoneType: None"). The likely cause of one CI run of the
    killed-worker test above with 6 of its 7 runs ok (2026-12-22; its log shows a finished task lost)."""
    import contextlib

    import distributed

    states = {1: ["finished"], 2: ["lost", "finished"], 3: ["finished"]}
    futs = []

    class Client:
        status = "running"

        def submit(self, fn, item, **kw):
            futs.append(_Future(item, states[item]))
            return futs[-1]

        def as_current(self):
            return contextlib.nullcontext()

    def wait(fs, timeout, return_when):
        # the race: a future is reported completed and is "lost" by the time it is looked at; the next wait sees
        # it computed again
        for f in fs:
            if getattr(f, "seen", False):
                f.advance()
            f.seen = True
        return list(fs), []

    monkeypatch.setattr(distributed, "wait", wait)
    ex = sw.DaskExecutor(jobs=2)
    monkeypatch.setattr(ex, "start", lambda: ex)
    ex.client = Client()
    got, failed = [], []
    ex.run(None, [1, 2, 3], lambda item, res: got.append((item, res)), lambda item, msg: failed.append((item, msg)))
    assert sorted(got) == [(1, 10), (2, 20), (3, 30)] and failed == []
