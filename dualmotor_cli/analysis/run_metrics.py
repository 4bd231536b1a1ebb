"""The experiment-specific metrics of a run (thesis chapter 6): switching region, force windows, limit cycles,
stiffness, computed from its time series and configuration (:func:`analysis_metrics`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..constants import LIN_ENCODER_MM_PER_TICK

# numpy, pandas, the trajectories, scenarios, metrics, strategies and the numba core (sim) are imported where a
# run needs them: resolving a configuration (``dualmotor list parameters rack``, the CLI's option checks) must
# not pay for them (numpy alone takes 0.2 s to import, numba with scipy a second).
if TYPE_CHECKING:
    import pandas as pd

    from ..scenarios import ScenarioParams


#: Feedforward torques within ±1 permille count as zero when counting the trajectory's torque reversals.
TORQUE_REVERSAL_DEADBAND_PERMILLE = 1.0


#: How long after torque control starts the push-back of figure 6.2 is looked for [s] ("very quickly pushed
#: back as torque control started", section 6.1).
PUSHBACK_WINDOW_S = 0.5


@dataclass(frozen=True)
class ForceInfo:
    """How a run's external force was realised (see :mod:`dualmotor_cli.scenarios`)."""

    scenario: ScenarioParams  # effective: jitter applied, force_n signed as applied
    case: str  # how its sign was set: none, same, opposite (relative to motor 2's torque at t_on)
    tau_m1_at_on_permille: float | None = None  # torque commands at the force's start (from the probe)
    tau_m2_at_on_permille: float | None = None


