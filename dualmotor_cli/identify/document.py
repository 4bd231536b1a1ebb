"""The identification's report (``report.md`` and ``report.html``) on the project's document model
(:mod:`dualmotor_cli.util.document`): each identified value beside the thesis's and its tolerance, what reading
each log found (warnings, repairs), the behaviour targets and the figures mirroring the thesis's; and the
directory written with it (:func:`write_all`: ``identified.json``, one directory per experiment).
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import shutil
from pathlib import Path

import numpy as np

from ..util.fileio import atomic_dir, json_safe
from .common import fill_identification_dir
from .names import EXPERIMENTS
from .pipeline import AllResult

TITLES = {
    "backlash": "Backlash (section 2.3, fig. 2.4)",
    "friction": "Friction model (section 4.3, figs. 4.3-4.4)",
    "static-friction": "Static friction (section 4.4)",
    "dynamic": "Dynamic model (eqs. 4.10-4.12, figs. 4.7-4.12)",
    "top-speed": "Top speed (section 2.2)",
    "presliding": "Pre-sliding stiffness σ_0 (beyond the thesis: LuGre's bristles, section 8.1)",
}


def _fmt(x) -> str:
    if x is None:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    if isinstance(x, float):
        return f"{x:.4g}" if abs(x) >= 1e-3 or x == 0 else f"{x:.3e}"
    return str(x)


def report_document(res: AllResult, *, figures: bool = True):
    """The report as a :class:`dualmotor_cli.util.document.Document` (figures under ``<experiment>/<name>``)."""
    from ..util.document import Document

    simulated = res.mode == "simulated"
    title = "Identification of the simulated rack against the thesis" if simulated else (
        f"Identification of {res.source}")  # fmt: skip
    doc = Document(title)
    doc.heading(1, title)
    doc.paragraph(f"Generated {_dt.datetime.now().astimezone().isoformat(timespec='seconds')} by `{res.command}`.")
    if simulated:
        doc.paragraph(
            "Each experiment ran on the simulated rack and was analysed from its raw log (table 2.1 units), exactly "
            "as a log of the real rack would be (`dualmotor identify <experiment> --from-log CSV`). The tolerances "
            "are the `calibration_targets` of `dualmotor_cli/reference/thesis_values.yaml`; the procedures are in "
            "`docs/identification.md`."
        )
        doc.paragraph(f"**Calibration: {'all targets pass' if res.all_pass else 'SOME TARGETS FAIL'}.**")
    else:
        logs = ", ".join(f"{exp}: `{r.source}`" for exp, r in res.results.items())
        missing = [e for e in EXPERIMENTS if e not in res.results]
        doc.paragraph(f"Logs analysed: {logs}." + (f" Not in the directory: {', '.join(missing)}." if missing else ""))
        doc.paragraph("This is another rack than the thesis's: the thesis's values are shown for comparison, not as "
                      "targets.")  # fmt: skip
        for kind, path in res.profiles.items():
            doc.paragraph(f"Written: the {kind} {'profile' if kind == 'rack' else 'feed-forward'} `{path}`.")
    doc.heading(2, "Identified values against the thesis")
    rows = []
    for r in res.checks:
        tol = "–" if r["tolerance_pct"] is None else f"{r['tolerance_pct']:g} %"
        dev = "–" if r["deviation_pct"] is None else f"{r['deviation_pct']:+.2f} %"
        result = "(comparison)" if r["pass"] is None else ("PASS" if r["pass"] else "FAIL")
        note = f" ({r['note']})" if r["note"] else ""
        rows.append([r["quantity"] + note, _fmt(r["identified"]), _fmt(r["thesis"]), r["unit"], tol, dev, result])
    doc.table(["quantity", "identified", "thesis", "unit", "tolerance", "deviation", "result"], rows, "lrrlrrl")
    if simulated:
        doc.paragraph(
            "The thesis's b1 and b2 absorb what its friction model missed on its rack (the text notes the mismatch "
            "after each step); on the simulated rack the identified friction model fits the rack, so b1 and b2 stay "
            "near zero and only b3 (the mass) is a calibration target."
        )
    notes = []
    for exp, r in res.results.items():
        info = r.log_info or {}
        for w in [*info.get("warnings", []), *r.warnings]:
            notes.append(f"{exp}: {w}")
        for rep in info.get("repairs", []):
            notes.append(f"{exp}: repaired {rep}")
    if notes or not simulated:
        doc.heading(2, "What the logs showed")
        doc.bullets(notes or ["no warnings, nothing repaired"])
    if res.behaviour:
        doc.heading(2, "Behaviour targets (chapter 6) measured on the same rack")
        brows = []
        for b in res.behaviour:
            meas = ", ".join(f"{k} = {_fmt(v)}" for k, v in b.measured.items()) or "–"
            note = f" — {b.note}" if b.note else ""
            brows.append([b.target, b.thesis, meas + note, b.criterion, "PASS" if b.passed else "FAIL"])
        doc.table(["target", "thesis", "measured", "criterion", "result"], brows)
    if figures:
        doc.heading(2, "Figures")
        for exp in EXPERIMENTS:
            r = res.results.get(exp)
            if r is None or r.figures is None:
                continue
            doc.heading(3, TITLES[exp])
            for name, fig in r.figures(r).items():
                doc.figure(f"{exp}/{name}", fig, f"{TITLES[exp]}: {name.replace('_', ' ')} — {r.source}")
        if res.behaviour_runs:
            doc.heading(3, "Behaviour runs")
            for name, fig in _behaviour_figures(res.behaviour_runs).items():
                doc.figure(f"behaviour/{name}", fig, name.replace("_", " "))
    return doc


def _behaviour_figures(runs: dict) -> dict:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from ..analysis.plotting import figure_run

    figs = {}
    if "step" in runs:
        figs["step"] = figure_run(runs["step"], "step of fig. 6.2, no compensation")
    if "weight_140n" in runs:
        figs["weight_140n"] = figure_run(runs["weight_140n"], "140 N weight after the step, no compensation")
    lc = {k: runs[k] for k in ("limit_cycle_regular", "limit_cycle_full_torque") if k in runs}
    if lc:
        fig = Figure(figsize=(10.0, 4.5), layout="tight")
        FigureCanvasAgg(fig)
        ax = fig.subplots()
        for name, ts in lc.items():
            t = ts["t_s"].to_numpy()
            sel = t >= t[-1] - 15.0
            p_um = (ts["p_mm"].to_numpy() - ts["p_traj_mm"].to_numpy()) * 1e3
            ax.plot(t[sel], p_um[sel], lw=1.0, label=name.replace("limit_cycle_", "") + " control")
        ax.set_xlabel("time t [s]")
        ax.set_ylabel("p − p_ref [µm]")
        ax.set_title("Standstill after the step (fig. 6.1)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
        figs["limit_cycles"] = fig
    return figs


def summary(res: AllResult) -> dict:
    """What ``identified.json`` holds: the values, each check, the behaviour targets, where each came from."""
    return {
        **res.identified,
        "mode": res.mode,
        "calibration_pass": res.all_pass if res.mode == "simulated" else None,
        "checks": res.checks,
        "behaviour": [b.__dict__ for b in res.behaviour],
        "sources": {exp: r.source for exp, r in res.results.items()},
        "warnings": {exp: r.warnings for exp, r in res.results.items() if r.warnings},
        "logs": {exp: r.log_info for exp, r in res.results.items() if r.log_info is not None},
        "profiles": {k: os.fspath(v) for k, v in res.profiles.items()},
        "generated": _dt.datetime.now().astimezone().isoformat(timespec="seconds"),
        "command": res.command,
    }


def write_all(res: AllResult, out_dir: str | os.PathLike, *, figures: bool = True) -> Path:
    """Write ``report.md``, ``report.html``, ``identified.json``, one directory per experiment (its data files
    and figures) and ``behaviour/``.

    The whole directory is built beside ``out_dir`` and swapped in (:func:`dualmotor_cli.util.fileio.atomic_dir`);
    entries of an existing ``out_dir`` that the pipeline does not produce (e.g. results of ``--from-log`` runs)
    are copied over first, so they survive.
    """
    out = Path(out_dir)
    own = {*EXPERIMENTS, "behaviour", "report.md", "report.html", "identified.json"}
    doc = report_document(res, figures=figures)
    with atomic_dir(out) as tmp:
        if out.is_dir():
            for entry in out.iterdir():
                if entry.name in own or entry.name.startswith("."):
                    continue
                if entry.is_dir():
                    shutil.copytree(entry, tmp / entry.name)
                else:
                    shutil.copy2(entry, tmp / entry.name)
        for exp, r in res.results.items():
            d = tmp / exp
            d.mkdir()
            fill_identification_dir(r, d, figures=False)  # the document writes the figures
        doc.write(tmp, figure_dir="", prune=False)
        text = json.dumps(json_safe(summary(res)), indent=2, ensure_ascii=False, allow_nan=False) + "\n"
        (tmp / "identified.json").write_text(text, encoding="utf-8")
    return out
