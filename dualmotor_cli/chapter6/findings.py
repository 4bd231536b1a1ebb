"""The thesis's chapter-6 findings checked against the runs: claims with our numbers, and a verdict.

Each finding of ``reference/thesis_values.yaml`` (``experiments.findings``) has a check here that turns it into
claims that can be true or false on the runs of a results directory, and gives the verdict *agrees* (every
checked claim holds), *partly agrees* (some do), *disagrees* (none does) or *not run* (no runs to check).
Where an experiment has several contexts (a grid or variant), a finding judges its reference context
(:func:`.tables.reference_context`: the one with most control settings) and says which.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..setting import label, order
from .load import Results, context_text, thesis_values
from .tables import (
    CASES,
    TICK_UM,
    cell_lookup,
    context_label,
    fmt,
    gap_um,
    iae_table,
    limit_cycle_table,
    matches_defaults,
    reference_context,
    weight_contexts,
    weight_table,
)

__all__ = ["FINDINGS", "Finding", "findings", "verdict"]


@dataclass
class Finding:
    """One finding of the thesis (``experiments.findings``) and our verdict on it."""

    key: str
    thesis: str
    ours: str
    verdict: str  # "agrees", "partly agrees", "disagrees", "not run"
    checks: list[tuple[str, bool | None]] = field(default_factory=list)  # (claim with our numbers, holds?)


def verdict(checks: list[tuple[str, bool | None]]) -> str:
    """``agrees`` if every known claim holds, ``partly agrees`` if some do, ``disagrees``, or ``not run``."""
    known = [ok for _, ok in checks if ok is not None]
    if not known:
        return "not run"
    if all(known):
        return "agrees"
    if any(known):
        return "partly agrees"
    return "disagrees"


def _at(runs, ctx) -> str:
    """`` (at key=value, ...)`` when the experiment has several contexts and the finding judges one."""
    if ctx is None or len({r.context for r in runs}) < 2:
        return ""
    return f" (at {context_text(ctx)})"


def finding_limit_cycles(res: Results, text: str) -> Finding:
    rows = limit_cycle_table(res)
    ctx = reference_context(res, "limit-cycle")
    rows = [r for r in rows if r["context"] == ctx]
    reg = [r for r in rows if r["mode"] == "regular control" and r["ptp_um"] is not None]
    trq = [r for r in rows if r["mode"] == "torque control" and r["ptp_um"] is not None]
    checks: list[tuple[str, bool | None]] = []
    parts = []
    if reg:
        r = reg[0]
        parts.append(
            f"regular control: {r['ptp_um']:.3g} um peak to peak ({r['ticks']:.0f} linear-encoder ticks), dominant "
            f"frequency {fmt(r['freq_hz'])} Hz"
        )
        checks.append(
            (
                f"limit cycles in regular control are small but present, a few um (ours {r['ptp_um']:.3g} um)",
                0.5 <= r["ptp_um"] <= 10.0,
            )
        )
    if trq:
        t = min(trq, key=lambda x: x["ptp_um"])
        parts.append(f"full torque control ({t['setting']}): {t['ptp_um']:.3g} um ({t['ticks']:.0f} ticks)")
        removed = t["ticks"] is not None and t["ticks"] <= 2.5  # at the encoder's resolution (±1 tick)
        if reg:
            removed = removed or t["ptp_um"] <= 0.5 * reg[0]["ptp_um"]
        checks.append(
            (
                f"removed in full torque control: at most 2 ticks, or half of regular control's (ours "
                f"{t['ticks']:.0f} ticks)",
                removed,
            )
        )
    if not rows:
        parts.append("no limit-cycle runs")
    ours = "; ".join(parts) + _at(res.of("limit-cycle"), ctx)
    return Finding("limit_cycles", text, ours, verdict(checks), checks)


def finding_step(res: Results, text: str) -> Finding:
    ctx = reference_context(res, "step")
    rows = {r["key"]: r for r in iae_table(res, "step", ctx)} if ctx is not None else {}
    checks: list[tuple[str, bool | None]] = []
    if not rows:
        return Finding("step", text, "no step runs", "not run")
    gap = float(np.mean(gap_um(res)))
    none, ls, lv = rows.get("none"), rows.get("ls_av") or rows.get("ls_s"), rows.get("lv_av")
    parts = []
    for k in order(rows):
        r = rows[k]
        parts.append(
            f"{r['setting']}: normalised IAE {fmt(r['normalised'])}, overshoot {fmt(r['overshoot_um'])} um, "
            f"settling {r['settling_s'].text(fmt='{:.2f}')} s"
        )
    if none and ls and lv and None not in (ls["normalised"], lv["normalised"]):
        order_ok = 1.0 <= ls["normalised"] < lv["normalised"]
        checks.append(
            (
                f"IAE ranking none < λ_s < λ_v (ours 1 : {ls['normalised']:.4g} : {lv['normalised']:.4g})",
                order_ok,
            )
        )
    settle = {k: r["settling_s"].mean for k, r in rows.items()}
    if none and settle.get("none") is not None and len(settle) > 1:
        others = [v for k, v in settle.items() if k != "none"]
        fastest = all(v is None or settle["none"] <= v for v in others)
        checks.append((f"no compensation settles fastest (ours {settle['none']:.2f} s; thesis ~1 s)", fastest))
        checks.append(
            (
                f"no compensation settles in ~1 s (ours {settle['none']:.2f} s, within a factor of 2?)",
                0.5 <= settle["none"] <= 2.0,
            )
        )
    if none and none["overshoot_um"] is not None:
        target = 1e-2 * gap
        checks.append(
            (
                f"no compensation overshoots by ~1e-2 of the gap, ~{target:.1f} um "
                f"(ours {none['overshoot_um']:.2g} um, within a factor of 3?)",
                target / 3 <= none["overshoot_um"] <= 3 * target,
            )
        )
    if ls and ls["overshoot_um"] is not None:
        checks.append(
            (
                f"λ_s: no overshoot (at most 2 linear-encoder ticks, {2 * TICK_UM:.3f} um; ours "
                f"{ls['overshoot_um']:.2g} um)",
                ls["overshoot_um"] <= 2 * TICK_UM + 1e-9,
            )
        )
    if ls and settle.get(ls["key"]) is not None:
        v = settle[ls["key"]]
        checks.append((f"λ_s settles in ~3 s (ours {v:.2f} s, within a factor of 2?)", 1.5 <= v <= 6.0))
    if lv and ls and settle.get("lv_av") is not None and settle.get(ls["key"]) is not None:
        checks.append(
            (
                f"λ_v is the worst: settles slowest (~7 s; ours {settle['lv_av']:.2f} s vs λ_s "
                f"{settle[ls['key']]:.2f} s) and overshoots (ours {fmt(lv['overshoot_um'])} um)",
                settle["lv_av"] > settle[ls["key"]]
                and (lv["overshoot_um"] or 0) > max(TICK_UM, ls["overshoot_um"] or 0),
            )
        )
    return Finding("step", text, "; ".join(parts) + _at(res.of("step"), ctx), verdict(checks), checks)


def finding_cosine(res: Results, text: str) -> Finding:
    if not res.of("cosine"):
        return Finding("cosine", text, "no cosine runs", "not run")
    ctx = reference_context(res, "cosine")
    rows = [r for r in iae_table(res, "cosine", ctx) if r["key"] != "none"]
    checks = []
    parts = []
    for r in rows:
        if r["normalised"] is None:
            continue
        parts.append(f"{r['setting']}: {r['normalised']:.3f}")
        checks.append(
            (
                f"{r['setting']}: normalised IAE within 10 % of 1 (ours {r['normalised']:.3f})",
                abs(r["normalised"] - 1) <= 0.1,
            )
        )
    ours = "normalised IAE in the switching region: " + (", ".join(parts) if parts else "no compensated run")
    return Finding("cosine", text, ours + _at(res.of("cosine"), ctx), verdict(checks), checks)


def weight_cells(res: Results) -> tuple[str | None, dict]:
    """The weight context the findings judge (its name) and its table cells by (setting, event, case).

    The context at weight.yaml's own configuration (its 1 s edges), then the one with most control settings,
    then a smooth force before a true step, then most runs.
    """
    runs = res.of("weight")
    found = weight_contexts(res)
    if not found:
        return None, {}
    defaults = res.defaults("weight") if len(found) > 1 else {}
    best = max(
        found,
        key=lambda c: (
            matches_defaults(c, defaults),
            len({r.key for r in runs if r.context == c}),
            context_label(c, runs, profile=True) != "true step",
            sum(r.context == c for r in runs),
        ),
    )
    return context_label(best, runs, profile=True), cell_lookup(weight_table(res, best))


def finding_weight(res: Results, text: str) -> Finding:
    variant, cells = weight_cells(res)
    if not cells:
        return Finding("weight", text, "no weight runs", "not run")
    gap = float(np.mean(gap_um(res)))
    keys = order(k for k, _, _ in cells)
    checks: list[tuple[str, bool | None]] = []

    def err(k, ev, case):
        c = cells.get((k, ev, case))
        return None if c is None else c["max_error"].mean

    def settle(k, ev, case):
        c = cells.get((k, ev, case))
        if c is None:
            return None
        return c["settling"].mean if c["settling"].missing == 0 else math.inf

    none_errs = [err("none", ev, c) for ev, c in CASES if err("none", ev, c) is not None]
    if none_errs:
        m = float(np.mean(none_errs)) * 1e3
        checks.append(
            (
                f"no compensation: errors ~1e-1 of the gap, ~{0.1 * gap:.0f} um (ours: mean of the four cases "
                f"{m:.1f} um, within a factor of 2?)",
                0.05 * gap <= m <= 0.2 * gap,
            )
        )
    comp = [k for k in keys if k != "none"]
    if "none" in keys and comp:
        wins = []
        for ev, case in CASES[1:]:
            e0 = err("none", ev, case)
            others = [err(k, ev, case) for k in comp if err(k, ev, case) is not None]
            if e0 is not None and others:
                wins.append(e0 <= min(others))
        if wins:
            checks.append(
                (
                    f"no compensation gives the smallest error in the three cases other than 'applied, same' "
                    f"(ours: in {sum(wins)} of {len(wins)})",
                    all(wins),
                )
            )
        e0, es, ev_ = err("none", "applied", "same"), err("ls_av", "applied", "same"), err("lv_av", "applied", "same")
        if None not in (e0, es, ev_):
            checks.append(
                (
                    f"applied with sign(τ_m2(0)) = sign(F_D): λ_s best, λ_v better than none (ours λ_s {es * 1e3:.1f}, "
                    f"λ_v {ev_ * 1e3:.1f}, none {e0 * 1e3:.1f} um)",
                    es <= ev_ < e0,
                )
            )
        lowest = []
        for ev, case in CASES:
            s0 = settle("none", ev, case)
            others = [settle(k, ev, case) for k in comp if settle(k, ev, case) is not None]
            if s0 is not None and others:
                lowest.append(s0 <= min(others))
        if lowest:
            checks.append(
                (
                    f"settling times lowest without compensation (ours: in {sum(lowest)} of {len(lowest)} cases)",
                    sum(lowest) >= 0.75 * len(lowest),
                )
            )
    parts = []
    for k in keys:
        vals = [err(k, ev, c) for ev, c in CASES]
        parts.append(f"{label(k)}: " + "/".join(fmt(v, "{:.0f}", 1e3) for v in vals) + " um")
    ours = f"max error ({variant}; applied-same/removed-same/applied-opposite/removed-opposite): " + "; ".join(parts)
    return Finding("weight", text, ours, verdict(checks), checks)


def finding_conclusion(res: Results, text: str) -> Finding:
    """No compensation best overall; λ_s + sign/av promising if the controlling motor keeps contact."""
    checks: list[tuple[str, bool | None]] = []
    score: dict[str, int] = {}
    contests = 0
    ctx = reference_context(res, "step")
    step = {r["key"]: r for r in iae_table(res, "step", ctx)} if ctx is not None else {}
    scored = [k for k in step if step[k]["region_iae_mm_s"] is not None]
    if len(step) > 1 and scored:
        contests += 1
        best = min(scored, key=lambda k: step[k]["region_iae_mm_s"])
        score[best] = score.get(best, 0) + 1
    _, cells = weight_cells(res)
    for ev, case in CASES:
        cand = {k: c["max_error"].mean for (k, e, cs), c in cells.items() if e == ev and cs == case}
        cand = {k: v for k, v in cand.items() if v is not None}
        if len(cand) > 1:
            contests += 1
            b = min(cand, key=cand.get)
            score[b] = score.get(b, 0) + 1
    if contests:
        leader = max(score, key=score.get)
        checks.append(
            (
                f"no compensation best overall (ours: best in {score.get('none', 0)} of {contests} comparisons "
                f"-- step IAE and the four weight cases; most often best: {label(leader)})",
                leader == "none",
            )
        )
        comp = {k: v for k, v in score.items() if k != "none"}
        if comp:
            top = max(comp, key=comp.get)
            checks.append(
                (
                    f"λ_s with sign/av is the most promising compensation (ours: {label(top)} wins most "
                    "comparisons among the compensations)",
                    top == "ls_av",
                )
            )
    # the thesis's explanation: where compensation is worse, the controlling motor (motor 1) crossed its gap
    worse = traversed = 0
    for (k, ev, case), c in cells.items():
        base = cells.get(("none", ev, case))
        if k == "none" or base is None or c["max_error"].mean is None or base["max_error"].mean is None:
            continue
        if c["max_error"].mean > base["max_error"].mean:
            worse += 1
            traversed += c["traversed_m1"] > 0
    if worse:
        checks.append(
            (
                f"where compensation is worse than none, motor 1 (the controlling motor) went through its gap "
                f"(ours: in {traversed} of {worse} such cases)",
                traversed >= 0.5 * worse,
            )
        )
    ours = "; ".join(c for c, _ in checks) if checks else "not enough runs"
    return Finding("conclusion", text, ours, verdict(checks), checks)


#: The check of each finding of ``thesis_values.yaml`` (``experiments.findings``), by its key.
FINDINGS: dict[str, Callable[[Results, str], Finding]] = {
    "limit_cycles": finding_limit_cycles,
    "step": finding_step,
    "cosine": finding_cosine,
    "weight": finding_weight,
    "conclusion": finding_conclusion,
}


def findings(res: Results) -> list[Finding]:
    """Every finding of ``thesis_values.yaml`` (``experiments.findings``) beside our simulation's."""
    texts = thesis_values()["experiments"]["findings"]
    out = []
    for key, text in texts.items():
        fn = FINDINGS.get(key)
        out.append(fn(res, text) if fn else Finding(key, text, "no analysis for this finding", "not run"))
    return out
