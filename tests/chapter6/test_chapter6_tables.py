"""The chapter-6 tables against hand computations on hand-made results directories."""

import pytest

from dualmotor_cli.chapter6 import tables
from dualmotor_cli.chapter6.load import load_results
from dualmotor_cli.chapter6.tables import Stat


def step_metrics(iae, overshoot_mm=0.0, settling=1.0, **more):
    return {
        "region_iae_mm_s": iae,
        "iae_mm_s": 10 * iae,
        "overshoot_mm": overshoot_mm,
        "settling_time_s": settling,
        "max_abs_error_mm": 0.03,
        "region_start_s": 3.08,
        "region_duration_s": 6.92,
        "gap_crossings_m1": 0,
        "gap_crossings_m2": 1,
        **more,
    }


def test_stat_is_the_median_and_5_to_95_percent_range_and_counts_unsettled_repetitions():
    s = Stat.of([1.0, None, 3.0])
    # numpy's linear percentiles of (1, 3): 1 + 0.05 * 2 = 1.1 and 1 + 0.95 * 2 = 2.9
    assert (s.n, s.median, s.lo, s.hi, s.missing) == (3, 2.0, pytest.approx(1.1), pytest.approx(2.9), 1)
    assert s.text() == "2 [1.1, 2.9] (1/3 not settled)"
    s = Stat.of([5.0, 1.0, 2.0, 100.0])  # a median, not a mean: one outlier does not move it
    assert s.median == 3.5 and s.hi == pytest.approx(85.75) and s.text(missing="–").startswith("3.5 [1.15, 85.")
    assert Stat.of([None]).text() == "not settled" and Stat.of([]).text() == "–"


def test_iae_is_normalised_run_by_run_against_no_compensation_of_the_same_context_and_repetition(tmp_path, build):
    # two gaps x two repetitions; by hand: gap 100 -> ls/none = 6/2 and 10/4, mean 2.75; gap 256.9 -> 9/3, 12/4: 3
    for gap, reps in ((100.0, ((2.0, 6.0), (4.0, 10.0))), (256.9, ((3.0, 9.0), (4.0, 12.0)))):
        for seed, (iae_none, iae_ls) in enumerate(reps):
            sc = {"seed": seed}
            build.run(tmp_path, "step", "none", step_metrics(iae_none), rack={"gap_motor1_um": gap}, scenario=sc)
            build.run(
                tmp_path,
                "step",
                "ls_av",
                step_metrics(iae_ls, overshoot_mm=1e-4 * (seed + 1), settling=None if seed else 4.0),
                rack={"gap_motor1_um": gap},
                scenario=sc,
            )
    rows = tables.iae_table(load_results(tmp_path), "step")
    assert [(r["context"], r["key"], r["n"]) for r in rows] == [
        ((("rack.gap_motor1_um", 100.0),), "none", 2),
        ((("rack.gap_motor1_um", 100.0),), "ls_av", 2),
        ((("rack.gap_motor1_um", 256.9),), "none", 2),
        ((("rack.gap_motor1_um", 256.9),), "ls_av", 2),
    ]
    assert [r["normalised"] for r in rows] == pytest.approx([1.0, 2.75, 1.0, 3.0])
    ls = rows[1]
    assert ls["region_iae_mm_s"] == pytest.approx(8.0) and ls["iae_mm_s"] == pytest.approx(80.0)
    assert ls["overshoot_um"] == pytest.approx(0.15)  # median of 0.1 and 0.2 um
    assert ls["settling_s"].text() == "4 (1/2 not settled)"
    assert ls["crossings"] == (0.0, 1.0)
    assert tables.pooled_text(ls["runs"]) == "2 runs: 2 repetitions (scenario.seed = 0, 1)"


def weight_metrics(applied_mm, removed_mm, *, sign, settled=(1.0, 2.0), traversed=False):
    return {
        "applied_max_abs_error_mm": applied_mm,
        "removed_max_abs_error_mm": removed_mm,
        "applied_settling_time_s": settled[0],
        "removed_settling_time_s": settled[1],
        "applied_traversed_m1": traversed,
        "removed_traversed_m1": False,
        "applied_traversed_m2": False,
        "removed_traversed_m2": False,
        "motor2_relative_sign": sign,
        "scenario_t_on_s": 3.0,
        "scenario_t_off_s": 10.0,
        "duration_s": 16.0,
        "scenario_rise_s": 1.0,
        "scenario_fall_s": 1.0,
        "scenario_force_n": 140.0 * sign,
    }


