"""A run's configuration: the sections' schema (:data:`SCHEMA`, :class:`RunConfig`) and its resolution from the
experiment's YAML files, a rack profile, ``--config`` files and ``--set`` overrides (:func:`resolve`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .. import config as cfgmod
from .. import experiments as expmod
from ..config import ConfigError
from ..constants import THESIS_SETTLING_BAND_MM, TOP_SPEED_MM_S
from ..control.params import PRESETS, ControllerParams
from ..defaults import from_yaml, param
from ..rack.params import RackParams

# numpy, pandas, the trajectories, scenarios, metrics, strategies and the numba core (sim) are imported where a
# run needs them: resolving a configuration (``dualmotor list parameters rack``, the CLI's option checks) must
# not pay for them (numpy alone takes 0.2 s to import, numba with scipy a second).
if TYPE_CHECKING:
    from ..scenarios import OpenLoopParams, ScenarioParams
    from ..trajectories import TrajectorySpec


def _f(default, unit, doc, **bounds):
    return field(default=default, metadata={"unit": unit, "doc": doc, **bounds})


@dataclass(frozen=True)
@from_yaml("simulation")
class SimulationParams:
    """How the rack is integrated and for how long (defaults: ``experiments/simulation.yaml``)."""

    duration_s: float = param("s", "simulated time", gt=0, max=3600)
    substeps: int = param("", "rack integration substeps per 1 ms sample", min=1, max=1000)


@dataclass(frozen=True)
class AnalysisParams:
    """Experiment-specific metrics computed after the run (thesis chapter 6; definitions in docs/chapter6.md).

    The region IAE is computed for every run with a stationary point after a motion; the disturbance and
    backlash-traversal metrics for every run whose force is applied and removed; the limit-cycle and stiffness
    metrics when switched on here (``experiments/limit-cycle.yaml``, ``experiments/stiffness.yaml``).
    """

    settling_band_mm: float = _f(
        THESIS_SETTLING_BAND_MM,
        "mm",
        "settling band of settling_time_s and the disturbance metrics (thesis 6.2)",
        gt=0,
    )
    region_delta_v_mm_s: float = _f(1.0, "mm/s", "switching region: |v_traj| below this (λ_v's δ_vmax)", gt=0)
    region_delta_p_mm: float | None = _f(
        None, "mm", "switching region: |s_traj - p_traj| below this (λ_s's δ_pmax; null: controller δ_2)", gt=0
    )
    region_margin_s: float = _f(0.0, "s", "widen the switching region by this on both sides", min=0)
    limit_cycle_from_s: float | None = _f(
        None, "s", "limit-cycle metrics (lc_*) of p_mm from this time on (null: not computed)", min=0
    )
    stiffness: bool = _f(False, "", "stiffness metrics over the force ramp t_on_s..t_on_s + rise_s")


@dataclass(frozen=True)
class StrategyConfig:
    """The compensation strategy that decides the motor torques, and its parameters."""

    name: str
    params: Any

    def plain(self) -> dict:
        return {"name": self.name, self.name: cfgmod.to_plain(self.params)}


def _validate_strategy(data: Mapping, prefix: str, provenance) -> StrategyConfig:
    """``strategy: {name: NAME, NAME: {params}, OTHER: {...}}``: params of inactive strategies are checked too."""
    from ..strategies import REGISTRY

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
        section, tunable = cfgmod.split_tunable(section)  # the tuner's ranges: checked here, not a parameter
        cfgmod.validate_tunable(
            tunable, REGISTRY[key].params_cls, prefix=f"{prefix}.{key}.{cfgmod.TUNABLE_KEY}", provenance=provenance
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


def _validate_trajectory(data: Mapping, prefix: str, provenance):
    from ..trajectories import TrajectorySpec

    spec = cfgmod.validate_section(data, TrajectorySpec, prefix=prefix, provenance=provenance)
    if spec.kind == "velocity_step":  # the velocity loop's step: a reference the drives can reach
        key = f"{prefix}.velocity_mm_s"
        v = spec.velocity_mm_s
        if v is None:
            raise ConfigError(
                "a velocity step needs a reference (trajectory.velocity_mm_s), got none",
                key=key,
                source=cfgmod.source_for(key, provenance),
            )
        if not math.isfinite(v) or abs(v) > TOP_SPEED_MM_S:
            raise ConfigError(
                f"must be at most the top speed {TOP_SPEED_MM_S:g} mm/s in size, got {v!r}",
                key=key,
                source=cfgmod.source_for(key, provenance),
            )
    return spec


def _validate_scenario(data: Mapping, prefix: str, provenance):
    from ..scenarios import ScenarioParams

    return cfgmod.validate_section(data, ScenarioParams, prefix=prefix, provenance=provenance)


def _validate_open_loop(data: Mapping, prefix: str, provenance):
    from ..scenarios import OpenLoopParams

    return cfgmod.validate_section(data, OpenLoopParams, prefix=prefix, provenance=provenance)


#: Section -> its frozen dataclass, or a validator ``(data, prefix, provenance) -> instance`` (strategy: by its
#: name; controller: preset applied; trajectory, scenario: their modules, which need numpy, imported on use).
SCHEMA = {
    "rack": RackParams,
    "controller": _validate_controller,
    "trajectory": _validate_trajectory,
    "strategy": _validate_strategy,
    "scenario": _validate_scenario,
    "open_loop": _validate_open_loop,
    "simulation": SimulationParams,
    "analysis": AnalysisParams,
}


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
    analysis: AnalysisParams = AnalysisParams()
    open_loop: OpenLoopParams | None = None  # None or kind none: the controller drives

    def plain(self) -> dict:
        """The resolved configuration as plain YAML-able data (what ``config.yaml`` holds).

        The ``analysis`` section (which metrics are computed, not how the rack moves) is included only when it
        differs from its defaults, and ``open_loop`` only when it drives the motors, so runs without either keep
        their configuration and hash.  Computed once (the
        configuration is frozen; a sweep asked for it three times a run, for the hash, the worker's
        ``config.yaml`` and the summary): the dict returned is shared, not to be modified.
        """
        out = self.__dict__.get("_plain")
        if out is not None:
            return out
        out = {
            "rack": cfgmod.to_plain(self.rack),
            "controller": cfgmod.to_plain(self.controller),
            "trajectory": cfgmod.to_plain(self.trajectory),
            "strategy": self.strategy.plain(),
            "scenario": cfgmod.to_plain(self.scenario),
            "simulation": cfgmod.to_plain(self.simulation),
        }
        if self.analysis != AnalysisParams():
            out["analysis"] = cfgmod.to_plain(self.analysis)
        if self.open_loop is not None and self.open_loop.kind != "none":  # runs without keep their hash
            out["open_loop"] = cfgmod.to_plain(self.open_loop)
        self.__dict__["_plain"] = out  # beside the frozen fields: not compared, not in repr, pickled with it
        return out

    def hash(self) -> str:
        """The configuration's hash (:func:`config.config_hash` of the experiment and :meth:`plain`), computed once."""
        h = self.__dict__.get("_hash")
        if h is None:
            h = self.__dict__["_hash"] = cfgmod.config_hash({"experiment": self.experiment, **self.plain()})
        return h


