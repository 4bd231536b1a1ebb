"""The sweep file: its schema (frozen dataclasses validated by :mod:`dualmotor_cli.config`, like a run's
configuration), the validated :class:`Sweep`, and its expansion into :class:`RunSpec`\\ s.

The file's structure is checked by :func:`config.validate_section` against :class:`SweepFile` (unknown keys,
types, bounds: the same code and the same one-line messages as a run's configuration); what a schema cannot say
(an experiment that exists, a strategy combination the file defines, a ``--set`` that parses, a name usable as
a directory) is checked after it, with :class:`ConfigError`\\ s of the same form.
"""

from __future__ import annotations

import itertools
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from .. import config as cfgmod
from ..config import ConfigError, parse_set

#: Identifying columns of ``summary.csv`` (see :func:`plan.identity_columns`).
ID_COLUMNS = ("experiment", "strategy", "lambda", "sign", "initial_sign", "repetition", "overrides")
#: Columns about the execution of a run; the varied keys come before them, every metric after them.
RUN_COLUMNS = ("status", "error", "log", "run_dir", "elapsed_s")

#: Placeholder in a variant's ``--set`` overrides for the name of the run's active strategy.
STRATEGY_PLACEHOLDER = "{strategy}"
DEFAULT_REPETITION_KEY = "scenario.seed"

Label = str | bool | int | float  # a label may be written as a YAML number or bool (256.9, true)
Sets = list[str] | None  # --set overrides (null: none)


def _f(default, doc, **meta):
    return field(default=default, metadata={"doc": doc, **meta})


@dataclass(frozen=True)
class SweepEntry:
    """One entry of ``experiments``: an experiment and what replaces or adds to the top level's keys for it."""

    experiment: str | None = _f(None, "the experiment's name (the key, in the mapping form)")
    strategies: list[Label] | None = _f(None, "names from the top-level strategies (default: all)")
    variants: dict[str, dict[Label, Sets]] | None = _f(None, "replaces the top-level variants")
    grid: dict[str, list[Any]] | None = _f(None, "replaces the top-level grid")
    sets: Sets = _f(None, "overrides after the top-level sets")
    repetitions: int | None = _f(None, "replaces the top-level repetitions", min=1)


@dataclass(frozen=True)
class SweepFile:
    """The keys of a sweep file (``docs/sweeps.md``)."""

    experiments: list[str | SweepEntry] | dict[str, SweepEntry | None] = _f(
        None, "a list of names or entries, or a mapping name -> entry"
    )
    name: str | None = _f(None, "the output directory's name (default: the file's stem)")
    description: str = _f("", "free text")
    strategies: dict[Label, Sets] | None = _f(None, "named combinations of --set overrides")
    variants: dict[str, dict[Label, Sets]] | None = _f(None, "dimensions; each label is a list of overrides")
    grid: dict[str, list[Any]] | None = _f(None, "key.path -> values (cartesian product)")
    sets: Sets = _f(None, "overrides for every run")
    repetitions: int = _f(1, "runs per combination, k = 0.. -> --set <repetition_key>=k", min=1)
    repetition_key: str = _f(DEFAULT_REPETITION_KEY, "the key the repetition index k is set to")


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
    """A validated sweep file (or one built in code: ``Sweep("name", (Block("step", ("none",)),), {"none": ()})``)."""

    name: str
    blocks: tuple[Block, ...]
    strategies: Mapping[str, tuple[str, ...]]
    description: str = ""
    repetition_key: str = DEFAULT_REPETITION_KEY
    sets: tuple[str, ...] = ()  # common to every run, before the blocks' own
    path: Path | None = None


@dataclass(frozen=True)
class RunSpec:
    """One run before resolution: an experiment and its ``--set`` overrides, with what identifies it.

    ``varied`` are configuration keys whose resolved values get a column of ``summary.csv`` each (grid keys, a
    block's ``sets``); ``columns`` are more columns given by whoever builds the runs (e.g. an ensemble's
    ``member`` and its drawn values), as ``(name, value)``.
    """

    experiment: str
    strategy: str  # the label of the strategy combination in the sweep file
    sets: tuple[str, ...]  # in order: common, block, strategy, variants, grid, repetition, command line
    variants: tuple[tuple[str, str], ...] = ()  # (dimension, label)
    overrides: tuple[str, ...] = ()  # the variant and grid overrides that tell this run from its siblings
    repetition: int = 0
    varied: tuple[str, ...] = ()
    columns: tuple[tuple[str, Any], ...] = ()


