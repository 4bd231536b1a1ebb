"""The thesis's findings checked on hand-made runs whose numbers make each claim hold or fail by construction."""

from dualmotor_cli.chapter6 import findings as fmod
from dualmotor_cli.chapter6.claims import CLAIMS
from dualmotor_cli.chapter6.load import load_results
from dualmotor_cli.chapter6.verdicts import finding_verdict
from dualmotor_cli.reference import thesis_values


def test_verdict_from_the_claims():
    assert finding_verdict([True, True]) == "agrees"
    assert finding_verdict([True, False, None]) == "partly agrees"
    assert finding_verdict([False]) == "disagrees"
    assert finding_verdict([None]) == "not run" and finding_verdict([]) == "not run"


def step(iae, overshoot_um, settling_s, pushback_um=0.0):
    return {
        "region_iae_mm_s": iae,
        "overshoot_mm": overshoot_um * 1e-3,
        "settling_time_s": settling_s,
        "pushback_mm": pushback_um * 1e-3,
    }


#: The thesis's step (section 6.1): none settles in ~1 s with ~1e-2 of the gap (2.1 um) overshoot, λ_s in ~3 s
#: without overshoot, λ_v in ~7 s with overshoot and pushed back (1 um = 51 ticks); IAE none < λ_s < λ_v.
THESIS_STEP = {"none": step(1.0, 2.1, 1.0), "ls_av": step(2.0, 0.0, 3.0), "lv_av": step(3.0, 5.0, 7.0, 1.0)}


def by_key(res):
    return {f.key: f for f in fmod.findings(res)}


def test_a_step_that_behaves_as_the_thesis_says_agrees_claim_by_claim(tmp_path, build):
    for key, m in THESIS_STEP.items():
        build.run(tmp_path, "step", key, m)
    f = by_key(load_results(tmp_path))["step"]
    assert f.verdict == "agrees" and f.set == "calibration"
    assert len(f.checks) == len([c for c in CLAIMS if c.finding == "step"]) == 9 and all(ok for _, ok in f.checks)
    texts = {c.claim.id: c.ours for c in f.claims}
    assert texts["step.iae_ranking"] == "1 : 2 : 3" and texts["step.lv_pushback"] == "51.2 ticks"
    assert f.ours.startswith("no compensation: normalised IAE 1, overshoot 2.1 um, settling 1.00 s;")


def test_the_twins_step_of_today_partly_agrees_for_the_reasons_the_report_gives(tmp_path, build):
    # the numbers of results/reproduce (issue 10's table): none settles in 0.28 s with 0.036 um overshoot
    for key, m in {
        "none": step(1.0, 0.0364, 0.28),
        "lv_av": step(75.99, 0.0168, 1.44),
        "ls_av": step(76.47, 0.134, 5.54, 3.75),
    }.items():
        build.run(tmp_path, "step", key, m)
    f = by_key(load_results(tmp_path))["step"]
    assert f.verdict == "partly agrees"
    assert {c.claim.id: c.holds for c in f.claims} == {
        "step.none_settling": False,
        "step.none_overshoot": False,
        "step.none_fastest": True,
        "step.ls_no_overshoot": False,  # 0.134 um = 6.9 ticks
        "step.ls_settling": True,
        "step.lv_overshoot": False,
        "step.lv_settling": False,
        "step.lv_pushback": False,  # λ_v's cart did not retreat at all
        "step.iae_ranking": False,
    }


def test_an_unsettled_run_fails_a_settling_range_rather_than_being_skipped(tmp_path, build):
    build.run(tmp_path, "step", "none", step(1.0, 2.1, None))
    build.run(tmp_path, "step", "ls_av", step(2.0, 0.0, 3.0))
    f = by_key(load_results(tmp_path))["step"]
    claims = {c.claim.id: c for c in f.claims}
    assert claims["step.none_settling"].holds is False and claims["step.none_settling"].ours == "not settled"
    assert claims["step.none_fastest"].holds is False
    assert claims["step.lv_settling"].holds is None and claims["step.lv_settling"].n == 0  # no λ_v run


