"""Chapter-6 analyses: the switching-region IAE, scenarios (profiles, jitter, force sign relative to motor 2), the
experiments' metrics on simulated runs, and the cross-run helpers of dualmotor_cli.suite."""

import math

import numpy as np
import pandas as pd
import pytest

from dualmotor_cli import metrics, runner, suite
from dualmotor_cli.constants import LIN_ENCODER_MM_PER_TICK
from dualmotor_cli.scenarios import ScenarioParams, effective_scenario, force_profile_n

THESIS = {
    "none": ["strategy.name=none"],
    "lv_av": ["strategy.name=thesis", "strategy.thesis.switching=v", "strategy.thesis.sign=av"],
    "ls_av": ["strategy.name=thesis", "strategy.thesis.switching=s", "strategy.thesis.sign=av"],
    "ls_s": ["strategy.name=thesis", "strategy.thesis.switching=s", "strategy.thesis.sign=s"],
}


def simulate(experiment, *sets):
    return runner.simulate_run(runner.resolve(experiment, sets=list(sets)))


# ------------------------------------------------------------------------------- the switching region


def synthetic_frame():
    """A reference that launches, moves, decelerates onto s_traj = 10 mm and rests there (1 ms samples)."""
    v = [0.0, 0.5, 5.0, 4.0, 3.0, 2.0, 0.8, 0.3, 0.0, 0.0, 0.0]
    a = [1.0, 1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, 0.0, 0.0, 0.0]
    p = [0.0, 0.0, 9.5, 9.7, 9.85, 9.95, 9.98, 9.99, 10.0, 10.0, 10.0]
    e = [0.0, 1.0, -2.0, 3.0, -4.0, 5.0, -6.0, 7.0, -8.0, 9.0, -10.0]
    return pd.DataFrame(
        {
            "t_s": np.arange(11) * 1e-3,
            "v_traj_mm_s": v,
            "a_traj_mm_s2": a,
            "p_traj_mm": p,
            "s_traj_mm": [10.0] * 11,
            "p_error_mm": e,
        }
    )


def test_switching_region_is_where_lambda_and_sign_av_of_the_reference_are_nonzero():
    ts = synthetic_frame()
    mask = metrics.switching_region_mask(ts, delta_v_mm_s=1.0, delta_p_mm=0.1)
    # sample 0-1: |v| < 1 but launching (sign/av 0); 2: decelerating but 0.5 mm away and at 5 mm/s;
    # 3: |s - p| = 0.3; 4: 0.15; 5: 0.05 -> in; 6-7: |v| < 1 too; 8-10: at rest, sign/av held -> in
    assert mask.tolist() == [False] * 5 + [True] * 6


def test_region_iae_matches_a_hand_computation():
    ts = synthetic_frame()
    mask = metrics.switching_region_mask(ts)
    e = np.abs(ts["p_error_mm"].to_numpy())
    hand = sum(0.5 * (e[k] + e[k + 1]) * 1e-3 for k in range(5, 10))
    assert metrics.iae_mm_s(ts, mask) == pytest.approx(hand, rel=1e-12)
    # widening by 2 ms on both sides takes samples 3 and 4 in (and nothing beyond the run's end)
    wide = metrics.switching_region_mask(ts, margin_s=2e-3)
    assert wide.tolist() == [False] * 3 + [True] * 8


def test_region_of_the_figure_6_2_step_starts_where_p_traj_is_within_delta2_of_p_f():
    ts, m = simulate("step", "simulation.duration_s=4")
    end = 3.2052577  # the step's duration (trajectories: case 3)
    assert end - 0.13 < m["region_start_s"] < end - 0.12
    assert m["region_duration_s"] == pytest.approx(4.0 - m["region_start_s"], abs=1e-9)
    mask = metrics.switching_region_mask(ts)
    assert m["region_iae_mm_s"] == pytest.approx(metrics.iae_mm_s(ts, mask))


def test_region_of_the_cosine_is_the_approach_to_each_turning_point():
    ts, m = simulate("cosine", "simulation.duration_s=3.2")
    mask = metrics.switching_region_mask(ts)
    t = ts["t_s"].to_numpy()
    starts, ends = t[1:][np.diff(mask.astype(int)) == 1], t[:-1][np.diff(mask.astype(int)) == -1]
    assert starts.tolist() == pytest.approx([1.478, 2.978])
    assert ends.tolist() == pytest.approx([1.500, 3.000])  # the turning point is the last sample of each stretch


# ------------------------------------------------------------------------------------------- scenarios


