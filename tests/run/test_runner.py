"""The orchestrator: composition, reproducibility from the saved config, and all-or-nothing result files."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from dualmotor_cli import run as runner
from dualmotor_cli.config import ConfigError
from dualmotor_cli.experiments import BASE_FILES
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
    # the tuning claim's measure (docs/calibration.md): each demanded torque reversal takes a pinion across its gap
    # with at most one damped bounce (the physical default's 10.32 kg motors cross 6 times for 2 demanded reversals;
    # the heavy motors before it stayed on their flanks)
    demanded = metrics["torque_reversals_demanded"]
    assert demanded == 2 and max(metrics["gap_crossings_m1"], metrics["gap_crossings_m2"]) <= 3 * demanded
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


# --------------------------------------------------------------- the chapter-6 experiments' analysis metrics

THESIS_SETS = {
    "none": ["strategy.name=none"],
    "lv_av": ["strategy.name=thesis", "strategy.thesis.switching=v", "strategy.thesis.sign=av"],
    "ls_av": ["strategy.name=thesis", "strategy.thesis.switching=s", "strategy.thesis.sign=av"],
}

#: The all-effects-off rack (tests/test_sim_linear.py): one rigid mass under the linear chapter-4 loop.
LINEAR_RACK = [
    "rack.backlash_enabled=false",
    "rack.friction_enabled=false",
    "rack.current_loop_enabled=false",
    "rack.speed_limit_enabled=false",
    "rack.quantization_enabled=false",
    "rack.torque_quantization_enabled=false",
    "controller.friction_ff_enabled=false",
    "controller.dynamic_ff_enabled=false",
    "strategy.name=none",
]


def simulate(experiment, *sets):
    return runner.simulate_run(runner.resolve(experiment, sets=list(sets)))


def test_the_hand_set_profile_gives_back_the_default_rack_before_the_calibration():
    """--rack hand-set with its feed-forward is the default of commit c22e482, whose step gave these metrics."""
    repo = Path(__file__).resolve().parents[2]
    cfg = runner.resolve("step", [repo / "docs/examples/hand-set-controller.yaml"], rack="hand-set")
    _, m = runner.simulate_run(cfg)
    assert m["iae_mm_s"] == pytest.approx(0.004365222175227903, rel=1e-9)
    assert m["max_abs_error_mm"] == pytest.approx(0.003145741270000001, rel=1e-9)
    assert m["settling_time_s"] == pytest.approx(0.28074229804536444, rel=1e-9)
    _, now = simulate("step")
    assert now["iae_mm_s"] != pytest.approx(m["iae_mm_s"], rel=0.01)  # the default rack is another rack now


def test_analysis_section_appears_in_the_config_only_when_set():
    assert "analysis" not in runner.resolve("step").plain()
    assert runner.resolve("limit-cycle").plain()["analysis"]["limit_cycle_from_s"] == 5.0


def test_limit_cycle_is_removed_in_full_torque_control():
    from dualmotor_cli.constants import LIN_ENCODER_MM_PER_TICK

    _, regular = simulate("limit-cycle")
    _, torque = simulate("limit-cycle", *THESIS_SETS["lv_av"])
    ticks = torque["lc_p_peak_to_peak_mm"] / LIN_ENCODER_MM_PER_TICK
    assert torque["lc_p_peak_to_peak_ticks"] == pytest.approx(ticks)
    assert ticks <= 2.0  # one tick either side: at the linear encoder's resolution (the behaviour target is 3)
    assert torque["lc_p_peak_to_peak_mm"] <= regular["lc_p_peak_to_peak_mm"]
    assert regular["lc_samples"] == 5001 and torque["lambda_min_applied"] == 1.0  # λ = 1 throughout


def test_weight_on_the_linear_rack_is_taken_up_exactly_and_removed_symmetrically():
    """Force balance once the integral action has taken the weight up: ΔF_motors = −F_D, error 0; a linear loop
    answers the removal with the mirror image of the application."""
    from dualmotor_cli.constants import N_PER_PERMILLE

    ts, m = simulate("weight", *LINEAR_RACK)
    t = ts["t_s"].to_numpy()
    before, held = np.flatnonzero(t < m["scenario_t_on_s"])[-1], np.flatnonzero(t < m["scenario_t_off_s"])[-1]
    tau = (ts["tau_m1_cmd_permille"] + ts["tau_m2_cmd_permille"]).to_numpy()
    assert (tau[held] - tau[before]) * N_PER_PERMILLE == pytest.approx(-m["scenario_force_n"], rel=1e-6)
    assert abs(ts["p_error_mm"].iloc[held]) < 1e-9
    assert m["removed_max_abs_error_mm"] == pytest.approx(m["applied_max_abs_error_mm"], rel=1e-6)


def test_weight_without_compensation_errors_are_a_tenth_of_the_gaps_a_true_step_more():
    """Thesis chapter 7, on figure 6.6: without compensation the errors were "about 10^-1 of the magnitude of the
    backlash"."""
    smooth = {c: simulate("weight", f"scenario.force_sign_relative_to_motor2={c}")[1] for c in ("same", "opposite")}
    step = {
        c: simulate("weight", f"scenario.force_sign_relative_to_motor2={c}", "scenario.rise_s=0", "scenario.fall_s=0")[
            1
        ]
        for c in ("same", "opposite")
    }

    def mean_error_um(ms):
        return np.mean([ms[c][f"{ev}_max_abs_error_mm"] * 1e3 for c in ms for ev in ("applied", "removed")])

    tenth_of_gap_um = 0.1 * (256.9 + 163.4) / 2  # table 2.3's gaps: 21.0 um
    assert 0.5 * tenth_of_gap_um <= mean_error_um(smooth) <= 2 * tenth_of_gap_um
    assert mean_error_um(step) > mean_error_um(smooth)
    m = smooth["same"]
    # without compensation both motors hold forward torque: a forward force reverses it, both pinions cross
    assert m["applied_traversed_m1"] and m["applied_traversed_m2"] and m["applied_gap_crossings_m1"] >= 1
    assert m["applied_settled"] and m["applied_settling_time_s"] < m["scenario_t_off_s"] - m["scenario_t_on_s"]
    assert m["scenario_t_on_s"] == 3.0 and m["scenario_rise_s"] == 1.0


