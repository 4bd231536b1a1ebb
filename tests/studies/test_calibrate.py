"""calibrate.py: the calibration file's validation, the paired members around a candidate, the objective, the CLI."""

from __future__ import annotations

import math

import pytest
import yaml
from typer.testing import CliRunner

from dualmotor_cli.cli import app
from dualmotor_cli.config import ConfigError
from dualmotor_cli.studies import calibrate as cal
from dualmotor_cli.studies.sweep import Execution

SERIAL = Execution(jobs=1)

cli = CliRunner()


def write(tmp_path, text: str):
    p = tmp_path / "cal.yaml"
    p.write_text(text)
    return p


def test_the_projects_calibration_file_is_valid_and_keeps_the_total_mass():
    spec = cal.load_spec()
    keys = [p.key for p in spec.parameters]
    assert "rack.friction_presliding_stiffness_n_per_um" in keys and keys[-1] == cal.MOTOR_MASS
    assert spec.members >= 1 and spec.total_mass_kg == 383.0
    sets = spec.sets({p.key: p.low for p in spec.parameters})
    masses = {s.split("=")[0]: float(s.split("=")[1]) for s in sets if "mass_kg" in s}
    assert sum(masses.values()) == pytest.approx(383.0)  # b3 fixes the total: the cart takes the rest


def test_the_projects_mechanism_calibration_file_offers_every_mechanism_with_its_own_substep_branch():
    from dualmotor_cli.experiments import experiments_dir
    from dualmotor_cli.rack.params import _EXCLUSIVE

    spec = cal.load_spec(experiments_dir() / "calibration" / "thesis-mechanisms.yaml")  # valid for every choice
    mech = spec.parameters[-1]
    assert mech.key == cal.MECHANISM and {f"rack.{k}" for k in _EXCLUSIVE} <= set(mech.choices)
    assert "rack.encoder_noise_enabled" in mech.choices


@pytest.mark.parametrize(
    "text, match",
    [
        ("parameters:\n  rack.nope: {low: 1, high: 2}\n", "rack.nope: unknown key"),
        ("parameters:\n  rack.mesh_damping_ratio: {low: -1.0, high: 2}\n", "mesh_damping_ratio: must be >= 0"),
        ("parameters:\n  rack.mesh_damping_ratio: {low: 0.5, high: 0.2}\n", "low .0.5. must be below high"),
        ("parameters:\n  rack.mesh_damping_ratio: {low: 0.2, high: 0.5}\nmembers: 0\n", "members: expected an int"),
        ("parameters:\n  rack.mesh_damping_ratio: {low: 0.2, high: 0.5, dist: x}\n", "dist: unknown key"),
        ("parameters:\n  rack.mesh_damping_ratio: {low: 0.0, high: 0.5, log: true}\n", "log range needs low > 0"),
        ("parameters: {}\nsampler: x\n", "sampler: unknown key"),
        ("parameters:\n  rack.mesh_damping_ratio: [1, 2]\n", "expected {low, high, log}"),
        ("switches: [rack.mesh_damping_ratio]\n", "switches.rack.mesh_damping_ratio: a switch is"),
        ("switches: [rack.nope_enabled]\n", "rack.nope_enabled: unknown key"),
        ("switches: rack.current_loop_enabled\n", "switches: expected a list"),
        ("switches: [controller.x_enabled]\n", "controller.x_enabled: unknown key|a mechanism is a rack key"),
    ],
)
def test_bad_calibration_files_are_one_line_errors_naming_the_key(tmp_path, text, match):
    with pytest.raises(ConfigError, match=match) as exc:
        cal.load_spec(write(tmp_path, text))
    assert "\n" not in str(exc.value)


