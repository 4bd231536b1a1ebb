"""Verdicts over ensemble members: each claim's fraction of members with a Wilson interval, each finding's verdict.

Every claim of :mod:`.claims` is evaluated once per member (:func:`.members.split`; a directory without an
ensemble is one member), at the reference contexts chosen from all the runs.  A claim's ``fraction`` is the
share of the members that could check it (those with the runs it needs) in which it holds, with the 95 %
Wilson score interval (:func:`wilson`).  It ``holds`` over the ensemble when that fraction is at least
``claims.agree_fraction`` (0.8) of ``reference/thesis_values.yaml``.  A finding **agrees** when each of its
checked claims holds, **partly agrees** when some do, **disagrees** when none does and is **not run** when no
member could check any.  Only the thesis's settings are judged (:func:`thesis_only`): other strategies in the
directory are shown beside the verdicts and never change one.

:func:`findings_json` is the machine-readable form ``dualmotor report`` writes beside ``report.md``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from statistics import NormalDist
from typing import Any

import numpy as np

from ..analysis.setting import THESIS_SETTINGS
from ..reference import thesis_values
from .claims import CLAIMS, Claim, Outcome, member_view, reference_contexts, thresholds
from .load import Results
from .members import ensemble_section, pool_members, split

__all__ = [
    "ClaimResult",
    "FindingVerdict",
    "evaluate",
    "finding_verdict",
    "findings_json",
    "fraction_text",
    "thesis_only",
    "wilson",
]


def wilson(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``k / n`` at ``confidence`` (two-sided).

    ``(p + z²/2n ± z·sqrt(p(1-p)/n + z²/4n²)) / (1 + z²/n)`` with ``z`` the normal quantile of
    ``(1 + confidence) / 2`` (1.95996 for 95 %).  Unlike the normal approximation it stays inside [0, 1] and
    is not empty at ``k = 0`` or ``k = n``.  ``n = 0`` gives the uninformative ``(0, 1)``.

    Raises
    ------
    ValueError
        If not ``0 <= k <= n`` or ``confidence`` is not in (0, 1).
    """
    if not (0 <= k <= n) or not (0 < confidence < 1):
        raise ValueError(f"need 0 <= k <= n and 0 < confidence < 1, got k={k}, n={n}, confidence={confidence}")
    if n == 0:
        return 0.0, 1.0
    z = NormalDist().inv_cdf(0.5 + confidence / 2)
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    # exact at the ends (rounding would otherwise leave 1e-17 outside [0, 1])
    return (0.0 if k == 0 else max(0.0, centre - half)), (1.0 if k == n else min(1.0, centre + half))


def fraction_text(k: int, n: int, rule: float | None = None, *, percent: bool = False) -> str:
    """``k / n`` written so that it never seems to contradict ``rule`` (a fraction a verdict compares with).

    Two decimals (``0.75``, or ``75%`` with ``percent``), more where rounding would carry the fraction across
    the rule: 51 of 64 members is 0.797, not 0.80, under a rule of 0.8.
    """
    f = k / n
    scale, unit = (100.0, "%") if percent else (1.0, "")
    digits = 0 if percent else 2
    if rule is not None:
        holds = f >= rule - 1e-12
        while digits < 6 and (round(f * scale, digits) >= rule * scale - 1e-9) != holds:
            digits += 1
    return f"{f * scale:.{digits}f}{unit}"


def fraction_with_interval(flags, rule: float | None = 0.8, empty: str = "n/a") -> str:
    """``k/n = f [lo, hi]`` of the members whose flag holds, with the 95 % Wilson interval (``empty`` if none)."""
    k, n = sum(bool(f) for f in flags), len(flags)
    if not n:
        return empty
    lo, hi = wilson(k, n)
    return f"{k}/{n} = {fraction_text(k, n, rule, percent=True)} [{lo:.0%}, {hi:.0%}]"


@dataclass(frozen=True)
class ClaimResult:
    """One claim over the members: its outcome per member, the fraction that holds and its interval."""

    claim: Claim
    outcomes: tuple[Outcome, ...]  # one per member, in member order
    k: int  # members in which it holds
    n: int  # members that could check it
    ci95: tuple[float, float]
    holds: bool | None  # fraction >= agree_fraction (None: no member could check it)
    ours: str

    @property
    def fraction(self) -> float | None:
        return self.k / self.n if self.n else None