def test_half_sine_profile():
    sc = ScenarioParams(force_n=50.0, profile="half_sine", t_on_s=1.0, t_off_s=2.0)
    t = np.array([0.5, 1.0, 1.5, 1.75, 2.0, 3.0])
    assert force_profile_n(t, sc) == pytest.approx([0.0, 0.0, 50.0, 50.0 * math.sin(0.75 * math.pi), 0.0, 0.0])
    with pytest.raises(ValueError, match="half_sine"):
        ScenarioParams(force_n=1.0, profile="half_sine", t_on_s=1.0, t_off_s=None)


def test_repetition_jitter_is_seeded_bounded_and_keeps_a_true_step():
    sc = ScenarioParams(
        force_n=140.0, t_on_s=3.0, t_off_s=10.0, rise_s=1.0, fall_s=1.0, timing_jitter_s=0.1, rise_jitter_fraction=0.3
    )
    assert effective_scenario(sc) is sc  # no seed: no jitter
    reps = [effective_scenario(ScenarioParams(**{**sc.__dict__, "seed": k})) for k in range(3)]
    again = effective_scenario(ScenarioParams(**{**sc.__dict__, "seed": 1}))
    assert again == reps[1] and reps[0] != reps[1]
    for r in reps:
        assert abs(r.t_on_s - 3.0) <= 0.1 and abs(r.t_off_s - 10.0) <= 0.1
        assert 0.7 <= r.rise_s <= 1.3 and 0.7 <= r.fall_s <= 1.3 and r.seed is None
    step = effective_scenario(ScenarioParams(**{**sc.__dict__, "seed": 2, "rise_s": 0.0, "fall_s": 0.0}))
    assert step.rise_s == 0.0 and step.fall_s == 0.0 and step.t_on_s != 3.0


@pytest.mark.parametrize("key", list(THESIS))
@pytest.mark.parametrize("case", ["same", "opposite"])
def test_force_sign_relative_to_motor2_realises_the_thesis_cases(key, case):
    sets = [
        *THESIS[key],
        f"scenario.force_sign_relative_to_motor2={case}",
        "scenario.t_off_s=4",
        "simulation.duration_s=5",
    ]
    ts, m = simulate("weight", *sets)
    tau2 = m["tau_m2_at_t_on_permille"]
    assert tau2 == ts["tau_m2_cmd_permille"].iloc[3000]  # the probe's prefix is the run's own
    assert m["motor2_relative_sign"] == (1.0 if case == "same" else -1.0)
    assert np.sign(m["scenario_force_n"]) == np.sign(tau2) * (1 if case == "same" else -1)
    # after a positive step motor 2 opposes the motion under sign/av and /s, and holds +τ without compensation
    assert np.sign(tau2) == (1 if key == "none" else -1)


def test_weight_auto_case_follows_the_thesis_strategys_initial_sign():
    _, m = simulate("weight", *THESIS["ls_av"], "strategy.thesis.initial_sign=opposite", "simulation.duration_s=4")
    assert m["disturbance_case"] == "opposite" and m["motor2_relative_sign"] == -1.0
    _, m = simulate("weight", *THESIS["none"], "simulation.duration_s=4")  # none: force_n's sign, +140 N
    assert m["scenario_force_n"] == 140.0 and m["motor2_relative_sign"] == 1.0


def test_relative_sign_without_motor2_torque_is_a_clear_error():
    with pytest.raises(ValueError, match="holds no torque"):
        simulate("limit-cycle", "scenario.force_sign_relative_to_motor2=same")


# ------------------------------------------------------------------------------ experiments' analyses


def test_limit_cycle_is_removed_in_full_torque_control():
    _, regular = simulate("limit-cycle")
    _, torque = simulate("limit-cycle", *THESIS["lv_av"])
    ticks = torque["lc_p_peak_to_peak_mm"] / LIN_ENCODER_MM_PER_TICK
    assert torque["lc_p_peak_to_peak_ticks"] == pytest.approx(ticks)
    assert ticks <= 1.5  # at or near the linear encoder's tick
    assert torque["lc_p_peak_to_peak_mm"] <= regular["lc_p_peak_to_peak_mm"]
    assert regular["lc_samples"] == 5001 and torque["lambda_min_applied"] == 1.0  # λ = 1 throughout


def test_weight_with_a_smooth_rise_gives_errors_of_tens_of_um_a_true_step_more():
    smooth = {c: simulate("weight", f"scenario.force_sign_relative_to_motor2={c}")[1] for c in ("same", "opposite")}
    step = {
        c: simulate("weight", f"scenario.force_sign_relative_to_motor2={c}", "scenario.rise_s=0", "scenario.fall_s=0")[
            1
        ]
        for c in ("same", "opposite")
    }

    def errors(ms):
        return [ms[c][f"{ev}_max_abs_error_mm"] * 1e3 for c in ms for ev in ("applied", "removed")]

    assert all(1.0 < e < 100.0 for e in errors(smooth)), errors(smooth)
    assert 10.0 <= np.mean(errors(smooth)) <= 60.0
    assert np.mean(errors(step)) > np.mean(errors(smooth))
    m = smooth["same"]
    # without compensation both motors hold forward torque: a forward force reverses it, both pinions cross
    assert m["applied_traversed_m1"] and m["applied_traversed_m2"] and m["applied_gap_crossings_m1"] >= 1
    assert m["applied_settled"] and 0 < m["applied_settling_time_s"] < 7.0
    assert m["scenario_t_on_s"] == 3.0 and m["scenario_rise_s"] == 1.0


