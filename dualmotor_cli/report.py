"""The chapter-6 report of a results directory: ``report.md`` and a self-contained ``report.html``.

::

    from dualmotor_cli import report
    md_path, html_path = report.write_report("results/reproduce")

The report reads only the results directory (``summary.csv`` and the run directories it lists, see
:mod:`dualmotor_cli.suite`) and ``reference/thesis_values.yaml``.  It regenerates the figures of thesis chapter 6
from the runs, gives the normalised-IAE, overshoot, settling-time and disturbance tables, and sets every finding
of the thesis beside what the simulation shows, with a plain verdict.  A partial results directory gives a
partial report: each section whose experiment has no runs says so.

``report.md`` links its figures from ``report-figures/`` (written beside it); ``report.html`` embeds them as
base64 PNG, so it is one file.  All three are written atomically.
"""

from __future__ import annotations

import base64
import html
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import suite
from .fileio import atomic_write_bytes, atomic_write_text

__all__ = ["REPORT_HTML", "REPORT_MD", "FIGURE_DIR", "build_report", "write_report"]

REPORT_MD = "report.md"
REPORT_HTML = "report.html"
FIGURE_DIR = "report-figures"

HOW_TO_ADD = {
    "limit-cycle": "dualmotor run limit-cycle; dualmotor run limit-cycle --lambda v --sign av",
    "step": "dualmotor run step --lambda none|--lambda v --sign av|--lambda s --sign av|--lambda s --sign s",
    "cosine": "dualmotor run cosine with the same four settings",
    "weight": "dualmotor run weight --set scenario.force_sign_relative_to_motor2=same|opposite "
    "--set scenario.seed=0|1|2 (and --set scenario.rise_s=0 --set scenario.fall_s=0 for a true step)",
    "weight-sweep": "dualmotor run weight-sweep --set scenario.force_n=20|50|100|140|200|300",
    "stiffness": "dualmotor run stiffness --set scenario.force_sign_relative_to_motor2=same|opposite",
}


# ---------------------------------------------------------------------------------------------------------
# A tiny document model rendered to Markdown and HTML
# ---------------------------------------------------------------------------------------------------------


@dataclass
class Doc:
    blocks: list[tuple] = field(default_factory=list)
    figures: list[tuple[str, bytes]] = field(default_factory=list)

    def h(self, level: int, text: str) -> None:
        self.blocks.append(("h", level, text))

    def p(self, text: str) -> None:
        self.blocks.append(("p", text))

    def ul(self, items: list[str]) -> None:
        if items:
            self.blocks.append(("ul", items))

    def table(self, header: list[str], rows: list[list[str]]) -> None:
        if rows:
            self.blocks.append(("table", header, rows))

    def missing(self, what: str, how: str | None = None) -> None:
        self.blocks.append(("missing", what + (f" (to add: `{how}`)" if how else "")))

    def fig(self, name: str, figure, caption: str) -> bool:
        if figure is None:
            return False
        png = suite.save_png(figure)
        self.figures.append((name, png))
        self.blocks.append(("fig", name, png, caption))
        return True


def _md_cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def render_md(doc: Doc) -> str:
    out: list[str] = []
    for b in doc.blocks:
        kind = b[0]
        if kind == "h":
            out.append("#" * b[1] + " " + b[2])
        elif kind == "p":
            out.append(b[1])
        elif kind == "missing":
            out.append(f"**Missing:** {b[1]}")
        elif kind == "ul":
            out.append("\n".join(f"- {item}" for item in b[1]))
        elif kind == "table":
            header, rows = b[1], b[2]
            lines = ["| " + " | ".join(_md_cell(h) for h in header) + " |", "|" + "---|" * len(header)]
            lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in rows]
            out.append("\n".join(lines))
        elif kind == "fig":
            out.append(f"![{b[3]}]({FIGURE_DIR}/{b[1]}.png)\n\n*{b[3]}*")
    return "\n\n".join(out) + "\n"


def _inline(text: str) -> str:
    """HTML-escape, then `code` and **bold** as in the Markdown."""
    s = html.escape(text, quote=False)
    parts = s.split("`")
    s = "".join(f"<code>{p}</code>" if i % 2 else p for i, p in enumerate(parts))
    parts = s.split("**")
    return "".join(f"<b>{p}</b>" if i % 2 else p for i, p in enumerate(parts))