def test_stiffness_on_the_linear_rack_is_the_ramp_following_closed_form():
    """Under F = r t the integral part must ramp at r / (2 N) permille/s, so K_i/v K_p x_ss = r / (2 N): the
    deflection tends to x_ss = r / (2 N K_i/v K_p) and the secant stiffness is F_max / x_ss."""
    from dualmotor_cli.constants import N_PER_PERMILLE

    cfg = runner.resolve("stiffness", sets=[*LINEAR_RACK, "scenario.force_sign_relative_to_motor2=opposite"])
    _, m = runner.simulate_run(cfg)
    rate, f_max = 200.0, 200.0  # stiffness.yaml: 0 -> 200 N over 1 s
    x_ss_um = rate / (2 * N_PER_PERMILLE * cfg.controller.k_iv_permille_per_mm * cfg.controller.k_p_per_s) * 1e3
    assert abs(m["stiffness_ramp_rate_n_per_s"]) == pytest.approx(rate, rel=1e-9)
    assert abs(m["stiffness_end_deflection_um"]) == pytest.approx(x_ss_um, rel=5e-3)  # 15.6 um
    assert m["stiffness_secant_n_per_um"] == pytest.approx(f_max / x_ss_um, rel=5e-3)  # 12.8 N/um
    # |x| <= x_ss throughout, so Σ F² / Σ F x >= Σ F² / (x_ss Σ F) = (2/3) F_max / x_ss for a linear ramp
    assert m["stiffness_n_per_um"] >= (2 / 3) * f_max / x_ss_um * (1 - 5e-3)


def test_stiffness_of_the_default_rack_keeps_the_motors_on_their_flanks():
    # the direction that keeps each setting's motors on their flanks (no compensation: against their torque)
    for key, case in (("none", "opposite"), ("ls_av", "same")):
        _, m = simulate("stiffness", *THESIS_SETS[key], f"scenario.force_sign_relative_to_motor2={case}")
        assert np.sign(m["stiffness_max_deflection_um"]) == np.sign(m["scenario_force_n"])
        assert abs(m["stiffness_ramp_rate_n_per_s"]) == pytest.approx(200.0, rel=0.01)
        assert m["stiffness_gap_crossings_m1"] == 0 and m["stiffness_n_per_um"] > 0


# ---------------------------------------------------------------------------------------------------------
# composition: rack profiles, one section in effect, the strategies in effect
# ---------------------------------------------------------------------------------------------------------

REPO_EXPERIMENTS = Path(__file__).resolve().parents[2] / "experiments"


@pytest.fixture
def exp_dir_with_rack(tmp_path):
    d = tmp_path / "experiments"
    shutil.copytree(REPO_EXPERIMENTS, d, ignore=shutil.ignore_patterns("sweeps", "racks"))  # only the profile below
    (d / "racks").mkdir(exist_ok=True)
    # the profile sets a rack key (over rack.yaml) and a key the step experiment sets too (the experiment wins)
    (d / "racks" / "wide.yaml").write_text(
        "# Wider gaps.\nrack:\n  gap_motor1_um: 300.0\nsimulation:\n  duration_s: 2.0\n  substeps: 10\n"
    )
    return d


