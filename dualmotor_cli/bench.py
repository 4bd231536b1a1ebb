"""Benchmark of the simulation core (``make bench``): throughput figures, written to ``results/bench.json``.

Measured after compilation (the numba cache is warmed first), best of several repetitions:

- ``substeps_per_second_single``: rack substeps per wall-clock second of one 10 s step run on one core;
- ``x_real_time_single``: simulated seconds per wall-clock second for that run;
- ``scenario_seconds_per_second_batch``: a batch of 256 step scenarios (gaps and distances varied) run on
  threads over all cores, in simulated seconds per wall-clock second, beside the same batch on one thread.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import sys
import time
from pathlib import Path

import numba
import numpy as np

from . import runner
from .fileio import atomic_write_json
from .sim import run_batch, run_prepared


def _best(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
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
    """Copies with their own output and state arrays (a run's memory is updated in place)."""
    return [dataclasses.replace(r, mem=r.mem.copy(), out=np.empty_like(r.out)) for r in runs]


def run_bench(batch_size: int = 256, repeat: int = 5, jobs: int | None = None) -> dict:
    """Measure the figures (see module docstring) and return them as a dict."""
    cfg = runner.resolve("step")
    single = runner.prepare_run(cfg)
    run_prepared(_fresh([single])[0])  # compile or load the cached core
    n_samples = single.traj.shape[0]
    duration_s = (n_samples - 1) * 1e-3
    t_single = _best(lambda: run_prepared(_fresh([single])[0]), repeat)

    runs = _batch(batch_size)
    jobs = jobs or os.cpu_count() or 1
    sim_seconds = sum((r.traj.shape[0] - 1) * 1e-3 for r in runs)
    t_batch_1 = _best(lambda: run_batch(_fresh(runs), jobs=1), max(1, repeat // 2))
    t_batch_n = _best(lambda: run_batch(_fresh(runs), jobs=jobs), max(1, repeat // 2))

    return {
        "command": " ".join([Path(sys.argv[0]).name, *sys.argv[1:]]) or "python -m dualmotor_cli.bench",
        "experiment": "step (figure 6.2, default rack, 10 s, strategy none)",
        "substeps_per_sample": single.substeps,
        "substeps_per_second_single": n_samples * single.substeps / t_single,
        "x_real_time_single": duration_s / t_single,
        "wall_s_single": t_single,
        "batch_size": batch_size,
        "jobs": jobs,
        "scenario_seconds_per_second_batch": sim_seconds / t_batch_n,
        "scenario_seconds_per_second_batch_one_thread": sim_seconds / t_batch_1,
        "batch_speedup": t_batch_1 / t_batch_n,
        "cpu_count": os.cpu_count(),
        "machine": platform.machine(),
        "python": platform.python_version(),
        "numba": numba.__version__,
        "numpy": np.__version__,
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m dualmotor_cli.bench", description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=256, help="scenarios in the batch (default 256)")
    ap.add_argument("--repeat", type=int, default=5, help="repetitions; the best counts (default 5)")
    ap.add_argument("--jobs", type=int, default=None, help="threads for the batch (default: all cores)")
    ap.add_argument("--out", type=Path, default=Path("results/bench.json"))
    args = ap.parse_args(argv)
    res = run_bench(args.batch, args.repeat, args.jobs)
    res["command"] = "python -m dualmotor_cli.bench " + " ".join(argv if argv is not None else sys.argv[1:])
    atomic_write_json(args.out, res)
    compiled_rate = 5e7  # C -O2 loop of a comparable rack model on one core of this machine (issue 2)
    print(f"single run : {res['substeps_per_second_single']:.3g} substeps/s "
          f"({res['substeps_per_second_single'] / compiled_rate:.2f} of the 5e7/s compiled reference), "
          f"{res['x_real_time_single']:.0f}x real time")  # fmt: skip
    print(f"batch      : {res['scenario_seconds_per_second_batch']:.0f} scenario-s/s on {res['jobs']} threads, "
          f"{res['batch_speedup']:.2f}x the one-thread batch")  # fmt: skip
    print(f"written    : {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