CSS = """
body { font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto; padding: 0 1em; line-height: 1.45; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.5em; text-align: left; vertical-align: top; }
th { background: #eee; }
figure { margin: 1em 0; } figure img { max-width: 100%; } figcaption { font-style: italic; font-size: 0.9em; }
.missing { background: #fff4e0; border-left: 4px solid #e0a040; padding: 0.4em 0.8em; }
.agrees { color: #176617; font-weight: bold; } .disagrees { color: #a01818; font-weight: bold; }
.partly { color: #a06000; font-weight: bold; } code { background: #f3f3f3; padding: 0 0.2em; }
"""


def _verdict_html(cell: str) -> str:
    for word, cls in (("partly agrees", "partly"), ("disagrees", "disagrees"), ("agrees", "agrees")):
        if cell.startswith(word):
            return f'<span class="{cls}">{html.escape(cell)}</span>'
    return _inline(cell)


def render_html(doc: Doc, title: str) -> str:
    out = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(title)}</title><style>{CSS}</style></head><body>",
    ]
    for b in doc.blocks:
        kind = b[0]
        if kind == "h":
            out.append(f"<h{b[1]}>{_inline(b[2])}</h{b[1]}>")
        elif kind == "p":
            out.append(f"<p>{_inline(b[1])}</p>")
        elif kind == "missing":
            out.append(f'<p class="missing"><b>Missing:</b> {_inline(b[1])}</p>')
        elif kind == "ul":
            out.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in b[1]) + "</ul>")
        elif kind == "table":
            header, rows = b[1], b[2]
            out.append("<table><tr>" + "".join(f"<th>{_inline(h)}</th>" for h in header) + "</tr>")
            for row in rows:
                out.append("<tr>" + "".join(f"<td>{_verdict_html(str(c))}</td>" for c in row) + "</tr>")
            out.append("</table>")
        elif kind == "fig":
            data = base64.b64encode(b[2]).decode("ascii")
            out.append(
                f'<figure><img alt="{html.escape(b[3])}" src="data:image/png;base64,{data}">'
                f"<figcaption>{_inline(b[3])}</figcaption></figure>"
            )
    out.append("</body></html>")
    return "\n".join(out) + "\n"


# ---------------------------------------------------------------------------------------------------------
# Sections
# ---------------------------------------------------------------------------------------------------------


def _f(x, fmt="{:.3g}", scale=1.0):
    return suite._fmt(x, fmt, scale)


def _section_findings(doc: Doc, res: suite.Results, found: list[suite.Finding]) -> None:
    doc.h(2, "The thesis's findings beside ours")
    doc.p(
        "Each finding as `thesis_values.yaml` records it (thesis chapter 6), what our simulation shows, and whether "
        "the two agree: **agrees** when every checked claim holds, **partly agrees** when some do, **disagrees** when "
        "none does, **not run** without the runs to check it. The claims and our numbers are listed below the table."
    )
    doc.table(
        ["finding", "thesis", "our simulation", "verdict"],
        [[f.key, f.thesis, f.ours, f.verdict] for f in found],
    )
    for f in found:
        if f.checks:
            doc.p(f"**{f.key}** ({f.verdict}):")
            doc.ul([("yes: " if ok else "no: " if ok is not None else "n/a: ") + claim for claim, ok in f.checks])


def _section_limit_cycle(doc: Doc, res: suite.Results) -> None:
    doc.h(2, "Limit cycles (figure 6.1)")
    rows = suite.limit_cycle_table(res)
    if not rows:
        doc.missing("no runs of experiment `limit-cycle` in this results directory", HOW_TO_ADD["limit-cycle"])
        return
    doc.p(
        "p_ref = 0 held; a short 100 N half-sine push at 0.2 s disturbs the (otherwise perfectly still) simulated "
        "rack, and the metrics are taken once it has died out. Peak to peak of the measured cart position p_mm, "
        f"in um and in linear-encoder ticks ({suite.TICK_UM * 1e3:.2f} nm), and the dominant frequency of its "
        "spectrum (Hann window, linear detrend)."
    )
    doc.table(
        ["setting", "mode", "window from [s]", "peak to peak [um]", "ticks", "RMS [um]", "dominant frequency [Hz]"],
        [
            [
                r["setting"],
                r["mode"],
                _f(r["from_s"], "{:g}"),
                _f(r["ptp_um"]),
                _f(r["ticks"], "{:.0f}"),
                _f(r["rms_um"]),
                _f(r["freq_hz"]),
            ]
            for r in rows
        ],
    )
    if not any(r["mode"] == "regular control" for r in rows):
        doc.missing("no regular-control (strategy none) limit-cycle run", "dualmotor run limit-cycle")
    if not any(r["mode"] == "torque control" for r in rows):
        doc.missing("no full-torque-control limit-cycle run", "dualmotor run limit-cycle --lambda v --sign av")
    doc.fig("fig-6-1", suite.figure_limit_cycle(res), "Figure 6.1 regenerated: position with p_ref = 0.")