def _ours(claim: Claim, outcomes: Sequence[Outcome], k: int, n: int) -> str:
    """Our numbers: the one member's text, or the median and [5 %, 95 %] range of the values over members."""
    checked = [o for o in outcomes if o.holds is not None]
    if not checked:
        return "not run"
    if len(checked) == 1:
        return checked[0].text
    vals = [o.value for o in checked if o.value is not None and math.isfinite(o.value)]
    unit = f" {claim.unit}" if claim.unit else ""
    parts = []
    if vals:
        lo, med, hi = np.percentile(vals, [5, 50, 95])
        parts.append(f"median {med:.3g}{unit} [5 %: {lo:.3g}, 95 %: {hi:.3g}] over {len(vals)} members")
    missing = [o for o in checked if o.value is None or not math.isfinite(o.value)]
    if missing:
        parts.append(f"{len(missing)} without a value ({missing[0].text})")
    return "; ".join(parts)


def claim_result(claim: Claim, outcomes: Sequence[Outcome], agree: float, confidence: float) -> ClaimResult:
    """A claim over the members: how many hold of those checked, the Wilson interval, and whether it holds."""
    checked = [o.holds for o in outcomes if o.holds is not None]
    k, n = sum(bool(h) for h in checked), len(checked)
    holds = None if n == 0 else k / n >= agree - 1e-12
    return ClaimResult(claim, tuple(outcomes), k, n, wilson(k, n, confidence), holds, _ours(claim, outcomes, k, n))


def finding_verdict(holds: Sequence[bool | None]) -> str:
    """``agrees`` (each checked claim holds), ``partly agrees`` (some), ``disagrees`` (none) or ``not run``."""
    known = [h for h in holds if h is not None]
    if not known:
        return "not run"
    if all(known):
        return "agrees"
    return "partly agrees" if any(known) else "disagrees"


@dataclass(frozen=True)
class FindingVerdict:
    """A finding over the members: its claims' results and its verdict."""

    key: str
    set: str
    claims: tuple[ClaimResult, ...]

    @property
    def verdict(self) -> str:
        return finding_verdict([c.holds for c in self.claims])


@dataclass(frozen=True)
class Evaluation:
    """Every finding's verdict over the ``members`` of a results directory."""

    members: tuple[int | None, ...]
    seed: int | None
    findings: dict[str, FindingVerdict]
    foreign: tuple[str, ...] = ()  # settings of the directory that are not the thesis's: in no verdict


def thesis_only(res: Results) -> tuple[Results, tuple[str, ...]]:
    """``res`` restricted to the thesis's settings (:data:`..setting.THESIS_SETTINGS`), and the others' keys.

    The thesis's claims are about its own settings: a strategy of ours (contact keeping) or a vendor's would
    otherwise enter "every compensated setting" or "most often best" and change a verdict it has no part in.
    """
    from dataclasses import replace

    foreign = tuple(dict.fromkeys(r.key for r in res.runs if r.key not in THESIS_SETTINGS))
    if not foreign:
        return res, ()
    return replace(res, runs=[r for r in res.runs if r.key in THESIS_SETTINGS]), foreign


def evaluate(res: Results, claims: Sequence[Claim] = CLAIMS) -> Evaluation:
    """Evaluate ``claims`` on every member of ``res`` (see the module doc), on the thesis's settings only."""
    pool_members(res)
    res, foreign = thesis_only(res)
    contexts = reference_contexts(res)
    parts = split(res)
    views = [member_view(m, sub, contexts) for m, sub in parts.items()]
    th = thresholds()
    agree, confidence = float(th["agree_fraction"]), float(th["confidence"])
    results = [claim_result(c, [c.predicate(v) for v in views], agree, confidence) for c in claims]
    order = list(thesis_values()["experiments"]["findings"])
    keys = list(dict.fromkeys([*order, *(c.finding for c in claims)]))
    found = {}
    for key in keys:
        mine = tuple(r for r in results if r.claim.finding == key)
        if mine:
            found[key] = FindingVerdict(key, mine[0].claim.set, mine)
    seed = ensemble_section(res).get("seed")
    return Evaluation(tuple(parts), int(seed) if isinstance(seed, int | float) else None, found, foreign)


def findings_json(ev: Evaluation) -> dict[str, Any]:
    """The ``findings.json`` mapping: ``{"members", "seed", "findings": {NAME: {"verdict", "set", "claims"}}}``.

    Each claim: ``id``, ``text``, ``fraction`` (None if no member could check it), ``ci95`` ([lo, hi]),
    ``holds`` (None likewise), ``ours``, and ``k``/``n`` (members in which it holds / that checked it).
    """
    return {
        "members": len(ev.members),
        "seed": ev.seed,
        "findings": {
            key: {
                "verdict": f.verdict,
                "set": f.set,
                "claims": [
                    {
                        "id": c.claim.id,
                        "text": c.claim.text,
                        "fraction": c.fraction,
                        "ci95": [c.ci95[0], c.ci95[1]],
                        "holds": c.holds,
                        "ours": c.ours,
                        "k": c.k,
                        "n": c.n,
                    }
                    for c in f.claims
                ],
            }
            for key, f in ev.findings.items()
        },
    }
