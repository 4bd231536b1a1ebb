"""Ensemble members of a results directory: which run belongs to which member, and one member's runs.

A sweep with an ``ensemble:`` section (docs/sweeps.md) runs every experiment on ``members`` racks drawn from
the unidentified parameters; summary.csv gives each run its ``member`` (0..N-1) and one column per drawn key,
and the sweep's copy ``sweep.yaml`` keeps the section.  The verdicts judge each claim once per member
(:mod:`.verdicts`), and the tables pool members like repetitions.  A results directory without members is
one member (``None``).

A run's member is its :attr:`.load.Run.member`, which :mod:`.load` reads from the summary row's ``member``
cell.  Where none was recorded (a directory without a summary), :func:`pool_members` numbers the distinct
combinations of the drawn keys' values in the runs' configurations and sets it; it also makes the drawn keys
pooled rather than context keys and adds ``member`` to each run's pooled values.  It is idempotent.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import yaml

from .load import SWEEP_COPY_FILE, Results, Run, _yaml_load, flatten

__all__ = ["MEMBER_KEY", "ensemble_section", "ensemble_keys", "member_of", "members", "pool_members", "split"]

#: The pooled key (and summary.csv column) that numbers the ensemble members.
MEMBER_KEY = "member"


def ensemble_section(res: Results) -> dict[str, Any]:
    """The ``ensemble:`` section of the results directory's ``sweep.yaml`` (empty without one)."""
    try:
        data = _yaml_load((res.root / SWEEP_COPY_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError, yaml.YAMLError):  # a malformed copy is no ensemble, never a failed report
        return {}
    ens = data.get("ensemble") if isinstance(data, dict) else None
    return ens if isinstance(ens, dict) else {}


def ensemble_keys(res: Results) -> tuple[str, ...]:
    """The drawn configuration keys: ``sweep.yaml``'s ``ensemble.parameters``, else none."""
    params = ensemble_section(res).get("parameters")
    return tuple(str(k) for k in params) if isinstance(params, dict) else ()


def member_of(run: Run) -> int | None:
    """The run's ensemble member (:attr:`.load.Run.member`); None outside an ensemble."""
    return run.member


def pool_members(res: Results) -> Results:
    """Make the ensemble's drawn keys pooled, not context, and give every run its ``member`` pooled value.

    Runs of a directory whose member is not recorded anywhere get one from the values of their drawn keys
    (sorted, one member per distinct combination).  Returns ``res`` (changed in place); idempotent.
    """
    keys = ensemble_keys(res)
    if keys:
        drop = set(keys)
        for r in res.runs:
            r.context = tuple((k, v) for k, v in r.context if k not in drop)
        res.varied = {e: tuple(k for k in ks if k not in drop) for e, ks in res.varied.items()}
        res.pooled_keys = tuple(dict.fromkeys([*res.pooled_keys, *keys]))
    unknown = [r for r in res.runs if member_of(r) is None]
    if keys and unknown:
        combos = {}
        for r in unknown:
            flat = flatten(r.config) if r.config else {}
            combos[id(r)] = tuple(repr(flat.get(k)) for k in keys)
        numbering = {c: i for i, c in enumerate(sorted(set(combos.values())))}
        for r in unknown:
            r.member = numbering[combos[id(r)]]
    for r in res.runs:
        m = member_of(r)
        if m is not None and all(k != MEMBER_KEY for k, _ in r.pooled):
            r.pooled = (*r.pooled, (MEMBER_KEY, m))
    return res


def members(res: Results) -> list[int | None]:
    """The members of ``res``, sorted; ``[None]`` for a directory without an ensemble (one member)."""
    found = {member_of(r) for r in res.runs}
    known = sorted(m for m in found if m is not None)
    return known if known else [None]


def _subset(res: Results, runs: Sequence[Run]) -> Results:
    """A :class:`Results` of some of ``res``'s runs, sharing its contexts, pooled keys and defaults cache."""
    return Results(
        res.root,
        list(runs),
        [],
        res.summary_columns,
        res.pooled_keys,
        res.varied,
        res.has_summary,
        res._defaults,
    )


def split(res: Results) -> dict[int | None, Results]:
    """One :class:`Results` per member (``{None: res}`` without an ensemble).

    Runs without a member in a directory that has members (e.g. a single run added by hand) belong to every
    member: they are the same rack for all.
    """
    found = members(res)
    if found == [None]:
        return {None: res}
    shared = [r for r in res.runs if member_of(r) is None]
    return {m: _subset(res, [r for r in res.runs if member_of(r) == m] + shared) for m in found}
