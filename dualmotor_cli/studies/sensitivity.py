"""Global sensitivity of the chapter-6 metrics to the parameters identification does not fix (SALib).

Which unidentified parameter moves which metric?  The parameters and their ranges are those of
``experiments/uncertainty.yaml`` (:func:`dualmotor_cli.studies.sweep.load_uncertainty`); the sample is drawn in the unit
hypercube and mapped through each parameter's inverse CDF (:func:`dualmotor_cli.studies.ensemble.values`), so an index
measures the effect of moving a parameter across its plausible range (a log-uniform one on its logarithm), and
derived keys (the cart mass that keeps the total of b3) follow their parameter.

Methods (SALib, Herman & Usher 2017):

``morris``
    elementary effects (Morris 1991; μ* of Campolongo et al. 2007): ``n`` trajectories of d + 1 points on a
    4-level grid, n(d + 1) sample points.  An elementary effect is the change of the metric over the step of one
    parameter divided by that step (2/3 of the range), so μ*, their mean absolute value, is in the metric's unit
    per full range of the parameter; σ large against μ* says interactions or non-linearity.
``sobol``
    Saltelli's sample for Sobol' first-order (S1) and total (ST) indices, n(d + 2) points (``n`` a power of 2):
    the fraction of the metric's variance due to one parameter alone, and with all its interactions.

Each sample point runs the :data:`SENSITIVITY_CASES` (the step's and the weight's settings) through the sweep engine
(:func:`dualmotor_cli.studies.sweep.run_specs`: any executor, ``--resume``), into a sweep directory with
``samples.csv``, ``indices.csv``, ``report.md`` and ``sensitivity.png``::

    from dualmotor_cli.studies import sensitivity
    from dualmotor_cli.studies.sweep import Execution
    res = sensitivity.run("results/sensitivity", method="morris", n=8, execution=Execution(jobs=2, timeseries="none"))
    res.indices  # rows: output, experiment, case, metric, parameter, index, value, conf
"""

from __future__ import annotations

import csv
import io
import math
import os
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path

import numpy as np

from ..analysis.numbers import finite_or_nan
from ..experiments import SETTINGS
from ..util.fileio import atomic_savefig, atomic_write_text
from . import ensemble as ensmod
from .sweep.executors import Execution

__all__ = [
    "SENSITIVITY_CASES",
    "Case",
    "Method",
    "Result",
    "analyze",
    "outputs",
    "run",
    "sample",
    "specs",
]

SAMPLE_COLUMN = "sample"
SAMPLES_FILE = "samples.csv"
INDICES_FILE = "indices.csv"
REPORT_FILE = "report.md"
FIGURE_FILE = "sensitivity.png"
MORRIS_LEVELS = 4


class Method(StrEnum):
    morris = "morris"
    sobol = "sobol"


@dataclass(frozen=True)
class Case:
    """One setting every sample point runs, and the metrics read from its run (summary column, unit, scale)."""

    experiment: str
    name: str
    sets: tuple[str, ...]
    metrics: tuple[tuple[str, str, float], ...]  # (summary column, label with unit, factor to that unit)


_NONE = SETTINGS["none"].sets
_LV = SETTINGS["lv_av"].sets
_LS = SETTINGS["ls_av"].sets
_STEP = (
    ("settling_time_s", "settling [s]", 1.0),
    ("overshoot_mm", "overshoot [um]", 1e3),
    ("region_iae_mm_s", "region IAE [um s]", 1e3),
)
_WEIGHT = (
    ("applied_max_abs_error_mm", "applied max error [um]", 1e3),
    ("removed_max_abs_error_mm", "removed max error [um]", 1e3),
)
_SAME = ("scenario.force_sign_relative_to_motor2=same",)

#: The step (figs. 6.2-6.3) under no compensation, λ_v and λ_s (sign_trqctrl/av), and the 140 N weight with its
#: 1 s edges, sign(τ_m2(0)) = sign(F_D), under no compensation and λ_s (figs. 6.6-6.7).
SENSITIVITY_CASES: tuple[Case, ...] = (
    Case("step", "none", _NONE, _STEP),
    Case("step", "lambda_v-av", _LV, _STEP),
    Case("step", "lambda_s-av", _LS, _STEP),
    Case("weight", "none", (*_NONE, *_SAME), _WEIGHT),
    Case("weight", "lambda_s-av", (*_LS, *_SAME), _WEIGHT),
)