def test_a_finding_judges_the_experiments_own_configuration_and_says_so(tmp_path, build):
    for key, m in THESIS_STEP.items():
        build.run(tmp_path, "step", key, m)  # rack.yaml's gap, 256.9 um
        build.run(tmp_path, "step", key, step(1.0, 0.0, 0.1), rack={"gap_motor1_um": 100.0})
    f = by_key(load_results(tmp_path))["step"]
    assert f.verdict == "agrees" and f.ours.endswith("(at rack.gap_motor1_um=256.9)")


def test_limit_cycle_claims_size_irregularity_and_removal(tmp_path, build):
    tick_mm = 1.953727e-5
    lc = {"lc_p_peak_to_peak_mm": 8 * tick_mm, "lc_p_peak_to_peak_ticks": 8.0, "lc_line_power_fraction": 0.3}
    build.run(tmp_path, "limit-cycle", "none", lc)
    build.run(tmp_path, "limit-cycle", "lv_av", {"lc_p_peak_to_peak_mm": tick_mm, "lc_p_peak_to_peak_ticks": 1.0})
    f = by_key(load_results(tmp_path))["limit_cycles"]
    assert f.verdict == "agrees" and [ok for _, ok in f.checks] == [True, True, True]
    # a pure line (90 % of the power in one peak) of 3 ticks: neither irregular nor big enough
    for d in tmp_path.iterdir():
        if d.is_dir():
            for p in d.iterdir():
                p.unlink()
            d.rmdir()
    build.run(tmp_path, "limit-cycle", "none", {**lc, "lc_p_peak_to_peak_ticks": 3.0, "lc_line_power_fraction": 0.9})
    build.run(tmp_path, "limit-cycle", "lv_av", {"lc_p_peak_to_peak_mm": tick_mm, "lc_p_peak_to_peak_ticks": 5.0})
    f = by_key(load_results(tmp_path))["limit_cycles"]
    assert f.verdict == "disagrees" and [ok for _, ok in f.checks] == [False, False, False]


#: The step's and the cosine's reference configuration (the experiments' own: backlash on, table 4.5's K_p 60).
REF = {"rack": {"backlash_enabled": True}, "controller": {"k_p_per_s": 60.0}}
RIGID = {"rack": {"backlash_enabled": False}, "controller": {"k_p_per_s": 60.0}}
EDGE = {"rack": {"backlash_enabled": True}, "controller": {"k_p_per_s": 90.0}}
EDGE_RIGID = {"rack": {"backlash_enabled": False}, "controller": {"k_p_per_s": 90.0}}


def crossing(c, demanded, hf_um):
    return {"gap_crossings_m1": c, "gap_crossings_m2": c, "torque_reversals_demanded": demanded,
            "hf_error_rms_mm": hf_um * 1e-3}  # fmt: skip


def tuning_claims(root):
    return {c.claim.id: c for c in by_key(load_results(root))["tuning"].claims}


def test_tuning_claims_allow_one_bounce_per_demanded_reversal_and_judge_oscillation_against_the_rigid_twin(
    tmp_path, build
):
    # the step: 6 crossings for 2 demanded (one bounce each) and 0.6 um above 20 Hz against a rigid 0.25 um
    # (limit 1.5 x 0.25 + 0.5 = 0.875 um): calm; the cosine: 90 crossings for 6 and 18 um against 3.7 (limit 6.05)
    build.run(tmp_path, "step", "none", {**step(1.0, 2.1, 1.0), **crossing(6, 2, 0.6)}, **REF)
    build.run(tmp_path, "step", "none", {**step(1.0, 2.1, 1.0), **crossing(0, 2, 0.25)}, **RIGID)
    build.run(tmp_path, "cosine", "none", {"region_iae_mm_s": 1.0, **crossing(90, 6, 18.0)}, **REF)
    build.run(tmp_path, "cosine", "none", {"region_iae_mm_s": 1.0, **crossing(0, 6, 3.7)}, **RIGID)
    claims = tuning_claims(tmp_path)
    holds = {k: c.holds for k, c in claims.items() if k.split(".")[1].split("_")[0] in ("step", "cosine")}
    assert holds == {
        "tuning.step_crossings": True,
        "tuning.step_oscillation": True,
        "tuning.cosine_crossings": False,
        "tuning.cosine_oscillation": False,
    }
    assert claims["tuning.cosine_crossings"].ours == "90/90 crossings for 6 demanded reversals"
    assert claims["tuning.step_oscillation"].n == 1 and claims["tuning.edge"].holds is None  # no K_p 90 runs