def test_members_are_paired_across_candidates_and_member_0_is_the_candidate():
    spec = cal.CalibrationSpec(
        (cal.Parameter("a", 1.0, 100.0, log=True), cal.Parameter("b", 0.0, 1.0)), members=5, perturbation=0.1, seed=3
    )
    one = cal.member_values(spec, {"a": 10.0, "b": 0.5})
    two = cal.member_values(spec, {"a": 20.0, "b": 0.2})
    assert one[0] == {"a": 10.0, "b": 0.5} and two[0] == {"a": 20.0, "b": 0.2}
    for m in range(1, 5):
        # the same z for both candidates: log parameters scale by the same factor, linear ones shift by the same step
        assert one[m]["a"] / 10.0 == pytest.approx(two[m]["a"] / 20.0)
        assert one[m]["b"] - 0.5 == pytest.approx(two[m]["b"] - 0.2)
    # clipped to the range
    edge = cal.member_values(cal.CalibrationSpec(spec.parameters, members=50, perturbation=10.0), {"a": 99.0, "b": 1})
    assert all(1.0 <= v["a"] <= 100.0 and 0.0 <= v["b"] <= 1.0 for v in edge)


def test_the_mechanism_choice_switches_at_most_one_on_and_its_members_share_it(tmp_path):
    spec = cal.load_spec(write(tmp_path, "parameters:\n  rack.mesh_damping_ratio: {low: 0.2, high: 1.0}\n"
                                         "switches: [rack.motor_friction_enabled, rack.encoder_noise_enabled]\n"
                                         "members: 4\n"))  # fmt: skip
    mech = spec.parameters[-1]
    assert (mech.key, mech.choices) == (cal.MECHANISM, ("rack.motor_friction_enabled", "rack.encoder_noise_enabled"))
    for choice, on in ((0.0, set()), (1.0, {"rack.motor_friction_enabled"}), (2.0, {"rack.encoder_noise_enabled"})):
        members = cal.member_values(spec, {"rack.mesh_damping_ratio": 0.5, cal.MECHANISM: choice})
        assert {m[cal.MECHANISM] for m in members} == {choice}  # never perturbed
        assert len({m["rack.mesh_damping_ratio"] for m in members}) == 4  # the float one is
        values = spec.config_values(members[1])
        assert {k for k in mech.choices if values[k] is True} == on
        assert all(values[k] is False for k in set(mech.choices) - on)
    assert cal.MECHANISM not in cal.ensemble_yaml(spec, members[0])["ensemble"]["parameters"]
    text = cal.calibrated_rack_yaml(spec, {"rack.mesh_damping_ratio": 0.5, cal.MECHANISM: 2.0}, 0.5, "s")
    assert "encoder_noise_enabled: true" in text and "motor_friction_enabled: false" in text
    assert cal.default_point(spec)[cal.MECHANISM] == 0.0  # the default rack has every mechanism off
    assert "rack.encoder_noise_enabled (its parameters" in cal.param_row(spec, cal.MECHANISM, 2.0)
    assert "| none (" in cal.param_row(spec, cal.MECHANISM, 0.0)


def test_a_mechanism_whose_range_ends_are_invalid_when_on_is_named(tmp_path):
    # the motors' stiction ratio 4 leaves the rail less breakaway than Coulomb once motor friction is on
    text = (
        "parameters:\n  rack.motor_friction_stiction_ratio: {low: 1.5, high: 4.0}\n"
        "  rack.friction_rail_fraction: {low: 0.7, high: 0.75}\nswitches: [rack.motor_friction_enabled]\n"
    )
    with pytest.raises(ConfigError, match="with rack.motor_friction_enabled on") as exc:
        cal.load_spec(write(tmp_path, text))
    assert "\n" not in str(exc.value)


def test_each_member_runs_every_calibration_experiment_with_its_own_values_and_columns():
    spec = cal.CalibrationSpec((cal.Parameter("rack.mesh_damping_ratio", 0.2, 1.0),), members=3, seed=1)
    specs = cal.candidate_specs(spec, {"rack.mesh_damping_ratio": 0.7})
    per_member = sum(len(s) * len(v) for _, s, v in cal.CALIBRATION_EXPERIMENTS)
    assert len(specs) == 3 * per_member
    members = [dict(s.columns)["member"] for s in specs]
    assert members == sorted(members) and set(members) == {0, 1, 2}
    first = specs[0]
    assert first.sets[-1] == "rack.mesh_damping_ratio=0.7" and dict(first.columns)["rack.mesh_damping_ratio"] == 0.7
    weight = cal.candidate_specs(spec, {"rack.mesh_damping_ratio": 0.7}, cal.VALIDATION_EXPERIMENTS)
    assert {s.variants for s in weight if s.experiment == "weight"} == {
        (("initial_sign", "same"),),
        (("initial_sign", "opposite"),),
    }


