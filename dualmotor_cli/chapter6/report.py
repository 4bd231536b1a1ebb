"""The chapter-6 report of a directory of runs: ``report.md`` and a self-contained ``report.html``.

::

    from dualmotor_cli import report
    md_path, html_path = report.write_report("results/reproduce")

The directory is a sweep's results directory or any directory of ``dualmotor run`` results
(:func:`dualmotor_cli.chapter6.load.load_results`).  The report is built from sections: first the thesis's
findings beside ours (:mod:`dualmotor_cli.chapter6.findings`), then one section per experiment of the
experiment registry that has one (:data:`SECTIONS`, in the registry's order), then the
experiments without a section and the failed runs.  A section whose runs are missing says so, with the
commands that add them (the record's ``hint``).  Figures are drawn in parallel worker processes.

``report.md`` links its figures from ``report-figures/`` (written beside it); ``report.html`` embeds them as
base64 PNG, so it is one file.  Everything is written atomically.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..util.document import Document
from . import sections, sections_disturbance, sections_outlook
from .findings import findings
from .load import Results, load_results
from .members import pool_members
from .sections import findings_section
from .verdicts import Evaluation, evaluate, findings_json

__all__ = [
    "FIGURE_DIR",
    "FINDINGS_JSON",
    "REPORT_HTML",
    "REPORT_MD",
    "build_report",
    "SECTIONS",
    "report_sections",
    "write_report",
]

REPORT_MD = "report.md"
FINDINGS_JSON = "findings.json"
REPORT_HTML = "report.html"
FIGURE_DIR = "report-figures"
TITLE = "dualmotor: thesis chapter 6"


def _registry(exp_dir: str | os.PathLike | None = None) -> dict[str, Any]:
    """The experiment registry; its built-in records when no experiments directory is at hand."""
    from .. import experiments
    from ..config import ConfigError

    try:
        return experiments.registry(exp_dir)
    except ConfigError:
        return {e.name: e for e in experiments.BUILTIN}


#: The report's section of each experiment that has one: experiment name -> ``section(doc, results, experiment)``.
SECTIONS: dict[str, Callable] = {
    "limit-cycle": sections.limit_cycle,
    "step": sections.step,
    "cosine": sections.cosine,
    "weight": sections_disturbance.weight,
    "weight-sweep": sections_disturbance.weight_sweep,
    "stiffness": sections_disturbance.stiffness,
    "velocity-step": sections_outlook.outlook,
}


def report_sections(exp_dir: str | os.PathLike | None = None) -> list[tuple[Any, Callable]]:
    """``(experiment record, section function)`` of every registered experiment with a section, in registry order."""
    return [(e, SECTIONS[e.name]) for e in _registry(exp_dir).values() if e.name in SECTIONS]


def build_report(
    res: Results, exp_dir: str | os.PathLike | None = None, evaluation: Evaluation | None = None
) -> Document:
    """The report of ``res`` as a :class:`~dualmotor_cli.util.document.Document` (figures still to be drawn).

    ``evaluation``: the verdicts over the members (:func:`.chapter6.verdicts.evaluate`), made here if None.
    """
    pool_members(res)  # ensemble members pool like repetitions: the tables' rows are per setting and context
    ev = evaluation if evaluation is not None else evaluate(res)
    doc = Document(TITLE)
    counts = {e: len(res.of(e)) for e in res.experiments}
    source = "" if res.has_summary else " (run directories, no summary.csv)"
    doc.heading(1, "Dual-motor backlash compensation: thesis chapter 6, reproduced")
    doc.paragraph(
        f"Results directory `{res.root}`{source}: {len(res.runs)} successful runs"
        + (f", {len(res.failed)} failed" if res.failed else "")
        + ". Runs per experiment: "
        + (", ".join(f"{e} {n}" for e, n in counts.items()) or "none")
        + ". Control settings: no compensation (both motors τ_totref), λ_v/λ_s (eqs. 5.3/5.4, λ = 1 at stationary "
        "points) with sign_trqctrl/av (eq. 5.5) or /s (eq. 5.6). Definitions: docs/chapter6.md and docs/metrics.md."
    )
    findings_section(doc, findings(res, ev), ev)
    sections = report_sections(exp_dir)
    for exp, section in sections:
        section(doc, res, exp)
    covered = {e.name for e, _ in sections}
    other = [e for e in res.experiments if e not in covered]
    if other:
        doc.heading(2, "Other experiments")
        doc.paragraph("Runs of experiments outside chapter 6 (not analysed here): " + ", ".join(other) + ".")
    if res.failed:
        doc.heading(2, "Failed runs")
        doc.table(
            ["experiment", "strategy", "status", "error"],
            [
                [r.get("experiment", ""), r.get("strategy", ""), r.get("status", ""), r.get("error", "")]
                for r in res.failed
            ],
        )
    return doc


def write_report(
    results_dir: str | os.PathLike, *, jobs: int | None = None, exp_dir: str | os.PathLike | None = None
) -> tuple[Path, Path]:
    """Write ``report.md`` (+ ``report-figures/*.png``), ``report.html`` and ``findings.json`` into ``results_dir``.

    ``findings.json`` is :func:`.chapter6.verdicts.findings_json` of the verdicts the report shows.

    ``jobs``: processes that draw the figures (None: one per core).

    Raises
    ------
    FileNotFoundError
        If ``results_dir`` is not a directory or holds no runs (neither ``summary.csv`` nor run directories).
    """
    t0 = time.perf_counter()
    root = Path(results_dir)
    from ..util.fileio import atomic_write_json

    res = pool_members(load_results(root))
    ev = evaluate(res)
    doc = build_report(res, exp_dir, ev)
    doc.render_figures(jobs)
    doc.paragraph(f"Report generated in {time.perf_counter() - t0:.1f} s.")
    md, html = doc.write(root, markdown=REPORT_MD, html=REPORT_HTML, figure_dir=FIGURE_DIR)
    atomic_write_json(root / FINDINGS_JSON, findings_json(ev))
    return md, html
