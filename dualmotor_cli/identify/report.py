"""``identify all``: the five experiments on the simulated rack, the calibration check against the thesis, the
behaviour targets of chapter 6 measured on the same rack, and ``report.md`` / ``identified.json``.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import shutil
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from ..constants import LIN_ENCODER_MM_PER_TICK
from ..control.params import ControllerParams
from ..fileio import atomic_dir, json_safe
from ..rack.params import RackParams
from . import backlash, dynamic, friction, static_friction, top_speed
from .common import Identification, fill_identification_dir

__all__ = [
    "EXPERIMENTS",
    "AllResult",
    "analyse",
    "behaviour_targets",
    "calibration_checks",
    "identified_values",
    "run_all",
    "simulate_log",
    "thesis_reference",
    "write_all",
]

#: The experiments in the order ``identify all`` runs them (friction before dynamic, which feeds it forward).
EXPERIMENTS = ("backlash", "friction", "static-friction", "dynamic", "top-speed")


def thesis_reference() -> dict:
    """``dualmotor_cli/reference/thesis_values.yaml``."""
    text = resources.files("dualmotor_cli").joinpath("reference/thesis_values.yaml").read_text(encoding="utf-8")
    return yaml.safe_load(text)


def simulate_log(
    experiment: str,
    rack: RackParams | None = None,
    controller: ControllerParams | None = None,
    *,
    substeps: int = 20,
    quick: bool = False,
    friction_model: dict | None = None,
):
    """The raw log of one experiment on the simulated rack (``quick``: shorter, for tests)."""
    rack = rack or RackParams()
    controller = controller or ControllerParams()
    if experiment == "backlash":
        return backlash.simulate_backlash_log(rack, controller, periods=2 if quick else 3, substeps=substeps)
    if experiment == "friction":
        speeds = (0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 10.0, 20.0, 50.0, 100.0, 150.0, 200.0) if quick else None
        kw = {"speeds_mm_s": speeds, "hold_s": 1.2} if quick else {}
        return friction.simulate_friction_log(rack, controller, substeps=substeps, **kw)
    if experiment == "static-friction":
        return static_friction.simulate_static_friction_log(
            rack, controller, repetitions=3 if quick else 5, substeps=substeps
        )
    if experiment == "dynamic":
        return dynamic.simulate_dynamic_log(rack, controller, friction=friction_model, substeps=substeps)
    if experiment == "top-speed":
        return top_speed.simulate_top_speed_log(rack, controller, substeps=substeps)
    raise ValueError(f"unknown experiment {experiment!r}; known: {', '.join(EXPERIMENTS)}")


def analyse(experiment: str, log, *, controller: ControllerParams | None = None, source: str = "simulated rack"):
    """Run one experiment's analysis on a validated raw log."""
    if experiment == "backlash":
        return backlash.identify_backlash(log, source=source)
    if experiment == "friction":
        return friction.identify_friction(log, source=source)
    if experiment == "static-friction":
        return static_friction.identify_static_friction(log, source=source)
    if experiment == "dynamic":
        return dynamic.identify_dynamic(log, controller=controller, source=source)
    if experiment == "top-speed":
        return top_speed.identify_top_speed(log, source=source)
    raise ValueError(f"unknown experiment {experiment!r}; known: {', '.join(EXPERIMENTS)}")


def identified_values(results: dict[str, Identification]) -> dict:
    """The flat set of identified values (``identified.json``) from whichever experiments are present."""
    out: dict = {}
    keys = {
        "backlash": ("gap_motor1_um", "gap_motor2_um", "alpha_motor1_deg", "alpha_motor2_deg"),
        "friction": ("friction_poly1", "friction_poly2", "friction_breakpoint_mm_s"),
        "static-friction": ("static_friction_permille",),
        "dynamic": ("b",),
        "top-speed": ("top_speed_mm_s",),
    }
    for exp, names in keys.items():
        if exp in results:
            for k in names:
                out[k] = results[exp].values[k]
    return out


def run_all(
    rack: RackParams | None = None,
    controller: ControllerParams | None = None,
    *,
    substeps: int = 20,
    quick: bool = False,
) -> dict[str, Identification]:
    """All five experiments on the simulated rack; the dynamic one feeds the identified friction model forward,
    as the thesis did (section 4.3)."""
    rack = rack or RackParams()
    controller = controller or ControllerParams()
    results: dict[str, Identification] = {}
    for exp in EXPERIMENTS:
        fm = None
        if exp == "dynamic":
            fm = {k: results["friction"].values[k] for k in friction.THESIS_FRICTION}
        log = simulate_log(exp, rack, controller, substeps=substeps, quick=quick, friction_model=fm)
        results[exp] = analyse(exp, log, controller=controller)
    return results