def test_the_objective_is_the_mean_fraction_with_unchecked_claims_as_zero():
    assert cal.objective_value({"a": 1.0, "b": 0.5, "c": None}) == pytest.approx(0.5)
    assert cal.objective_value({}) == 0.0
    assert not math.isnan(cal.objective_value({"a": 0.0}))


def test_cli_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path):
    out = tmp_path / "out"
    r = cli.invoke(app, ["calibrate", "--spec", str(write(tmp_path, "parameters:\n  rack.x: {low: 1, high: 2}\n")),
                         "--out", str(out)])  # fmt: skip
    assert r.exit_code == 2 and "rack.x: unknown key" in r.output and not out.exists()
    r = cli.invoke(app, ["calibrate", "--spec", str(tmp_path / "missing.yaml"), "--out", str(out)])
    assert r.exit_code == 2 and "cannot read the calibration file" in r.output and not out.exists()


@pytest.mark.slow
def test_a_study_writes_the_rack_and_report_and_resumes_by_name(tmp_path):
    spec = cal.CalibrationSpec((cal.Parameter("rack.friction_presliding_stiffness_n_per_um", 1.0, 30.0, log=True),),
                               members=1, seed=0)  # fmt: skip
    res = cal.calibrate(
        tmp_path, spec=spec, trials=1, execution=Execution(jobs=1), validate=False, identification_tries=1
    )
    assert res.trials == 1 and (tmp_path / "study.db").is_file()
    assert res.rack_path.read_text().startswith("# Rack fitted by `dualmotor calibrate`")
    assert "## Validation set (held out, never in the objective)" in res.report_path.read_text()
    assert set(res.calibration) == {c.id for c in cal_claims() if c.set == "calibration"}
    again = cal.calibrate(
        tmp_path, spec=spec, trials=2, execution=Execution(jobs=1), validate=False, identification_tries=1
    )
    assert again.trials == 2  # the stored trial counted, one more run
    assert sorted(p.name for p in (tmp_path / "trials").iterdir()) == ["0000", "0001"]


def cal_claims():
    from dualmotor_cli.chapter6.claims import CLAIMS

    return CLAIMS


def test_every_drawn_configuration_key_is_an_ensemble_parameter_so_members_pool_into_one_context():
    # the mass split sets three keys; were any of them not in sweep.yaml's ensemble, each member would be its own
    # context and the claims would judge one member (the bug this guards against)
    spec = cal.load_spec()
    point = {p.key: p.low for p in spec.parameters}
    drawn = set(cal.ensemble_yaml(spec, point)["ensemble"]["parameters"])
    assert drawn == set(spec.config_values(point)) and "rack.cart_mass_kg" in drawn
    (first, *_) = cal.candidate_specs(spec, point)
    assert {k for k, _ in first.columns} == {"member", *drawn}


def test_a_candidate_whose_identification_cannot_run_is_the_worst_infeasible_one(monkeypatch):
    """A rack so rattly that the friction experiment finds no steady points must not stop the study."""
    from dualmotor_cli.identify import common, pipeline

    def refuse(**_):
        raise common.IdentificationError("simulated rack: found 10 stationary velocity steps at 5 distinct speeds")

    monkeypatch.setattr(pipeline, "identify_simulated", refuse)
    spec = cal.CalibrationSpec((cal.Parameter("rack.mesh_damping_ratio", 0.2, 1.0),))
    ok, checks = cal.identification_checks(spec, {"rack.mesh_damping_ratio": 0.5})
    assert ok is False and len(checks) == 1 and "identification impossible" in checks[0]["quantity"]
    assert cal.targets_missed(checks) == cal.UNIDENTIFIABLE > 5  # worse than missing every one of the five targets
    assert cal.targets_missed([{"pass": False}, {"pass": True}, {"pass": False}]) == 2
    res = cal.CalibrationResult("s", "u", 1, {"rack.mesh_damping_ratio": 0.5}, 0.1, identification=checks)
    assert "identification impossible" in cal.report_text(res, spec)