def test_stiffness_slope_is_positive_and_finite():
    # the direction that keeps each setting's motors on their flanks (no compensation: against their torque)
    for key, case in (("none", "opposite"), ("ls_av", "same")):
        _, m = simulate("stiffness", *THESIS[key], f"scenario.force_sign_relative_to_motor2={case}")
        k = m["stiffness_n_per_um"]
        assert k is not None and math.isfinite(k) and 0.5 < k < 1000, (key, k)
        assert m["stiffness_secant_n_per_um"] > 0
        assert np.sign(m["stiffness_max_deflection_um"]) == np.sign(m["scenario_force_n"])
        assert abs(m["stiffness_ramp_rate_n_per_s"]) == pytest.approx(200.0, rel=0.01)
        assert m["stiffness_gap_crossings_m1"] == 0


def test_stiffness_metrics_on_a_linear_spring():
    t = np.arange(0, 2.001, 1e-3)
    f = np.clip(t - 1.0, 0, None) * 100.0
    ts = pd.DataFrame(
        {"t_s": t, "f_ext_n": f, "p_traj_mm": 0.0, "p_mm": f / 20.0 * 1e-3, "contact_m1": 1, "contact_m2": -1}
    )
    m = metrics.stiffness_metrics(ts, 1.0, 2.0)
    assert m["stiffness_n_per_um"] == pytest.approx(20.0)
    assert m["stiffness_secant_n_per_um"] == pytest.approx(20.0)
    assert m["stiffness_max_deflection_um"] == pytest.approx(5.0)
    assert m["stiffness_gap_crossings_m1"] == 0


def test_backlash_traversal_metrics_reset_at_t_on():
    t = np.arange(0, 3.0, 1e-3)
    e1 = np.where(t < 1.0, 7.0, np.where(t < 2.0, 7.0 + 250.0, 7.0 + 1.0))
    ts = pd.DataFrame({"t_s": t, "enc_diff_m1_um": e1, "enc_diff_m2_um": 3.0, "lambda": 1.0, "sign_trqctrl": -1.0})
    m = metrics.backlash_traversal_metrics(ts, 1.0, 2.0, (256.9, 163.4))
    assert m["applied_enc_diff_m1_excursion_um"] == pytest.approx(250.0)
    assert m["applied_traversed_m1"] and not m["applied_traversed_m2"]
    assert m["removed_enc_diff_m1_end_um"] == pytest.approx(1.0) and m["sign_trqctrl_changes"] == 0


def test_analysis_section_appears_in_the_config_only_when_set():
    assert "analysis" not in runner.resolve("step").plain()
    assert runner.resolve("limit-cycle").plain()["analysis"]["limit_cycle_from_s"] == 5.0


# ----------------------------------------------------------------------------------- suite helpers


def test_strategy_key_and_verdicts():
    assert suite.strategy_key({"strategy": {"name": "none"}}) == "none"
    assert suite.strategy_key({"strategy": {"name": "thesis", "thesis": {"switching": "s", "sign": "av"}}}) == "ls_av"
    assert suite.strategy_key({"strategy": {"name": "thesis", "thesis": {"switching": "none"}}}) == "none"
    assert suite.strategy_key({"strategy": {"name": "full-preload"}}) == "full-preload"
    assert suite._verdict([("a", True), ("b", True)]) == "agrees"
    assert suite._verdict([("a", True), ("b", False), ("c", None)]) == "partly agrees"
    assert suite._verdict([("a", False)]) == "disagrees"
    assert suite._verdict([("a", None)]) == "not run"


def test_decimate_keeps_the_extremes():
    t = np.arange(100_000) * 1e-3
    y = np.sin(t)
    y[54_321] = 9.0
    td, yd = suite.decimate(t, y, 2000)
    assert len(td) <= 2100 and yd.max() == 9.0 and yd.min() == pytest.approx(y.min())
    assert np.all(np.diff(td) >= 0)


def test_stat_counts_unsettled_repetitions():
    s = suite.Stat.of([1.0, None, 3.0])
    assert (s.n, s.mean, s.lo, s.hi, s.missing) == (3, 2.0, 1.0, 3.0, 1)
    assert "1/3 not settled" in s.text()
    assert suite.Stat.of([None]).text() == "not settled"
