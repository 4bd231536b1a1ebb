"""The identification's targets: the thesis's values and our tolerances (``calibration_targets`` of
``reference/thesis_values.yaml``; none lives in code), each identified value checked against them
(:func:`calibration_checks`), and the behaviour targets of chapter 6 measured on the identified rack
(:func:`behaviour_targets`).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..constants import LIN_ENCODER_MM_PER_TICK
from ..reference import thesis_values
from . import friction


def thesis_reference() -> dict:
    """``dualmotor_cli/reference/thesis_values.yaml`` (:func:`dualmotor_cli.reference.thesis_values`), a copy the
    caller may change."""
    return copy.deepcopy(thesis_values())


def calibration_targets(reference: Mapping | None = None) -> dict:
    """The ``calibration_targets`` section: the thesis's values, our tolerances and behaviour thresholds."""
    return dict((reference or thesis_reference())["calibration_targets"])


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


def calibration_checks(identified: dict, reference: dict | None = None, *, rack=None) -> list[dict]:
    """Each identified value beside the thesis's value and the tolerance of ``calibration_targets``.

    Rows with ``tolerance_pct = None`` are shown for comparison only (the thesis's other coefficients).  The thesis
    reports no pre-sliding: σ_0 is checked against ``rack``'s own (the configuration's: on the simulated rack the
    rack that was identified, for a rack's logs the base it is compared with; no row without it).
    """
    ref = reference or thesis_reference()
    tg = calibration_targets(ref)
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
    if "presliding_stiffness_n_per_um" in identified and rack is not None:
        t = tg["presliding_stiffness"]
        rows.append(_check("pre-sliding stiffness σ_0", identified["presliding_stiffness_n_per_um"],
                           rack.friction_presliding_stiffness_n_per_um, t["tolerance_pct"], "N/µm",
                           "against the configuration's rack: the thesis reports none"))  # fmt: skip
    if identified.get("presliding_damping_ratio") is not None and rack is not None:
        t = tg["presliding_damping_ratio"]
        rows.append(_check("pre-sliding damping ratio ζ", identified["presliding_damping_ratio"],
                           rack.friction_presliding_damping_ratio, t["tolerance_pct"], "",
                           "against the configuration's rack: the thesis reports none"))  # fmt: skip
    if identified.get("presliding_elastic_fraction") is not None and rack is not None:
        t = tg["presliding_elastic_fraction"]
        rows.append(_check("pre-sliding elastic fraction κ", identified["presliding_elastic_fraction"],
                           rack.friction_presliding_elastic_fraction, t["tolerance_pct"], "",
                           "against the configuration's rack: the thesis reports none"))  # fmt: skip
    return rows


@dataclass
class Behaviour:
    """One behaviour target of chapter 6 measured on the simulated rack."""

    target: str
    thesis: str
    measured: dict
    criterion: str
    passed: bool
    note: str = ""


def behaviour_targets(
    config_files=(), sets=(), *, exp_dir=None, reference: Mapping | None = None
) -> tuple[list[Behaviour], dict]:
    """Measure ``behaviour_targets`` of ``thesis_values.yaml`` on the rack of the configuration; the pass
    thresholds are ``calibration_targets.behaviour``.

    - step of fig. 6.2 without compensation: peak torque, chatter index after the trajectory's end, gap
      crossings after the end, overshoot;
    - limit cycles with the chapter-6 ``limit-cycle`` experiment (p_ref = 0 held, a short push, metrics from
      its analysis window): regular control (strategy ``none``) and full torque control (strategy ``thesis``
      with λ_v, λ = 1 at rest, sign_trqctrl/av holding the initial sign);
    - the 140 N weight (section 6.2) hung on 2 s after the step's end with a 0.5 s rise, removed 4 s later;
    - convergence: the step's IAE and peak error at 20 and 40 substeps.

    Returns the targets and the time series of the runs (for figures).
    """
    from .. import run as runner
    from ..analysis import metrics
    from ..strategies import REGISTRY
    from ..trajectories import trajectory_end_s

    sets = list(sets)
    ref = reference or thesis_reference()
    bt = ref["behaviour_targets"]
    th = calibration_targets(ref)["behaviour"]
    out: list[Behaviour] = []
    runs: dict = {}

    lim = th["step_no_compensation"]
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
    ok = (
        meas["max_abs_torque_permille"] <= lim["max_abs_torque_permille"]
        and m["chatter_index"] <= lim["max_chatter_index_permille_per_sample"]
        and cross <= lim["max_gap_crossings_after_end"]
        and meas["overshoot_um"] <= lim["max_overshoot_um"]
    )
    crit = (f"max |τ| ≤ {lim['max_abs_torque_permille']:g} ‰, chatter index ≤ "
            f"{lim['max_chatter_index_permille_per_sample']:g} ‰/sample, ≤ {lim['max_gap_crossings_after_end']} gap "
            f"crossings after the end, overshoot ≤ {lim['max_overshoot_um']:g} µm")  # fmt: skip
    out.append(Behaviour("step without compensation", bt["step_no_compensation"], meas, crit, bool(ok)))

    # Limit cycles: the chapter-6 experiment (p_ref = 0 held after a short push; metrics from its analysis window).
    tick_um = 1e3 * LIN_ENCODER_MM_PER_TICK
    reg_max = th["limit_cycle_regular_control"]["max_peak_to_peak_um"]
    cfg = runner.resolve("limit-cycle", config_files, [*sets, "strategy.name=none"], exp_dir=exp_dir)
    ts, m_lc = runner.simulate_run(cfg)
    runs["limit_cycle_regular"] = ts
    ptp_reg = 1e3 * m_lc["lc_p_peak_to_peak_mm"]
    out.append(Behaviour("limit cycle, regular control", bt["limit_cycle_regular_control"],
                         {"p_peak_to_peak_um": ptp_reg, "encoder_ticks": ptp_reg / tick_um,
                          "dominant_frequency_hz": m_lc["lc_dominant_frequency_hz"]},
                         f"peak-to-peak ≤ {reg_max:g} µm", bool(ptp_reg <= reg_max),
                         "the simulated rack settles to within a few encoder ticks: smaller than the thesis's "
                         "few-µm cycles" if ptp_reg < 0.5 else ""))  # fmt: skip
    full = th["limit_cycle_full_torque_control"]
    ticks = full["max_peak_to_peak_ticks"]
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
                             f"peak-to-peak ≤ {ticks:g} linear-encoder ticks ({ticks * tick_um:.3f} µm) with λ = "
                             f"{full['lambda_at_rest']:g}",
                             bool(ptp <= ticks * tick_um + 1e-9 and lam == full["lambda_at_rest"]),
                             "regular control is as small here, so the simulated rack does not show the contrast of "
                             "fig. 6.1" if ptp_reg <= ticks * tick_um + 1e-9 else ""))  # fmt: skip
    else:
        out.append(Behaviour("limit cycle, full torque control", bt["limit_cycle_full_torque_control"], {},
                             "thesis strategy not available", False, "not measured"))  # fmt: skip

    lo, hi = th["weight_140N"]["max_error_applied_um"]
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
                         f"{lo:g} µm ≤ max error while applied < {hi:g} µm", bool(lo <= err_on < hi)))  # fmt: skip

    max_change = th["convergence"]["max_change_pct"]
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
                         f"IAE and peak error change by < {max_change:g} % from 20 to 40 substeps",
                         bool(100 * max(rel.values()) < max_change)))  # fmt: skip
    return out, runs
