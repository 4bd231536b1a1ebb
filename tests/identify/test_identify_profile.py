"""A rack profile and feed-forward from identified values; the round trip through the profile's twin."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from dualmotor_cli import run as runner
from dualmotor_cli.identify import EXPERIMENTS, analyse, pipeline, simulate_log, targets
from dualmotor_cli.identify.friction import friction_magnitude
from dualmotor_cli.identify.profile import fit_rack_friction, kept_defaults, rack_profile, write_profiles
from dualmotor_cli.logs import write_raw_log
from dualmotor_cli.logs.twincat import write_scope_export

#: A rack with other gaps, friction and mass than the default one (cart 340 kg: 361 kg in all with the default's
#: 10.32 kg motors; at 300 kg, 321 kg in all, the top-speed run's speed still changes by 1 % at its end and the
#: identification refuses it -- with the 68.35 kg motors before, 300 kg made 437 kg and settled).
OTHER = {
    "gap_motor1_um": 190.0, "gap_motor2_um": 240.0, "friction_coulomb_n": 44.0, "friction_breakaway_n": 63.0,
    "friction_viscous_n_per_mm_s": 0.22, "cart_mass_kg": 340.0,
}  # fmt: skip


def test_the_friction_fit_recovers_the_rack_curve():
    rack = runner.resolve("step", sets=[f"rack.{k}={v}" for k, v in OTHER.items()]).rack
    v = np.array([0.5, 1, 2, 3, 5, 8, 12, 20, 40, 80, 120, 160, 200.0])
    p = {k: getattr(rack, k) for k in ("friction_breakaway_n", "friction_coulomb_n", "friction_stribeck_velocity_mm_s",
                                       "friction_viscous_n_per_mm_s", "friction_quadratic_n_per_mm2_s2")}  # fmt: skip
    f = (p["friction_coulomb_n"] + (p["friction_breakaway_n"] - p["friction_coulomb_n"]) * np.exp(
        -v / p["friction_stribeck_velocity_mm_s"]) + p["friction_viscous_n_per_mm_s"] * v
         + p["friction_quadratic_n_per_mm2_s2"] * v * v)  # fmt: skip
    fit, dev = fit_rack_friction(v, f)
    assert dev < 1e-6
    for k, want in p.items():
        assert fit[k] == pytest.approx(want, rel=1e-4), k
    fixed, _ = fit_rack_friction(v, f, breakaway_n=p["friction_breakaway_n"])
    assert fixed["friction_breakaway_n"] == p["friction_breakaway_n"]


@pytest.fixture(scope="module")
def round_trip(tmp_path_factory):
    d = tmp_path_factory.mktemp("rt")
    cfg_a = runner.resolve("step", sets=[f"rack.{k}={v}" for k, v in OTHER.items()])
    (d / "logs").mkdir()
    for exp in EXPERIMENTS:
        log = simulate_log(exp, cfg_a.rack, cfg_a.controller)
        if exp == "backlash":  # one of them as the rack's PLC would export it
            write_scope_export(log, d / "logs" / f"{exp}.csv")
        else:
            write_raw_log(log, d / "logs" / f"{exp}.csv")
    rack_file, ctrl_file = d / "racks" / "other.yaml", d / "other-controller.yaml"
    res = pipeline.identify_logs(d / "logs", write_rack=rack_file, write_controller=ctrl_file, command="test")
    cfg_b = runner.resolve("step", [rack_file])
    twin = {exp: analyse(exp, simulate_log(exp, cfg_b.rack, cfg_b.controller), controller=cfg_b.controller)
            for exp in EXPERIMENTS}  # fmt: skip
    return res, twin, cfg_a, cfg_b, rack_file, ctrl_file


@pytest.mark.slow
def test_round_trip_gives_the_same_values_within_the_calibration_tolerances(round_trip):
    res, twin, _, _, _, _ = round_trip
    tg = targets.calibration_targets()
    a, b = res.identified, pipeline.identified_values(twin)
    for key in ("gap_motor1_um", "gap_motor2_um"):
        assert abs(b[key] / a[key] - 1) * 100 <= tg["backlash_gap_um"]["tolerance_pct"], key
    v = np.linspace(0, tg["friction_curve"]["range_mm_s"][1], 401)
    dev = np.max(np.abs(friction_magnitude(b, v) / friction_magnitude(a, v) - 1)) * 100
    assert dev <= tg["friction_curve"]["tolerance_pct"]
    for key, target in (("static_friction_permille", "static_friction_single_motor_permille"),
                        ("top_speed_mm_s", "v_max_both_motors_mm_s")):  # fmt: skip
        assert abs(b[key] / a[key] - 1) * 100 <= tg[target]["tolerance_pct"], key
    assert abs(b["b"][2] / a["b"][2] - 1) * 100 <= tg["dynamic_model_b3"]["tolerance_pct"]
    # and much closer than the tolerances: the twin is the rack, up to the identification's own bias
    assert b["gap_motor1_um"] == pytest.approx(a["gap_motor1_um"], abs=1.0) and dev < 2.5  # largest near 0 mm/s
    # b3 of the sliding samples reads +2.5 % high with the default rack's soft pre-sliding (1.4 N/um; +0.3 % at
    # 10 N/um, tests/identify/test_identify_dynamic.py), so the twin's mass carries it once more
    assert b["b"][2] == pytest.approx(a["b"][2], rel=0.035) and b["top_speed_mm_s"] == pytest.approx(
        a["top_speed_mm_s"], rel=0.005
    )


@pytest.mark.slow
def test_the_profile_is_the_rack_that_was_logged(round_trip):
    _, _, cfg_a, cfg_b, _, _ = round_trip
    ra, rb = cfg_a.rack, cfg_b.rack
    assert rb.gap_motor1_um == pytest.approx(ra.gap_motor1_um, abs=1.0)
    assert rb.gap_motor2_um == pytest.approx(ra.gap_motor2_um, abs=1.0)
    assert rb.friction_coulomb_n == pytest.approx(ra.friction_coulomb_n, rel=0.01)
    assert rb.friction_viscous_n_per_mm_s == pytest.approx(ra.friction_viscous_n_per_mm_s, rel=0.02)
    assert rb.friction_breakaway_n == pytest.approx(ra.friction_breakaway_n, rel=0.02)
    total = lambda r: r.cart_mass_kg + r.motor1_mass_kg + r.motor2_mass_kg  # noqa: E731
    assert total(rb) == pytest.approx(total(ra), rel=0.035)  # b3's bias from the soft pre-sliding (above)
    assert rb.no_load_speed_mm_s == pytest.approx(ra.no_load_speed_mm_s, rel=0.01)
    assert rb.mesh_stiffness_n_per_um == ra.mesh_stiffness_n_per_um  # not identifiable: the base value


@pytest.mark.slow
def test_every_value_says_where_it_came_from(round_trip):
    res, _, _, _, rack_file, ctrl_file = round_trip
    text = rack_file.read_text()
    assert text.splitlines()[0].startswith("# Rack profile identified from logs")
    body = text.split("\nrack:\n", 1)[1].splitlines()
    values = [x for x in body if not x.strip().startswith("#")]
    assert len(values) == len(yaml.safe_load(text)["rack"]) and all(" # " in x for x in values)
    gap = next(x for x in values if x.strip().startswith("gap_motor1_um:"))
    assert "identified: backlash experiment (section 2.3" in gap and "logs/backlash.csv" in gap
    mass = next(x for x in values if x.strip().startswith("cart_mass_kg:"))
    assert "dynamic experiment" in mass and "logs/dynamic.csv" in mass
    stiff = next(x for x in values if x.strip().startswith("mesh_stiffness_n_per_um:"))
    assert "base value: the identification experiments do not determine it" in stiff
    ctrl = runner.resolve("step", [ctrl_file])
    assert list(ctrl.controller.dynamic_b) == pytest.approx(res.identified["b"], rel=1e-5)
    assert ctrl.strategy.name == "none"
    thesis = runner.resolve("step", [ctrl_file], ["strategy.name=thesis"]).strategy.params
    assert thesis.tau_trqctrl_permille == pytest.approx(res.identified["static_friction_permille"])
    assert "identified: static-friction experiment" in ctrl_file.read_text()
    # contact keeping's observer knows the rack too: its gaps and b_3 are the identified ones, not the thesis's
    ck = runner.resolve("step", [ctrl_file], ["strategy.name=contact-keeping"]).strategy.params
    assert ck.gap_motor1_um == pytest.approx(res.identified["gap_motor1_um"], rel=1e-5)
    assert ck.gap_motor2_um == pytest.approx(res.identified["gap_motor2_um"], rel=1e-5)
    assert ck.observer_inertia_permille_per_mm_s2 == pytest.approx(res.identified["b"][2], rel=1e-5)


def test_missing_logs_keep_the_base_values_with_a_comment(tmp_path):
    cfg = runner.resolve("step")
    (tmp_path / "logs").mkdir()
    write_raw_log(simulate_log("top-speed", cfg.rack, cfg.controller), tmp_path / "logs" / "top-speed.csv")
    res = pipeline.identify_logs(
        tmp_path / "logs", write_rack=tmp_path / "r.yaml", write_controller=tmp_path / "c.yaml"
    )
    prof = rack_profile(res.results, cfg.rack)
    assert prof["no_load_speed_mm_s"].identified
    assert prof["no_load_speed_mm_s"].value == pytest.approx(cfg.rack.no_load_speed_mm_s, rel=0.002)
    assert not prof["gap_motor1_um"].identified and prof["gap_motor1_um"].comment == "base value: no backlash log"
    assert prof["cart_mass_kg"].value == cfg.rack.cart_mass_kg
    ctrl = (tmp_path / "c.yaml").read_text()
    assert "friction model (eq. 4.7): not identified (no friction log)" in ctrl
    kept = kept_defaults(res.results, cfg.rack)  # what the terminal names as left at the defaults
    assert {"gap_motor1_um", "gap_motor2_um", "cart_mass_kg", "friction_coulomb_n"} <= set(kept["rack"])
    assert "no_load_speed_mm_s" not in kept["rack"] and "mesh_stiffness_n_per_um" not in kept["rack"]
    assert len(kept["controller"]) == 4 and any("τ_trqctrl" in k for k in kept["controller"])
    notes = pipeline.unmatched_logs(tmp_path / "logs")
    assert len(notes) == 5 and all(n.startswith("no ") for n in notes)  # five experiments without a log
    assert runner.resolve("step", [tmp_path / "r.yaml", tmp_path / "c.yaml"]).rack == cfg.rack.__class__(
        **{**cfg.rack.__dict__, "no_load_speed_mm_s": prof["no_load_speed_mm_s"].value}
    )


def test_a_profile_that_would_not_load_is_not_written(tmp_path):
    cfg = runner.resolve("step")
    (tmp_path / "logs").mkdir()
    write_raw_log(simulate_log("top-speed", cfg.rack, cfg.controller), tmp_path / "logs" / "top-speed.csv")
    res = pipeline.identify_logs(tmp_path / "logs")
    bad_base = cfg.rack.__class__(**{**cfg.rack.__dict__, "torque_limit_permille": -5.0})  # invalid on load
    from dualmotor_cli.config import ConfigError

    with pytest.raises(ConfigError, match="torque_limit_permille"):
        write_profiles(res.results, bad_base, rack_path=tmp_path / "r.yaml")
    assert list(tmp_path.iterdir()) == [tmp_path / "logs"]


def test_a_log_that_matches_no_experiment_is_named_with_the_name_it_meant(tmp_path):
    for name in ("backlash.csv", "static_friction.csv", "notes.txt"):
        (tmp_path / name).write_text("t_ms\n")
    notes = pipeline.unmatched_logs(tmp_path)
    assert any("static_friction.csv: matches no experiment" in n and "rename it static-friction.csv" in n
               for n in notes)  # fmt: skip
    assert any("notes.txt: matches no experiment, not read" == n.split("/")[-1] for n in notes)
    assert {n.split(" log in")[0] for n in notes if n.startswith("no ")} == {
        "no friction",
        "no static-friction",
        "no dynamic",
        "no top-speed",
        "no presliding",
    }