# ------------------------------------------------------------------------------------------ calibration


def friction_curve_deviation(values: dict, v_max_mm_s: float = 200.0, n: int = 401) -> tuple[float, float]:
    """Largest relative deviation of an identified mag_fric from eq. 4.7 over 0..v_max, and where it is."""
    v = np.linspace(0.0, v_max_mm_s, n)
    ref = friction.friction_magnitude(friction.THESIS_FRICTION, v)
    dev = np.abs(friction.friction_magnitude(values, v) / ref - 1.0)
    i = int(np.argmax(dev))
    return float(dev[i]), float(v[i])


def _check(name, identified, thesis, tol_pct, unit, note=""):
    dev = None if identified is None else (identified / thesis - 1.0)
    ok = None if tol_pct is None or dev is None else bool(abs(dev) * 100.0 <= tol_pct)
    return {
        "quantity": name,
        "identified": identified,
        "thesis": thesis,
        "unit": unit,
        "tolerance_pct": tol_pct,
        "deviation_pct": None if dev is None else 100.0 * dev,
        "pass": ok,
        "note": note,
    }


def calibration_checks(identified: dict, reference: dict | None = None) -> list[dict]:
    """Each identified value beside the thesis's value and the tolerance of ``calibration_targets``.

    Rows with ``tolerance_pct = None`` are shown for comparison only (the thesis's other coefficients).
    """
    ref = reference or thesis_reference()
    tg = ref["calibration_targets"]
    bl = ref["backlash"]
    rows = []
    if "gap_motor1_um" in identified:
        tol = tg["backlash_gap_um"]["tolerance_pct"]
        rows += [
            _check("Δp_1 gap motor 1", identified["gap_motor1_um"], tg["backlash_gap_um"]["motor1"], tol, "µm"),
            _check("Δp_2 gap motor 2", identified["gap_motor2_um"], tg["backlash_gap_um"]["motor2"], tol, "µm"),
            _check("α_1 (eq. 2.1)", identified["alpha_motor1_deg"], bl["angle_motor1_deg"], tol, "°", "follows Δp_1"),
            _check("α_2 (eq. 2.1)", identified["alpha_motor2_deg"], bl["angle_motor2_deg"], tol, "°", "follows Δp_2"),
        ]
    if "friction_poly1" in identified:
        tol = tg["friction_curve"]["tolerance_pct"]
        vmax = float(tg["friction_curve"]["range_mm_s"][1])
        dev, at = friction_curve_deviation(identified, vmax)
        rows.append(
            {
                "quantity": f"friction curve mag_fric, max deviation over 0-{vmax:.0f} mm/s",
                "identified": 100.0 * dev,
                "thesis": 0.0,
                "unit": "%",
                "tolerance_pct": tol,
                "deviation_pct": 100.0 * dev,
                "pass": bool(100.0 * dev <= tol),
                "note": f"largest at {at:.1f} mm/s",
            }
        )
        th = friction.THESIS_FRICTION
        for i, (a, b) in enumerate(zip(identified["friction_poly1"], th["friction_poly1"], strict=True)):
            rows.append(_check(f"polynomial 1 coefficient of v^{1 - i}", a, b, None, "‰"))
        for i, (a, b) in enumerate(zip(identified["friction_poly2"], th["friction_poly2"], strict=True)):
            rows.append(_check(f"polynomial 2 coefficient of v^{2 - i}", a, b, None, "‰"))
        rows.append(
            _check("breakpoint", identified["friction_breakpoint_mm_s"], th["friction_breakpoint_mm_s"], None, "mm/s")
        )
    if "static_friction_permille" in identified:
        t = tg["static_friction_single_motor_permille"]
        rows.append(_check("single-motor static friction", identified["static_friction_permille"], t["value"],
                           t["tolerance_pct"], "‰"))  # fmt: skip
    if "b" in identified:
        t = tg["dynamic_model_b3"]
        b_th = ref["control"]["dynamic_model_b"]
        rows.append(_check("b1 (eq. 4.12)", identified["b"][0], b_th[0], None, "‰/mm"))
        rows.append(_check("b2 (eq. 4.12)", identified["b"][1], b_th[1], None, "‰/(mm/s)"))
        rows.append(_check("b3 (eq. 4.12)", identified["b"][2], t["value"], t["tolerance_pct"], "‰/(mm/s²)"))
    if "top_speed_mm_s" in identified:
        t = tg["v_max_both_motors_mm_s"]
        rows.append(_check("top speed, both motors", identified["top_speed_mm_s"], t["value"], t["tolerance_pct"],
                           "mm/s"))  # fmt: skip
    return rows