def label_text(value: Label) -> str:
    """A label as written in ``summary.csv``: a string as it is, a number or bool as YAML (``256.9``, ``true``)."""
    return value if isinstance(value, str) else render_value(value)


def render_value(value: Any) -> str:
    """A value as the text after ``=`` of a ``--set`` (YAML flow; floats exactly, by ``repr``)."""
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


# ---------------------------------------------------------------------------------------------------------
# What the schema cannot say
# ---------------------------------------------------------------------------------------------------------


class _Checker:
    """Raises the file's ConfigErrors: ``source: key: message``, the format of every configuration error."""

    def __init__(self, path: str | os.PathLike | None):
        self.source = None if path is None else str(path)

    def fail(self, key: str | None, message: str) -> ConfigError:
        return ConfigError(message, key=key, source=self.source)

    def sets(self, value: list[str] | None, key: str) -> tuple[str, ...]:
        out = []
        for i, text in enumerate(value or ()):
            try:
                parse_set(text)
            except ConfigError as exc:
                raise self.fail(f"{key}[{i}]", exc.message) from None
            out.append(text.strip())
        return tuple(out)

    def config_key(self, text: str, key: str) -> str:
        try:
            parse_set(f"{text}=0")
        except ConfigError as exc:
            raise self.fail(key, exc.message) from None
        return text.strip()

    def grid(self, value: Mapping[str, list] | None, key: str) -> tuple[tuple[str, tuple[str, ...]], ...]:
        out = []
        for gkey, values in (value or {}).items():
            item_key = f"{key}.{gkey}"
            self.config_key(gkey, item_key)
            if not values:
                raise self.fail(item_key, "expected a non-empty list of values, got an empty list")
            try:
                rendered = tuple(render_value(v) for v in values)
            except (TypeError, ValueError) as exc:
                raise self.fail(item_key, f"cannot write a value as YAML: {exc}") from None
            out.append((gkey.strip(), rendered))
        return tuple(out)

    def variants(self, value: Mapping[str, Mapping] | None, key: str):
        out = []
        for dim, labels in (value or {}).items():
            dim_key = f"{key}.{dim}"
            if not dim:
                raise self.fail(key, "a variant dimension needs a name")
            if dim in ID_COLUMNS[:1] + ID_COLUMNS[5:] or dim in RUN_COLUMNS or dim == "strategy":
                raise self.fail(dim_key, f"{dim!r} is a column of summary.csv; name the dimension otherwise")
            if not labels:
                raise self.fail(dim_key, "expected at least one label")
            items = [(label_text(lab), self.sets(sets, f"{dim_key}.{lab}")) for lab, sets in labels.items()]
            names = [lab for lab, _ in items]
            if len(set(names)) != len(names):
                raise self.fail(dim_key, f"duplicate label in {names}")
            out.append((dim, tuple(items)))
        return tuple(out)

    def strategy_refs(self, value: list, key: str, table: Mapping[str, tuple[str, ...]]) -> tuple[str, ...]:
        if not value:
            raise self.fail(key, "expected a non-empty list of strategy names, got an empty list")
        names = []
        for i, item in enumerate(value):
            name = label_text(item)
            if name not in table:
                raise self.fail(
                    f"{key}[{i}]", f"unknown strategy combination {name!r}; the sweep has {', '.join(table)}"
                )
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
    from ..experiments import names as experiment_names

    check = _Checker(path)
    provenance = None if path is None else {str(k): str(path) for k in (data if isinstance(data, Mapping) else {})}
    try:
        if not isinstance(data, Mapping):
            raise check.fail(None, f"a sweep file is a mapping, got {type(data).__name__}")
        if data.get("experiments") is None:
            raise check.fail("experiments", "missing required key (a list of experiments or a mapping)")
        f = cfgmod.validate_section(data, SweepFile, provenance=provenance)
    except ConfigError as exc:
        if exc.source is None and path is not None:
            raise ConfigError(exc.message, key=exc.key, source=str(path)) from None
        raise
    sweep_name = f.name if f.name is not None else name
    if not sweep_name:
        raise check.fail("name", "missing required key (the sweep's name)")
    if "/" in sweep_name or sweep_name in (".", ".."):
        raise check.fail("name", f"must be usable as a directory name, got {sweep_name!r}")
    strategies = (
        {label_text(k): check.sets(v, f"strategies.{k}") for k, v in f.strategies.items()}
        if f.strategies
        else {"default": ()}
    )
    if f.strategies is not None and not f.strategies:
        raise check.fail("strategies", "expected at least one strategy combination")
    variants = check.variants(f.variants, "variants")
    grid = check.grid(f.grid, "grid")
    repetition_key = check.config_key(f.repetition_key, "repetition_key")

    if isinstance(f.experiments, list):
        entries = [
            (f"experiments[{i}]", SweepEntry(experiment=e) if isinstance(e, str) else e)
            for i, e in enumerate(f.experiments)
        ]
    else:
        entries = [(f"experiments.{k}", SweepEntry(experiment=k) if e is None else e) for k, e in f.experiments.items()]
        for (key, entry), k in zip(entries, f.experiments, strict=True):
            if entry.experiment not in (None, k):
                raise check.fail(f"{key}.experiment", f"the mapping's key names the experiment ({k!r})")
        entries = [(key, replace(e, experiment=k)) for (key, e), k in zip(entries, f.experiments, strict=True)]
    if not entries:
        raise check.fail("experiments", "expected a non-empty list or mapping of experiments")
    try:
        known = experiment_names(exp_dir)
    except ConfigError as exc:
        raise check.fail("experiments", exc.message) from None
    blocks = []
    for key, e in entries:
        if e.experiment is None:
            raise check.fail(f"{key}.experiment", "missing required key (the experiment's name)")
        if e.experiment not in known:
            raise check.fail(key, f"unknown experiment {e.experiment!r}; known: {', '.join(known)}")
        blocks.append(
            Block(
                experiment=e.experiment,
                strategies=tuple(strategies)
                if e.strategies is None
                else check.strategy_refs(e.strategies, f"{key}.strategies", strategies),
                variants=variants if e.variants is None else check.variants(e.variants, f"{key}.variants"),
                grid=grid if e.grid is None else check.grid(e.grid, f"{key}.grid"),
                sets=check.sets(e.sets, f"{key}.sets"),
                repetitions=f.repetitions if e.repetitions is None else e.repetitions,
            )
        )
    return Sweep(
        name=sweep_name,
        blocks=tuple(blocks),
        strategies=strategies,
        description=f.description,
        repetition_key=repetition_key,
        sets=check.sets(f.sets, "sets"),
        path=None if path is None else Path(path),
    )