def test_a_rack_profile_composes_after_the_base_files_before_the_experiment(exp_dir_with_rack):
    d = exp_dir_with_rack
    files = runner.yaml_files("step", ["extra.yaml"], rack="wide", exp_dir=d)
    assert [f.name for f in files] == [*BASE_FILES, "wide.yaml", "step.yaml", "extra.yaml"]
    cfg = runner.resolve("step", rack="wide", exp_dir=d)
    assert cfg.rack.gap_motor1_um == 300.0  # the profile over rack.yaml
    assert cfg.simulation.substeps == 10  # the profile over simulation.yaml
    assert cfg.simulation.duration_s == 10.0  # step.yaml over the profile
    assert cfg.hash() != runner.resolve("step", exp_dir=d).hash()
    assert runner.resolve("step", sets=["rack.gap_motor1_um=300.0", "simulation.substeps=10"], exp_dir=d) == cfg


def test_an_unknown_rack_profile_is_a_config_error(exp_dir_with_rack):
    with pytest.raises(ConfigError, match="unknown rack 'narrow'; known: wide"):
        runner.resolve("step", rack="narrow", exp_dir=exp_dir_with_rack)


@pytest.mark.parametrize("experiment", ["step", "weight", "limit-cycle"])
def test_one_section_in_effect_is_that_section_of_the_resolved_run(experiment):
    sets = ["rack.gap_motor2_um=150", "strategy.name=thesis", "controller.preset=table_4_4"]
    cfg = runner.resolve(experiment, sets=sets)
    for section in runner.SCHEMA:
        assert runner.resolve_section(section, experiment, sets=sets) == getattr(cfg, section), section


def test_a_section_in_effect_without_an_experiment_is_the_base_files():
    assert runner.resolve_section("scenario").force_n == 0.0
    assert runner.resolve_section("scenario", "weight").force_n == 140.0
    with pytest.raises(ConfigError, match="unknown section 'nope'"):
        runner.resolve_section("nope")
    with pytest.raises(ConfigError, match="unknown section"):  # other sections' keys are still checked
        runner.resolve_section("rack", sets=["nosection.x=1"])


def test_the_strategies_in_effect_are_every_strategy_as_composed():
    from dualmotor_cli.strategies import REGISTRY

    active, params = runner.strategies_in_effect("weight", sets=["strategy.position-error.e_min_mm=0.02"])
    assert active == "none" and list(params) == list(REGISTRY)
    assert params["thesis"].initial_sign == "same"  # weight.yaml over strategy.yaml's none
    assert params["position-error"].e_min_mm == 0.02
    with pytest.raises(ConfigError, match="strategy.thesis.sign"):
        runner.strategies_in_effect(sets=["strategy.thesis.sign=zz"])


# ---------------------------------------------------------------------------------------------------------
# warnings, the analysis named by the registry, light imports
# ---------------------------------------------------------------------------------------------------------


def test_a_run_that_ends_mid_motion_warns_once(caplog):
    from dualmotor_cli.trajectories import trajectory_end_s

    cfg = runner.resolve("step", sets=["simulation.duration_s=2"])
    end_s = trajectory_end_s(cfg.trajectory)
    msg = runner.end_of_motion_warning(cfg)
    assert "mid-motion" in msg and "duration_s = 2 s" in msg and f"ends at {end_s:.6g} s" in msg
    assert runner.end_of_motion_warning(runner.resolve("step", sets=[f"simulation.duration_s={end_s}"])) is None
    assert runner.end_of_motion_warning(runner.resolve("cosine", sets=["simulation.duration_s=1"])) is None  # periodic
    with caplog.at_level("WARNING", logger="dualmotor_cli.run"):
        short = runner.run_experiment("step", sets=["simulation.duration_s=2"], out_root=None)
        full = runner.run_experiment("step", sets=["simulation.duration_s=4"], out_root=None)
    assert [r.getMessage() for r in caplog.records] == [msg]
    # what it warns about: the short run ends with the trajectory still moving, the full one at rest
    assert short.timeseries["v_traj_mm_s"].iloc[-1] > 1.0 and full.timeseries["v_traj_mm_s"].iloc[-1] == 0.0


