"""The orchestrator: configuration -> parameters -> trajectory -> simulation -> metrics -> result files.

Library use (the CLI calls exactly this)::

    from dualmotor_cli import runner
    cfg = runner.resolve("step", sets=["rack.gap_motor1_um=200"])
    ts, metrics = runner.simulate_run(cfg)           # in memory
    result = runner.run_experiment("step")           # and written under results/
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from . import config as cfgmod
from .config import ConfigError
from .control.params import PRESETS, ControllerParams, controller_numeric
from .fileio import atomic_dir, json_safe
from .metrics import compute_metrics
from .rack.params import RackParams, rack_numeric
from .scenarios import ScenarioParams, force_profile_n, force_sign
from .sim import COLUMNS, PreparedRun, prepare, run_prepared
from .strategies import REGISTRY, get_strategy
from .trajectories import TrajectorySpec, sample_trajectory, trajectory_end_s


def _f(default, unit, doc, **bounds):
    return field(default=default, metadata={"unit": unit, "doc": doc, **bounds})


@dataclass(frozen=True)
class SimulationParams:
    """How the rack is integrated and for how long."""

    duration_s: float = _f(10.0, "s", "simulated time", gt=0, max=3600)
    substeps: int = _f(20, "", "rack integration substeps per 1 ms sample", min=1, max=1000)


@dataclass(frozen=True)
class StrategyConfig:
    """The compensation strategy that decides the motor torques, and its parameters."""

    name: str
    params: Any

    def plain(self) -> dict:
        return {"name": self.name, self.name: cfgmod.to_plain(self.params)}


def _validate_strategy(data: Mapping, prefix: str, provenance) -> StrategyConfig:
    """``strategy: {name: NAME, NAME: {params}, OTHER: {...}}``: params of inactive strategies are checked too."""
    name = data.get("name", "none")
    if name not in REGISTRY:
        raise ConfigError(
            f"unknown strategy {name!r}; known: {', '.join(REGISTRY)}",
            key=f"{prefix}.name",
            source=cfgmod.source_for(f"{prefix}.name", provenance),
        )
    params = None
    for key, section in data.items():
        if key == "name":
            continue
        if key not in REGISTRY:
            raise ConfigError(
                f"unknown key {key!r}: expected 'name' or a strategy section ({', '.join(REGISTRY)})",
                key=f"{prefix}.{key}",
                source=cfgmod.source_for(f"{prefix}.{key}", provenance),
            )
        inst = cfgmod.validate_section(
            section, REGISTRY[key].params_cls, prefix=f"{prefix}.{key}", provenance=provenance
        )
        if key == name:
            params = inst
    if params is None:
        params = REGISTRY[name].params_cls()
    return StrategyConfig(name, params)


def _validate_controller(data: Mapping, prefix: str, provenance) -> ControllerParams:
    data = cfgmod.apply_preset(data, PRESETS, prefix=prefix, provenance=provenance)
    return cfgmod.validate_section(data, ControllerParams, prefix=prefix, provenance=provenance)


SCHEMA = {
    "rack": RackParams,
    "controller": _validate_controller,
    "trajectory": TrajectorySpec,
    "strategy": _validate_strategy,
    "scenario": ScenarioParams,
    "simulation": SimulationParams,
}

#: Files under ``experiments/`` every run starts from, in this order; the experiment's own file comes after.
BASE_FILES = ("rack.yaml", "controller.yaml", "strategy.yaml", "scenario.yaml", "simulation.yaml")


@dataclass(frozen=True)
class RunConfig:
    """A fully resolved, validated run: everything needed to reproduce it."""

    experiment: str
    rack: RackParams
    controller: ControllerParams
    trajectory: TrajectorySpec
    strategy: StrategyConfig
    scenario: ScenarioParams
    simulation: SimulationParams

    def plain(self) -> dict:
        """The resolved configuration as plain YAML-able data (what ``config.yaml`` holds)."""
        return {
            "rack": cfgmod.to_plain(self.rack),
            "controller": cfgmod.to_plain(self.controller),
            "trajectory": cfgmod.to_plain(self.trajectory),
            "strategy": self.strategy.plain(),
            "scenario": cfgmod.to_plain(self.scenario),
            "simulation": cfgmod.to_plain(self.simulation),
        }

    def hash(self) -> str:
        return cfgmod.config_hash({"experiment": self.experiment, **self.plain()})


def experiments_dir(path: str | os.PathLike | None = None) -> Path:
    """Where the experiment YAML files are: ``path``, ``$DUALMOTOR_EXPERIMENTS``, ``./experiments`` or the repo's."""
    for cand in (path, os.environ.get("DUALMOTOR_EXPERIMENTS"), "experiments"):
        if cand and Path(cand).is_dir():
            return Path(cand)
    repo = Path(__file__).resolve().parent.parent / "experiments"
    if repo.is_dir():
        return repo
    raise ConfigError(f"no experiments directory found (looked for {path or './experiments'})")


def experiment_names(exp_dir: str | os.PathLike | None = None) -> list[str]:
    """Experiments that can be run: every ``experiments/*.yaml`` that is not a base file."""
    d = experiments_dir(exp_dir)
    return sorted(p.stem for p in d.glob("*.yaml") if p.name not in BASE_FILES)