def yaml_files(
    experiment: str | None,
    config_files: Sequence[str | os.PathLike] = (),
    *,
    rack: str | None = None,
    exp_dir: str | os.PathLike | None = None,
) -> list[Path]:
    """The YAML files of a run in the order they are merged.

    The base files (:data:`experiments.BASE_FILES`), the rack profile ``experiments/racks/<rack>.yaml``
    (``--rack``), the experiment's file ``experiments/<experiment>.yaml`` (none if ``experiment`` is None), then
    ``config_files``.
    """
    d = expmod.experiments_dir(exp_dir)
    files = [d / f for f in expmod.BASE_FILES if (d / f).is_file()]
    if rack is not None:
        files.append(expmod.get_rack(rack, d).path)
    if experiment is not None:
        files.append(expmod.get(experiment, d).path)
    return files + [Path(f) for f in config_files]


def compose_config(
    experiment: str | None,
    config_files: Sequence[str | os.PathLike] = (),
    sets: Sequence[str] = (),
    *,
    rack: str | None = None,
    exp_dir: str | os.PathLike | None = None,
) -> tuple[dict, cfgmod.Provenance]:
    """The composed, not yet validated configuration (:func:`yaml_files` merged, ``sets`` last) and its
    provenance (which file or ``--set`` gave each key)."""
    return cfgmod.compose(yaml_files(experiment, config_files, rack=rack, exp_dir=exp_dir), sets)


