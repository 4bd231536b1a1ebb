"""Planning: identifying and varied columns, duplicates, and the cached resolver equal to runner.resolve."""

from __future__ import annotations

import pytest
from sweep_helpers import REPO_SWEEPS, SHORT, write_sweep

from dualmotor_cli import config as cfgmod
from dualmotor_cli import run as runner
from dualmotor_cli.config import ConfigError
from dualmotor_cli.studies import sweep as sw


def test_identifying_columns_come_from_the_resolved_configuration(tmp_path):
    same = {"same": ["strategy.{strategy}.initial_sign=same"]}
    data = {
        "experiments": [
            "step",
            {"experiment": "step", "strategies": ["lv-s", "none"], "variants": {"initial_sign": same}},
        ],
        "strategies": {
            "none": ["strategy.name=none"],
            "lv-s": ["strategy.name=thesis", "strategy.thesis.switching=v", "strategy.thesis.sign=s"],
            "preload": ["strategy.name=constant-preload"],
        },
        "sets": SHORT,
    }
    spec = sw.load_sweep(write_sweep(tmp_path, data))
    planned, dup = sw.plan(sw.expand(spec), tmp_path / "out")
    none, lvs, preload, lvs_same, none_same = (p.ids for p in planned)
    assert (none["lambda"], none["sign"], none["initial_sign"]) == ("none", "", "")
    assert (lvs["lambda"], lvs["sign"], lvs["initial_sign"]) == ("v", "s", "")
    assert (preload["lambda"], preload["sign"], preload["strategy"]) == ("", "", "preload")
    assert (lvs_same["lambda"], lvs_same["initial_sign"], lvs_same["overrides"]) == ("v", "same", "")
    assert not dup and all(p["repetition"] == 0 for p in (none, lvs, preload))
    thesis = planned[3]
    assert thesis.cfg.strategy.params.initial_sign == "same"  # {strategy} became the active strategy, thesis
    assert thesis.run_dir == runner.run_dir(thesis.cfg, tmp_path / "out")
    # strategy none has no initial_sign parameter: that run does not resolve and keeps its error
    assert planned[4].cfg is None and "strategy.none.initial_sign" in planned[4].error
    assert none_same["initial_sign"] == "same"  # the variant's label


def test_runs_with_the_same_resolved_configuration_are_planned_once(tmp_path):
    data = {"experiments": ["step"], "grid": {"simulation.duration_s": [2, 2.0]}}
    planned, dup = sw.plan(sw.expand(sw.load_sweep(write_sweep(tmp_path, data))), tmp_path)
    assert len(planned) == 1 and len(dup) == 1


def test_thesis_suite_has_the_chapter_6_combinations_and_every_run_resolves(tmp_path):
    try:
        spec = sw.load_sweep(REPO_SWEEPS / "thesis.yaml")
    except ConfigError as exc:
        pytest.skip(f"an experiment of thesis.yaml is not written yet: {exc}")
    planned, dup = sw.plan(sw.expand(spec), tmp_path)
    assert not dup and [p.error for p in planned if p.error] == []
    settings = {("none", ""), ("v", "av"), ("s", "av"), ("s", "s")}  # figures 6.2-6.7
    for exp in ("step", "cosine", "weight"):
        assert {(p.ids["lambda"], p.ids["sign"]) for p in planned if p.ids["experiment"] == exp} == settings
    weight = [p for p in planned if p.ids["experiment"] == "weight"]
    default = [p for p in weight if p.cfg.scenario.rise_s == 1.0]  # the experiment's 1 s edges: figs. 6.6-6.7
    assert len(default) == 4 * 2 * 3
    assert {(p.ids["initial_sign"], p.ids["repetition"], p.cfg.scenario.seed) for p in default} == {
        (case, k, k) for case in ("same", "opposite") for k in range(3)
    }
    true_step = [p for p in weight if p.cfg.scenario.rise_s == 0 and p.cfg.scenario.fall_s == 0]
    assert {(p.ids["lambda"], p.ids["sign"]) for p in true_step} == settings and len(true_step) == 8
    edges = {p.cfg.scenario.rise_s for p in weight if p.ids["strategy"] == "none"}
    assert edges == {0.0, 0.25, 0.5, 1.0, 2.0}  # the report's argument for the default edge time