# -------------------------------------------------------------------------------------- behaviour targets


@dataclass
class Behaviour:
    """One behaviour target of chapter 6 measured on the simulated rack."""

    target: str
    thesis: str
    measured: dict
    criterion: str
    passed: bool
    note: str = ""


@dataclass
class AllResult:
    results: dict[str, Identification]
    identified: dict
    checks: list[dict]
    behaviour: list[Behaviour] = field(default_factory=list)
    behaviour_runs: dict = field(default_factory=dict)
    command: str = ""

    @property
    def all_pass(self) -> bool:
        return all(r["pass"] is not False for r in self.checks)


def behaviour_targets(config_files=(), sets=(), *, exp_dir=None) -> tuple[list[Behaviour], dict]:
    """Measure ``behaviour_targets`` of ``thesis_values.yaml`` on the rack of the configuration.

    - step of fig. 6.2 without compensation: peak torque, chatter index after the trajectory's end, gap
      crossings after the end, overshoot;
    - limit cycles with the chapter-6 ``limit-cycle`` experiment (p_ref = 0 held, a short push, metrics from
      its analysis window): regular control (strategy ``none``) and full torque control (strategy ``thesis``
      with λ_v, λ = 1 at rest, sign_trqctrl/av holding the initial sign);
    - the 140 N weight (section 6.2) hung on 2 s after the step's end with a 0.5 s rise, removed 4 s later;
    - convergence: the step's IAE and peak error at 20 and 40 substeps.

    Returns the targets and the time series of the runs (for figures).
    """
    from .. import metrics, runner
    from ..strategies import REGISTRY
    from ..trajectories import trajectory_end_s

    sets = list(sets)
    ref = thesis_reference()
    bt = ref["behaviour_targets"]
    out: list[Behaviour] = []
    runs: dict = {}

    cfg = runner.resolve("step", config_files, [*sets, "strategy.name=none"], exp_dir=exp_dir)
    te = trajectory_end_s(cfg.trajectory)
    ts, m = runner.simulate_run(cfg)
    runs["step"] = ts
    tail = ts[ts["t_s"] >= te]
    cross = metrics.gap_crossings(tail["contact_m1"]) + metrics.gap_crossings(tail["contact_m2"])
    meas = {
        "max_abs_torque_permille": m["max_abs_torque_permille"],
        "chatter_index_permille_per_sample": m["chatter_index"],
        "gap_crossings_after_end": cross,
        "overshoot_um": 1e3 * m["overshoot_mm"],
    }
    ok = meas["max_abs_torque_permille"] <= 500 and m["chatter_index"] <= 1.0 and cross == 0
    ok = ok and meas["overshoot_um"] <= 5.0
    out.append(Behaviour("step without compensation", bt["step_no_compensation"], meas,
                         "max |τ| ≤ 500 ‰, chatter index ≤ 1 ‰/sample, 0 gap crossings after the end, overshoot ≤ 5 µm",
                         bool(ok)))  # fmt: skip

    # Limit cycles: the chapter-6 experiment (p_ref = 0 held after a short push; metrics from its analysis window).
    cfg = runner.resolve("limit-cycle", config_files, [*sets, "strategy.name=none"], exp_dir=exp_dir)
    ts, m_lc = runner.simulate_run(cfg)
    runs["limit_cycle_regular"] = ts
    ptp_reg = 1e3 * m_lc["lc_p_peak_to_peak_mm"]
    tick_um = 1e3 * LIN_ENCODER_MM_PER_TICK
    out.append(Behaviour("limit cycle, regular control", bt["limit_cycle_regular_control"],
                         {"p_peak_to_peak_um": ptp_reg, "encoder_ticks": ptp_reg / tick_um,
                          "dominant_frequency_hz": m_lc["lc_dominant_frequency_hz"]},
                         "peak-to-peak ≤ 5 µm", bool(ptp_reg <= 5.0),
                         "the simulated rack settles to within a few encoder ticks: smaller than the thesis's "
                         "few-µm cycles" if ptp_reg < 0.5 else ""))  # fmt: skip
    if "thesis" in REGISTRY:
        cfg = runner.resolve(
            "limit-cycle", config_files,
            [*sets, "strategy.name=thesis", "strategy.thesis.switching=v", "strategy.thesis.sign=av"],
            exp_dir=exp_dir,
        )  # fmt: skip
        ts, m_lc = runner.simulate_run(cfg)
        runs["limit_cycle_full_torque"] = ts
        lam = float(ts["lambda"].iloc[-1])
        ptp = 1e3 * m_lc["lc_p_peak_to_peak_mm"]
        out.append(Behaviour("limit cycle, full torque control", bt["limit_cycle_full_torque_control"],
                             {"p_peak_to_peak_um": ptp, "encoder_ticks": ptp / tick_um, "lambda_at_rest": lam,
                              "tau_m2_at_rest_permille": float(ts["tau_m2_cmd_permille"].iloc[-1])},
                             "peak-to-peak ≤ 3 linear-encoder ticks (0.059 µm) with λ = 1",
                             bool(ptp <= 3 * tick_um + 1e-9 and lam == 1.0),
                             "regular control is as small here, so the simulated rack does not show the contrast of "
                             "fig. 6.1" if ptp_reg <= 3 * tick_um + 1e-9 else ""))  # fmt: skip
    else:
        out.append(Behaviour("limit cycle, full torque control", bt["limit_cycle_full_torque_control"], {},
                             "thesis strategy not available", False, "not measured"))  # fmt: skip

    t_on = te + 2.0
    w_sets = [*sets, "strategy.name=none", f"simulation.duration_s={te + 10.0}", "scenario.force_n=140",
              f"scenario.t_on_s={t_on}", f"scenario.t_off_s={t_on + 4.0}", "scenario.rise_s=0.5",
              "scenario.fall_s=0.5"]  # fmt: skip
    cfg = runner.resolve("step", config_files, w_sets, exp_dir=exp_dir)
    ts, _ = runner.simulate_run(cfg)
    runs["weight_140n"] = ts
    dm = metrics.disturbance_metrics(ts, t_on, t_on + 4.0)
    err_on = 1e3 * dm["applied_max_abs_error_mm"]
    err_off = 1e3 * dm["removed_max_abs_error_mm"]
    gap_mean = 0.5 * (cfg.rack.gap_motor1_um + cfg.rack.gap_motor2_um)
    out.append(Behaviour("140 N weight, no compensation", bt["weight_140N_without_gap_crossing_um"],
                         {"max_error_applied_um": err_on, "max_error_removed_um": err_off,
                          "fraction_of_mean_gap": err_on / gap_mean,
                          "settling_applied_s": dm["applied_settling_time_s"],
                          "gap_crossings_applied": dm["applied_gap_crossings_m1"] + dm["applied_gap_crossings_m2"]},
                         "10 µm ≤ max error while applied < 100 µm", bool(10.0 <= err_on < 100.0)))  # fmt: skip

    conv = {}
    for n in (20, 40):
        cfg = runner.resolve("step", config_files, [*sets, "strategy.name=none", f"simulation.substeps={n}"],
                             exp_dir=exp_dir)  # fmt: skip
        conv[n] = runner.simulate_run(cfg)[1]
    rel = {
        k: abs(conv[20][k] - conv[40][k]) / max(abs(conv[20][k]), abs(conv[40][k]))
        for k in ("iae_mm_s", "max_abs_error_mm")
    }
    out.append(Behaviour("convergence in the substep", bt["convergence"],
                         {f"{k}_change_pct": 100 * v for k, v in rel.items()},
                         "IAE and peak error change by < 1 % from 20 to 40 substeps",
                         bool(max(rel.values()) < 0.01)))  # fmt: skip
    return out, runs