def load_sweep(path: str | os.PathLike, *, exp_dir=None) -> Sweep:
    """Read and validate a sweep file; its name defaults to the file's stem."""
    return parse_sweep(cfgmod.load_yaml(path), path=path, name=Path(path).stem, exp_dir=exp_dir)


def _set_key(text: str) -> str:
    return text.split("=", 1)[0].strip()


def expand(sweep: Sweep, extra_sets: Sequence[str] = ()) -> list[RunSpec]:
    """Every run of the sweep, in file order: block x strategy x variants x grid x repetition.

    ``extra_sets`` (the command line's ``--set``) come last in every run, so they win.  Each run's ``varied``
    keys are its block's grid keys and the keys of its block's ``sets``.
    """
    runs = []
    for b in sweep.blocks:
        variant_axes = [[(dim, label, sets) for label, sets in items] for dim, items in b.variants]
        grid_axes = [[f"{key}={value}" for value in values] for key, values in b.grid]
        varied = tuple(dict.fromkeys([*(_set_key(s) for s in b.sets), *(key for key, _ in b.grid)]))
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
                    varied=varied,
                )
            )
    return runs


def default_out_dir(sweep: Sweep, root: str | os.PathLike = "results/sweeps") -> Path:
    """``results/sweeps/<sweep name>``."""
    return Path(root) / sweep.name