def test_weight_table_pools_repetitions_per_setting_case_and_event(tmp_path, build):
    for seed, (a, r) in enumerate(((0.010, 0.020), (0.030, 0.040), (0.020, 0.060))):
        sc = {"seed": seed, "rise_s": 1.0, "fall_s": 1.0}
        build.run(tmp_path, "weight", "none", weight_metrics(a, r, sign=1.0, traversed=seed == 2), scenario=sc)
    build.run(tmp_path, "weight", "ls_av", weight_metrics(0.005, 0.5, sign=-1.0, settled=(3.0, None)))
    res = load_results(tmp_path)
    (ctx,) = tables.weight_contexts(res)
    cells = tables.cell_lookup(tables.weight_table(res, ctx))
    assert set(cells) == {("none", "applied", "same"), ("none", "removed", "same"), ("ls_av", "applied", "opposite"),
                          ("ls_av", "removed", "opposite")}  # fmt: skip
    applied = cells[("none", "applied", "same")]
    assert (applied["n"], applied["max_error"].median, applied["max_error"].lo, applied["max_error"].hi) == (
        3,
        pytest.approx(0.020),
        pytest.approx(0.011),  # 5 % of the way from 0.010 to 0.020
        pytest.approx(0.029),
    )
    assert applied["traversed_m1"] == 1 and applied["window_s"] == 7.0  # t_off - t_on
    assert cells[("none", "removed", "same")]["window_s"] == 6.0  # duration - t_off
    assert cells[("ls_av", "removed", "opposite")]["settling"].text() == "not settled"
    assert applied["max_error"].text(1e3, "{:.1f}") == "20.0 [11.0, 29.0]"


def test_rise_time_table_one_row_per_edge_time_and_the_mean_of_the_four_cases(tmp_path, build):
    for rise in (0.0, 1.0):
        for sign, case in ((1.0, "same"), (-1.0, "opposite")):
            m = weight_metrics(0.01 * (1 + rise) * (2 if case == "same" else 1), 0.01, sign=sign)
            sc = {"rise_s": rise, "fall_s": rise, "force_sign_relative_to_motor2": case}
            build.run(tmp_path, "weight", "none", m, scenario=sc)
    rows = tables.rise_time_table(load_results(tmp_path))
    assert [r["rise_s"] for r in rows] == [0.0, 1.0]
    # rise 1: applied-same 0.04, removed-same 0.01, applied-opposite 0.02, removed-opposite 0.01 -> mean 0.02
    assert rows[1]["cells"][("applied", "same")] == pytest.approx(0.04)
    assert rows[1]["mean"] == pytest.approx(0.02) and rows[0]["mean"] == pytest.approx(0.0125)


def test_weight_sweep_rows_per_magnitude_and_stiffness_per_case(tmp_path, build):
    for f in (50.0, 140.0):
        m = {**weight_metrics(f * 1e-4, f * 2e-4, sign=1.0), "scenario_force_n": f}
        build.run(tmp_path, "weight-sweep", "none", m, scenario={"force_n": f, "profile": "half_sine"})
    for setting, sign in (("none", -1.0), ("ls_av", 1.0)):
        m = {"motor2_relative_sign": sign, "stiffness_n_per_um": 8.5, "stiffness_secant_n_per_um": 12.8,
             "scenario_force_n": 200.0 * sign, "stiffness_end_deflection_um": 15.6}  # fmt: skip
        build.run(tmp_path, "stiffness", setting, m)
    res = load_results(tmp_path)
    sweep = tables.weight_sweep_table(res)
    assert [(r["profile"], r["force_n"], r["applied_um"], r["removed_um"]) for r in sweep] == [
        ("half-sine", 50.0, pytest.approx(5.0), pytest.approx(10.0)),
        ("half-sine", 140.0, pytest.approx(14.0), pytest.approx(28.0)),
    ]
    assert sweep[0]["other"] == ""  # the magnitude is its own column, not "other"
    stiff = tables.stiffness_table(res)
    assert [(r["key"], r["case"], r["force_n"], r["k"]) for r in stiff] == [
        ("none", "opposite", -200.0, 8.5),
        ("ls_av", "same", 200.0, 8.5),
    ]


def test_reference_context_is_the_experiments_own_configuration(tmp_path, build):
    for gap in (100.0, 256.9, 400.0):
        build.run(tmp_path, "step", "none", step_metrics(1.0), rack={"gap_motor1_um": gap})
    build.run(tmp_path, "step", "ls_av", step_metrics(1.0), rack={"gap_motor1_um": 400.0})
    res = load_results(tmp_path)
    # rack.yaml's gap of motor 1 is the thesis's 256.9 um: that context, although 400 um has more settings
    assert tables.reference_context(res, "step") == (("rack.gap_motor1_um", 256.9),)
    res._defaults["step"] = {}  # an experiment the registry does not know: most settings
    assert tables.reference_context(res, "step") == (("rack.gap_motor1_um", 400.0),)
    assert tables.reference_context(res, "cosine") is None
