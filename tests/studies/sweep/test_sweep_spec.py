"""The sweep file: validated by the configuration's validator (one line naming key and file), expanded in file order."""

from __future__ import annotations

import pytest
from sweep_helpers import GRID_SWEEP, REPO_SWEEPS, invoke, write_sweep

from dualmotor_cli.config import ConfigError
from dualmotor_cli.studies import sweep as sw


def test_expansion_is_the_cartesian_product_in_file_order(tmp_path):
    spec = sw.load_sweep(write_sweep(tmp_path, GRID_SWEEP))
    runs = sw.expand(spec)
    # step: 2 strategies x 2 variants x 2 x 2 grid values; cosine: 1 strategy x 2 variants x 3 repetitions
    assert len(runs) == 2 * 2 * 2 * 2 + 2 * 3
    first = runs[0]
    assert first.experiment == "step" and first.strategy == "none" and first.repetition == 0
    assert first.sets == (
        "simulation.duration_s=2",
        "strategy.name=none",
        "rack.cart_mass_kg=200",
        "rack.gap_motor1_um=200",
        "controller.anti_windup_enabled=true",
    )
    assert first.overrides == ("load=light", "rack.gap_motor1_um=200", "controller.anti_windup_enabled=true")
    # the last grid key varies fastest, then the earlier ones, then the variants, then the strategies
    assert [r.overrides[1:] for r in runs[:4]] == [
        ("rack.gap_motor1_um=200", "controller.anti_windup_enabled=true"),
        ("rack.gap_motor1_um=200", "controller.anti_windup_enabled=false"),
        ("rack.gap_motor1_um=256.9", "controller.anti_windup_enabled=true"),
        ("rack.gap_motor1_um=256.9", "controller.anti_windup_enabled=false"),
    ]
    cosine = [r for r in runs if r.experiment == "cosine"]
    assert [r.repetition for r in cosine] == [0, 1, 2, 0, 1, 2]
    assert [r.sets[-1] for r in cosine[:3]] == ["scenario.seed=0", "scenario.seed=1", "scenario.seed=2"]
    assert all(r.overrides in (("load=light",), ("load=heavy",)) for r in cosine)  # the block's empty grid


# --- bad sweep files --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("data", "needle"),
    [
        ({"experiments": ["step"], "repetitons": 3}, "repetitons: unknown key"),
        ({"experiments": ["step"], "repetitions": "three"}, "repetitions: expected int"),
        ({"experiments": ["nope"]}, "experiments[0]: unknown experiment 'nope'"),
        ({"experiments": {"step": {"strategies": ["x"]}}}, "experiments.step.strategies[0]: unknown strategy"),
        ({"experiments": {"step": {"gird": {}}}}, "experiments.step.gird: unknown key"),
        (
            {"experiments": ["step"], "grid": {"rack.gap_motor1_um": 200}},
            "grid.rack.gap_motor1_um: expected a list (list[Any]), got int 200",
        ),
        ({"experiments": ["step"], "strategies": {"a": "strategy.name=none"}}, "strategies.a: expected a list"),
        ({"experiments": ["step"], "sets": ["novalue"]}, "sets[0]: expected KEY=VALUE"),
        ({"experiments": ["step"], "variants": {"initial_sign": ["same"]}}, "variants.initial_sign: expected a map"),
        ({"strategies": {"a": []}}, "experiments: missing required key"),
        (
            {"experiments": ["step"], "grid": {"rack.gap_motor1_um": []}},
            "grid.rack.gap_motor1_um: expected a non-empty",
        ),
        ({"experiments": {"step": {"strategies": "none"}}}, "experiments.step.strategies: expected a list"),
        ({"experiments": [{"experiment": "step", "repetitions": 0}]}, "experiments[0].repetitions: must be >= 1"),
        ({"experiments": [5]}, "experiments[0]: expected str | SweepEntry, got int 5"),
        ({"experiments": ["step"], "variants": {"status": {"a": []}}}, "variants.status: 'status' is a column"),
        ({"experiments": ["step"], "repetition_key": "a..b"}, "repetition_key: empty key segment"),
    ],
)
def test_bad_sweep_file_is_one_line_naming_key_and_file_exit_2(tmp_path, data, needle):
    path = write_sweep(tmp_path, data)
    res = invoke(path, "--out", tmp_path / "out")
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0] and str(path) in lines[0], res.output
    assert not (tmp_path / "out").exists()


def test_sweep_file_syntax_error_and_missing_file(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("experiments: [step\n")
    for path in (bad, tmp_path / "missing.yaml"):
        res = invoke(path)
        assert res.exit_code == 2 and len(res.output.strip().splitlines()) == 1 and str(path) in res.output


def test_parse_errors_are_config_errors_with_the_source():
    with pytest.raises(ConfigError) as exc:
        sw.parse_sweep({"experiments": ["step"], "grid": []}, path="x.yaml", name="x")
    assert exc.value.source == "x.yaml" and exc.value.key == "grid"


# --- the repository's sweep files ----------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["example", "ci", "thesis", "thesis-ensemble"])
def test_repository_sweep_files_are_valid(name):
    path = REPO_SWEEPS / f"{name}.yaml"
    try:
        spec = sw.load_sweep(path)
    except ConfigError as exc:
        if "unknown experiment" in str(exc):
            pytest.skip(f"an experiment of {path.name} is not written yet: {exc}")
        raise
    runs = sw.expand(spec)
    assert runs and spec.name == name


@pytest.mark.parametrize(
    "name", ["thesis-ensemble", pytest.param("thesis-ensemble-around-default", marks=pytest.mark.slow)]
)
def test_the_suites_velocity_steps_are_at_the_references_the_claims_read(name):
    """The velocity loop's claims read their references from thesis_values.yaml; a suite that stepped to others
    would leave those claims not run."""
    from dualmotor_cli.reference import thesis_values

    velocity = thesis_values()["claims"]["velocity"]
    wanted = {*velocity["low_references_mm_s"], *velocity["high_references_mm_s"]}
    runs = [r for r in sw.expand(sw.load_sweep(REPO_SWEEPS / f"{name}.yaml")) if r.experiment == "velocity-step"]
    prefix = "trajectory.velocity_mm_s="
    stepped = {float(s.removeprefix(prefix)) for r in runs for s in r.sets if s.startswith(prefix)}
    assert stepped == wanted