def analysis_metrics(ts: pd.DataFrame, cfg: Any, info: ForceInfo | None = None) -> dict:
    """The experiment-specific metrics of a run (chapter 6), computed from its time series and configuration.

    ``cfg`` is the run's resolved configuration (a :class:`dualmotor_cli.run.config.RunConfig`: this layer
    reads its sections and imports nothing of the layer above).

    Keys (all runs): ``region_iae_mm_s`` (∫|p_error| dt over :func:`metrics.switching_region_mask`, None if the
    region is empty), ``region_start_s``, ``region_duration_s``, ``lambda_iae_mm_s`` and ``lambda_active_s``
    (the same over this run's own samples with λ > 0), ``scenario_*`` (the effective force: signed
    ``force_n``, ``t_on_s``, ``t_off_s``, ``rise_s``, ``fall_s``, ``profile``, ``seed``), ``disturbance_case``,
    ``torque_reversals_demanded`` (:func:`metrics.torque_reversals` of ``tau_ff_permille``), ``hf_error_rms_mm``
    (:func:`metrics.high_frequency_error_rms_mm`), ``velocity_overshoot_pct`` (a velocity step's,
    :func:`metrics.velocity_overshoot_pct`; None for other trajectories) ``pushback_mm``
    (:func:`metrics.pushback_mm` over :data:`PUSHBACK_WINDOW_S`), ``launch_regulator_torque_rms_permille`` and
    ``arrival_regulator_torque_rms_permille`` (:func:`metrics.regulator_torque_windows_permille`).  With a force
    applied and removed:
    :func:`metrics.disturbance_metrics` and :func:`metrics.backlash_traversal_metrics`.  With
    ``analysis.limit_cycle_from_s``: ``lc_*`` from :func:`metrics.limit_cycle_metrics` and
    ``lc_p_peak_to_peak_ticks``.  With ``analysis.stiffness``: :func:`metrics.stiffness_metrics` over
    ``t_on_s .. t_on_s + rise_s``.
    """
    import numpy as np

    from ..scenarios import effective_scenario
    from . import metrics as metmod

    an = cfg.analysis
    if info is None:
        info = ForceInfo(effective_scenario(cfg.scenario), "none")
    sc = info.scenario
    delta_p = an.region_delta_p_mm if an.region_delta_p_mm is not None else cfg.controller.friction_delta2_mm
    mask = metmod.switching_region_mask(
        ts,
        delta_v_mm_s=an.region_delta_v_mm_s,
        delta_p_mm=delta_p,
        margin_s=an.region_margin_s,
    )
    t = metmod.column(ts, "t_s")
    dt = np.diff(t)
    lam = metmod.column(ts, "lambda") > 0
    out: dict[str, Any] = {
        "region_iae_mm_s": metmod.iae_mm_s(ts, mask) if (mask[:-1] & mask[1:]).any() else None,
        "region_start_s": float(t[mask][0]) if mask.any() else None,
        "region_duration_s": float(np.sum(dt[mask[:-1] & mask[1:]])),
        "lambda_iae_mm_s": metmod.iae_mm_s(ts, lam),
        "lambda_active_s": float(np.sum(dt[lam[:-1] & lam[1:]])),
        "scenario_force_n": sc.force_n,
        "scenario_t_on_s": sc.t_on_s,
        "scenario_t_off_s": sc.t_off_s,
        "scenario_rise_s": sc.rise_s,
        "scenario_fall_s": sc.fall_s,
        "scenario_profile": sc.profile,
        "scenario_seed": cfg.scenario.seed,
        "disturbance_case": info.case if sc.force_n != 0 else None,
        "tau_m1_at_t_on_permille": info.tau_m1_at_on_permille,
        "tau_m2_at_t_on_permille": info.tau_m2_at_on_permille,
        # what the claims of docs/calibration.md need: the trajectory's own torque reversals, the error's
        # oscillation and the push-back as torque control starts
        "torque_reversals_demanded": metmod.torque_reversals(
            metmod.column(ts, "tau_ff_permille"), TORQUE_REVERSAL_DEADBAND_PERMILLE
        ),
        "hf_error_rms_mm": metmod.high_frequency_error_rms_mm(ts),
        "pushback_mm": metmod.pushback_mm(ts, PUSHBACK_WINDOW_S, delta_v_mm_s=cfg.trajectory.delta_v_mm_s),
        # the velocity loop's step responses (section 4.1)
        "velocity_overshoot_pct": (
            metmod.velocity_overshoot_pct(ts, cfg.trajectory.velocity_mm_s)
            if cfg.trajectory.kind == "velocity_step"
            else None
        ),
    }
    # the regulator's torque at launch and arrival (figure 4.13)
    out.update(metmod.regulator_torque_windows_permille(ts, delta_v_mm_s=cfg.trajectory.delta_v_mm_s))
    if sc.force_n != 0 and sc.t_on_s <= t[-1]:
        if info.tau_m2_at_on_permille is None:
            k_on = int(np.searchsorted(t, sc.t_on_s - 1e-9))
            out["tau_m1_at_t_on_permille"] = float(metmod.column(ts, "tau_m1_cmd_permille")[k_on])
            out["tau_m2_at_t_on_permille"] = float(metmod.column(ts, "tau_m2_cmd_permille")[k_on])
        tau2 = out["tau_m2_at_t_on_permille"]
        # sign(τ_m2(0)) relative to sign(F_D), as the thesis labels its cases (whatever set the force's sign)
        out["motor2_relative_sign"] = None if tau2 == 0 else float(np.sign(tau2) * np.sign(sc.force_n))
    if sc.force_n != 0 and sc.t_off_s is not None and sc.t_on_s < sc.t_off_s < t[-1]:
        out.update(metmod.disturbance_metrics(ts, sc.t_on_s, sc.t_off_s, band_mm=an.settling_band_mm))
        out.update(
            metmod.backlash_traversal_metrics(
                ts, sc.t_on_s, sc.t_off_s, (cfg.rack.gap_motor1_um, cfg.rack.gap_motor2_um)
            )
        )
    if an.limit_cycle_from_s is not None:
        lc = metmod.limit_cycle_metrics(ts, an.limit_cycle_from_s)
        out.update({f"lc_{k}": v for k, v in lc.items()})
        ptp = lc["p_peak_to_peak_mm"]
        out["lc_p_peak_to_peak_ticks"] = None if ptp is None else ptp / LIN_ENCODER_MM_PER_TICK
    if an.stiffness and sc.force_n != 0:
        t_end = sc.t_on_s + sc.rise_s if sc.profile == "trapezoid" else 0.5 * (sc.t_on_s + sc.t_off_s)
        out.update(metmod.stiffness_metrics(ts, sc.t_on_s, t_end))
    return out