@pytest.mark.slow
def test_the_cached_resolver_gives_runner_resolves_configuration_run_by_run(tmp_path):
    spec = sw.load_sweep(REPO_SWEEPS / "thesis.yaml")
    resolver = sw.Resolver(cache_size=4)  # small: entries are evicted and validated again
    planner = sw.Planner(tmp_path, resolver=resolver)
    for run_spec in sw.expand(spec):
        run_spec, cfg = planner.resolve(run_spec)
        assert cfg == runner.resolve(run_spec.experiment, sets=list(run_spec.sets))
    for experiment, (merged, _) in resolver._bases.items():  # the shared composition was never modified
        assert merged == cfgmod.compose(runner.yaml_files(experiment))[0]
    for sets in (["rack.gap_motor1_um=-3"], ["rack.nope=1"], ["nosection.x=1"], ["strategy.name=nope"]):
        with pytest.raises(ConfigError) as mine:
            resolver.resolve("step", sets)
        with pytest.raises(ConfigError) as theirs:
            runner.resolve("step", sets=sets)
        assert str(mine.value) == str(theirs.value)


def test_a_section_revalidated_by_its_changed_keys_is_the_fully_validated_one():
    # a grid over rack keys: each run re-validates only the keys that differ from the rack last validated in full
    resolver = sw.Resolver()
    grid = [
        [], ["rack.gap_motor1_um=200"], ["rack.gap_motor1_um=200.0"], ["rack.gap_motor1_um=171.25"],
        ["rack.start_position_mm=0.0"], ["rack.start_position_mm=-0.0"], ["rack.friction_model=karnopp"],
        ["rack.gap_motor1_um=180", "rack.mesh_stiffness_n_per_um=40"], ["rack.motor_friction_enabled=true"],
        ["simulation.duration_s=2"], ["simulation.substeps=40"],
    ]  # fmt: skip
    for sets in grid:
        mine = resolver.resolve("step", sets)
        assert mine == runner.resolve("step", sets=sets), sets
        assert repr(mine) == repr(runner.resolve("step", sets=sets))  # -0.0 and int-vs-float alike
    # a changed key that is invalid, or that breaks the section's own checks: the error of a full validation
    for sets in (["rack.gap_motor1_um=-3"], ["rack.gap_motor1_um=abc"],
                 ["rack.motor_friction_enabled=true", "rack.gearbox_compliance_enabled=true"]):  # fmt: skip
        with pytest.raises(ConfigError) as mine:
            resolver.resolve("step", sets)
        with pytest.raises(ConfigError) as theirs:
            runner.resolve("step", sets=sets)
        assert str(mine.value) == str(theirs.value)
    after = ["rack.gap_motor1_um=190"]
    assert resolver.resolve("step", after) == runner.resolve("step", sets=after)


def test_summary_columns_carry_each_varied_keys_resolved_value(tmp_path):
    data = {
        "experiments": [
            {"experiment": "weight", "sets": ["scenario.rise_s=0", "scenario.fall_s=0"]},
            {"experiment": "weight", "variants": {"edges": {"0.5 s": ["scenario.rise_s=0.5", "scenario.fall_s=0.5"]}}},
            {"experiment": "step", "grid": {"rack.gap_motor1_um": [200, 256.9]}},
        ],
        "strategies": {"none": ["strategy.name=none"]},
        "sets": SHORT,
    }
    specs = sw.expand(sw.load_sweep(write_sweep(tmp_path, data)))
    assert sw.varied_columns(specs) == ["scenario.rise_s", "scenario.fall_s", "edges", "rack.gap_motor1_um"]
    planned, _ = sw.plan(specs, tmp_path)
    cols = [p.columns for p in planned]
    default_edge = runner.resolve("step").scenario.rise_s  # a key the step does not vary still has its value
    assert cols[0] == {"scenario.rise_s": 0.0, "scenario.fall_s": 0.0, "edges": None, "rack.gap_motor1_um": 256.9}
    assert cols[1]["edges"] == "0.5 s" and cols[1]["scenario.rise_s"] == 0.5  # the run's own value, not a label
    assert cols[2]["rack.gap_motor1_um"] == 200.0 and cols[2]["scenario.rise_s"] == default_edge
    assert [c["rack.gap_motor1_um"] for c in cols[2:]] == [200.0, 256.9]  # resolved: a float, as config.yaml has it
    cfg = planned[0].cfg
    assert sw.config_value(cfg, "strategy.name") == "none" and sw.config_value(cfg, "strategy.thesis.sign") is None
    assert sw.config_value(cfg, "rack.nope") is None