REGION_TEXT = (
    '**Switching region** (the thesis integrates the absolute error "at the region where the switching functions '
    'were active"): the samples where eq. 5.1 would give τ_m2 ≠ τ_totref if λ and sign_trqctrl were evaluated on '
    "the reference trajectory, i.e. where λ_v (|v_traj| < δ_vmax = 1 mm/s) or λ_s (|s_traj − p_traj| < δ_pmax = "
    "δ_2 = 0.1 mm) is non-zero **and** sign_trqctrl/av of the reference is non-zero (the reference is slowing down "
    "towards, or resting at, a stationary point it approached). It depends on the trajectory only, so it is the "
    "same for every control setting, and IAE = ∫|p_error| dt over it (trapezoid rule on t_s, only intervals whose "
    "both ends are in the region) can be normalised against the no-compensation run of the same experiment and "
    "overrides. The step's region runs from where p_traj comes within 0.1 mm of p_f (0.125 s before the step ends) "
    "to the end of the run; the cosine's is the 22 ms before each turning point (`analysis.region_margin_s` widens "
    "it). Overshoot: the largest excursion past the reference in the direction of the last motion; settling time: "
    "from the end of the trajectory to the last entry into |p_error| <= 1e-4 mm."
)


def _section_iae(doc: Doc, res: suite.Results, experiment: str, numbers: tuple[str, str], title: str) -> None:
    doc.h(2, f"{title} (figures {numbers[0]}, {numbers[1]})")
    rows = suite.iae_table(res, experiment)
    if not rows:
        doc.missing(f"no runs of experiment `{experiment}` in this results directory", HOW_TO_ADD[experiment])
        return
    if experiment == "step":
        doc.p(REGION_TEXT)
    r0 = rows[0]
    doc.p(
        f"Switching region: from t = {_f(r0['region_start_s'], '{:.3f}')} s, {_f(r0['region_duration_s'], '{:.3f}')} s "
        "in all."
    )
    header = ["setting", "runs", "region IAE [mm·s]", "normalised IAE", "overshoot [um]", "settling [s]"]
    header += ["max error [um]", "IAE whole run [mm·s]", "gap crossings m1/m2"]
    doc.table(
        header,
        [
            [
                r["setting"],
                str(r["n"]),
                _f(r["region_iae_mm_s"]),
                _f(r["normalised"]),
                _f(r["overshoot_um"]),
                r["settling_s"].text(fmt="{:.3g}") if experiment == "step" else "–",
                _f(r["max_error_um"]),
                _f(r["iae_mm_s"]),
                f"{_f(r['crossings'][0], '{:.0f}')}/{_f(r['crossings'][1], '{:.0f}')}",
            ]
            for r in rows
        ],
    )
    if not any(r["key"] == "none" for r in rows):
        doc.missing(f"no no-compensation `{experiment}` run to normalise against", f"dualmotor run {experiment}")
    if experiment == "step":
        doc.fig("fig-6-2", suite.figure_step(res), "Figure 6.2 regenerated: the end of the step, and λ.")
    else:
        doc.fig("fig-6-4", suite.figure_cosine(res), "Figure 6.4 regenerated: around a turning point, and λ.")
    doc.fig(
        f"fig-{numbers[1].replace('.', '-')}",
        suite.figure_iae_bars(res, experiment, numbers[1]),
        f"Figure {numbers[1]} regenerated: normalised IAE in the switching region.",
    )


