"""The cached resolver: :func:`.config.resolve` for many runs of a few experiments.

:class:`Resolver`: the experiment's YAML files are composed once per sweep (``run.resolve`` reads and parses
six files, 11-17 ms a run), and each section is validated once per distinct content (a grid over one rack key
validates the other six sections once).  It returns the same :class:`.config.RunConfig` as ``run.resolve``
(``tests/sweep/test_sweep_plan.py`` checks it run by run on the thesis suite).  :func:`config_value` reads a
dotted key back from a resolved configuration.
"""

from __future__ import annotations

import copy
import json
import math
import os
from collections import OrderedDict
from collections.abc import Sequence
from typing import Any

from .. import config as cfgmod
from ..config import ConfigError, parse_set
from . import config as runcfg

#: Placeholder in a variant's ``--set`` overrides for the name of the run's active strategy.
STRATEGY_PLACEHOLDER = "{strategy}"


class Resolver:
    """Resolve runs like :func:`.config.resolve` with the YAML files composed once per experiment.

    ``cache_size`` bounds the validated sections kept (distinct contents), so memory stays flat over a long
    sweep whose every run differs in one section.
    """

    def __init__(self, exp_dir: str | os.PathLike | None = None, cache_size: int = 512):
        self.exp_dir = exp_dir
        self.cache_size = cache_size
        self._bases: dict[str, tuple[dict, dict]] = {}
        self._sections: OrderedDict[tuple[str, str], Any] = OrderedDict()
        self._sets: dict[str, tuple[tuple[str, ...], Any]] = {}  # --set text -> parsed (parse_set runs YAML)
        self._last: dict[str, tuple[dict, Any]] = {}  # section -> (its data, instance) last validated in full

    def _base(self, experiment: str) -> tuple[dict, dict]:
        if experiment not in self._bases:
            self._bases[experiment] = cfgmod.compose(runcfg.yaml_files(experiment, exp_dir=self.exp_dir))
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

    def resolve(self, experiment: str, sets: Sequence[str] = ()) -> runcfg.RunConfig:
        """The run's configuration; raises :class:`ConfigError` exactly as ``run.resolve`` would.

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

    def _validated(self, experiment: str, data: dict, prov: dict | None) -> runcfg.RunConfig:
        schema = runcfg.SCHEMA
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
            for name in list(missing):
                inst = self._by_difference(name, data.get(name), schema[name], prov)
                if inst is not None:
                    sections[name] = inst
                    if missing[name] is not None:
                        self._sections[missing[name]] = inst
                    del missing[name]
        if missing:
            sub = {n: data[n] for n in missing if n in data}
            got = cfgmod.validate(sub, {n: schema[n] for n in missing}, prov)
            for name, key in missing.items():
                sections[name] = got[name]
                if key is not None:
                    self._sections[key] = got[name]
                if isinstance(data.get(name), dict):
                    self._last[name] = (data[name], got[name])
            while len(self._sections) > self.cache_size:
                self._sections.popitem(last=False)
        return runcfg.RunConfig(experiment=experiment, **{n: sections[n] for n in schema})

    def _by_difference(self, name: str, raw: Any, entry: Any, prov: dict | None) -> Any:
        """The section ``name`` validated from the last one validated in full, re-validating only the keys whose
        values differ (a grid over one rack key re-validated the hundred others each run: a third of the sweep
        parent's time).  ``validate_section`` gives the other keys the last instance's values, which are what
        validating them again gives (the same type and value, -0.0 apart from 0.0), and builds the instance as
        before, its own checks included.  None where this does not apply (the section validated in full)."""
        last = self._last.get(name)
        if last is None or not isinstance(raw, dict) or not isinstance(entry, type):
            return None
        last_raw, last_inst = last
        if raw.keys() != last_raw.keys():
            return None
        changed = {k: v for k, v in raw.items() if not _same_value(v, last_raw[k])}
        if not changed or len(changed) > 8:
            return None
        return cfgmod.validate_section(changed, entry, prefix=name, provenance=prov, defaults=last_inst)


_MISSING = object()

_PLAIN_SCALARS = (str, int, bool, type(None))


def _same_value(a: Any, b: Any) -> bool:
    """True if ``a`` and ``b`` validate alike: the same type and value (floats to the sign of zero; a mapping or
    list by its JSON text, which tells 1 from 1.0)."""
    if type(a) is not type(b):
        return False
    if type(a) is float:
        return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)
    if type(a) in _PLAIN_SCALARS:
        return a == b
    try:
        return a == b and json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    except (TypeError, ValueError):
        return False


def config_value(cfg: runcfg.RunConfig, key: str) -> Any:
    """The resolved value of a dotted key (as ``config.yaml`` holds it), None if the configuration has none.

    ``strategy.NAME.x`` has a value only for the active strategy (``config.yaml`` holds only its section).
    """
    parts = key.replace(STRATEGY_PLACEHOLDER, cfg.strategy.name).split(".")
    obj: Any = cfg
    for i, part in enumerate(parts):
        if isinstance(obj, runcfg.StrategyConfig):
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