def test_a_step_just_past_its_rigid_twins_limit_oscillates_and_a_second_bounce_is_too_many(tmp_path, build):
    build.run(tmp_path, "step", "none", {**step(1.0, 2.1, 1.0), **crossing(8, 2, 0.88)}, **REF)
    build.run(tmp_path, "step", "none", {**step(1.0, 2.1, 1.0), **crossing(0, 2, 0.25)}, **RIGID)
    claims = tuning_claims(tmp_path)
    assert claims["tuning.step_crossings"].holds is False  # 8 > 3 x 2
    assert claims["tuning.step_oscillation"].holds is False  # 0.88 > 0.875 um


def test_the_tuning_edge_holds_when_the_step_or_the_cosine_oscillates_at_k_p_90(tmp_path, build):
    build.run(tmp_path, "step", "none", {**step(1.0, 2.1, 1.0), **crossing(6, 2, 0.6)}, **REF)
    build.run(tmp_path, "step", "none", {**step(1.0, 2.1, 1.0), **crossing(10, 2, 1.04)}, **EDGE)
    build.run(tmp_path, "step", "none", {**step(1.0, 2.1, 1.0), **crossing(0, 2, 0.28)}, **EDGE_RIGID)
    build.run(tmp_path, "cosine", "none", {"region_iae_mm_s": 1.0, **crossing(6, 6, 4.17)}, **EDGE)
    build.run(tmp_path, "cosine", "none", {"region_iae_mm_s": 1.0, **crossing(0, 6, 4.01)}, **EDGE_RIGID)
    edge = tuning_claims(tmp_path)["tuning.edge"]
    assert edge.holds is True and edge.ours.startswith("step: oscillates")


def test_a_twin_still_calm_at_k_p_90_fails_the_edge(tmp_path, build):
    # the heavy-motor default: the step at K_p 90 crosses nowhere and keeps its rigid twin's HF
    build.run(tmp_path, "step", "none", {**step(1.0, 2.1, 1.0), **crossing(0, 2, 0.26)}, **EDGE)
    build.run(tmp_path, "step", "none", {**step(1.0, 2.1, 1.0), **crossing(0, 2, 0.28)}, **EDGE_RIGID)
    assert tuning_claims(tmp_path)["tuning.edge"].holds is False


def velocity_runs(root, build, overshoots):
    """Velocity steps of ``{(preset, reference): overshoot %}``."""
    for (preset, v), o in overshoots.items():
        build.run(root, "velocity-step", "none", {"velocity_overshoot_pct": o},
                  controller={"preset": preset}, trajectory={"kind": "velocity_step", "velocity_mm_s": v})  # fmt: skip


THESIS_VELOCITY = {
    **{("table_4_1", v): o for v, o in ((10.0, 4.0), (20.0, 6.0), (100.0, 0.7), (200.0, 0.8))},
    **{(t, v): 0.0 for t in ("table_4_2", "table_4_3") for v in (10.0, 20.0, 100.0, 200.0)},
}


def test_the_velocity_loop_claims_hold_on_the_thesis_s_step_responses(tmp_path, build):
    velocity_runs(tmp_path, build, THESIS_VELOCITY)
    plain = {"rack": {"backlash_enabled": True}, "controller": {"preset": "table_4_4", "pi_variant": "plain"}}
    weighted = {"rack": {"backlash_enabled": True},
                "controller": {"preset": "table_4_4", "pi_variant": "reference_weight"}}  # fmt: skip
    build.run(tmp_path, "step", "none", {**step(1.0, 2.1, 1.0), "max_abs_error_mm": 0.010}, **plain)
    build.run(tmp_path, "step", "none", {**step(1.0, 2.1, 1.0), "max_abs_error_mm": 0.012}, **weighted)
    claims = tuning_claims(tmp_path)
    velocity = {k: c.holds for k, c in claims.items() if k.startswith("tuning.velocity")}
    assert velocity == {
        "tuning.velocity_low_overshoot": True,
        "tuning.velocity_high_no_overshoot": True,
        "tuning.velocity_scheduled": True,
        "tuning.velocity_weighted": True,
        "tuning.velocity_weight_delays": True,
    }
    assert claims["tuning.velocity_low_overshoot"].ours == "10 mm/s 4 %, 20 mm/s 6 %"
    assert all(claims[k].claim.set == "calibration" for k in velocity)


