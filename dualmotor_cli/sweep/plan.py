"""Planning: resolve every run (cheaply: files read once, sections validated once), identify it by its
configuration's hash, and give it its summary columns.

:class:`Resolver` is :func:`runner.resolve` for many runs of a few experiments: the experiment's YAML files are
composed once per sweep (``runner.resolve`` reads and parses six files, 11-17 ms a run), and each section is
validated once per distinct content (a grid over one rack key validates the other six sections once).  It
returns the same :class:`runner.RunConfig` as ``runner.resolve`` (``tests/sweep/test_sweep_plan.py`` checks
it run by run on the thesis suite).
"""

from __future__ import annotations

import copy
import json
import os
from collections import OrderedDict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from .. import config as cfgmod
from .. import runner
from ..config import ConfigError, parse_set
from ..setting import configured_case, control_setting
from .executors import error_line
from .spec import ID_COLUMNS, STRATEGY_PLACEHOLDER, RunSpec


class Resolver:
    """Resolve runs like :func:`runner.resolve` with the YAML files composed once per experiment.

    ``cache_size`` bounds the validated sections kept (distinct contents), so memory stays flat over a long
    sweep whose every run differs in one section.
    """

    def __init__(self, exp_dir: str | os.PathLike | None = None, cache_size: int = 512):
        self.exp_dir = exp_dir
        self.cache_size = cache_size
        self._bases: dict[str, tuple[dict, dict]] = {}
        self._sections: OrderedDict[tuple[str, str], Any] = OrderedDict()
        self._sets: dict[str, tuple[tuple[str, ...], Any]] = {}  # --set text -> parsed (parse_set runs YAML)

    def _base(self, experiment: str) -> tuple[dict, dict]:
        if experiment not in self._bases:
            self._bases[experiment] = cfgmod.compose(runner.run_files(experiment, exp_dir=self.exp_dir))
        return self._bases[experiment]

    def _parsed(self, expr: str) -> tuple[tuple[str, ...], Any]:
        hit = self._sets.get(expr)
        if hit is None:
            path, value = parse_set(expr)
            hit = self._sets[expr] = (tuple(path), value)
            if len(self._sets) > 4 * self.cache_size:
                self._sets.pop(next(iter(self._sets)))
        return hit

    def _apply(self, merged: dict, sets: Sequence[str]) -> dict | None:
        """``config.apply_sets(merged, sets)`` without provenance, copying only the mappings on the sets' paths
        (the rest is shared with ``merged``, which nothing modifies); None where ``apply_sets`` would raise."""
        out = dict(merged)
        copied: set[int] = {id(out)}
        for expr in sets:
            try:
                path, value = self._parsed(expr)
            except ConfigError:
                return None
            node = out
            for seg in path[:-1]:
                child = node.get(seg)
                if child is None:
                    child = {}
                elif not isinstance(child, dict):
                    return None
                elif id(child) not in copied:
                    child = dict(child)
                copied.add(id(child))
                node[seg] = child
                node = child
            node[path[-1]] = copy.deepcopy(value)
        return out

    def resolve(self, experiment: str, sets: Sequence[str] = ()) -> runner.RunConfig:
        """The run's configuration; raises :class:`ConfigError` exactly as ``runner.resolve`` would.

        The fast path applies the overrides without provenance (it only names files in messages); any problem
        is then reported by the exact path, ``config.apply_sets`` and ``config.validate`` with provenance.
        """
        merged, base_prov = self._base(experiment)
        data = self._apply(merged, sets)
        if data is not None:
            try:
                return self._validated(experiment, data, None)
            except ConfigError:
                pass
        prov = dict(base_prov)
        data = cfgmod.apply_sets(merged, list(sets), prov)
        return self._validated(experiment, data, prov)

    def _validated(self, experiment: str, data: dict, prov: dict | None) -> runner.RunConfig:
        schema = runner.SCHEMA
        if any(k not in schema for k in data):
            cfgmod.validate(data, schema, prov)  # raises the unknown-section error
        sections: dict[str, Any] = {}
        missing: dict[str, tuple[str, str] | None] = {}
        for name in schema:
            try:
                key = (name, json.dumps(data.get(name), sort_keys=True))
            except (TypeError, ValueError):  # not JSON-able (YAML dates, odd keys): validate every time
                key = None
            inst = self._sections.get(key) if key is not None else None
            if inst is None:
                missing[name] = key
            else:
                self._sections.move_to_end(key)
                sections[name] = inst
        if missing:
            sub = {n: data[n] for n in missing if n in data}
            got = cfgmod.validate(sub, {n: schema[n] for n in missing}, prov)
            for name, key in missing.items():
                sections[name] = got[name]
                if key is not None:
                    self._sections[key] = got[name]
            while len(self._sections) > self.cache_size:
                self._sections.popitem(last=False)
        return runner.RunConfig(experiment=experiment, **{n: sections[n] for n in schema})


@dataclass
class PlannedRun:
    """A run resolved (or not: ``error``) and placed: its identifying columns, its varied columns and directory."""

    index: int
    spec: RunSpec
    ids: dict
    cfg: runner.RunConfig | None = None
    run_dir: Path | None = None
    error: str | None = None
    columns: dict = field(default_factory=dict)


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
    if cfg is not None:  # the classifier the report reads these columns back with (dualmotor_cli.setting)
        setting = control_setting(cfg)
        lam, sign, init = setting.switching, setting.sign, configured_case(cfg)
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