def _rise_argument(doc: Doc, res: suite.Results) -> None:
    g1, g2 = suite._gap_um(res)
    target = 0.1 * 0.5 * (g1 + g2)
    rows = suite.rise_time_table(res)
    doc.h(3, "The force's rise and fall time")
    doc.p(
        "The thesis hung a 140 N weight on the cart by hand. A true step (0 s edges) makes the motors cross their "
        "gaps while the cart is free; a hand-hung weight comes on over a fraction of a second or more, and with a "
        "slow enough edge the motors cross while static friction still holds the cart. The thesis reports errors "
        f"of about 1e-1 of the gaps without compensation (~{target:.0f} um for gaps of {g1:g} and {g2:g} um). "
        "Below: our no-compensation maximum errors against the edge time (mean over repetitions of each case)."
    )
    if not rows:
        doc.missing("no no-compensation weight runs", HOW_TO_ADD["weight"])
        return
    doc.table(
        [
            "rise/fall [s]",
            "runs",
            *[f"{ev}, {case} [um]" for ev, case in suite.CASES],
            "mean of the four [um]",
            "/ thesis ~1e-1 gap",
        ],
        [
            [
                f"{r['rise_s']:g}",
                str(r["n"]),
                *[_f(r["cells"][c], "{:.1f}", 1e3) for c in suite.CASES],
                _f(r["mean"], "{:.1f}", 1e3),
                _f(None if r["mean"] is None else r["mean"] * 1e3 / target, "{:.2f}"),
            ]
            for r in rows
        ],
    )
    good = [r for r in rows if r["mean"] is not None]
    if len(good) >= 2:
        best = min(good, key=lambda r: abs(np.log(r["mean"] * 1e3 / target)))
        step = next((r for r in good if r["rise_s"] == 0), None)
        text = (
            f"The edge time whose errors come closest to the thesis's ~{target:.0f} um is {best['rise_s']:g} s "
            f"(mean {best['mean'] * 1e3:.1f} um)"
        )
        if step is not None and step is not best:
            text += f"; a true step gives {step['mean'] * 1e3:.1f} um, {step['mean'] / best['mean']:.1f} times as much"
        doc.p(text + ". This is why `experiments/weight.yaml` uses smooth 1 s edges by default; both are shown.")
        doc.fig("fig-rise", suite.figure_rise_time(res), "No-compensation errors against the force's edge time.")
    else:
        doc.missing(
            "weight runs at one edge time only, so the default cannot be argued from this directory's data",
            "dualmotor run weight --strategy none --set scenario.rise_s=0|0.25|0.5|1|2 (fall_s likewise)",
        )