def _problem(params: Sequence[ensmod.Parameter]) -> dict:
    return {"num_vars": len(params), "names": [p.key for p in params], "bounds": [[0.0, 1.0]] * len(params)}


def sample(params: Sequence[ensmod.Parameter], method: str, n: int, seed: int = 0) -> np.ndarray:
    """SALib's sample of the unit hypercube: Morris ``n`` trajectories, or Saltelli's ``n (d + 2)`` points."""
    problem = _problem(params)
    if Method(method) is Method.morris:
        from SALib.sample import morris

        return morris.sample(problem, n, num_levels=MORRIS_LEVELS, seed=seed)
    from SALib.sample import sobol

    return sobol.sample(problem, n, calc_second_order=False, seed=seed)


def specs(
    params: Sequence[ensmod.Parameter],
    unit: np.ndarray,
    cases: Sequence[Case] = SENSITIVITY_CASES,
    sets: Sequence[str] = (),
):
    """One run per (case, sample point): the point's values as ``--set`` overrides after the case's, ``sets``
    last; the column ``sample`` and the drawn keys as summary columns."""
    from .sweep import RunSpec

    keys = tuple(dict.fromkeys(k for p in params for k in p.keys))
    out = []
    for case in cases:
        for i, u in enumerate(unit):
            row = ensmod.values(params, u)
            out.append(
                RunSpec(
                    case.experiment,
                    case.name,
                    (*case.sets, *ensmod.member_sets(row), *sets),
                    varied=keys,
                    columns=((SAMPLE_COLUMN, i),),
                )
            )
    return out


def outputs(
    rows: Sequence[Mapping], n_points: int, cases: Sequence[Case] = SENSITIVITY_CASES
) -> dict[tuple, np.ndarray]:
    """``(experiment, case, metric) -> values over the sample points`` from the summary's rows.

    A run that did not settle has the run's duration as its settling time (censored, not missing: "never
    settled" must count as slow); a failed run's values are NaN.
    """
    out: dict[tuple, np.ndarray] = {}
    by = {(r["experiment"], r["strategy"], int(r[SAMPLE_COLUMN])): r for r in rows}
    for case in cases:
        for col, _, scale in case.metrics:
            y = np.full(n_points, math.nan)
            for i in range(n_points):
                r = by.get((case.experiment, case.name, i))
                if r is None or r.get("status") != "ok":
                    continue
                v = finite_or_nan(r.get(col))
                if col.endswith("settling_time_s") and (math.isnan(v) or str(r.get("settled")).lower() == "false"):
                    v = finite_or_nan(r.get("duration_s"))
                y[i] = v * scale
            out[(case.experiment, case.name, col)] = y
    return out


def analyze(params: Sequence[ensmod.Parameter], method: str, unit: np.ndarray, y: np.ndarray, seed: int = 0):
    """Indices of one output: ``[(parameter, index name, value, confidence), ...]`` (NaN if a value is missing)."""
    problem = _problem(params)
    names = [p.key for p in params]
    if np.isnan(y).any():
        kinds = ("mu_star", "sigma") if Method(method) is Method.morris else ("S1", "ST")
        return [(k, kind, math.nan, math.nan) for k in names for kind in kinds]
    if Method(method) is Method.morris:
        from SALib.analyze import morris

        # one trajectory gives one elementary effect per parameter: its spread σ is undefined (NaN), which numpy
        # would announce with a RuntimeWarning on the user's terminal
        with warnings.catch_warnings():
            if len(y) < 2 * (len(names) + 1):
                warnings.simplefilter("ignore", RuntimeWarning)
            res = morris.analyze(problem, unit, y, num_levels=MORRIS_LEVELS, print_to_console=False, seed=seed)
        return [
            row
            for j, k in enumerate(names)
            for row in (
                (k, "mu_star", float(res["mu_star"][j]), float(res["mu_star_conf"][j])),
                (k, "sigma", float(res["sigma"][j]), math.nan),
            )
        ]
    from SALib.analyze import sobol

    res = sobol.analyze(problem, y, calc_second_order=False, print_to_console=False, seed=seed)
    return [
        row
        for j, k in enumerate(names)
        for row in (
            (k, "S1", float(res["S1"][j]), float(res["S1_conf"][j])),
            (k, "ST", float(res["ST"][j]), float(res["ST_conf"][j])),
        )
    ]


