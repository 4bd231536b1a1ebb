"""The thesis's findings checked on hand-made runs whose numbers make each claim hold or fail by construction."""

from dualmotor_cli.chapter6 import findings as fmod
from dualmotor_cli.chapter6.load import load_results, thesis_values


def test_verdict_from_the_claims():
    assert fmod.verdict([("a", True), ("b", True)]) == "agrees"
    assert fmod.verdict([("a", True), ("b", False), ("c", None)]) == "partly agrees"
    assert fmod.verdict([("a", False)]) == "disagrees"
    assert fmod.verdict([("a", None)]) == "not run" and fmod.verdict([]) == "not run"


def step(iae, overshoot_um, settling_s):
    return {"region_iae_mm_s": iae, "overshoot_mm": overshoot_um * 1e-3, "settling_time_s": settling_s}


#: The thesis's step (section 6.1): none settles in ~1 s with ~1e-2 of the gap (2.1 um) overshoot, λ_s in ~3 s
#: without overshoot, λ_v in ~7 s with overshoot; IAE none < λ_s < λ_v.
THESIS_STEP = {"none": step(1.0, 2.1, 1.0), "ls_av": step(2.0, 0.0, 3.0), "lv_av": step(3.0, 5.0, 7.0)}


def test_a_step_that_behaves_as_the_thesis_says_agrees_claim_by_claim(tmp_path, build):
    for key, m in THESIS_STEP.items():
        build.run(tmp_path, "step", key, m)
    f = fmod.finding_step(load_results(tmp_path), "text")
    assert f.verdict == "agrees" and len(f.checks) == 7 and all(ok for _, ok in f.checks)
    claims = [c for c, _ in f.checks]
    assert claims[0] == "IAE ranking none < λ_s < λ_v (ours 1 : 2 : 3)"
    assert "~2.1 um (ours 2.1 um" in claims[3]  # 1e-2 of the mean gap, (256.9 + 163.4) / 2 = 210.15 um
    assert f.ours.startswith("no compensation: normalised IAE 1, overshoot 2.1 um, settling 1.00 s;")


def test_the_twins_step_of_today_partly_agrees_for_the_reasons_the_report_gives(tmp_path, build):
    # the numbers of results/reproduce (issue 10's table): none settles in 0.28 s with 0.036 um overshoot
    for key, m in {
        "none": step(1.0, 0.0364, 0.28),
        "lv_av": step(75.99, 0.0168, 1.44),
        "ls_av": step(76.47, 0.134, 5.54),
    }.items():
        build.run(tmp_path, "step", key, m)
    f = fmod.finding_step(load_results(tmp_path), "text")
    holds = {c.split(" (")[0]: ok for c, ok in f.checks}
    assert f.verdict == "partly agrees"
    assert holds == {
        "IAE ranking none < λ_s < λ_v": False,
        "no compensation settles fastest": True,
        "no compensation settles in ~1 s": False,
        "no compensation overshoots by ~1e-2 of the gap, ~2.1 um": False,
        "λ_s: no overshoot": False,
        "λ_s settles in ~3 s": True,
        "λ_v is the worst: settles slowest": False,
    }


def test_a_finding_judges_the_experiments_own_configuration_and_says_so(tmp_path, build):
    for key, m in THESIS_STEP.items():
        build.run(tmp_path, "step", key, m)  # rack.yaml's gap, 256.9 um
        build.run(tmp_path, "step", key, step(1.0, 0.0, 0.1), rack={"gap_motor1_um": 100.0})
    f = fmod.finding_step(load_results(tmp_path), "text")
    assert f.verdict == "agrees" and f.ours.endswith("(at rack.gap_motor1_um=256.9)")


def weight(applied_um, removed_um, sign):
    return {
        "applied_max_abs_error_mm": applied_um * 1e-3,
        "removed_max_abs_error_mm": removed_um * 1e-3,
        "applied_settling_time_s": 1.0,
        "removed_settling_time_s": 1.0,
        "motor2_relative_sign": sign,
        "applied_traversed_m1": applied_um > 35,
        "removed_traversed_m1": removed_um > 35,
    }


def test_weight_and_conclusion_from_the_four_cases(tmp_path, build):
    # max errors [um] (applied-same, removed-same, applied-opposite, removed-opposite), as figure 6.6 reads:
    table = {"none": (55, 18, 8, 18), "lv_av": (11, 36, 74, 39), "ls_av": (10, 160, 66, 31)}
    for key, (a_s, r_s, a_o, r_o) in table.items():
        build.run(tmp_path, "weight", key, weight(a_s, r_s, 1.0), scenario={"force_sign_relative_to_motor2": "same"})
        build.run(
            tmp_path, "weight", key, weight(a_o, r_o, -1.0), scenario={"force_sign_relative_to_motor2": "opposite"}
        )
    res = load_results(tmp_path)
    f = fmod.finding_weight(res, "text")
    holds = [ok for _, ok in f.checks]
    # mean none error (55 + 18 + 8 + 18) / 4 = 24.75 um against ~21 um; none best in the three other cases;
    # applied-same: λ_s 10 <= λ_v 11 < none 55; settling equal everywhere (ties count as lowest)
    assert holds == [True, True, True, True] and f.verdict == "agrees"
    assert "24.8 um" in f.checks[0][0] and f.ours.endswith("λ_s, sign/av: 10/160/66/31 um")
    c = fmod.finding_conclusion(res, "text")
    # best per case: applied-same λ_s, the other three none -> none 3 of 4, λ_s leads the compensations;
    # compensation worse than none in 6 cases, motor 1 traversed (here: error > 35 um) in 5 of them
    assert [ok for _, ok in c.checks] == [True, True, True]
    assert "best in 3 of 4 comparisons" in c.checks[0][0] and "in 5 of 6 such cases" in c.checks[2][0]


def test_every_finding_of_the_thesis_has_a_check_and_is_not_run_without_runs(tmp_path, build):
    build.run(tmp_path, "stiffness", "none", {})
    found = fmod.findings(load_results(tmp_path))
    assert [f.key for f in found] == list(thesis_values()["experiments"]["findings"]) == list(fmod.FINDINGS)
    assert {f.verdict for f in found} == {"not run"}