# ------------------------------------------------------------------------------------------------ writing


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


def _cell(text) -> str:
    """Table-cell text: a literal | would end the cell."""
    return str(text).replace("|", "\\|")


def report_markdown(res: AllResult, figure_names: dict[str, list[str]], behaviour_figs: list[str]) -> str:
    """The text of ``report.md``."""
    lines = [
        "# Identification of the simulated rack against the thesis",
        "",
        f"Generated {_dt.datetime.now().astimezone().isoformat(timespec='seconds')} by `{res.command}`.",
        "Each experiment ran on the simulated rack and was analysed from its raw log (table 2.1 units), exactly as a "
        "log of the real rack would be (`dualmotor identify <experiment> --from-log CSV`). See "
        "`docs/identification.md` for the procedures.",
        "",
        f"**Calibration: {'all targets pass' if res.all_pass else 'SOME TARGETS FAIL'}.**",
        "",
        "## Identified values against the thesis",
        "",
        "| quantity | identified | thesis | unit | tolerance | deviation | result |",
        "| --- | ---: | ---: | --- | ---: | ---: | --- |",
    ]
    for r in res.checks:
        tol = "–" if r["tolerance_pct"] is None else f"{r['tolerance_pct']:g} %"
        dev = "–" if r["deviation_pct"] is None else f"{r['deviation_pct']:+.2f} %"
        result = "(comparison)" if r["pass"] is None else ("PASS" if r["pass"] else "**FAIL**")
        note = f" ({r['note']})" if r["note"] else ""
        lines.append(
            f"| {_cell(r['quantity'] + note)} | {_fmt(r['identified'])} | {_fmt(r['thesis'])} | {r['unit']} | {tol} | "
            f"{dev} | {result} |"
        )
    lines += [
        "",
        "The thesis's b1 and b2 absorb what its friction model missed on its rack (the text notes the mismatch "
        "after each step); on the simulated rack the identified friction model fits the rack, so b1 and b2 stay "
        "near zero and only b3 (the mass) is a calibration target.",
        "",
        "## Behaviour targets (chapter 6) measured on the same rack",
        "",
        "| target | thesis | measured | criterion | result |",
        "| --- | --- | --- | --- | --- |",
    ]
    for b in res.behaviour:
        meas = ", ".join(f"{k} = {_fmt(v)}" for k, v in b.measured.items()) or "–"
        note = f" — {b.note}" if b.note else ""
        result = "PASS" if b.passed else "**FAIL**"
        lines.append(
            f"| {_cell(b.target)} | {_cell(b.thesis)} | {_cell(meas + note)} | {_cell(b.criterion)} | {result} |"
        )
    lines += ["", "## Figures", ""]
    titles = {
        "backlash": "Backlash (fig. 2.4)",
        "friction": "Friction model (figs. 4.3-4.4)",
        "static-friction": "Static friction (section 4.4)",
        "dynamic": "Dynamic model (figs. 4.7-4.12)",
        "top-speed": "Top speed (section 2.2)",
    }
    for exp in EXPERIMENTS:
        if figure_names.get(exp):
            lines += [f"### {titles[exp]}", ""]
            lines += [f"![{name}]({exp}/{name})" for name in figure_names[exp]]
            lines.append("")
    if behaviour_figs:
        lines += ["### Behaviour runs", ""] + [f"![{n}](behaviour/{n})" for n in behaviour_figs] + [""]
    return "\n".join(lines)