@pytest.mark.slow
def test_the_run_figure_draws_the_runs_settling_band(tmp_path, monkeypatch):
    from dualmotor_cli.analysis import plotting

    bands = []
    original = plotting.figure_run
    monkeypatch.setattr(
        plotting,
        "figure_run",
        lambda ts, title, **kw: bands.append(kw["settling_band_mm"]) or original(ts, title, **kw),
    )
    runner.run_experiment(
        "step", sets=["simulation.duration_s=4", "analysis.settling_band_mm=0.002"], out_root=tmp_path
    )
    assert bands == [0.002]


@pytest.mark.slow
def test_resolving_imports_neither_numpy_nor_the_core():
    code = (
        "import sys; from dualmotor_cli import run as runner; runner.resolve_section('rack'); "
        "runner.resolve_section('controller', 'weight'); "
        "print(sorted(m for m in ('numpy', 'pandas', 'numba', 'matplotlib', 'dualmotor_cli.sim') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_the_default_rack_is_one_rack_however_it_is_reached():
    """``run.default_rack`` is the definition; the dataclass defaults and every shipped experiment agree with it."""
    from dualmotor_cli.experiments import names
    from dualmotor_cli.rack.params import RackParams

    rack = runner.default_rack(REPO_EXPERIMENTS)
    assert rack == RackParams()
    needs = {"velocity-step": ["trajectory.velocity_mm_s=20"]}  # an experiment whose reference has no default
    assert all(
        runner.resolve(name, sets=needs.get(name, []), exp_dir=REPO_EXPERIMENTS).rack == rack
        for name in names(REPO_EXPERIMENTS)
    )
    assert runner.default_rack(REPO_EXPERIMENTS, rack="hand-set") != rack  # a profile replaces it


@pytest.mark.slow  # a subprocess: the full suite runs it
def test_a_run_reads_the_record_by_name_as_its_frame_and_needs_no_pandas(tmp_path):
    """simulate_record's metrics are simulate_run's (the same columns, read without pandas), the files of a run
    written from the record are those of the DataFrame, and a run in a fresh process never imports pandas."""
    import subprocess
    import sys

    import numpy as np

    from dualmotor_cli.run import rundir

    cfg = runner.resolve("weight", sets=["simulation.duration_s=2.5"])
    rec, m_rec = runner.simulate_record(cfg)
    ts, m_df = runner.simulate_run(cfg)
    assert m_rec == m_df and "tau_m2_at_t_on_permille" in m_rec
    assert list(rec.columns) == list(ts.columns) and len(rec) == len(ts)
    np.testing.assert_array_equal(rec.to_numpy().view(np.uint64), ts.to_numpy().view(np.uint64))
    for fmt in ("csv", "parquet"):
        assert rundir.timeseries_bytes(rec, fmt) == rundir.timeseries_bytes(ts, fmt)
    result = runner.RunResult(cfg, rec, m_rec)
    assert result.timeseries.equals(ts) and result.record is rec

    code = (
        "import sys\n"
        "from dualmotor_cli import run\n"
        f"run.run_config(run.resolve('step', sets=['simulation.duration_s=0.5']), out_root={str(tmp_path)!r})\n"
        f"run.run_config(run.resolve('step', sets=['simulation.duration_s=0.4']), out_root={str(tmp_path)!r}, "
        "figure=False, timeseries='parquet')\n"
        "print('pandas' in sys.modules, 'matplotlib' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    # the figure drawn in-process here (no worker): matplotlib; no pandas, also where pyarrow writes the Parquet file
    # (pa.array would import it: 0.3 s in every sweep worker)
    assert out.split() == ["False", "True"]


def test_plain_and_hash_are_computed_once_and_stay_those_of_the_fields():
    import dataclasses
    import pickle

    cfg = runner.resolve("step", sets=["rack.gap_motor1_um=170"])
    plain, h = cfg.plain(), cfg.hash()
    assert cfg.plain() is plain and cfg.hash() == h
    fresh = dataclasses.replace(cfg)  # a new instance: computed anew, the same
    assert fresh.plain() == plain and fresh.plain() is not plain and fresh.hash() == h
    assert pickle.loads(pickle.dumps(cfg)) == cfg and repr(cfg) == repr(fresh)
    other = dataclasses.replace(cfg, rack=dataclasses.replace(cfg.rack, gap_motor1_um=171.0))
    assert other.hash() != h and other.plain()["rack"]["gap_motor1_um"] == 171.0


def test_a_gap_typed_in_mm_gets_a_plausibility_warning():
    from dualmotor_cli import run

    cfg = run.resolve("step", sets=["rack.gap_motor1_um=0.2e-3"])
    (text,) = run.unit_warnings(cfg)
    assert text.startswith("rack.gap_motor1_um = 0.0002 um is far below any real backlash") and "in um" in text
    assert run.unit_warnings(run.resolve("step")) == []