@dataclass
class Result:
    """What :func:`run` did and wrote."""

    out_dir: Path
    method: str
    n: int
    points: int
    parameters: tuple[ensmod.Parameter, ...]
    cases: tuple[Case, ...] = SENSITIVITY_CASES
    indices: list[dict] = field(default_factory=list)
    outcome: object = None  # the sweep's SweepOutcome
    wall_s: float = 0.0

    @property
    def main_index(self) -> str:
        return "mu_star" if self.method == Method.morris else "ST"


def _label(case: Case, col: str) -> str:
    unit_label = next(lab for c, lab, _ in case.metrics if c == col)
    return f"{case.experiment} {case.name}: {unit_label}"


#: The runs of a sensitivity study keep no time series (only their metrics are analysed).
NO_TIMESERIES = Execution(timeseries="none")


def run(
    out_dir: str | os.PathLike,
    *,
    method: str = Method.morris,
    n: int = 8,
    seed: int = 0,
    uncertainty: str | os.PathLike | None = None,
    exp_dir=None,
    sets: Sequence[str] = (),
    cases: Sequence[Case] = SENSITIVITY_CASES,
    execution: Execution = NO_TIMESERIES,
    force: bool = False,
    on_start=None,
    on_result=None,
) -> Result:
    """Sample, run every case at every point (the sweep engine, on ``execution``; ``force`` runs all again in a
    directory that holds runs; ``on_start`` and ``on_result`` are :func:`run_specs`'s progress callbacks), analyse
    and write ``samples.csv``, ``indices.csv``, ``report.md`` and ``sensitivity.png`` into ``out_dir``.

    Interrupted (Ctrl-C: ``outcome.interrupted``), it returns with the finished runs kept and nothing analysed
    or written over them; ``execution.resume`` runs the rest.

    Raises
    ------
    ConfigError
        A bad uncertainty file (naming the key and file), ``n`` < 1 or, for sobol, not a power of 2.
    """
    from ..config import ConfigError
    from .sweep import load_uncertainty, run_specs

    t0 = time.perf_counter()
    if n < 1 or (Method(method) is Method.sobol and n & (n - 1)):
        raise ConfigError(f"must be >= 1 (and a power of 2 for sobol), got {n}", key="--n")
    params = load_uncertainty(uncertainty, exp_dir=exp_dir)
    unit = sample(params, method, n, seed)
    keys = tuple(dict.fromkeys(k for p in params for k in p.keys))
    table = [ensmod.values(params, u) for u in unit]
    out = Path(out_dir)
    samples_text = ensmod.table_csv(table, keys).replace(ensmod.MEMBER_COLUMN, SAMPLE_COLUMN, 1)
    outcome = run_specs(
        specs(params, unit, cases, sets),
        out,
        exp_dir=exp_dir,
        execution=execution,
        force=force,
        files={SAMPLES_FILE: samples_text},
        on_start=on_start,
        on_result=on_result,
    )
    res = Result(out, str(method), n, len(unit), params, tuple(cases), outcome=outcome)
    if outcome.interrupted:  # indices of a part of the sample would read as the whole: nothing is analysed
        res.wall_s = time.perf_counter() - t0
        return res
    ys = outputs(outcome.rows, len(unit), cases)
    case_of = {(c.experiment, c.name): c for c in cases}
    for (exp, name, col), y in ys.items():
        label = _label(case_of[(exp, name)], col)
        for key, kind, value, conf in analyze(params, method, unit, y, seed):
            res.indices.append(
                {"output": label, "experiment": exp, "case": name, "metric": col, "parameter": key, "index": kind,
                 "value": value, "conf": conf, "mean": float(np.nanmean(y)) if np.isfinite(y).any() else math.nan}
            )  # fmt: skip
    res.wall_s = time.perf_counter() - t0
    _write(res)
    return res


