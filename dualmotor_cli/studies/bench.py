"""Benchmark of the core and of the sweeps a user runs (``make bench``): figures written to ``results/bench.json``.

Measured after compilation (the numba cache is warmed first), best of several repetitions:

- ``substeps_per_second_single``, ``x_real_time_single``: one 10 s step run on one core;
- ``core_ideal_scenario_seconds_per_second``: cores x that single run's simulated seconds per wall second, what
  the core alone could give on every core;
- ``scenario_seconds_per_second_batch``: a batch of 256 step scenarios (gaps and distances varied) run by
  :func:`sim.run_batch` on threads over all cores (and on one thread), its output arrays allocated and touched
  before the clock starts (see :func:`_fresh`), as for the single run;
- ``friction_cost``: the core's CPU time on the 10 s step with LuGre, Karnopp and no friction, alternated in one
  call, their ratio and the default's real-time factor in CPU time (:func:`friction_cost_cpu`);
- ``run_cost_breakdown_cpu_ms``: CPU time of each step of a sweep run (:func:`run_cost_breakdown`);
- ``sweep_metrics_only_scenario_seconds_per_second``: a sweep of ``--sweep-runs`` 10 s step runs (a grid over the
  gap of motor 1) through :func:`sweep.run_sweep` -- the code path of ``dualmotor sweep`` -- on the process
  executor with ``--timeseries none``, from the call to its return (planning, pool, writing, summary);
- ``sweep_parquet_scenario_seconds_per_second`` and ``parquet_bytes_per_run``: the same sweep writing Parquet;
- ``sweep_process_none``, ``sweep_process_parquet``: ``dualmotor sweep FILE`` of ``--process-runs`` (1,000) 10 s
  steps run as a process, as the user runs it (start-up, warm-up, the runs, the summary), with ``--timeseries
  none`` and ``parquet``: wall time, scenario-s per wall s, its fraction of the core's ideal (measured in the same
  call: cores x the faster of the single run before and right after the sweep, ``core_ideal_...`` in each entry),
  the disk usage of a run's directory as ``du`` counts it, and the CPU of the whole process tree a run
  (``cpu_ms_per_run``) with the core's share of it (``core_cpu_fraction``: the fraction of the ideal the sweep
  reaches on an idle machine, whatever the load it was measured under);
- ``first_compile_run_step_wall_s``: ``dualmotor run step`` in a fresh process on an empty cache
  (``NUMBA_CACHE_DIR`` a fresh directory), ``cached_run_step_wall_s`` the same once cached (the median of
  :data:`CACHED_RUN_CALLS` calls, ``cached_run_step_wall_s_range`` their least and most), and in another fresh
  cache ``compile_core_wall_s`` / ``compile_core_cpu_s`` (the core with the default rack's substeps),
  ``compile_mechanism_cpu_s`` (each other mechanism's substeps, compiled at its first use) and
  ``compile_strategy_cpu_s`` (each strategy's step);
- ``thesis_suite_wall_s``: ``dualmotor sweep experiments/sweeps/thesis.yaml --report`` in a fresh process (its
  wall time, start-up and report included), and ``thesis_suite_sweep_only_wall_s`` the same with ``--no-report``;
- ``sweep_10k_parent_rss_mb``: with ``--large`` (``make bench-large``): the largest resident memory of the
  ``dualmotor sweep`` process over a 10,000-run metrics-only sweep, sampled with the number of runs done, and its
  growth after the first 1,000 runs.

Other helpers share this 2-core machine: the load average at the start and the end is recorded beside the
figures.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from .. import run as runner
from ..sim import run_batch, run_prepared
from ..util.fileio import atomic_write_json

#: Calls of the cached ``dualmotor run step``, of which the bench reports the median and the range.
CACHED_RUN_CALLS = 5

THESIS_SWEEP = Path(__file__).resolve().parents[2] / "experiments" / "sweeps" / "thesis.yaml"


def _best(fn, repeat: int, setup=None) -> float:
    """The fastest of ``repeat`` calls of ``fn(setup())`` (``fn()`` without ``setup``); ``setup`` is not timed."""
    best = float("inf")
    for _ in range(repeat):
        arg = setup() if setup is not None else None
        t0 = time.perf_counter()
        fn(arg) if setup is not None else fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _batch(n: int) -> list:
    """``n`` prepared step runs with the gaps and the step distance varied (a small parameter sweep)."""
    rng = np.random.default_rng(0)
    base = runner.resolve("step")
    runs = []
    for _ in range(n):
        cfg = dataclasses.replace(
            base,
            rack=dataclasses.replace(
                base.rack,
                gap_motor1_um=float(rng.uniform(150, 300)),
                gap_motor2_um=float(rng.uniform(100, 250)),
            ),
            trajectory=dataclasses.replace(base.trajectory, distance_mm=float(rng.uniform(50, 400))),
        )
        runs.append(runner.prepare_run(cfg))
    return runs


def _fresh(runs: list) -> list:
    """Copies with their own output and state arrays (a run's memory is updated in place).

    The output arrays are touched here, outside the timing: the first write to fresh memory costs a page fault,
    and page faults of threads in one process queue on one lock, so a batch on threads measured the kernel's
    memory management as much as the core (a sweep's worker processes do not share that lock).
    """
    out = []
    for r in runs:
        buf = np.empty_like(r.out)
        buf.fill(0.0)
        out.append(dataclasses.replace(r, mem=r.mem.copy(), out=buf))
    return out


def _grid_sweep(n: int):
    """A sweep of ``n`` 10 s steps without compensation, a grid over the gap of motor 1 (distinct runs)."""
    from .sweep import Block, Sweep

    gaps = tuple(repr(round(150.0 + 150.0 * i / max(1, n - 1), 6)) for i in range(n))
    block = Block("step", ("none",), grid=(("rack.gap_motor1_um", gaps),))
    return Sweep("bench", (block,), {"none": ("strategy.name=none",)}, sets=("simulation.duration_s=10",))


def sweep_rate(n: int, timeseries: str, jobs: int, repeat: int = 2) -> tuple[float, float, float]:
    """``(scenario-s per wall s, wall s, mean time-series bytes per run)`` of the best of ``repeat`` sweeps."""
    from ..run import rundir
    from .sweep import Execution, run_sweep

    spec = _grid_sweep(n)
    best_wall, nbytes = float("inf"), 0.0
    for _ in range(repeat):
        with tempfile.TemporaryDirectory(prefix="dualmotor-bench-") as tmp:
            outcome = run_sweep(spec, Path(tmp) / "s", execution=Execution(jobs=jobs, timeseries=timeseries))
            if outcome.count("ok") != n:
                raise RuntimeError(f"bench sweep: {outcome.count('ok')} of {n} runs ok")
            if outcome.wall_s < best_wall:
                best_wall = outcome.wall_s
                if timeseries != "none":
                    name = rundir.TIMESERIES_FILES[timeseries]
                    sizes = [p.stat().st_size for p in Path(tmp, "s").glob(f"*/{name}")]
                    nbytes = float(np.mean(sizes))
    return n * 10.0 / best_wall, best_wall, nbytes


def friction_cost_cpu(repeat: int = 15) -> dict:
    """The core's CPU time (``time.thread_time``, best of ``repeat``) on the 10 s step with each friction model,
    the runs alternated so that the machine's load falls on each alike: LuGre (the default), Karnopp and none;
    ``x_real_time_cpu`` is the default's simulated seconds per CPU second, the load-proof form of
    ``x_real_time_single``."""
    base = runner.resolve("step")
    rack = base.rack
    cfgs = {
        "lugre": base,
        "karnopp": dataclasses.replace(base, rack=dataclasses.replace(rack, friction_model="karnopp")),
        "none": dataclasses.replace(base, rack=dataclasses.replace(rack, friction_enabled=False)),
    }
    prepared = {name: runner.prepare_run(cfg) for name, cfg in cfgs.items()}
    best = dict.fromkeys(prepared, float("inf"))
    for p in prepared.values():
        run_prepared(_fresh([p])[0])  # compiled and warm
    for _ in range(repeat):
        for name, p in prepared.items():
            r = _fresh([p])[0]
            t0 = time.thread_time()
            run_prepared(r)
            best[name] = min(best[name], time.thread_time() - t0)
    duration_s = (prepared["lugre"].traj.shape[0] - 1) * 1e-3
    return {
        "core_cpu_ms": {name: round(t * 1e3, 3) for name, t in best.items()},
        "lugre_over_karnopp": best["lugre"] / best["karnopp"],
        "x_real_time_cpu": duration_s / best["lugre"],
    }


def run_cost_breakdown(n: int = 20) -> dict:
    """CPU milliseconds (``time.thread_time``) of each step of a sweep run, mean over ``n`` distinct 10 s steps.

    The steps of :func:`sweep.execute_task`: resolve (the sweep's cached resolver), the run directory's hash,
    prepare (trajectory sampling and packing), the core, the record by column name (``sim.Record``, as the
    worker reads it), ``compute_metrics``,
    ``analysis_metrics``, ``config.yaml``, ``metrics.json`` and the Parquet file.
    """

    import pyarrow.parquet  # noqa: F401 - imported once by a sweep's worker, not a cost of each run

    from ..analysis import metrics as metmod
    from ..analysis.run_metrics import analysis_metrics
    from ..run import rundir
    from ..run.simulate import _prepare
    from ..sim import Record
    from ..trajectories import trajectory_end_s
    from .sweep import Resolver

    resolver = Resolver()
    resolver.resolve("step")
    acc: dict[str, float] = {}

    def tick(key: str, t0: float) -> float:
        t = time.thread_time()
        acc[key] = acc.get(key, 0.0) + t - t0
        return t

    for i in range(n):
        t = time.thread_time()
        cfg = resolver.resolve("step", [f"rack.gap_motor1_um={150.0 + i}"])
        t = tick("resolve", t)
        cfg.hash()
        t = tick("hash", t)
        prepared, info = _prepare(cfg)
        t = tick("prepare", t)
        arr = run_prepared(prepared)
        t = tick("core", t)
        ts = Record(arr)
        t = tick("record", t)
        metrics = metmod.compute_metrics(
            ts, trajectory_end_s=trajectory_end_s(cfg.trajectory), delta_v_mm_s=cfg.trajectory.delta_v_mm_s
        )
        t = tick("compute_metrics", t)
        metrics.update(analysis_metrics(ts, cfg, info))
        t = tick("analysis_metrics", t)
        rundir.config_text(cfg, "/x")
        t = tick("config_yaml", t)
        rundir.metrics_text(metrics)
        t = tick("metrics_json", t)
        rundir.parquet_bytes(ts)
        tick("parquet", t)
    return {k: round(v / n * 1e3, 3) for k, v in acc.items()}


def _dualmotor() -> list[str]:
    return [sys.executable, "-m", "dualmotor_cli.cli"]


def thesis_suite_wall(jobs: int, report: bool = True) -> float:
    """Wall time of ``dualmotor sweep experiments/sweeps/thesis.yaml --report`` (or ``--no-report``) in a fresh
    process."""
    with tempfile.TemporaryDirectory(prefix="dualmotor-bench-") as tmp:
        flag = "--report" if report else "--no-report"
        cmd = [*_dualmotor(), "sweep", str(THESIS_SWEEP), flag, "-q", "--out", str(Path(tmp) / "thesis")]
        t0 = time.perf_counter()
        proc = subprocess.run([*cmd, "--jobs", str(jobs)], capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if proc.returncode not in (0, 3):  # 3: a run diverged (the suite's business, not the bench's)
            raise RuntimeError(f"thesis suite failed ({proc.returncode}): {proc.stderr.strip()[-500:]}")
    return wall


def _rss_mb(pid: int) -> float | None:
    try:
        with open(f"/proc/{pid}/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def _grid_sweep_file(path: Path, n: int, duration_s: float = 10.0) -> Path:
    """A sweep file of ``n`` steps of ``duration_s`` without compensation, a grid over the gap of motor 1."""
    import yaml

    gaps = [round(150.0 + 150.0 * i / max(1, n - 1), 6) for i in range(n)]
    spec = {
        "name": "bench",
        "experiments": ["step"],
        "strategies": {"none": ["strategy.name=none"]},
        "grid": {"rack.gap_motor1_um": gaps},
        "sets": [f"simulation.duration_s={duration_s:g}"],
    }
    path.write_text(yaml.safe_dump(spec))
    return path


def du_bytes(root: Path) -> int:
    """Disk usage of ``root`` and everything under it, as ``du`` counts it (allocated blocks, directories too)."""
    total = 0
    for dirpath, _, files in os.walk(root):
        total += os.stat(dirpath).st_blocks * 512
        total += sum(os.stat(os.path.join(dirpath, f)).st_blocks * 512 for f in files)
    return total


def sweep_process(n: int, timeseries: str, jobs: int) -> dict:
    """``dualmotor sweep FILE --timeseries X`` of ``n`` 10 s steps in a fresh process, as a user runs it: wall
    time from the command to its exit (start-up, warm-up, the runs, summary.csv), and the disk usage of a run's
    directory (config.yaml, metrics.json, the time series and the directory itself, mean over the runs)."""
    with tempfile.TemporaryDirectory(prefix="dualmotor-bench-") as tmp:
        spec = _grid_sweep_file(Path(tmp) / "bench.yaml", n)
        out = Path(tmp) / "out"
        cmd = [*_dualmotor(), "sweep", str(spec), "--out", str(out), "--timeseries", timeseries, "-q", "--no-report"]
        cpu0 = _children_cpu_s()
        t0 = time.perf_counter()
        proc = subprocess.run([*cmd, "--jobs", str(jobs)], capture_output=True, text=True)
        wall = time.perf_counter() - t0
        cpu_s = _children_cpu_s() - cpu0
        if proc.returncode != 0:
            raise RuntimeError(f"bench sweep failed ({proc.returncode}): {proc.stderr.strip()[-500:]}")
        run_dirs = [p for p in out.iterdir() if p.is_dir() and p.name.startswith("step-")]
        if len(run_dirs) != n:
            raise RuntimeError(f"bench sweep: {len(run_dirs)} of {n} run directories")
        per_run = sum(du_bytes(p) for p in run_dirs) / n
    return {
        "wall_s": wall,
        "scenario_seconds_per_second": n * 10.0 / wall,
        "du_bytes_per_run": per_run,
        "cpu_ms_per_run": cpu_s / n * 1e3,
    }


def _children_cpu_s() -> float:
    """User + system CPU seconds of this process's finished children (the sweep's process and its workers)."""
    import resource

    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def first_compile() -> dict:
    """The first compile from an empty cache (``NUMBA_CACHE_DIR`` a fresh directory), in fresh processes:
    ``dualmotor run step`` end to end, then the core alone and each strategy's step (:data:`_COMPILE_TIMES_CHILD`)."""
    import json

    out: dict = {}
    with tempfile.TemporaryDirectory(prefix="dualmotor-bench-") as tmp:
        env = {**os.environ, "NUMBA_CACHE_DIR": str(Path(tmp) / "numba")}
        t0 = time.perf_counter()
        proc = subprocess.run(
            [*_dualmotor(), "run", "step", "--out", str(Path(tmp) / "r")], capture_output=True, text=True, env=env
        )
        out["first_compile_run_step_wall_s"] = time.perf_counter() - t0
        if proc.returncode != 0:
            raise RuntimeError(f"first compile failed ({proc.returncode}): {proc.stderr.strip()[-500:]}")
        cached = []
        for _ in range(CACHED_RUN_CALLS):  # one call is at the mercy of the host's speed that second
            t0 = time.perf_counter()
            subprocess.run([*_dualmotor(), "run", "step", "--out", str(Path(tmp) / "r")], capture_output=True, env=env)
            cached.append(time.perf_counter() - t0)
        out["cached_run_step_wall_s"] = statistics.median(cached)
        out["cached_run_step_wall_s_range"] = [min(cached), max(cached)]
    with tempfile.TemporaryDirectory(prefix="dualmotor-bench-") as tmp:
        env = {**os.environ, "NUMBA_CACHE_DIR": str(Path(tmp) / "numba")}
        proc = subprocess.run([sys.executable, "-c", _COMPILE_TIMES_CHILD], capture_output=True, text=True, env=env)
        if proc.returncode != 0:
            raise RuntimeError(f"compile times failed ({proc.returncode}): {proc.stderr.strip()[-500:]}")
        out.update(json.loads(proc.stdout.strip().splitlines()[-1]))
    return out


#: Run in a fresh process on an empty cache (``python -c``, so that nothing has imported the core before the clock
#: starts): CPU and wall seconds of compiling the core (the import of :mod:`dualmotor_cli.sim`, and the default
#: rack's substeps), then CPU seconds of each other rack mechanism's substeps and of each registered strategy's step
#: on a 0.1 s step.  Prints one JSON line.
_COMPILE_TIMES_CHILD = """
import json, time
w0, c0 = time.perf_counter(), time.process_time()
from dualmotor_cli import sim
from dualmotor_cli.rack import dynamics
res = {"compile_core_wall_s": time.perf_counter() - w0, "compile_core_cpu_s": time.process_time() - c0}
mech = {}
for name, fn in zip(dynamics.VARIANT_NAMES[1:], dynamics.ADVANCE[1:]):
    c0 = time.process_time()
    fn.compile(sim.ADVANCE_SIG)
    mech[name] = round(time.process_time() - c0, 3)
res["compile_mechanism_cpu_s"] = mech
from dualmotor_cli import run as runner
from dualmotor_cli.strategies import REGISTRY
per = {}
for name in REGISTRY:
    c0 = time.process_time()
    cfg = runner.resolve("step", sets=[f"strategy.name={name}", "simulation.duration_s=0.1"])
    sim.run_prepared(runner.prepare_run(cfg))
    per[name] = round(time.process_time() - c0, 3)
res["compile_strategy_cpu_s"] = per
print(json.dumps(res))
"""


def large_sweep_rss(n: int, jobs: int, duration_s: float = 2.0) -> dict:
    """Run ``dualmotor sweep`` over ``n`` metrics-only steps of ``duration_s``; sample the parent's RSS against
    runs done (short runs: the parent's bookkeeping per run is the same, the sweep takes a fifth of the time)."""
    import yaml

    with tempfile.TemporaryDirectory(prefix="dualmotor-bench-") as tmp:
        gaps = [round(150.0 + 150.0 * i / max(1, n - 1), 6) for i in range(n)]
        path = Path(tmp) / "large.yaml"
        path.write_text(
            yaml.safe_dump(
                {
                    "name": "large",
                    "experiments": ["step"],
                    "strategies": {"none": ["strategy.name=none"]},
                    "grid": {"rack.gap_motor1_um": gaps},
                }  # fmt: skip
            )
        )
        out = Path(tmp) / "out"
        cmd = [*_dualmotor(), "sweep", str(path), "--out", str(out), "--timeseries", "none", "-q", "--no-report"]
        t0 = time.perf_counter()
        proc = subprocess.Popen([*cmd, "--jobs", str(jobs)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        samples: list[tuple[int, float]] = []
        log = out / "results.jsonl"
        while proc.poll() is None:
            rss = _rss_mb(proc.pid)
            try:
                with open(log, "rb") as f:
                    done = sum(chunk.count(b"\n") for chunk in iter(lambda: f.read(1 << 20), b""))
            except OSError:
                done = 0
            if rss is not None:
                samples.append((done, rss))
            time.sleep(0.5)
        wall = time.perf_counter() - t0
        err = proc.stderr.read().decode(errors="replace") if proc.stderr else ""
        if proc.returncode != 0:
            raise RuntimeError(f"large sweep failed ({proc.returncode}): {err.strip()[-500:]}")
    after = [r for d, r in samples if d >= 1000]
    at_1000 = after[0] if after else float("nan")
    return {
        "sweep_10k_runs": n,
        "sweep_10k_run_duration_s": duration_s,
        "sweep_10k_wall_s": wall,
        "sweep_10k_parent_rss_mb": max(r for _, r in samples),
        "sweep_10k_parent_rss_mb_at_1000_runs": at_1000,
        "sweep_10k_parent_rss_growth_after_1000_runs_mb": (max(after) - at_1000) if after else float("nan"),
        "sweep_10k_rss_samples": samples[:: max(1, len(samples) // 40)],
    }


def _load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def run_bench(
    batch_size: int = 256,
    repeat: int = 5,
    jobs: int | None = None,
    sweep_runs: int = 240,
    thesis: bool = True,
    large: int = 0,
    process_runs: int = 1000,
    compile_first: bool = True,
) -> dict:
    """Measure the figures (see module docstring) and return them as a dict."""
    load_start = _load()
    jobs = jobs or os.cpu_count() or 1
    cfg = runner.resolve("step")
    single = runner.prepare_run(cfg)
    run_prepared(_fresh([single])[0])  # compile or load the cached core
    n_samples = single.traj.shape[0]
    duration_s = (n_samples - 1) * 1e-3
    t_single = _best(lambda rs: run_prepared(rs[0]), repeat, lambda: _fresh([single]))
    core_ideal = jobs * duration_s / t_single

    runs = _batch(batch_size)
    sim_seconds = sum((r.traj.shape[0] - 1) * 1e-3 for r in runs)
    t_batch_1 = _best(lambda rs: run_batch(rs, jobs=1), max(1, repeat // 2), lambda: _fresh(runs))
    t_batch_n = _best(lambda rs: run_batch(rs, jobs=jobs), max(1, repeat // 2), lambda: _fresh(runs))
    untouched = [dataclasses.replace(r, mem=r.mem.copy(), out=np.empty_like(r.out)) for r in runs]
    t_batch_untouched = _best(lambda rs: run_batch(rs, jobs=jobs), 1, lambda: untouched)  # page faults timed
    untouched.clear()
    runs.clear()  # 256 prepared runs: free them before the sweeps fork their workers

    res: dict = {
        "experiment": "step (figure 6.2, default rack, 10 s, strategy none)",
        "substeps_per_sample": single.substeps,
        "substeps_per_second_single": n_samples * single.substeps / t_single,
        "x_real_time_single": duration_s / t_single,
        "wall_s_single": t_single,
        "core_ideal_scenario_seconds_per_second": core_ideal,
        "batch_size": batch_size,
        "jobs": jobs,
        "scenario_seconds_per_second_batch": sim_seconds / t_batch_n,
        "scenario_seconds_per_second_batch_one_thread": sim_seconds / t_batch_1,
        "batch_speedup": t_batch_1 / t_batch_n,
        "batch_fraction_of_core_ideal": sim_seconds / t_batch_n / core_ideal,
        "scenario_seconds_per_second_batch_page_faults_timed": sim_seconds / t_batch_untouched,
    }
    res["friction_cost"] = friction_cost_cpu(repeat=3 * repeat)
    res["run_cost_breakdown_cpu_ms"] = run_cost_breakdown()
    if sweep_runs:
        rate, wall, _ = sweep_rate(sweep_runs, "none", jobs)
        res.update(
            sweep_runs=sweep_runs,
            sweep_metrics_only_scenario_seconds_per_second=rate,
            sweep_metrics_only_wall_s=wall,
            sweep_metrics_only_fraction_of_core_ideal=rate / core_ideal,
        )
        rate, wall, nbytes = sweep_rate(sweep_runs, "parquet", jobs)
        res.update(
            sweep_parquet_scenario_seconds_per_second=rate,
            sweep_parquet_wall_s=wall,
            sweep_parquet_fraction_of_core_ideal=rate / core_ideal,
            parquet_bytes_per_run=nbytes,
        )
    if process_runs:
        for ts in ("none", "parquet"):
            # The ideal of the same call: the single run measured again right after the sweep, the faster of the two
            # counting (this shared VM's speed drifts by up to 2x within minutes; a stale ideal gave fractions > 1).
            r = sweep_process(process_runs, ts, jobs)
            t_after = _best(lambda rs: run_prepared(rs[0]), repeat, lambda: _fresh([single]))
            ideal = jobs * duration_s / min(t_single, t_after)
            res[f"sweep_process_{ts}"] = {**r, "runs": process_runs, "core_ideal_scenario_seconds_per_second": ideal,
                "fraction_of_core_ideal": r["scenario_seconds_per_second"] / ideal,
                # load-proof: the core's CPU a run against the whole process tree's CPU a run (start-up included)
                "core_cpu_fraction": res["run_cost_breakdown_cpu_ms"]["core"] / r["cpu_ms_per_run"]}  # fmt: skip
            t_single = t_after
    if compile_first:
        res.update(first_compile())
    if thesis:
        res["thesis_suite_sweep_only_wall_s"] = thesis_suite_wall(jobs, report=False)
        res["thesis_suite_wall_s"] = thesis_suite_wall(jobs)
    if large:
        res.update(large_sweep_rss(large, jobs))
    res.update(
        load_average_start=load_start,
        load_average_end=_load(),
        cpu_count=os.cpu_count(),
        machine=platform.machine(),
        python=platform.python_version(),
        numba=numba.__version__,
        numpy=np.__version__,
        date=time.strftime("%Y-%m-%d %H:%M:%S"),
    )
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m dualmotor_cli.studies.bench", description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=256, help="scenarios in the batch (default 256)")
    ap.add_argument("--repeat", type=int, default=5, help="repetitions; the best counts (default 5)")
    ap.add_argument("--jobs", type=int, default=None, help="threads/processes (default: all cores)")
    ap.add_argument("--sweep-runs", type=int, default=240, help="10 s runs in the sweep figures (default 240; 0: skip)")
    ap.add_argument("--no-thesis", action="store_true", help="skip the thesis suite's wall time")
    ap.add_argument("--large", type=int, default=0, help="also a sweep of this many runs for the parent's RSS")
    ap.add_argument("--only-large", action="store_true", help="only the large sweep; merge into --out")
    ap.add_argument("--process-runs", type=int, default=1000, help="runs of dualmotor sweep as a process (0: skip)")
    ap.add_argument("--no-compile", action="store_true", help="skip the first compile in a fresh cache directory")
    ap.add_argument("--out", type=Path, default=Path("results/bench.json"))
    args = ap.parse_args(argv)
    command = "python -m dualmotor_cli.studies.bench " + " ".join(argv if argv is not None else sys.argv[1:])
    jobs = args.jobs or os.cpu_count() or 1
    if args.only_large:
        import json

        res = json.loads(args.out.read_text()) if args.out.is_file() else {}
        res.update(large_sweep_rss(args.large or 10_000, jobs), large_command=command, load_average_large=_load())
        atomic_write_json(args.out, res)
        print(f"10k sweep  : parent RSS <= {res['sweep_10k_parent_rss_mb']:.0f} MB, "
              f"+{res['sweep_10k_parent_rss_growth_after_1000_runs_mb']:.1f} MB after 1000 runs, "
              f"{res['sweep_10k_wall_s']:.0f} s")  # fmt: skip
        print(f"written    : {args.out}")
        return 0
    res = run_bench(
        args.batch, args.repeat, args.jobs, args.sweep_runs, not args.no_thesis, args.large, args.process_runs,
        not args.no_compile,
    )  # fmt: skip
    res["command"] = command
    atomic_write_json(args.out, res)
    ideal = res["core_ideal_scenario_seconds_per_second"]
    compiled_rate = 5e7  # C -O2 loop of a comparable rack model on one core of this machine (issue 2)
    print(f"single run : {res['substeps_per_second_single']:.3g} substeps/s "
          f"({res['substeps_per_second_single'] / compiled_rate:.2f} of the 5e7/s compiled reference), "
          f"{res['x_real_time_single']:.0f}x real time; ideal {ideal:.0f} scenario-s/s ({jobs} cores)")  # fmt: skip
    fc = res["friction_cost"]
    print(f"friction   : core CPU ms (best of {3 * args.repeat}) {fc['core_cpu_ms']}, "
          f"LuGre {fc['lugre_over_karnopp']:.2f}x Karnopp; {fc['x_real_time_cpu']:.0f}x real time (CPU)")  # fmt: skip
    print(f"run costs  : {res['run_cost_breakdown_cpu_ms']} (CPU ms)")
    print(f"batch      : {res['scenario_seconds_per_second_batch']:.0f} scenario-s/s on {res['jobs']} threads, "
          f"{res['batch_fraction_of_core_ideal']:.2f} of the core ideal")  # fmt: skip
    if "sweep_metrics_only_scenario_seconds_per_second" in res:
        print(f"sweep none : {res['sweep_metrics_only_scenario_seconds_per_second']:.0f} scenario-s/s "
              f"({res['sweep_metrics_only_fraction_of_core_ideal']:.2f} of ideal), {res['sweep_runs']} runs "
              f"in {res['sweep_metrics_only_wall_s']:.2f} s")  # fmt: skip
        print(f"sweep pq   : {res['sweep_parquet_scenario_seconds_per_second']:.0f} scenario-s/s "
              f"({res['sweep_parquet_fraction_of_core_ideal']:.2f} of ideal), "
              f"{res['parquet_bytes_per_run'] / 1e6:.3f} MB per run")  # fmt: skip
    for ts in ("none", "parquet"):
        if f"sweep_process_{ts}" in res:
            r = res[f"sweep_process_{ts}"]
            print(f"sweep {ts:7s}: {r['runs']} runs as a process in {r['wall_s']:.1f} s, "
                  f"{r['scenario_seconds_per_second']:.0f} scenario-s/s ({r['fraction_of_core_ideal']:.2f} of ideal), "
                  f"{r['du_bytes_per_run'] / 1e6:.3f} MB per run (du); {r['cpu_ms_per_run']:.1f} ms of CPU a run, "
                  f"the core {r['core_cpu_fraction']:.2f} of it")  # fmt: skip
    if "first_compile_run_step_wall_s" in res:
        print(f"compile    : first dualmotor run step {res['first_compile_run_step_wall_s']:.1f} s from an empty cache "
              f"(cached {res['cached_run_step_wall_s']:.2f} s, the median of {CACHED_RUN_CALLS} calls: "
              f"{res['cached_run_step_wall_s_range'][0]:.2f}-{res['cached_run_step_wall_s_range'][1]:.2f} s); "
              f"the core {res['compile_core_wall_s']:.1f} s wall, "
              f"{res['compile_core_cpu_s']:.1f} s CPU; mechanisms (CPU s) {res['compile_mechanism_cpu_s']}; "
              f"strategies (CPU s) {res['compile_strategy_cpu_s']}")  # fmt: skip
    if "thesis_suite_wall_s" in res:
        print(f"thesis     : {res['thesis_suite_wall_s']:.1f} s wall (sweep + report), "
              f"{res['thesis_suite_sweep_only_wall_s']:.1f} s with --no-report")  # fmt: skip
    if "sweep_10k_parent_rss_mb" in res:
        print(f"10k sweep  : parent RSS <= {res['sweep_10k_parent_rss_mb']:.0f} MB, "
              f"+{res['sweep_10k_parent_rss_growth_after_1000_runs_mb']:.1f} MB after 1000 runs")  # fmt: skip
    print(f"load       : {res['load_average_start']} -> {res['load_average_end']}; written {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