def _behaviour_figures(runs: dict) -> dict:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from ..plotting import figure_run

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


def write_all(res: AllResult, out_dir: str | os.PathLike, *, figures: bool = True) -> Path:
    """Write ``report.md``, ``identified.json``, one directory per experiment and ``behaviour/``.

    The whole directory is built beside ``out_dir`` and swapped in (:func:`dualmotor_cli.fileio.atomic_dir`);
    entries of an existing ``out_dir`` that ``identify all`` does not produce (e.g. results of ``--from-log``
    runs) are copied over first, so they survive.
    """
    from ..plotting import save_figure

    out = Path(out_dir)
    own = {*EXPERIMENTS, "behaviour", "report.md", "identified.json"}
    with atomic_dir(out) as tmp:
        if out.is_dir():
            for entry in out.iterdir():
                if entry.name in own or entry.name.startswith("."):
                    continue
                if entry.is_dir():
                    shutil.copytree(entry, tmp / entry.name)
                else:
                    shutil.copy2(entry, tmp / entry.name)
        names = {}
        for exp, r in res.results.items():
            d = tmp / exp
            d.mkdir()
            names[exp] = fill_identification_dir(r, d, figures=figures)
        bnames = []
        if figures and res.behaviour_runs:
            (tmp / "behaviour").mkdir()
            for name, fig in _behaviour_figures(res.behaviour_runs).items():
                save_figure(fig, tmp / "behaviour" / f"{name}.png")
                bnames.append(f"{name}.png")
        summary = {
            **res.identified,
            "calibration_pass": res.all_pass,
            "checks": res.checks,
            "behaviour": [b.__dict__ for b in res.behaviour],
            "generated": _dt.datetime.now().astimezone().isoformat(timespec="seconds"),
            "command": res.command,
        }
        (tmp / "identified.json").write_text(json.dumps(json_safe(summary), indent=2, ensure_ascii=False) + "\n")
        (tmp / "report.md").write_text(report_markdown(res, names, bnames) + "\n", encoding="utf-8")
    return out