def _section_weight(doc: Doc, res: suite.Results) -> None:
    doc.h(2, "140 N weight applied and removed (figures 6.6-6.15)")
    runs = res.of("weight")
    if not runs:
        doc.missing("no runs of experiment `weight` in this results directory", HOW_TO_ADD["weight"])
        return
    doc.p(
        "After a 20 mm step the cart rests; the force comes on at t_on, is held, and goes off at t_off. For each "
        "case sign(τ_m2(0)) = ±sign(F_D) -- the sign of motor 2's torque command at the instant the force starts, "
        "times the force's sign (without compensation both motors hold about +70 permille at rest after a positive "
        "step, with the thesis's sign/av motor 2 holds -143) -- the maximum |p_error| and the settling time into "
        "1e-4 mm measured from the start of the application (window t_on..t_off) and of the removal (t_off to the "
        "end). Mean over repetitions [min, max] (the thesis repeated each case three times; `scenario.seed` jitters "
        "t_on/t_off by ±0.1 s and the edge times by ±30 %). Traversed: runs in which the motor's encoder difference "
        "(reset at t_on) moved by more than half its gap."
    )
    _rise_argument(doc, res)
    variants = suite.weight_variants(res, min_settings=2) or suite.weight_variants(res)
    for variant in variants:
        rows = suite.weight_table(res, variant)
        if not rows:
            continue
        doc.h(3, f"Variant: {variant}")
        doc.table(
            ["setting", "case", "event", "runs", "edge [s]", "max error [um]", "settling [s]", "traversed m1/m2"],
            [
                [
                    r["setting"],
                    suite.CASE_TEXT[r["case"]],
                    r["event"],
                    str(r["n"]),
                    r["rise_s"].text(fmt="{:.2f}"),
                    r["max_error"].text(1e3, "{:.1f}"),
                    r["settling"].text(fmt="{:.2f}"),
                    f"{r['traversed_m1']}/{r['traversed_m2']} of {r['n']}",
                ]
                for r in rows
            ],
        )
        tag = variant.replace(" ", "-").replace("/", "-")
        doc.fig(
            f"fig-6-6-{tag}",
            suite.figure_weight_bars(res, variant, "max_error"),
            f"Figure 6.6 regenerated ({variant}): maximum position error, mean with [min, max].",
        )
        doc.fig(
            f"fig-6-7-{tag}",
            suite.figure_weight_bars(res, variant, "settling"),
            f"Figure 6.7 regenerated ({variant}): settling time.",
        )
        doc.h(4, f"Backlash traversal ({variant})")
        chosen = {}
        for r in sorted(
            (r for r in runs if r.variant == variant and r.path is not None),
            key=lambda r: (r.seed is not None, r.seed or 0),
        ):
            chosen.setdefault((r.key, r.case), r)
        drawn = 0
        for (key, case), number in suite.TRAVERSAL_FIGURES.items():
            run = chosen.pop((key, case), None)
            if run is None:
                continue
            drawn += doc.fig(
                f"fig-{number.replace('.', '-')}-{tag}",
                suite.figure_traversal(run, number),
                f"Figure {number} regenerated ({variant}, seed {run.seed}): {run.label}, {suite.CASE_TEXT[case]}.",
            )
        for (_, case), run in chosen.items():
            drawn += doc.fig(
                f"fig-traversal-{run.key}-{case}-{tag}",
                suite.figure_traversal(run),
                f"Backlash traversal ({variant}): {run.label}, {suite.CASE_TEXT.get(case or '', case)}.",
            )
        if not drawn:
            doc.missing("no weight run with its time series")
    if "true step" not in suite.weight_variants(res, min_settings=2):
        doc.missing(
            "no weight runs with a true step force for several control settings",
            "dualmotor run weight --set scenario.rise_s=0 --set scenario.fall_s=0 ...",
        )


def _section_weight_sweep(doc: Doc, res: suite.Results) -> None:
    doc.h(2, "Beyond the thesis: force pulses of several magnitudes (section 8.1)")
    rows = suite.weight_sweep_table(res)
    if not rows:
        doc.missing("no runs of experiment `weight-sweep` in this results directory", HOW_TO_ADD["weight-sweep"])
        return
    doc.p(
        "The weight experiment's start, loaded with smooth, exactly repeatable pulses instead of a hung weight: a "
        "1 s half-sine (default) or a linear ramp-hold-ramp (`scenario.profile=trapezoid`), over a range of "
        "magnitudes. Maximum |p_error| during the pulse (t_on..t_off) and after it, and the settling time into "
        "1e-4 mm after it (within the rest of the run)."
    )
    header = ["profile", "setting", "case", "|F| [N]", "max during the pulse [um]", "max after it [um]"]
    header += ["settling after it [s]", "m1/m2 traversed"]
    doc.table(
        header,
        [
            [
                r["profile"],
                r["setting"],
                suite.CASE_TEXT.get(r["case"], r["case"]),
                f"{r['force_n']:g}",
                _f(r["applied_um"], "{:.1f}"),
                _f(r["removed_um"], "{:.1f}"),
                r["removed_settling"].text(fmt="{:.2f}"),
                f"{'yes' if r['traversed_m1'] else 'no'}/{'yes' if r['traversed_m2'] else 'no'}",
            ]
            for r in rows
        ],
    )
    for profile in dict.fromkeys(r["profile"] for r in rows):
        doc.fig(
            f"fig-weight-sweep-{profile}",
            suite.figure_weight_sweep(res, profile),
            f"Maximum error against the force's magnitude ({profile}).",
        )


