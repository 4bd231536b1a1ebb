"""Chapter-6 analyses: the experiments' metrics on simulated runs, and the cross-run helpers of dualmotor_cli.suite.

(The switching-region and stiffness metrics are tested in test_metrics.py, the scenarios in test_scenarios.py.)"""

import math

import numpy as np
import pytest

from dualmotor_cli import runner, suite
from dualmotor_cli.constants import LIN_ENCODER_MM_PER_TICK

THESIS = {
    "none": ["strategy.name=none"],
    "lv_av": ["strategy.name=thesis", "strategy.thesis.switching=v", "strategy.thesis.sign=av"],
    "ls_av": ["strategy.name=thesis", "strategy.thesis.switching=s", "strategy.thesis.sign=av"],
    "ls_s": ["strategy.name=thesis", "strategy.thesis.switching=s", "strategy.thesis.sign=s"],
}


def simulate(experiment, *sets):
    return runner.simulate_run(runner.resolve(experiment, sets=list(sets)))


# ------------------------------------------------------------------------------ experiments' analyses


@pytest.mark.slow
def test_limit_cycle_is_removed_in_full_torque_control():
    _, regular = simulate("limit-cycle")
    _, torque = simulate("limit-cycle", *THESIS["lv_av"])
    ticks = torque["lc_p_peak_to_peak_mm"] / LIN_ENCODER_MM_PER_TICK
    assert torque["lc_p_peak_to_peak_ticks"] == pytest.approx(ticks)
    assert ticks <= 1.5  # at or near the linear encoder's tick
    assert torque["lc_p_peak_to_peak_mm"] <= regular["lc_p_peak_to_peak_mm"]
    assert regular["lc_samples"] == 5001 and torque["lambda_min_applied"] == 1.0  # λ = 1 throughout


@pytest.mark.slow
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


@pytest.mark.slow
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