def resolve(
    experiment: str,
    config_files: Sequence[str | os.PathLike] = (),
    sets: Sequence[str] = (),
    *,
    exp_dir: str | os.PathLike | None = None,
) -> RunConfig:
    """Compose and validate the configuration of one run.

    Files are merged in order: the base files, ``experiments/<experiment>.yaml``, then ``config_files``;
    ``sets`` (``key.path=value``) override last.

    Raises
    ------
    ConfigError
        One line naming the key and the file for an unknown key, a wrong type or an impossible value.
    """
    d = experiments_dir(exp_dir)
    exp_file = d / f"{experiment}.yaml"
    if not exp_file.is_file():
        raise ConfigError(f"unknown experiment {experiment!r}; known: {', '.join(experiment_names(d))}")
    files = [d / f for f in BASE_FILES if (d / f).is_file()] + [exp_file, *map(Path, config_files)]
    merged, prov = cfgmod.compose(files, sets)
    sections = cfgmod.validate(merged, SCHEMA, prov)
    return RunConfig(experiment=experiment, **sections)


def trajectory_array(samples) -> np.ndarray:
    """(N, 5) array p, v, a, j, s_traj for the core; undefined jerk (NaN) becomes 0 (unused by the loop)."""
    j = np.nan_to_num(samples.j_mm_s3, nan=0.0)
    return np.column_stack([samples.p_mm, samples.v_mm_s, samples.a_mm_s2, j, samples.s_mm])


def prepare_run(cfg: RunConfig) -> PreparedRun:
    """Turn a resolved configuration into the packed arrays of the simulation core."""
    samples = sample_trajectory(cfg.trajectory, cfg.simulation.duration_s)
    return prepare(
        rack_numeric(cfg.rack),
        controller_numeric(cfg.controller),
        get_strategy(cfg.strategy.name),
        cfg.strategy.params,
        trajectory_array(samples),
        f_ext_n=force_profile_n(samples.t_s, cfg.scenario),
        substeps=cfg.simulation.substeps,
        f_sign=force_sign(cfg.scenario),
    )


def simulate_run(cfg: RunConfig) -> tuple[pd.DataFrame, dict]:
    """Simulate a resolved run in memory; returns the time series and its metrics.

    Raises
    ------
    SimulationDiverged
        If the integration produced NaN or a runaway state.
    """
    ts = pd.DataFrame(run_prepared(prepare_run(cfg)), columns=list(COLUMNS))
    metrics = compute_metrics(
        ts, trajectory_end_s=trajectory_end_s(cfg.trajectory), delta_v_mm_s=cfg.trajectory.delta_v_mm_s
    )
    return ts, metrics


@dataclass
class RunResult:
    """What a run produced: its configuration, time series, metrics and (if written) its directory."""

    config: RunConfig
    timeseries: pd.DataFrame
    metrics: dict
    path: Path | None = None


def run_dir(cfg: RunConfig, out_root: str | os.PathLike = "results") -> Path:
    """``<out_root>/<experiment>-<hash of the resolved config>``."""
    return Path(out_root) / f"{cfg.experiment}-{cfg.hash()}"


def write_run(result: RunResult, out_root: str | os.PathLike = "results", *, figure: bool = True) -> Path:
    """Write ``timeseries.csv``, ``metrics.json``, ``config.yaml`` and ``figure.png``, all or nothing."""
    from .plotting import figure_run, save_figure  # matplotlib only when figures are written

    final = run_dir(result.config, out_root)
    with atomic_dir(final) as tmp:
        result.timeseries.to_csv(tmp / "timeseries.csv", index=False)
        (tmp / "config.yaml").write_text(
            f"# dualmotor resolved configuration of experiment {result.config.experiment!r}\n"
            f"# reproduce: dualmotor run {result.config.experiment} --config {final / 'config.yaml'}\n"
            + cfgmod.dump_yaml(result.config.plain())
        )
        (tmp / "metrics.json").write_text(json.dumps(json_safe(result.metrics), indent=2) + "\n")
        if figure:
            fig = figure_run(result.timeseries, f"{result.config.experiment} ({result.config.strategy.name})")
            save_figure(fig, tmp / "figure.png")
    result.path = final
    return final


def run_experiment(
    experiment: str,
    config_files: Sequence[str | os.PathLike] = (),
    sets: Iterable[str] = (),
    *,
    out_root: str | os.PathLike | None = "results",
    exp_dir: str | os.PathLike | None = None,
    figure: bool = True,
) -> RunResult:
    """Resolve, simulate and (unless ``out_root`` is None) write one experiment run."""
    cfg = resolve(experiment, config_files, list(sets), exp_dir=exp_dir)
    ts, metrics = simulate_run(cfg)
    result = RunResult(cfg, ts, metrics)
    if out_root is not None:
        write_run(result, out_root, figure=figure)
    return result


def command_line() -> str:
    """The command line of this process, for provenance in outputs."""
    return " ".join([Path(sys.argv[0]).name, *sys.argv[1:]])