def resolve(
    experiment: str,
    config_files: Sequence[str | os.PathLike] = (),
    sets: Sequence[str] = (),
    *,
    exp_dir: str | os.PathLike | None = None,
    rack: str | None = None,
) -> RunConfig:
    """Compose and validate the configuration of one run.

    Files are merged in order: the base files, the rack profile ``experiments/racks/<rack>.yaml`` if ``rack``
    is given, ``experiments/<experiment>.yaml``, then ``config_files``; ``sets`` (``key.path=value``) override
    last.

    Raises
    ------
    ConfigError
        One line naming the key and the file for an unknown key, a wrong type or an impossible value (or an
        unknown experiment or rack profile).
    """
    merged, prov = compose_config(experiment, config_files, sets, rack=rack, exp_dir=exp_dir)
    sections = cfgmod.validate(merged, SCHEMA, prov)
    return RunConfig(experiment=experiment, **sections)


def _unchecked(data: Mapping, prefix: str, provenance) -> None:
    return None


def resolve_section(
    section: str,
    experiment: str | None = None,
    config_files: Sequence[str | os.PathLike] = (),
    sets: Sequence[str] = (),
    *,
    rack: str | None = None,
    exp_dir: str | os.PathLike | None = None,
) -> Any:
    """One section of the configuration in effect, validated: what ``dualmotor list parameters`` shows.

    Composed like :func:`resolve` (``experiment`` None: the base files only); only ``section`` is validated,
    so listing the rack needs neither the strategies nor the simulation core.  ``strategy`` gives a
    :class:`StrategyConfig`, ``controller`` its :class:`ControllerParams` with the preset applied.
    """
    if section not in SCHEMA:
        raise ConfigError(f"unknown section {section!r}; known: {', '.join(SCHEMA)}")
    merged, prov = compose_config(experiment, config_files, sets, rack=rack, exp_dir=exp_dir)
    schema = {name: (entry if name == section else _unchecked) for name, entry in SCHEMA.items()}
    return cfgmod.validate(merged, schema, prov)[section]


def default_rack(exp_dir: str | os.PathLike | None = None, *, rack: str | None = None) -> RackParams:
    """The default rack: ``rack.yaml`` of the experiments directory (then the profile ``rack``, ``--rack``), as
    every run composes it -- no experiment file sets rack keys, so it is every experiment's rack.

    For the package's own experiments directory it is ``RackParams()`` (the dataclass reads its defaults from the
    same file, :mod:`dualmotor_cli.defaults`); ``tests/run/test_runner.py`` checks that the two agree.
    """
    return resolve_section("rack", None, rack=rack, exp_dir=exp_dir)


def strategies_in_effect(
    experiment: str | None = None,
    config_files: Sequence[str | os.PathLike] = (),
    sets: Sequence[str] = (),
    *,
    rack: str | None = None,
    exp_dir: str | os.PathLike | None = None,
) -> tuple[str, dict[str, Any]]:
    """The active strategy's name and every registered strategy's parameters as composed (base files, ...)."""
    from ..strategies import REGISTRY

    active = resolve_section("strategy", experiment, config_files, sets, rack=rack, exp_dir=exp_dir)
    merged, prov = compose_config(experiment, config_files, sets, rack=rack, exp_dir=exp_dir)
    data = merged.get("strategy") or {}
    params = {
        name: cfgmod.validate_section(
            cfgmod.split_tunable(data.get(name))[0], s.params_cls, prefix=f"strategy.{name}", provenance=prov
        )
        for name, s in REGISTRY.items()
    }
    return active.name, params