def varied_columns(specs: Iterable[RunSpec]) -> list[str]:
    """The summary's columns for what the runs vary, in the order first met: variant dimensions (those not
    named like an identifying column), varied configuration keys, then the specs' own columns."""
    cols: dict[str, None] = {}
    for spec in specs:
        for dim, _ in spec.variants:
            if dim not in ID_COLUMNS:
                cols[dim] = None
        for key in spec.varied:
            cols[key] = None
        for name, _ in spec.columns:
            cols[name] = None
    return list(cols)


_MISSING = object()


def config_value(cfg: runner.RunConfig, key: str) -> Any:
    """The resolved value of a dotted key (as ``config.yaml`` holds it), None if the configuration has none.

    ``strategy.NAME.x`` has a value only for the active strategy (``config.yaml`` holds only its section).
    """
    parts = key.replace(STRATEGY_PLACEHOLDER, cfg.strategy.name).split(".")
    obj: Any = cfg
    for i, part in enumerate(parts):
        if isinstance(obj, runner.StrategyConfig):
            if part == "name" and i == len(parts) - 1:
                return obj.name
            if part != obj.name:
                return None
            obj = obj.params
            continue
        obj = obj.get(part, _MISSING) if isinstance(obj, dict) else getattr(obj, part, _MISSING)
        if obj is _MISSING:
            return None
    return cfgmod.to_plain(obj)


def _given_value(spec: RunSpec, key: str) -> Any:
    """The value a run's overrides give ``key`` (the last one wins), for runs that do not resolve."""
    value = None
    for s in spec.sets:
        k, _, text = s.partition("=")
        if k.strip() == key:
            try:
                value = parse_set(s)[1]
            except ConfigError:
                value = text
    return value


def run_columns(spec: RunSpec, cfg: runner.RunConfig | None, columns: Sequence[str]) -> dict:
    """The run's value of each varied column: its variant label, its resolved value of a key, or its own."""
    labels = dict(spec.variants)
    own = dict(spec.columns)
    out = {}
    for c in columns:
        if c in own:
            out[c] = own[c]
        elif c in labels:
            out[c] = labels[c]
        elif "." in c:
            out[c] = config_value(cfg, c) if cfg is not None else _given_value(spec, c)
        else:
            out[c] = None
    return out


class Planner:
    """Plans runs one at a time (so a sweep can start running before it has planned its last run).

    ``{strategy}`` in a run's overrides is replaced by its active strategy's name, found by resolving the run
    without the overrides that contain it.  A run that resolves to the configuration of an earlier one is a
    duplicate (:meth:`plan` returns None and counts it).
    """

    def __init__(self, out_dir: str | os.PathLike, *, exp_dir=None, columns: Sequence[str] = (), resolver=None):
        self.out_dir = Path(out_dir)
        self.resolver = resolver or Resolver(exp_dir)
        self.columns = list(columns)
        self.duplicates: list[RunSpec] = []
        self._seen: set[str] = set()
        self._active: dict[tuple, str] = {}
        self._next = 0

    def resolve(self, spec: RunSpec) -> tuple[RunSpec, runner.RunConfig]:
        sets = list(spec.sets)
        if any(STRATEGY_PLACEHOLDER in s for s in sets):
            base = tuple(s for s in sets if STRATEGY_PLACEHOLDER not in s)
            key = (spec.experiment, base)
            if key not in self._active:
                self._active[key] = self.resolver.resolve(spec.experiment, base).strategy.name
            spec = replace(spec, sets=tuple(s.replace(STRATEGY_PLACEHOLDER, self._active[key]) for s in sets))
        return spec, self.resolver.resolve(spec.experiment, spec.sets)

    def plan(self, spec: RunSpec) -> PlannedRun | None:
        cfg = error = None
        try:
            spec, cfg = self.resolve(spec)
        except ConfigError as exc:
            error = str(exc)
        except (ValueError, TypeError, OSError) as exc:
            error = error_line(exc)
        run = PlannedRun(self._next, spec, identity_columns(spec, cfg), cfg, error=error)
        if cfg is not None:
            run.run_dir = runner.run_dir(cfg, self.out_dir)
            if run.run_dir.name in self._seen:
                self.duplicates.append(spec)
                return None
            self._seen.add(run.run_dir.name)
        run.columns = run_columns(spec, cfg, self.columns)
        self._next += 1
        return run


def plan(
    specs: Sequence[RunSpec], out_dir: str | os.PathLike, *, exp_dir=None
) -> tuple[list[PlannedRun], list[RunSpec]]:
    """Resolve every run; returns the planned runs and the specs dropped as duplicates of an earlier run.

    A run whose configuration does not resolve keeps its :class:`ConfigError` as ``error`` (it becomes a
    failed row).
    """
    planner = Planner(out_dir, exp_dir=exp_dir, columns=varied_columns(specs))
    planned = [run for run in map(planner.plan, specs) if run is not None]
    return planned, planner.duplicates