def test_the_files_fixed_sets_reach_every_run_and_the_rack_profile(tmp_path):
    text = (
        "parameters:\n  rack.mesh_restitution: {low: 0.05, high: 0.5}\n"
        "sets: [rack.mesh_contact_law=restitution]\nmembers: 2\n"
    )
    spec = cal.load_spec(write(tmp_path, text))
    assert spec.fixed_sets == ("rack.mesh_contact_law=restitution",)
    specs = cal.candidate_specs(spec, {"rack.mesh_restitution": 0.1})
    assert all(s.sets.count("rack.mesh_contact_law=restitution") == 1 for s in specs)
    head = cal.calibrated_rack_yaml(spec, {"rack.mesh_restitution": 0.1}, 0.5, "s")
    assert yaml.safe_load(head)["rack"] == {"mesh_contact_law": "restitution", "mesh_restitution": 0.1}
    for bad in ("sets: [nokey]\n", "sets: [rack.mesh_restitution=0.2]\n"):
        with pytest.raises(ConfigError, match="sets:"):
            cal.load_spec(write(tmp_path, "parameters:\n  rack.mesh_restitution: {low: 0.05, high: 0.5}\n" + bad))


def test_the_calibration_runs_the_tuning_claims_twins_and_the_velocity_steps():
    spec = cal.CalibrationSpec((cal.Parameter("rack.mesh_damping_ratio", 0.2, 1.0),), members=1, seed=1)
    specs = cal.candidate_specs(spec, {"rack.mesh_damping_ratio": 0.7})
    twins = {s.variants for s in specs if s.experiment == "cosine"}
    assert twins == {(), (("twin", "rigid"),), (("twin", "K_p 90"),), (("twin", "K_p 90 rigid"),)}
    steps = [s for s in specs if s.experiment == "velocity-step"]
    assert len(steps) == 12 and all(s.strategy == "none" for s in steps)
    assert "trajectory.velocity_mm_s=200.0" in steps[-1].sets and "controller.preset=table_4_3" in steps[-1].sets


def test_a_start_outside_the_ranges_is_refused_in_one_line():
    spec = cal.load_spec()
    assert cal.start_point(spec, "physical-candidate")["motor_mass_kg"] == 10.0
    with pytest.raises(ConfigError, match="--start hand-set: ") as exc:
        cal.start_point(spec, "hand-set")  # its motors are not in 9-20 kg
    assert "\n" not in str(exc.value)


def test_the_calibration_searches_inside_the_plausible_ranges_the_ensembles_draw():
    """Every fitted range is experiments/uncertainty.yaml's, so a fit can be the centre of `make reproduce-around`."""
    from dualmotor_cli.studies import sweep

    drawn = {p.key: (p.low, p.high) for p in sweep.load_uncertainty()}
    drawn[cal.MOTOR_MASS] = drawn["rack.motor1_mass_kg"]
    for p in cal.load_spec().parameters:
        assert (p.low, p.high) == pytest.approx(drawn[p.key]), p.key


def test_a_value_within_the_margin_of_its_ranges_end_is_not_off_the_ends():
    spec = cal.CalibrationSpec((cal.Parameter("a", 1.0, 100.0, log=True), cal.Parameter("b", 0.0, 1.0)))
    assert cal.off_the_ends(spec, {"a": 10.0, "b": 0.5}, 0.05)
    assert not cal.off_the_ends(spec, {"a": 1.2, "b": 0.5}, 0.05)  # log10(1.2) / 2 = 0.04 of the log range
    assert not cal.off_the_ends(spec, {"a": 10.0, "b": 0.97}, 0.05)
    assert cal.off_the_ends(spec, {"a": 1.2, "b": 0.97}, 0.0)