def _section_stiffness(doc: Doc, res: suite.Results) -> None:
    doc.h(2, "Beyond the thesis: stiffness at standstill (section 8.1, as Halt 2009)")
    rows = suite.stiffness_table(res)
    if not rows:
        doc.missing("no runs of experiment `stiffness` in this results directory", HOW_TO_ADD["stiffness"])
        return
    doc.p(
        "A force ramps linearly from 0 at standstill; deflection x = (p − p_traj) relative to the rest position. "
        "k = Σ F² / Σ F·x over the ramp (the inverse of the least-squares slope of x on F through the origin); the "
        "secant is max |F| / max |x| (the worst case). The integral action takes a held force up completely (the "
        "loop's static stiffness is infinite), so under a ramp the deflection tends to a value proportional to the "
        "ramp's rate: these stiffnesses hold at the rate given."
    )
    doc.table(
        [
            "setting",
            "case",
            "runs",
            "F max [N]",
            "rate [N/s]",
            "k [N/um]",
            "secant [N/um]",
            "max deflection [um]",
            "deflection at ramp end [um]",
            "gap crossings m1/m2",
        ],
        [
            [
                r["setting"],
                suite.CASE_TEXT.get(r["case"] or "", "–"),
                str(r["n"]),
                _f(r["force_n"], "{:+.0f}"),
                _f(r["rate"], "{:.0f}"),
                _f(r["k"]),
                _f(r["k_secant"]),
                _f(r["max_def"], "{:.1f}"),
                _f(r["end_def"], "{:.1f}"),
                f"{_f(r['crossings'][0], '{:.0f}')}/{_f(r['crossings'][1], '{:.0f}')}",
            ]
            for r in rows
        ],
    )
    doc.fig("fig-stiffness", suite.figure_stiffness(res), "Force against deflection during the slow ramp.")


def build_report(res: suite.Results) -> Doc:
    """The report of ``res`` as a :class:`Doc` (blocks and rendered figures)."""
    doc = Doc()
    counts = {e: len(res.of(e)) for e in res.experiments}
    doc.h(1, "Dual-motor backlash compensation: thesis chapter 6, reproduced")
    doc.p(
        f"Results directory `{res.root}`: {len(res.runs)} successful runs"
        + (f", {len(res.failed)} failed" if res.failed else "")
        + ". Runs per experiment: "
        + (", ".join(f"{e} {n}" for e, n in counts.items()) or "none")
        + ". Control settings: no compensation (both motors τ_totref), λ_v/λ_s (eqs. 5.3/5.4, λ = 1 at stationary "
        "points) with sign_trqctrl/av (eq. 5.5) or /s (eq. 5.6). Definitions: docs/chapter6.md and docs/metrics.md."
    )
    found = suite.findings(res)
    _section_findings(doc, res, found)
    _section_limit_cycle(doc, res)
    _section_iae(doc, res, "step", ("6.2", "6.3"), "Finite-jerk step")
    _section_iae(doc, res, "cosine", ("6.4", "6.5"), "Cosine")
    _section_weight(doc, res)
    _section_weight_sweep(doc, res)
    _section_stiffness(doc, res)
    other = [e for e in res.experiments if e not in suite.EXPERIMENTS]
    if other:
        doc.h(2, "Other experiments")
        doc.p("Runs of experiments outside chapter 6 (not analysed here): " + ", ".join(other) + ".")
    if res.failed:
        doc.h(2, "Failed runs")
        doc.table(
            ["experiment", "strategy", "status", "error"],
            [
                [r.get("experiment", ""), r.get("strategy", ""), r.get("status", ""), r.get("error", "")]
                for r in res.failed
            ],
        )
    return doc


def write_report(results_dir: str | os.PathLike) -> tuple[Path, Path]:
    """Write ``report.md`` (+ ``report-figures/*.png``) and ``report.html`` into ``results_dir``.

    Raises
    ------
    FileNotFoundError
        If ``results_dir/summary.csv`` does not exist.
    """
    t0 = time.perf_counter()
    root = Path(results_dir)
    res = suite.load_results(root)
    doc = build_report(res)
    doc.p(f"Report generated in {time.perf_counter() - t0:.1f} s.")
    figdir = root / FIGURE_DIR
    figdir.mkdir(parents=True, exist_ok=True)
    written = set()
    for name, png in doc.figures:
        atomic_write_bytes(figdir / f"{name}.png", png)
        written.add(f"{name}.png")
    for old in figdir.glob("*.png"):  # figures of an earlier report of this directory that this one has not
        if old.name not in written:
            old.unlink(missing_ok=True)
    md = root / REPORT_MD
    html_path = root / REPORT_HTML
    atomic_write_text(md, render_md(doc))
    atomic_write_text(html_path, render_html(doc, "dualmotor: thesis chapter 6"))
    return md, html_path