def test_the_velocity_loop_claims_fail_where_the_twin_differs(tmp_path, build):
    # table 4.1 calm at 10 mm/s, overshooting at 250; the schedule overshooting at 20; the weight changing nothing
    velocity_runs(tmp_path, build, {**THESIS_VELOCITY, ("table_4_1", 10.0): 1.0, ("table_4_1", 200.0): 3.0,
                                    ("table_4_2", 20.0): 2.5})  # fmt: skip
    plain = {"rack": {"backlash_enabled": True}, "controller": {"preset": "table_4_4", "pi_variant": "plain"}}
    weighted = {"rack": {"backlash_enabled": True},
                "controller": {"preset": "table_4_4", "pi_variant": "reference_weight"}}  # fmt: skip
    build.run(tmp_path, "step", "none", {**step(1.0, 2.1, 1.0), "max_abs_error_mm": 0.010}, **plain)
    build.run(tmp_path, "step", "none", {**step(1.0, 2.1, 1.0), "max_abs_error_mm": 0.0105}, **weighted)
    claims = tuning_claims(tmp_path)
    assert {k: c.holds for k, c in claims.items() if k.startswith("tuning.velocity")} == {
        "tuning.velocity_low_overshoot": False,
        "tuning.velocity_high_no_overshoot": False,
        "tuning.velocity_scheduled": False,
        "tuning.velocity_weighted": True,
        "tuning.velocity_weight_delays": False,  # 1.05 x, below 1.1
    }
    del claims["tuning.velocity_low_overshoot"]  # one missing reference: the claim is not run, not failed
    for d in tmp_path.iterdir():
        if d.name.startswith("velocity-step") and '"velocity_overshoot_pct": 1.0' in (d / "metrics.json").read_text():
            for p in d.iterdir():
                p.unlink()
            d.rmdir()
    assert tuning_claims(tmp_path)["tuning.velocity_low_overshoot"].holds is None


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
    found = by_key(load_results(tmp_path))
    f = found["weight"]
    # mean none error (55 + 18 + 8 + 18) / 4 = 24.75 um against ~21 um; none best in the three other cases;
    # applied-same: λ_s 10 <= λ_v 11 < none 55; settling equal everywhere (ties count as lowest)
    assert [ok for _, ok in f.checks] == [True, True, True, True] and f.verdict == "agrees"
    assert f.set == "validation" and f.claims[0].ours == "24.8 um"
    assert f.ours.endswith(
        "λ_s, sign/av: applied-same 10, removed-same 160, applied-opposite 66, removed-opposite 31"
    )  # each value named by its case
    c = found["conclusion"]
    # best per case: applied-same λ_s, the other three none -> none 3 of 4, λ_s leads the compensations;
    # compensation worse than none in 6 cases, motor 1 traversed (here: error > 35 um) in 5 of them
    assert [ok for _, ok in c.checks] == [True, True, True]
    ours = [x.ours for x in c.claims]
    assert ours[0].startswith("best in 3 of 4") and ours[2] == "motor 1 crossed in 5 of 6"


def test_every_finding_of_the_thesis_has_claims_and_is_not_run_without_runs(tmp_path, build):
    build.run(tmp_path, "stiffness", "none", {})
    found = fmod.findings(load_results(tmp_path))
    assert [f.key for f in found] == list(thesis_values()["experiments"]["findings"])
    assert set(fmod.DESCRIPTIONS) == {f.key for f in found} == {c.finding for c in CLAIMS}
    assert {f.verdict for f in found} == {"not run"}
    assert {f.key: f.set for f in found} == {
        "limit_cycles": "calibration",
        "step": "calibration",
        "tuning": "calibration",
        "cosine": "validation",
        "weight": "validation",
        "conclusion": "validation",
    }
