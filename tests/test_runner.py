"""The orchestrator: composition, reproducibility from the saved config, and all-or-nothing result files."""

import json

import pytest
import yaml

from dualmotor_cli import runner
from dualmotor_cli.config import ConfigError
from dualmotor_cli.sim import SimulationDiverged


@pytest.fixture(scope="module")
def step_result(tmp_path_factory):
    out = tmp_path_factory.mktemp("results")
    return runner.run_experiment("step", out_root=out), out


@pytest.mark.slow
def test_step_writes_the_four_result_files(step_result):
    result, out = step_result
    assert result.path.parent == out and result.path.name.startswith("step-")
    for name in ("timeseries.csv", "metrics.json", "config.yaml", "figure.png"):
        assert (result.path / name).stat().st_size > 0
    metrics = json.loads((result.path / "metrics.json").read_text())
    for key in ("iae_mm_s", "max_abs_error_mm", "overshoot_mm", "settling_time_s", "final_error_mm"):
        assert key in metrics
    assert metrics["gap_crossings_m1"] == 0 and metrics["gap_crossings_m2"] == 0
    # the step of figure 6.2 ends at p_f = 300 mm and the cart follows it to within microns
    assert result.timeseries["p_traj_mm"].iloc[-1] == 300.0
    assert abs(metrics["final_error_mm"]) < 1e-4


@pytest.mark.slow
def test_saved_config_reproduces_the_run_exactly(step_result, tmp_path):
    result, _ = step_result
    again = runner.run_experiment("step", [result.path / "config.yaml"], out_root=tmp_path)
    assert again.config == result.config
    assert again.path.name == result.path.name  # same resolved config, same hash
    assert again.metrics == result.metrics


@pytest.mark.slow
def test_set_overrides_change_the_config_and_its_hash():
    base = runner.resolve("step")
    other = runner.resolve("step", sets=["rack.gap_motor1_um=200", "trajectory.distance_mm=1e2"])
    assert other.rack.gap_motor1_um == 200.0 and other.trajectory.distance_mm == 100.0
    assert other.hash() != base.hash()
    assert runner.resolve("step").hash() == base.hash()


def test_later_config_files_override_earlier_ones(tmp_path):
    a = tmp_path / "a.yaml"
    b = tmp_path / "b.yaml"
    a.write_text("rack:\n  cart_mass_kg: 200\n")
    b.write_text("rack:\n  cart_mass_kg: 250\n")
    assert runner.resolve("step", [a, b]).rack.cart_mass_kg == 250.0
    assert runner.resolve("step", [b, a]).rack.cart_mass_kg == 200.0


def test_controller_preset_supplies_gains_and_explicit_keys_win():
    cfg = runner.resolve("step", sets=["controller.preset=table_4_4"])
    assert cfg.controller.k_iv_permille_per_mm == 350.0 and not cfg.controller.friction_ff_enabled
    cfg = runner.resolve("step", sets=["controller.preset=table_4_4", "controller.k_iv_permille_per_mm=100"])
    assert cfg.controller.k_iv_permille_per_mm == 100.0


@pytest.mark.parametrize(
    ("sets", "needle"),
    [
        (["rack.gap_motr1_um=3"], "rack.gap_motr1_um"),
        (["trajectory.v_max_mm_s=-5"], "trajectory.v_max_mm_s"),
        (["trajectory.period_s=0"], "trajectory.period_s"),
        (["simulation.substeps=abc"], "simulation.substeps"),
        (["strategy.name=nonsense"], "strategy.name"),
        (["nosection.x=1"], "nosection"),
    ],
)
def test_bad_values_raise_one_line_errors_naming_the_key(sets, needle):
    with pytest.raises(ConfigError) as exc:
        runner.resolve("step", sets=sets)
    msg = str(exc.value)
    assert needle in msg and "\n" not in msg and "--set" in msg


def test_error_names_the_file_that_set_the_bad_value(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("trajectory:\n  v_max_mm_s: -1\n")
    with pytest.raises(ConfigError) as exc:
        runner.resolve("step", [bad])
    assert str(bad) in str(exc.value) and "trajectory.v_max_mm_s" in str(exc.value)


def test_a_diverging_run_raises_and_writes_nothing(tmp_path):
    with pytest.raises(SimulationDiverged, match=r"t = \d"):
        runner.run_experiment(
            "step", sets=["rack.mesh_stiffness_n_per_um=1e5", "simulation.substeps=1"], out_root=tmp_path
        )
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("experiment", ["cosine", "step-infinite-jerk"])
def test_other_experiments_run(experiment):
    cfg = runner.resolve(experiment, sets=["simulation.duration_s=4"])
    ts, metrics = runner.simulate_run(cfg)
    assert len(ts) == 4001
    assert metrics["max_abs_torque_permille"] < 1000  # no saturation
    # the cosine's deceleration reverses the torque at speed, the pinions cross their gaps and the loop
    # rattles for a few hundred ms (tens of um); bounded, never diverging
    assert metrics["max_abs_error_mm"] < 0.1


@pytest.mark.slow
def test_resolved_config_yaml_is_plain_and_complete(step_result):
    result, _ = step_result
    saved = yaml.safe_load((result.path / "config.yaml").read_text())
    assert set(saved) == {"rack", "controller", "trajectory", "strategy", "scenario", "simulation"}
    assert saved["controller"]["delta_v_mm_s"] == 1e-10  # floats survive YAML (no '1e-10' string)