def _indices_csv(rows: Sequence[Mapping]) -> str:
    cols = ["output", "experiment", "case", "metric", "parameter", "index", "value", "conf", "mean"]
    buf = io.StringIO()
    w = csv.DictWriter(buf, cols, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()


def _matrix(res: Result) -> tuple[list[str], list[str], np.ndarray]:
    """Outputs x parameters of the main index (μ* or ST)."""
    outs = list(dict.fromkeys(r["output"] for r in res.indices))
    params = [p.key for p in res.parameters]
    m = np.full((len(outs), len(params)), math.nan)
    for r in res.indices:
        if r["index"] == res.main_index:
            m[outs.index(r["output"]), params.index(r["parameter"])] = r["value"]
    return outs, params, m


def _short(key: str) -> str:
    return key.split(".", 1)[-1]


def _report(res: Result) -> str:
    outs, params, m = _matrix(res)
    index = "μ*" if res.main_index == "mu_star" else res.main_index
    what = (
        "μ* (Morris: mean absolute elementary effect, in the metric's unit per full range of the parameter)"
        if res.method == Method.morris
        else "ST (Sobol' total index: fraction of the variance with all interactions)"
    )
    o = res.outcome
    failed = sum(v for k, v in (o.counts if o else {}).items() if k != "ok")
    lines = [
        "# Sensitivity of the chapter-6 metrics to the unidentified parameters",
        "",
        f"Method {res.method}, n = {res.n}: {res.points} sample points x {len(res.cases)} settings = "
        f"{o.total if o else 0} runs ({failed} not ok), {res.wall_s:.0f} s. Parameters and ranges: "
        "`experiments/uncertainty.yaml`; each index measures the effect of moving a parameter across its range "
        "(a log-uniform one on its logarithm). A settling time that never settled counts as the run's duration.",
        "",
        f"## The three strongest drivers of each metric, by {what}",
        "",
        "| metric | mean | 1st | 2nd | 3rd |",
        "| --- | --- | --- | --- | --- |",
    ]
    means = {r["output"]: r["mean"] for r in res.indices}
    for i, out in enumerate(outs):
        row = m[i]
        if np.isnan(row).all():
            lines.append(f"| {out} | {means[out]:.3g} | (missing in some runs) | | |")
            continue
        order = np.argsort(-np.nan_to_num(row, nan=-np.inf))[:3]
        cells = [f"{_short(params[j])} {row[j]:.3g}" for j in order]
        lines.append(f"| {out} | {means[out]:.3g} | " + " | ".join(cells) + " |")
    lines += [
        "",
        f"## {index} of every parameter, as a fraction of the metric's strongest",
        "",
        "| parameter | " + " | ".join(outs) + " |",
        "| --- |" + " --- |" * len(outs),
    ]
    top = np.nanmax(np.where(np.isnan(m), -np.inf, m), axis=1, keepdims=True)
    rel = np.where(top > 0, m / np.where(top > 0, top, 1.0), math.nan)
    for j, p in enumerate(params):
        lines.append(f"| {_short(p)} | " + " | ".join("" if math.isnan(v) else f"{v:.2f}" for v in rel[:, j]) + " |")
    lines += ["", f"![indices]({FIGURE_FILE})", "", f"Every index with its confidence: `{INDICES_FILE}`; the sample: "
              f"`{SAMPLES_FILE}`; the runs: `summary.csv`.", ""]  # fmt: skip
    return "\n".join(lines)


def _figure(res: Result):
    from matplotlib.figure import Figure

    outs, params, m = _matrix(res)
    ncol = 4
    nrow = max(1, math.ceil(len(outs) / ncol))
    fig = Figure(figsize=(4.2 * ncol, 0.35 * len(params) * nrow + 0.9 * nrow), dpi=80)
    names = [_short(p) for p in params]
    ypos = np.arange(len(params))
    for i, out in enumerate(outs):
        ax = fig.add_subplot(nrow, ncol, i + 1)
        ax.barh(ypos, np.nan_to_num(m[i]), color="tab:blue")
        ax.set_yticks(ypos)
        ax.set_yticklabels(names if i % ncol == 0 else [""] * len(names), fontsize=7)
        ax.invert_yaxis()
        ax.set_title(out, fontsize=8)
        ax.tick_params(axis="x", labelsize=7)
    fig.suptitle(
        f"{'μ*' if res.main_index == 'mu_star' else res.main_index} per metric ({res.method}, n = {res.n})", fontsize=10
    )
    fig.subplots_adjust(left=0.14, right=0.98, top=0.93, bottom=0.04, wspace=0.25, hspace=0.45)
    return fig


def _write(res: Result) -> None:
    atomic_write_text(res.out_dir / INDICES_FILE, _indices_csv(res.indices))
    atomic_write_text(res.out_dir / REPORT_FILE, _report(res))
    atomic_savefig(res.out_dir / FIGURE_FILE, _figure(res))
