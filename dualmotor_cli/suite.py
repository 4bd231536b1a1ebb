"""Thesis chapter 6 across runs: load a results directory, compare strategies, build the chapter's figures.

A *results directory* (what ``dualmotor sweep`` writes) holds ``summary.csv`` (one row per run: the identifying
columns ``experiment, strategy, lambda, sign, initial_sign, repetition, overrides``, ``status, error, run_dir`` and
every metric of the run's ``metrics.json``) and the run directories (``timeseries.csv``, ``metrics.json``,
``config.yaml``).  :func:`load_results` reads that, and nothing else, into a :class:`Results`; the analyses
(``*_table``, :func:`findings`) and the figure builders (``figure_*``, each returning a
:class:`matplotlib.figure.Figure`) work from it.  :mod:`dualmotor_cli.report` assembles them into the report.

Runs are classified from their own ``config.yaml`` and ``metrics.json`` (not from how a sweep labelled them):

- the **control setting** (:func:`strategy_key`): ``none`` (strategy none, or the thesis's with λ = 0), ``lv_av``,
  ``ls_av``, ``ls_s``, ``lv_s`` (the thesis's λ_v/λ_s with sign_trqctrl/av or /s), or another strategy's name;
- the **case** sign(τ_m2(0)) = ±sign(F_D) of a disturbance run from the metric ``motor2_relative_sign`` (the sign of
  motor 2's torque command at the instant the force starts, times the force's sign), whatever set it;
- the **variant** of a weight run from its nominal (configured) edge times: a true step (0 s) or smooth edges.

Every figure is drawn from the time series downsampled to at most a few thousand points per line (min/max per
bucket, so spikes survive) and saved as PNG at a modest resolution; see :func:`save_png`.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .constants import LIN_ENCODER_MM_PER_TICK

__all__ = [
    "CASE_COLOURS",
    "EXPERIMENTS",
    "Finding",
    "Results",
    "findings",
    "iae_table",
    "limit_cycle_table",
    "load_results",
    "rise_time_table",
    "stiffness_table",
    "strategy_key",
    "strategy_label",
    "thesis_values",
    "weight_sweep_table",
    "weight_table",
]

#: The chapter-6 experiments the report has a section for (beyond-the-thesis ones last).
EXPERIMENTS = ("limit-cycle", "step", "cosine", "weight", "weight-sweep", "stiffness")

#: Control settings in the thesis's order (figures 6.2-6.15), then λ_v + sign/s (not evaluated by the thesis).
STRATEGY_ORDER = ("none", "lv_av", "ls_av", "ls_s", "lv_s")
STRATEGY_LABELS = {
    "none": "no compensation",
    "lv_av": "λ_v, sign/av",
    "ls_av": "λ_s, sign/av",
    "ls_s": "λ_s, sign/s",
    "lv_s": "λ_v, sign/s",
}
STRATEGY_COLOURS = {
    "none": "black",
    "lv_av": "tab:orange",
    "ls_av": "tab:blue",
    "ls_s": "tab:green",
    "lv_s": "tab:purple",
}

#: Line styles, so that settings with identical results (λ_s with /av and /s on a plain step) stay visible.
STRATEGY_LINESTYLES = {"ls_s": (0, (5, 3)), "lv_s": ":"}

#: Figures 6.6-6.7 colour their four cases (thesis text: blue, cyan, red, magenta).
CASES = (("applied", "same"), ("removed", "same"), ("applied", "opposite"), ("removed", "opposite"))
CASE_COLOURS = {
    ("applied", "same"): "blue",
    ("removed", "same"): "cyan",
    ("applied", "opposite"): "red",
    ("removed", "opposite"): "magenta",
}
CASE_TEXT = {"same": "sign(τ_m2(0)) = sign(F_D)", "opposite": "sign(τ_m2(0)) = −sign(F_D)"}

#: Thesis figure numbers of the backlash-traversal plots, by (control setting, case) (section 6.2).
TRAVERSAL_FIGURES = {
    ("none", "same"): "6.8",
    ("none", "opposite"): "6.9",
    ("lv_av", "same"): "6.10",
    ("lv_av", "opposite"): "6.11",
    ("ls_av", "same"): "6.12",
    ("ls_av", "opposite"): "6.13",
    ("ls_s", "same"): "6.14",
    ("ls_s", "opposite"): "6.15",
}

TICK_UM = LIN_ENCODER_MM_PER_TICK * 1e3
DPI = 80
MAX_POINTS = 2500


# ---------------------------------------------------------------------------------------------------------
# Loading
# ---------------------------------------------------------------------------------------------------------


def thesis_values() -> dict:
    """``dualmotor_cli/reference/thesis_values.yaml`` as a mapping."""
    path = Path(__file__).resolve().parent / "reference" / "thesis_values.yaml"
    return yaml.safe_load(path.read_text(encoding="utf-8"))


def strategy_key(cfg: Mapping) -> str:
    """The control setting of a resolved configuration (``config.yaml`` as a mapping), see the module doc."""
    st = cfg.get("strategy") or {}
    name = st.get("name", "none")
    if name == "thesis":
        p = st.get("thesis") or {}
        sw = p.get("switching", "s")
        if sw == "none":
            return "none"
        return f"l{sw}_{p.get('sign', 'av')}"
    return str(name)


def strategy_label(key: str) -> str:
    return STRATEGY_LABELS.get(key, key)


def _order(keys: Iterable[str]) -> list[str]:
    keys = list(dict.fromkeys(keys))
    known = [k for k in STRATEGY_ORDER if k in keys]
    return known + sorted(k for k in keys if k not in STRATEGY_ORDER)


def _yaml_load(text: str) -> Any:
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    return yaml.load(text, Loader=loader)  # noqa: S506 - a safe loader


def _float(x: Any) -> float | None:
    if x is None:
        return None
    if isinstance(x, bool):
        return float(x)
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _bool(x: Any) -> bool | None:
    if isinstance(x, bool):
        return x
    if isinstance(x, str):
        if x.strip().lower() == "true":
            return True
        if x.strip().lower() == "false":
            return False
    return None


@dataclass
class Run:
    """One successful run of a results directory."""

    experiment: str
    key: str  # control setting (strategy_key)
    path: Path | None  # its run directory, None if missing
    metrics: dict  # from metrics.json if readable, else the summary row's cells
    config: dict  # config.yaml (empty if missing)
    row: dict  # the summary row

    @property
    def label(self) -> str:
        return strategy_label(self.key)

    def m(self, name: str) -> float | None:
        """A numeric metric (None if missing or not a number)."""
        return _float(self.metrics.get(name))

    def flag(self, name: str) -> bool | None:
        return _bool(self.metrics.get(name))

    @property
    def scenario(self) -> dict:
        return self.config.get("scenario") or {}

    @property
    def case(self) -> str | None:
        """``same``/``opposite`` from ``motor2_relative_sign`` (or the summary's ``initial_sign``)."""
        s = self.m("motor2_relative_sign")
        if s is not None and s != 0:
            return "same" if s > 0 else "opposite"
        init = (self.row.get("initial_sign") or "").strip()
        return init if init in ("same", "opposite") else None

    @property
    def seed(self) -> int | None:
        s = self.scenario.get("seed")
        return None if s is None else int(s)

    @property
    def nominal_rise_s(self) -> float | None:
        return _float(self.scenario.get("rise_s"))

    @property
    def variant(self) -> str:
        """Weight-run variant: ``true step``, ``half-sine`` or e.g. ``1 s cosine edges`` (nominal edge times)."""
        sc = self.scenario
        if sc.get("profile") == "half_sine":
            return "half-sine"
        rise = _float(sc.get("rise_s")) or 0.0
        fall = _float(sc.get("fall_s")) or 0.0
        if rise == 0 and fall == 0:
            return "true step"
        edges = f"{rise:g} s" if rise == fall else f"{rise:g}/{fall:g} s"
        return f"{edges} {sc.get('edge', 'cosine')} edges"

    def timeseries(self, columns: Sequence[str]) -> pd.DataFrame | None:
        """Columns of the run's time series, CSV or Parquet, re-simulated if the run kept none
        (:func:`rundir.read_timeseries`); None if the run directory cannot give them."""
        from .config import ConfigError
        from .rundir import read_timeseries
        from .sim import SimulationDiverged

        if self.path is None:
            return None
        try:
            return read_timeseries(self.path, list(dict.fromkeys(["t_s", *columns])))
        except (KeyError, ValueError, OSError, ConfigError, SimulationDiverged, pd.errors.ParserError):
            return None


@dataclass
class Results:
    """The successful runs of a results directory, by experiment, plus what was not usable."""

    root: Path
    runs: list[Run]
    failed: list[dict] = field(default_factory=list)  # summary rows whose status is not ok
    summary_columns: list[str] = field(default_factory=list)

    def of(self, experiment: str) -> list[Run]:
        return [r for r in self.runs if r.experiment == experiment]

    @cached_property
    def experiments(self) -> list[str]:
        return list(dict.fromkeys(r.experiment for r in self.runs))


def load_results(results_dir: str | os.PathLike) -> Results:
    """Read ``summary.csv`` and each listed run directory (``metrics.json``, ``config.yaml``).

    Raises
    ------
    FileNotFoundError
        If ``results_dir/summary.csv`` does not exist.
    """
    root = Path(results_dir)
    summary = root / "summary.csv"
    if not summary.is_file():
        raise FileNotFoundError(f"{summary} not found (a results directory has summary.csv)")
    with open(summary, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
        columns = list(reader.fieldnames or [])
    runs: list[Run] = []
    failed: list[dict] = []
    for row in rows:
        status = (row.get("status") or "ok").strip()
        if status != "ok":
            failed.append(row)
            continue
        rd = (row.get("run_dir") or "").strip()
        path = None
        if rd:
            p = Path(rd) if Path(rd).is_absolute() else root / rd
            path = p if p.is_dir() else None
        metrics: dict = {k: v for k, v in row.items() if v not in (None, "")}
        config: dict = {}
        if path is not None:
            try:
                metrics = {**metrics, **json_load(path / "metrics.json")}
            except (OSError, ValueError):
                pass
            try:
                config = _yaml_load((path / "config.yaml").read_text(encoding="utf-8")) or {}
            except (OSError, yaml.YAMLError):
                config = {}
        key = strategy_key(config) if config else _key_from_row(row)
        runs.append(Run((row.get("experiment") or "").strip(), key, path, metrics, config, row))
    return Results(root, runs, failed, columns)


def json_load(path: Path) -> dict:
    import json

    return json.loads(path.read_text(encoding="utf-8"))


def _key_from_row(row: Mapping) -> str:
    """The control setting from the summary's columns when the run's config.yaml is not available."""
    lam = (row.get("lambda") or "").strip()
    sign = (row.get("sign") or "").strip()
    if lam == "none":
        return "none"
    if lam in ("v", "s") and sign in ("av", "s"):
        return f"l{lam}_{sign}"
    return (row.get("strategy") or "unknown").strip()


# ---------------------------------------------------------------------------------------------------------
# Statistics helpers
# ---------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Stat:
    """Mean and spread of a metric over repetitions; unsettled (None) values are counted, not averaged."""

    n: int
    mean: float | None
    lo: float | None
    hi: float | None
    missing: int = 0  # repetitions whose value was None (e.g. not settled inside the window)

    @classmethod
    def of(cls, values: Iterable[float | None]) -> Stat:
        vals = list(values)
        good = [v for v in vals if v is not None]
        if not good:
            return cls(len(vals), None, None, None, len(vals))
        return cls(len(vals), float(np.mean(good)), float(min(good)), float(max(good)), len(vals) - len(good))

    def text(self, scale: float = 1.0, fmt: str = "{:.3g}") -> str:
        if self.mean is None:
            return "not settled" if self.n else "–"
        s = fmt.format(self.mean * scale)
        if self.n > 1 and self.hi is not None and self.lo is not None and self.hi > self.lo:
            s += f" [{fmt.format(self.lo * scale)}, {fmt.format(self.hi * scale)}]"
        if self.missing:
            s += f" ({self.missing}/{self.n} not settled)"
        return s


def _group(runs: Iterable[Run], keyfn) -> dict:
    out: dict = {}
    for r in runs:
        out.setdefault(keyfn(r), []).append(r)
    return out


def _fmt(x: float | None, fmt: str = "{:.3g}", scale: float = 1.0, none: str = "–") -> str:
    return none if x is None else fmt.format(x * scale)


# ---------------------------------------------------------------------------------------------------------
# Analyses (tables are lists of rows: dicts of display strings and raw numbers)
# ---------------------------------------------------------------------------------------------------------


def limit_cycle_table(res: Results) -> list[dict]:
    """Figure 6.1: per run, peak-to-peak [um and ticks], RMS and dominant frequency of p_mm in the window."""
    rows = []
    for r in sorted(res.of("limit-cycle"), key=lambda r: _order([r.key, *STRATEGY_ORDER]).index(r.key)):
        lam_min = r.m("lambda_min_applied")
        mode = "regular control" if r.key == "none" else "torque control"
        rows.append(
            {
                "run": r,
                "setting": r.label,
                "mode": mode,
                "ptp_um": _scaled(r.m("lc_p_peak_to_peak_mm"), 1e3),
                "ticks": r.m("lc_p_peak_to_peak_ticks"),
                "rms_um": _scaled(r.m("lc_p_rms_mm"), 1e3),
                "freq_hz": r.m("lc_dominant_frequency_hz"),
                "from_s": _float((r.config.get("analysis") or {}).get("limit_cycle_from_s")),
                "lambda_min": lam_min,
            }
        )
    return rows


def _scaled(x: float | None, k: float) -> float | None:
    return None if x is None else x * k


def iae_table(res: Results, experiment: str) -> list[dict]:
    """Figures 6.3/6.5: per control setting, the region IAE normalised against no compensation.

    Runs are matched with the no-compensation run of the same experiment, ``overrides`` and repetition; several
    matches are averaged.  Also the whole-run IAE, overshoot, settling time and maximum error (mean over runs).
    """
    runs = res.of(experiment)

    def ctx(r: Run) -> tuple:
        return ((r.row.get("overrides") or "").strip(), (r.row.get("repetition") or "").strip())

    base = {ctx(r): r.m("region_iae_mm_s") for r in runs if r.key == "none"}
    rows = []
    for key, group in ((k, [r for r in runs if r.key == k]) for k in _order(r.key for r in runs)):
        norm = [
            r.m("region_iae_mm_s") / base[ctx(r)]
            for r in group
            if r.m("region_iae_mm_s") is not None and base.get(ctx(r))
        ]
        rows.append(
            {
                "key": key,
                "setting": strategy_label(key),
                "n": len(group),
                "region_iae_mm_s": Stat.of(r.m("region_iae_mm_s") for r in group).mean,
                "normalised": float(np.mean(norm)) if norm else None,
                "iae_mm_s": Stat.of(r.m("iae_mm_s") for r in group).mean,
                "overshoot_um": _scaled(Stat.of(r.m("overshoot_mm") for r in group).mean, 1e3),
                "settling_s": Stat.of(r.m("settling_time_s") for r in group),
                "max_error_um": _scaled(Stat.of(r.m("max_abs_error_mm") for r in group).mean, 1e3),
                "region_start_s": Stat.of(r.m("region_start_s") for r in group).mean,
                "region_duration_s": Stat.of(r.m("region_duration_s") for r in group).mean,
                "crossings": (
                    Stat.of(r.m("gap_crossings_m1") for r in group).mean,
                    Stat.of(r.m("gap_crossings_m2") for r in group).mean,
                ),
            }
        )
    return rows


def weight_variants(res: Results, experiment: str = "weight", min_settings: int = 1) -> list[str]:
    """Variants of the weight runs with at least ``min_settings`` control settings; smooth ones first."""
    runs = res.of(experiment)
    names = [
        v
        for v in dict.fromkeys(r.variant for r in runs)
        if len({r.key for r in runs if r.variant == v}) >= min_settings
    ]
    return sorted(names, key=lambda v: (v == "true step", -sum(r.variant == v for r in runs), v))


def weight_table(res: Results, variant: str | None = None, experiment: str = "weight") -> list[dict]:
    """Figures 6.6/6.7: per control setting, case and event, max error and settling time over repetitions."""
    runs = [r for r in res.of(experiment) if variant is None or r.variant == variant]
    rows = []
    for key in _order(r.key for r in runs):
        for event, case in CASES:
            group = [r for r in runs if r.key == key and r.case == case]
            if not group:
                continue
            window = None
            t_on, t_off, dur = (group[0].m(k) for k in ("scenario_t_on_s", "scenario_t_off_s", "duration_s"))
            if t_on is not None and t_off is not None and dur is not None:
                window = (t_off - t_on) if event == "applied" else dur - t_off
            rows.append(
                {
                    "key": key,
                    "setting": strategy_label(key),
                    "event": event,
                    "case": case,
                    "n": len(group),
                    "max_error": Stat.of(r.m(f"{event}_max_abs_error_mm") for r in group),
                    "settling": Stat.of(r.m(f"{event}_settling_time_s") for r in group),
                    "window_s": window,
                    "traversed_m1": sum(bool(r.flag(f"{event}_traversed_m1")) for r in group),
                    "traversed_m2": sum(bool(r.flag(f"{event}_traversed_m2")) for r in group),
                    "rise_s": Stat.of(
                        r.m("scenario_rise_s" if event == "applied" else "scenario_fall_s") for r in group
                    ),
                }
            )
    return rows


def _cell_lookup(rows: list[dict]) -> dict:
    return {(r["key"], r["event"], r["case"]): r for r in rows}


def rise_time_table(res: Results, experiment: str = "weight") -> list[dict]:
    """The argument for the default edge time: no-compensation errors against the nominal rise time.

    For each nominal ``rise_s`` among the no-compensation weight runs: the mean (over repetitions) maximum error
    of each of the four events and their mean, against the thesis's "about 1e-1 of the gaps".
    """
    runs = [r for r in res.of(experiment) if r.key == "none" and r.scenario.get("profile", "trapezoid") == "trapezoid"]
    rows = []
    for rise, group in sorted(_group(runs, lambda r: r.nominal_rise_s or 0.0).items()):
        cells = {}
        for event, case in CASES:
            cells[(event, case)] = Stat.of(r.m(f"{event}_max_abs_error_mm") for r in group if r.case == case).mean
        vals = [v for v in cells.values() if v is not None]
        rows.append({"rise_s": rise, "n": len(group), "cells": cells, "mean": float(np.mean(vals)) if vals else None})
    return rows


def weight_sweep_table(res: Results) -> list[dict]:
    """Section 8.1: max error after application and removal against the force magnitude, per setting/case/profile."""
    rows = []
    runs = res.of("weight-sweep")
    for (profile, key, case, mag), group in sorted(
        _group(runs, lambda r: (r.variant, r.key, r.case or "", abs(r.m("scenario_force_n") or 0.0))).items(),
        key=lambda kv: (
            kv[0][0],
            _order([kv[0][1], *STRATEGY_ORDER]).index(kv[0][1]),
            {"same": 0, "opposite": 1}.get(kv[0][2], 2),
            kv[0][3],
        ),
    ):
        rows.append(
            {
                "profile": profile,
                "key": key,
                "setting": strategy_label(key),
                "case": case,
                "force_n": mag,
                "n": len(group),
                "applied_um": _scaled(Stat.of(r.m("applied_max_abs_error_mm") for r in group).mean, 1e3),
                "removed_um": _scaled(Stat.of(r.m("removed_max_abs_error_mm") for r in group).mean, 1e3),
                "applied_settling": Stat.of(r.m("applied_settling_time_s") for r in group),
                "removed_settling": Stat.of(r.m("removed_settling_time_s") for r in group),
                "traversed_m1": any(r.flag("applied_traversed_m1") or r.flag("removed_traversed_m1") for r in group),
                "traversed_m2": any(r.flag("applied_traversed_m2") or r.flag("removed_traversed_m2") for r in group),
            }
        )
    return rows


def stiffness_table(res: Results) -> list[dict]:
    """Section 8.1: stiffness under the slow ramp per setting and case."""
    rows = []
    runs = res.of("stiffness")
    for key in _order(r.key for r in runs):
        for case in ("same", "opposite", None):
            group = [r for r in runs if r.key == key and r.case == case]
            if not group:
                continue
            rows.append(
                {
                    "key": key,
                    "setting": strategy_label(key),
                    "case": case,
                    "n": len(group),
                    "force_n": Stat.of(r.m("scenario_force_n") for r in group).mean,
                    "rate": Stat.of(r.m("stiffness_ramp_rate_n_per_s") for r in group).mean,
                    "k": Stat.of(r.m("stiffness_n_per_um") for r in group).mean,
                    "k_secant": Stat.of(r.m("stiffness_secant_n_per_um") for r in group).mean,
                    "max_def": Stat.of(r.m("stiffness_max_deflection_um") for r in group).mean,
                    "end_def": Stat.of(r.m("stiffness_end_deflection_um") for r in group).mean,
                    "crossings": (
                        Stat.of(r.m("stiffness_gap_crossings_m1") for r in group).mean,
                        Stat.of(r.m("stiffness_gap_crossings_m2") for r in group).mean,
                    ),
                    "runs": group,
                }
            )
    return rows


# ---------------------------------------------------------------------------------------------------------
# Findings: each thesis finding beside what our simulation shows
# ---------------------------------------------------------------------------------------------------------


@dataclass
class Finding:
    """One finding of the thesis (``experiments.findings``) and our verdict on it."""

    key: str
    thesis: str
    ours: str
    verdict: str  # "agrees", "partly agrees", "disagrees", "not run"
    checks: list[tuple[str, bool | None]] = field(default_factory=list)  # (claim with our numbers, holds?)


def _verdict(checks: list[tuple[str, bool | None]]) -> str:
    known = [ok for _, ok in checks if ok is not None]
    if not known:
        return "not run"
    if all(known):
        return "agrees"
    if any(known):
        return "partly agrees"
    return "disagrees"


def _gap_um(res: Results) -> tuple[float, float]:
    for r in res.runs:
        rack = r.config.get("rack") or {}
        if "gap_motor1_um" in rack:
            return float(rack["gap_motor1_um"]), float(rack["gap_motor2_um"])
    tv = thesis_values()["backlash"]
    return float(tv["gap_motor1_um"]), float(tv["gap_motor2_um"])


def finding_limit_cycles(res: Results, text: str) -> Finding:
    rows = limit_cycle_table(res)
    reg = [r for r in rows if r["mode"] == "regular control" and r["ptp_um"] is not None]
    trq = [r for r in rows if r["mode"] == "torque control" and r["ptp_um"] is not None]
    checks: list[tuple[str, bool | None]] = []
    parts = []
    if reg:
        r = reg[0]
        parts.append(
            f"regular control: {r['ptp_um']:.3g} um peak to peak ({r['ticks']:.0f} linear-encoder ticks), dominant "
            f"frequency {_fmt(r['freq_hz'])} Hz"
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
    return Finding("limit_cycles", text, "; ".join(parts), _verdict(checks), checks)


def finding_step(res: Results, text: str) -> Finding:
    rows = {r["key"]: r for r in iae_table(res, "step")}
    checks: list[tuple[str, bool | None]] = []
    if not rows:
        return Finding("step", text, "no step runs", "not run")
    gap = float(np.mean(_gap_um(res)))
    none, ls, lv = rows.get("none"), rows.get("ls_av") or rows.get("ls_s"), rows.get("lv_av")
    parts = []
    for k in _order(rows):
        r = rows[k]
        parts.append(
            f"{r['setting']}: normalised IAE {_fmt(r['normalised'])}, overshoot {_fmt(r['overshoot_um'])} um, "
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
                f"{settle[ls['key']]:.2f} s) and overshoots (ours {_fmt(lv['overshoot_um'])} um)",
                settle["lv_av"] > settle[ls["key"]]
                and (lv["overshoot_um"] or 0) > max(TICK_UM, ls["overshoot_um"] or 0),
            )
        )
    return Finding("step", text, "; ".join(parts), _verdict(checks), checks)


def finding_cosine(res: Results, text: str) -> Finding:
    rows = [r for r in iae_table(res, "cosine") if r["key"] != "none"]
    if not res.of("cosine"):
        return Finding("cosine", text, "no cosine runs", "not run")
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
    return Finding("cosine", text, ours, _verdict(checks), checks)


def _weight_cells(res: Results) -> tuple[str | None, dict]:
    variants = weight_variants(res)
    if not variants:
        return None, {}
    # the variant with most control settings, then most runs (the default smooth one when the sweep has it)
    best = max(
        variants,
        key=lambda v: (
            len({r.key for r in res.of("weight") if r.variant == v}),
            v != "true step",
            sum(r.variant == v for r in res.of("weight")),
        ),
    )
    return best, _cell_lookup(weight_table(res, best))


def finding_weight(res: Results, text: str) -> Finding:
    variant, cells = _weight_cells(res)
    if not cells:
        return Finding("weight", text, "no weight runs", "not run")
    gap = float(np.mean(_gap_um(res)))
    keys = _order(k for k, _, _ in cells)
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
        parts.append(f"{strategy_label(k)}: " + "/".join(_fmt(v, "{:.0f}", 1e3) for v in vals) + " um")
    ours = f"max error ({variant}; applied-same/removed-same/applied-opposite/removed-opposite): " + "; ".join(parts)
    return Finding("weight", text, ours, _verdict(checks), checks)


def finding_conclusion(res: Results, text: str) -> Finding:
    """No compensation best overall; λ_s + sign/av promising if the controlling motor keeps contact."""
    checks: list[tuple[str, bool | None]] = []
    score: dict[str, int] = {}
    contests = 0
    step = {r["key"]: r for r in iae_table(res, "step")}
    if len(step) > 1:
        contests += 1
        best = min(
            (k for k in step if step[k]["region_iae_mm_s"] is not None), key=lambda k: step[k]["region_iae_mm_s"]
        )
        score[best] = score.get(best, 0) + 1
    _, cells = _weight_cells(res)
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
                f"-- step IAE and the four weight cases; most often best: {strategy_label(leader)})",
                leader == "none",
            )
        )
        comp = {k: v for k, v in score.items() if k != "none"}
        if comp:
            top = max(comp, key=comp.get)
            checks.append(
                (
                    f"λ_s with sign/av is the most promising compensation (ours: {strategy_label(top)} wins most "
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
    return Finding("conclusion", text, ours, _verdict(checks), checks)


FINDINGS = {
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


# ---------------------------------------------------------------------------------------------------------
# Figures
# ---------------------------------------------------------------------------------------------------------


def _figure(w: float, h: float, **adjust: float) -> Figure:
    """A figure with fixed margins (a layout engine would double the cost of drawing it)."""
    fig = Figure(figsize=(w, h), dpi=DPI)
    FigureCanvasAgg(fig)
    fig.subplots_adjust(**{"left": 0.1, "right": 0.97, "bottom": 0.12, "top": 0.9, "hspace": 0.3, **adjust})
    return fig


def decimate(t: np.ndarray, y: np.ndarray, n: int = MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """At most ~``n`` points: per bucket its first sample's time with the bucket's min and max (spikes survive)."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.size <= n:
        return t, y
    b = max(2, int(math.ceil(2 * t.size / n)))
    m = t.size // b
    tt = t[: m * b].reshape(m, b)
    yy = y[: m * b].reshape(m, b)
    lo, hi = yy.min(axis=1), yy.max(axis=1)
    ts = np.repeat(tt[:, 0], 2) + np.tile([0.0, 0.5], m) * (tt[:, -1] - tt[:, 0]).repeat(2)
    ys = np.empty(2 * m)
    first_min = yy.argmin(axis=1) < yy.argmax(axis=1)
    ys[0::2] = np.where(first_min, lo, hi)
    ys[1::2] = np.where(first_min, hi, lo)
    return np.concatenate([ts, t[m * b :]]), np.concatenate([ys, y[m * b :]])


def save_png(fig: Figure) -> bytes:
    """The figure as PNG bytes (Agg, :data:`DPI` dots per inch)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue()


def _style(ax, xlabel=None, ylabel=None, title=None, legend=True):
    ax.grid(True, alpha=0.3)
    if xlabel:
        ax.set_xlabel(xlabel)
    if ylabel:
        ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize="medium")
    if legend and ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize="small", loc="best")


def figure_limit_cycle(res: Results) -> Figure | None:
    """Figure 6.1: measured cart position with p_ref = 0, regular control and full torque control."""
    rows = limit_cycle_table(res)
    rows = [r for r in rows if r["run"].path is not None]
    if not rows:
        return None
    fig = _figure(8.0, 2.2 * len(rows) + 0.6, top=0.86, hspace=0.45, bottom=0.1)
    axes = fig.subplots(len(rows), 1, sharex=True, squeeze=False)[:, 0]
    for ax, row in zip(axes, rows, strict=True):
        ts = row["run"].timeseries(["p_mm"])
        if ts is None:
            continue
        t, p = decimate(ts["t_s"].to_numpy(), ts["p_mm"].to_numpy() * 1e3)
        ax.plot(t, p, lw=0.8, color=STRATEGY_COLOURS.get(row["run"].key, "tab:blue"))
        if row["from_s"] is not None:
            ax.axvspan(row["from_s"], t[-1], color="tab:green", alpha=0.08, lw=0)
            sel = ts["t_s"].to_numpy() >= row["from_s"]
            win = ts["p_mm"].to_numpy()[sel] * 1e3
            if win.size:
                pad = max(3 * TICK_UM, 0.3 * (win.max() - win.min()))
                ax.set_ylim(win.min() - pad, win.max() + pad)
        _style(
            ax,
            ylabel="p [µm]",
            title=f"{row['mode']} ({row['setting']}): {_fmt(row['ptp_um'])} µm peak to peak "
            f"({_fmt(row['ticks'], '{:.0f}')} ticks) from t = {_fmt(row['from_s'], '{:g}')} s; "
            f"f = {_fmt(row['freq_hz'])} Hz",
            legend=False,
        )
    axes[-1].set_xlabel("time t [s]")
    fig.suptitle("Figure 6.1: position with p_ref = 0 (window of the metrics shaded)", fontsize="medium")
    return fig


def _by_key(runs: list[Run]) -> dict[str, Run]:
    out: dict[str, Run] = {}
    for r in sorted(runs, key=lambda r: (r.seed is not None, r.seed or 0)):
        if r.path is not None:
            out.setdefault(r.key, r)
    return {k: out[k] for k in _order(out)}


def figure_step(res: Results) -> Figure | None:
    """Figure 6.2: the step's end in the switching region, position relative to p_f, and λ."""
    runs = _by_key(res.of("step"))
    if not runs:
        return None
    fig = _figure(8.0, 5.5, top=0.94, bottom=0.09, hspace=0.12)
    ax, axl = fig.subplots(2, 1, sharex=True, height_ratios=(3, 1))
    t0 = ref = None
    t_end = 0.0
    y_lo, y_hi = -1.0, 0.5
    for key, r in runs.items():
        ts = r.timeseries(["p_mm", "p_traj_mm", "lambda"])
        if ts is None:
            continue
        pf = float(ts["p_traj_mm"].iloc[-1])
        start = r.m("region_start_s") or 0.0
        t0 = start if t0 is None else min(t0, start)
        settle = r.m("settling_time_s")
        end = (r.m("region_start_s") or 0) + 0.2 + (settle if settle is not None else 3.0)
        t_end = max(t_end, end)
        ls = STRATEGY_LINESTYLES.get(key, "-")
        t, p = decimate(ts["t_s"].to_numpy(), (ts["p_mm"].to_numpy() - pf) * 1e3)
        ax.plot(t, p, lw=1.0, color=STRATEGY_COLOURS.get(key), ls=ls, label=r.label)
        sel = t >= start - 0.1
        y_lo = min(y_lo, float(np.min(p[sel]))) if sel.any() else y_lo
        y_hi = max(y_hi, float(np.max(p[sel]))) if sel.any() else y_hi
        t, lam = decimate(ts["t_s"].to_numpy(), ts["lambda"].to_numpy())
        axl.plot(t, lam, lw=1.0, color=STRATEGY_COLOURS.get(key), ls=ls, label=r.label)
        ref = ts
    if t0 is None or ref is None:
        return None
    tr = ref["t_s"].to_numpy()
    sel = tr >= t0 - 0.1
    ax.plot(
        tr[sel],
        (ref["p_traj_mm"].to_numpy()[sel] - float(ref["p_traj_mm"].iloc[-1])) * 1e3,
        "k--",
        lw=0.8,
        label="p_traj",
    )
    ax.axhspan(-0.1, 0.1, color="tab:green", alpha=0.15, lw=0, label="±0.1 µm")
    ax.set_xlim(t0 - 0.1, max(t_end, t0 + 1.0))
    ax.set_ylim(max(y_lo, -150.0) * 1.05, max(y_hi, 0.5) + 0.05 * (y_hi - y_lo))
    _style(ax, ylabel="p − p_f [µm]", title="Figure 6.2: finite-jerk step (j 300, a 200, v 200, p_f 300 mm)")
    _style(axl, xlabel="time t [s]", ylabel="λ", legend=False)
    axl.set_ylim(-0.05, 1.05)
    return fig


def figure_iae_bars(res: Results, experiment: str, number: str) -> Figure | None:
    """Figures 6.3/6.5: region IAE normalised against no compensation."""
    rows = [r for r in iae_table(res, experiment) if r["normalised"] is not None]
    if not rows:
        return None
    fig = _figure(6.0, 3.2, top=0.9, bottom=0.12)
    ax = fig.subplots()
    xs = np.arange(len(rows))
    vals = [r["normalised"] for r in rows]
    ax.bar(xs, vals, color=[STRATEGY_COLOURS.get(r["key"], "gray") for r in rows])
    for x, v in zip(xs, vals, strict=True):
        ax.text(x, v, f"{v:.3g}", ha="center", va="bottom", fontsize="small")
    ax.set_xticks(xs, [r["setting"] for r in rows], fontsize="small")
    ax.axhline(1.0, color="k", lw=0.6)
    _style(
        ax,
        ylabel="normalised IAE",
        title=f"Figure {number}: IAE in the switching region / no compensation",
        legend=False,
    )
    return fig


def _region_mask(run: Run, ts: pd.DataFrame) -> np.ndarray:
    """The run's switching region (:func:`metrics.switching_region_mask`) with its configured bands."""
    from .metrics import switching_region_mask

    an = run.config.get("analysis") or {}
    dp = an.get("region_delta_p_mm") or (run.config.get("controller") or {}).get("friction_delta2_mm") or 0.1
    return switching_region_mask(
        ts, delta_v_mm_s=an.get("region_delta_v_mm_s", 1.0), delta_p_mm=dp, margin_s=an.get("region_margin_s", 0.0)
    )


def figure_cosine(res: Results) -> Figure | None:
    """Figure 6.4: position error around a turning point of the cosine (the switching region shaded)."""
    runs = _by_key(res.of("cosine"))
    if not runs:
        return None
    fig = _figure(8.0, 5.0, top=0.94, bottom=0.1, hspace=0.12)
    ax, axl = fig.subplots(2, 1, sharex=True, height_ratios=(3, 1))
    window = None
    cols = ["p_error_mm", "v_traj_mm_s", "a_traj_mm_s2", "p_traj_mm", "s_traj_mm", "lambda"]
    for key, r in runs.items():
        ts = r.timeseries(cols)
        if ts is None:
            continue
        t = ts["t_s"].to_numpy()
        if window is None:
            mask = _region_mask(r, ts)
            # the first stretch of the region after a third of the run: its end is a turning point
            ends = np.flatnonzero(mask[:-1] & ~mask[1:] & (t[:-1] > 0.3 * t[-1]))
            tp = float(t[ends[0]]) if ends.size else float(t[len(t) // 2])
            window = (tp - 0.35, tp + 0.35)
            sel = (t >= window[0]) & (t <= window[1])
            m = mask & sel
            if m.any():
                ax.axvspan(t[m][0], t[m][-1], color="tab:green", alpha=0.12, lw=0, label="switching region")
        sel = (t >= window[0]) & (t <= window[1])
        ls = STRATEGY_LINESTYLES.get(key, "-")
        c = STRATEGY_COLOURS.get(key)
        ax.plot(t[sel], -ts["p_error_mm"].to_numpy()[sel] * 1e3, lw=1.0, color=c, ls=ls, label=r.label)
        axl.plot(t[sel], ts["lambda"].to_numpy()[sel], lw=1.0, color=c, ls=ls)
    if window is None:
        return None
    _style(ax, ylabel="p − p_traj [µm]", title="Figure 6.4: cosine, A = 90 mm, T = 3 s, around a turning point")
    _style(axl, xlabel="time t [s]", ylabel="λ", legend=False)
    axl.set_ylim(-0.05, 1.05)
    return fig


def figure_weight_bars(res: Results, variant: str, what: str) -> Figure | None:
    """Figures 6.6 (``what='max_error'``) and 6.7 (``'settling'``): per setting, the four cases' mean [min, max]."""
    rows = weight_table(res, variant)
    if not rows:
        return None
    keys = _order(r["key"] for r in rows)
    cells = _cell_lookup(rows)
    fig = _figure(8.0, 4.2, left=0.08, top=0.92, bottom=0.25)
    ax = fig.subplots()
    width = 0.2
    for j, (ev, case) in enumerate(CASES):
        xs, hs, lo, hi, hatch = [], [], [], [], []
        for i, k in enumerate(keys):
            c = cells.get((k, ev, case))
            if c is None:
                continue
            st = c[what]
            scale = 1e3 if what == "max_error" else 1.0
            x = i + (j - 1.5) * width
            if st.mean is None:
                h = (c["window_s"] or 0.0) if what == "settling" else 0.0
                xs.append(x), hs.append(h), lo.append(0.0), hi.append(0.0), hatch.append(True)
                continue
            xs.append(x), hs.append(st.mean * scale)
            lo.append(st.mean * scale - st.lo * scale), hi.append(st.hi * scale - st.mean * scale)
            hatch.append(st.missing > 0)
        if not xs:
            continue
        bars = ax.bar(
            xs,
            hs,
            width,
            color=CASE_COLOURS[(ev, case)],
            edgecolor="k",
            lw=0.4,
            label=f"F_D {ev}, {CASE_TEXT[case]}",
            yerr=[lo, hi],
            capsize=2,
        )
        for b, h in zip(bars, hatch, strict=True):
            if h:
                b.set_hatch("//")
    ax.set_xticks(np.arange(len(keys)), [strategy_label(k) for k in keys], fontsize="small")
    if what == "max_error":
        _style(ax, ylabel="max |p_error| [µm]", title=f"Figure 6.6: maximum position error, 140 N ({variant})")
    else:
        _style(
            ax,
            ylabel="settling time [s]",
            title=f"Figure 6.7: settling time into 1e-4 mm ({variant}; hatched: not settled in some runs)",
        )
    ax.legend(fontsize="x-small", loc="upper center", bbox_to_anchor=(0.5, -0.08), ncols=2)
    return fig


def figure_traversal(run: Run, number: str | None = None) -> Figure | None:
    """Figures 6.8-6.15: encoder differences (reset at t_on), λ, sign_trqctrl and F_D when applied and removed."""
    cols = ["enc_diff_m1_um", "enc_diff_m2_um", "lambda", "sign_trqctrl", "f_ext_n"]
    ts = run.timeseries(cols)
    t_on, t_off = run.m("scenario_t_on_s"), run.m("scenario_t_off_s")
    if ts is None or t_on is None or t_off is None:
        return None
    t = ts["t_s"].to_numpy()
    k0 = max(0, int(np.searchsorted(t, t_on - 1e-9)) - 1)
    e1 = ts["enc_diff_m1_um"].to_numpy() - ts["enc_diff_m1_um"].to_numpy()[k0]
    e2 = ts["enc_diff_m2_um"].to_numpy() - ts["enc_diff_m2_um"].to_numpy()[k0]
    gaps = (
        _float((run.config.get("rack") or {}).get("gap_motor1_um")),
        _float((run.config.get("rack") or {}).get("gap_motor2_um")),
    )
    rise = run.m("scenario_rise_s") or 0.0
    fall = run.m("scenario_fall_s") or 0.0
    windows = (("applied", t_on - 0.25, t_on + rise + 2.25), ("removed", t_off - 0.25, t_off + fall + 2.25))
    fig = _figure(9.0, 6.5, left=0.09, top=0.9, bottom=0.08, hspace=0.15, wspace=0.12)
    axes = fig.subplots(4, 2, sharex="col", height_ratios=(3, 1, 1, 1))
    for col, (name, a, b) in enumerate(windows):
        sel = (t >= a) & (t <= b)
        ax = axes[0, col]
        ax.plot(t[sel], e1[sel], lw=0.9, label="motor 1")
        ax.plot(t[sel], e2[sel], lw=0.9, label="motor 2")
        for g, c in zip(gaps, ("tab:blue", "tab:orange"), strict=True):
            if g is not None:
                for s in (-1, 1):
                    ax.axhline(s * g, color=c, lw=0.5, ls="--")
        _style(ax, ylabel="encoder diff. [µm]" if col == 0 else None, title=f"F_D {name}", legend=col == 0)
        axes[1, col].plot(t[sel], ts["lambda"].to_numpy()[sel], color="k", lw=0.9)
        axes[1, col].set_ylim(-0.05, 1.05)
        _style(axes[1, col], ylabel="λ" if col == 0 else None, legend=False)
        axes[2, col].step(t[sel], ts["sign_trqctrl"].to_numpy()[sel], color="k", lw=0.9, where="post")
        axes[2, col].set_ylim(-1.2, 1.2)
        _style(axes[2, col], ylabel="sign_trqctrl" if col == 0 else None, legend=False)
        axes[3, col].plot(t[sel], ts["f_ext_n"].to_numpy()[sel], color="gray", lw=0.9)
        _style(axes[3, col], xlabel="time t [s]", ylabel="F_D [N]" if col == 0 else None, legend=False)
    num = f"Figure {number}: " if number else ""
    fig.suptitle(
        f"{num}encoder differences, {run.label}, {CASE_TEXT.get(run.case or '', run.case or '')} "
        f"({run.variant}; F_D = {_fmt(run.m('scenario_force_n'), '{:+.0f}')} N)",
        fontsize="medium",
    )
    return fig


def figure_rise_time(res: Results) -> Figure | None:
    """No-compensation maximum errors against the edge time, beside the thesis's ~1e-1 of the gaps."""
    rows = rise_time_table(res)
    if len(rows) < 2:
        return None
    g1, g2 = _gap_um(res)
    fig = _figure(6.5, 3.5, top=0.9, bottom=0.14)
    ax = fig.subplots()
    xs = [r["rise_s"] for r in rows]
    ax.axhspan(
        0.1 * min(g1, g2), 0.1 * max(g1, g2), color="tab:green", alpha=0.15, lw=0, label="thesis: ~1e-1 of the gaps"
    )
    for ev, case in CASES:
        ys = [None if r["cells"][(ev, case)] is None else r["cells"][(ev, case)] * 1e3 for r in rows]
        ax.plot(
            xs,
            [np.nan if y is None else y for y in ys],
            "o-",
            color=CASE_COLOURS[(ev, case)],
            lw=1,
            label=f"{ev}, {case}",
        )
    ax.plot(xs, [np.nan if r["mean"] is None else r["mean"] * 1e3 for r in rows], "ks--", lw=1.2, label="mean")
    _style(
        ax,
        xlabel="rise/fall time of the force [s]",
        ylabel="max |p_error| [µm]",
        title="No compensation, 140 N: maximum error against the force's edge time",
    )
    return fig


def figure_weight_sweep(res: Results, profile: str) -> Figure | None:
    """Section 8.1: maximum error against the force magnitude, per setting and case."""
    rows = [r for r in weight_sweep_table(res) if r["profile"] == profile]
    if not rows:
        return None
    cases = [c for c in ("same", "opposite") if any(r["case"] == c for r in rows)] or [""]
    fig = _figure(9.0, 3.8, left=0.07, top=0.84, bottom=0.13, wspace=0.08)
    axes = fig.subplots(1, len(cases), squeeze=False, sharey=True)[0]
    for ax, case in zip(axes, cases, strict=True):
        for key in _order(r["key"] for r in rows):
            sel = sorted((r for r in rows if r["key"] == key and r["case"] == case), key=lambda r: r["force_n"])
            if not sel:
                continue
            f = [r["force_n"] for r in sel]
            c = STRATEGY_COLOURS.get(key, "gray")
            ax.plot(
                f,
                [np.nan if r["applied_um"] is None else r["applied_um"] for r in sel],
                "o-",
                color=c,
                lw=1,
                label=f"{strategy_label(key)}, applied",
            )
            ax.plot(
                f,
                [np.nan if r["removed_um"] is None else r["removed_um"] for r in sel],
                "s--",
                color=c,
                lw=1,
                label=f"{strategy_label(key)}, removed",
            )
        _style(
            ax,
            xlabel="|F| [N]",
            ylabel="max |p_error| [µm]" if ax is axes[0] else None,
            title=CASE_TEXT.get(case, case),
        )
    fig.suptitle(f"Force pulses of several magnitudes ({profile})", fontsize="medium")
    return fig


def figure_stiffness(res: Results) -> Figure | None:
    """Section 8.1: force against deflection during the slow ramp, per setting and case."""
    rows = stiffness_table(res)
    if not rows:
        return None
    cases = [c for c in ("same", "opposite", None) if any(r["case"] == c for r in rows)]
    fig = _figure(9.0, 3.8, left=0.07, top=0.84, bottom=0.13, wspace=0.15)
    axes = fig.subplots(1, len(cases), squeeze=False)[0]
    for ax, case in zip(axes, cases, strict=True):
        for row in (r for r in rows if r["case"] == case):
            run = row["runs"][0]
            ts = run.timeseries(["p_mm", "p_traj_mm", "f_ext_n"])
            t_on = run.m("scenario_t_on_s")
            if ts is None or t_on is None:
                continue
            t = ts["t_s"].to_numpy()
            k0 = max(0, int(np.searchsorted(t, t_on - 1e-9)) - 1)
            x = (ts["p_mm"].to_numpy() - ts["p_traj_mm"].to_numpy()) * 1e3
            x = x - x[k0]
            sel = t >= t_on
            ax.plot(
                x[sel],
                ts["f_ext_n"].to_numpy()[sel],
                lw=1.0,
                color=STRATEGY_COLOURS.get(row["key"], "gray"),
                label=f"{row['setting']}: k = {_fmt(row['k'])} N/µm",
            )
        _style(
            ax,
            xlabel="deflection p − p_rest [µm]",
            ylabel="F [N]" if ax is axes[0] else None,
            title=CASE_TEXT.get(case or "", "force"),
        )
    fig.suptitle("Stiffness: slow force ramp at standstill (ramp and hold)", fontsize="medium")
    return fig
