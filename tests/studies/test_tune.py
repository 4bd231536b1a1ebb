"""tune.py and `dualmotor tune`: the search space's validation, the ensemble, bad input, outputs and resuming."""

from __future__ import annotations

import csv
import sqlite3

import pytest
import yaml
from typer.testing import CliRunner

from dualmotor_cli.cli import app
from dualmotor_cli.config import ConfigError
from dualmotor_cli.studies import tune

cli = CliRunner()

# A weight experiment that fits into 3.5 s (the 20 mm step rests by 1.3 s), for every run of a tiny tune
TINY = [
    "--set", "simulation.duration_s=3.5", "--set", "scenario.t_on_s=1.6", "--set", "scenario.t_off_s=2.4",
    "--set", "scenario.rise_s=0.2", "--set", "scenario.fall_s=0.2",
]  # fmt: skip


def test_declared_space_comes_from_the_yaml_and_lies_inside_the_valid_values():
    space = tune.tunable_space("contact-keeping")
    assert space["observer_weight"] == (0.0, 1.0)
    assert set(tune.tunable_space("thesis")) == {"tau_trqctrl_permille", "delta_pmin_mm", "delta_pmax_mm"}


def test_a_subset_with_its_own_range():
    assert tune.tunable_space("contact-keeping", {"fade_gain": (0.1, 0.5)}) == {"fade_gain": (0.1, 0.5)}


@pytest.mark.parametrize(
    ("ranges", "sets", "needle"),
    [
        ({"gap_motor1_um": (100.0, 200.0)}, [], "not declared tunable"),
        ({"observer_weight": (0.5, 1.5)}, [], "must be <= 1"),
        ({"fade_gain": (2.0, 1.0)}, [], "low < high"),
        (None, ["strategy.contact-keeping.tunable.observer_weight=[-1, 0.5]"], "observer_weight[0]: must be >= 0"),
        (None, ["strategy.contact-keeping.tunable.initial={a: 1}"], "unknown key"),
    ],
)
def test_bad_space_is_a_config_error(ranges, sets, needle):
    with pytest.raises(ConfigError, match=None) as info:
        tune.tunable_space("contact-keeping", ranges, sets=sets)
    assert needle in str(info.value)


def test_ensemble_is_the_sweeps_ensemble_from_uncertainty_yaml():
    from dualmotor_cli.studies import ensemble
    from dualmotor_cli.studies.sweep.ensemble_spec import load_uncertainty

    a, b = tune.ensemble_members(8, seed=3), tune.ensemble_members(8, seed=3)
    assert a == b and len(set(a)) == 8
    assert tune.ensemble_members(8, seed=4) != a
    # the same draw a sweep's `ensemble: {sampler: sobol, parameters: from uncertainty.yaml}` makes
    rows = ensemble.draw(ensemble.Ensemble(members=8, seed=3, sampler="sobol", parameters=load_uncertainty()))
    assert [m[:-1] for m in a] == [ensemble.member_sets(r) for r in rows]
    assert [m[-1] for m in a] == [f"scenario.seed={m}" for m in range(8)]
    for member in a:  # the mass split keeps the total (b_3 of eq. 4.12)
        masses = {s.split("=")[0]: float(s.split("=")[1]) for s in member if "mass" in s}
        assert set(masses) == {"rack.cart_mass_kg", "rack.motor1_mass_kg", "rack.motor2_mass_kg"}
        assert sum(masses.values()) == pytest.approx(383.0, abs=1e-6)


def test_a_bad_uncertainty_file_is_one_config_error(tmp_path):
    bad = tmp_path / "u.yaml"
    bad.write_text("parameters:\n  rack.no_such_key: {dist: uniform, low: 0, high: 1}\n")
    with pytest.raises(ConfigError) as info:
        tune.ensemble_members(4, uncertainty=bad)
    assert "rack.no_such_key" in str(info.value)


def test_score_of_the_baseline_is_one():
    m = {
        "region_iae_mm_s": 2.0, "copper_loss_proxy": 5.0, "applied_max_abs_error_mm": 0.1,
        "removed_max_abs_error_mm": 0.2, "applied_settling_time_s": 1.0, "removed_settling_time_s": None,
        "scenario_t_on_s": 3.0, "scenario_t_off_s": 10.0,
    }  # fmt: skip
    base = {(i, c): dict(m) for i in range(3) for c, _, _ in tune.MEMBER_RUNS}
    assert tune.score(base, base) == pytest.approx((1.0,) * len(tune.OBJECTIVES))
    half = {k: {**v, "copper_loss_proxy": 10.0} for k, v in base.items()}
    assert tune.score(half, base)[tune.OBJECTIVES.index("copper")] == pytest.approx(2.0)
    failed = {**base, (0, "step"): None}
    assert tune.score(failed, base) is None


def test_a_member_whose_weight_window_never_settles_counts_the_window_length():
    """One member's candidate never settles after the weight is applied: its settling ratio is window / none's."""
    m = {
        "region_iae_mm_s": 2.0, "copper_loss_proxy": 5.0, "applied_max_abs_error_mm": 0.1,
        "removed_max_abs_error_mm": 0.2, "applied_settling_time_s": 1.0, "removed_settling_time_s": 0.5,
        "scenario_t_on_s": 3.0, "scenario_t_off_s": 10.0,
    }  # fmt: skip
    base = {(i, c): dict(m) for i in range(3) for c, _, _ in tune.MEMBER_RUNS}
    cand = {k: dict(v) for k, v in base.items()}
    cand[(1, "weight-same")]["applied_settling_time_s"] = None  # member 1 never settles in this window
    ratios = tune.member_ratios(cand, base)["weight_settling"]
    # per member: (same, opposite) x (applied, removed); member 1's first ratio is the 7 s window over 1 s
    assert ratios[4] == pytest.approx(7.0) and ratios[:4] == [1.0] * 4 and ratios[5:] == [1.0] * 7
    settling = tune.score(cand, base)[tune.OBJECTIVES.index("weight_settling")]
    assert settling == pytest.approx((7.0 + 11 * 1.0) / 12)  # finite: the tuning can still rank it


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["contact-keeping", "--param", "gap_motor1_um"], "not declared tunable"),
        (["contact-keeping", "--param", "preload_permille=-10:50"], "must be >= 0"),
        (["contact-keeping", "--trials", "0"], "--trials"),
        pytest.param(  # optuna's SQL storage imports SQLAlchemy: a second, in the full suite
            ["contact-keeping", "--storage", "sqlite:////no/such/dir/study.db"],
            "cannot open storage",
            marks=pytest.mark.slow,
        ),
        pytest.param(  # optuna's storage layer takes most of a second to import: in the full suite
            ["contact-keeping", "--storage", "nosuchdb://x"], "cannot open storage", marks=pytest.mark.slow
        ),
        (["no-such-strategy"], "unknown strategy"),
        (["contact-keeping", "--set", "strategy.contact-keeping.fade_gain=0.5"], "is tuned"),
        (["contact-keeping", "--param", "fade_gain", "--set", "strategy.contact-keeping.fade_gain=0.5"], "is tuned"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, args, needle):
    out = tmp_path / "out"
    res = cli.invoke(app, ["tune", *args, "--out", str(out)])
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in res.output
    assert not out.exists()


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("strategy: {name: thesis, thesis: {tau_trqctrl_permille: 50}}", "expected a strategy.contact-keeping"),
        ("strategy: {name: contact-keeping, contact-keeping: {fade_gain: 9.0}}", "contact-keeping.fade_gain"),
        ("strategy: {name: contact-keeping, contact-keeping: {fade_gain: fast}}", "expected a number"),
        ("strategy: {name: contact-keeping, contact-keeping: {gap_motor1_um: 250}}", "sets none of the tuned"),
        ("strategy: [unclosed", "cannot read"),
    ],
)
def test_a_bad_start_file_is_one_line_exit_2_and_writes_nothing(tmp_path, text, needle):
    start = tmp_path / "start.yaml"
    start.write_text(text + "\n")
    out = tmp_path / "out"
    res = cli.invoke(app, ["tune", "contact-keeping", "--start", str(start), "--out", str(out)])
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0] and str(start) in lines[0] and "Traceback" not in res.output
    assert not out.exists()


def test_start_params_take_the_files_tuned_values_only(tmp_path):
    start = tmp_path / "best.yaml"
    start.write_text("strategy:\n  name: contact-keeping\n  contact-keeping: {fade_gain: 0.5, gap_motor1_um: 250}\n")
    space = tune.tunable_space("contact-keeping")
    assert tune.start_params(start, "contact-keeping", space) == {"fade_gain": 0.5}


@pytest.mark.slow
def test_tiny_tune_writes_its_files_and_resumes_from_sqlite(tmp_path):
    out = tmp_path / "t"
    args = ["tune", "contact-keeping", "--members", "1", "--out", str(out), "--jobs", "1", *TINY]
    start = tmp_path / "start.yaml"
    start.write_text("strategy:\n  name: contact-keeping\n  contact-keeping: {fade_gain: 0.25, preload_permille: 60}\n")
    res = cli.invoke(app, [*args, "--trials", "2", "--start", str(start)])
    assert res.exit_code == 0, res.output
    for name in ("pareto.csv", "best.yaml", "pareto.png", "report.md", "study.db"):
        assert (out / name).is_file(), name
    best = yaml.safe_load((out / "best.yaml").read_text())
    assert best["strategy"]["name"] == "contact-keeping"
    assert set(best["strategy"]["contact-keeping"]) == set(tune.tunable_space("contact-keeping"))
    rows = list(csv.DictReader((out / "pareto.csv").open()))
    assert 1 <= len(rows) <= 2 and sum(r["best"] == "true" for r in rows) == 1

    def complete():
        with sqlite3.connect(out / "study.db") as db:
            return db.execute("select count(*) from trials where state = 'COMPLETE'").fetchone()[0]

    assert complete() == 2
    # a session killed mid-trial leaves it RUNNING: the next session asks for the same parameters again
    import optuna

    study = optuna.load_study(study_name="tune-contact-keeping", storage=f"sqlite:///{out / 'study.db'}")
    space = tune.tunable_space("contact-keeping")
    killed = study.ask({k: optuna.distributions.FloatDistribution(lo, hi) for k, (lo, hi) in space.items()})
    res = cli.invoke(app, [*args, "--trials", "3"])  # a study in OUT: without --resume or --force, refused
    assert res.exit_code == 2 and "--resume continues it, --force starts it again" in res.output, res.output
    res = cli.invoke(app, [*args, "--trials", "3", "--resume"])  # the same study: one more trial, not three
    assert res.exit_code == 0, res.output
    assert complete() == 3
    study = optuna.load_study(study_name="tune-contact-keeping", storage=f"sqlite:///{out / 'study.db'}")
    states = {t.number: t.state.name for t in study.trials}
    assert states[killed.number] == "FAIL"
    first = study.trials[0].params  # --start: the new study's first candidate is the file's
    assert (first["fade_gain"], first["preload_permille"]) == (0.25, 60.0)
    assert study.trials[-1].state.name == "COMPLETE" and study.trials[-1].params == killed.params
    # best.yaml works as --config
    res = cli.invoke(app, ["run", "step", "--config", str(out / "best.yaml"), "--duration", "0.05", "--out",
                           str(tmp_path / "run")])  # fmt: skip
    assert res.exit_code == 0, res.output


@pytest.mark.slow
def test_pareto_png_has_plain_tick_labels(tmp_path, monkeypatch):
    import matplotlib.figure

    from dualmotor_cli.studies.tune import outputs

    assert [outputs._plain(x) for x in (0.5, 2.0, 0.03, 1.0)] == ["0.5", "2", "0.03", "1"]
    assert [outputs._plain_minor(x) for x in (0.2, 0.3, 5.0, 7.0)] == ["0.2", "", "5", ""]
    seen = []
    real = matplotlib.figure.Figure.savefig

    def spy(fig, *a, **k):
        fig.canvas.draw()
        seen.extend(t.get_text() for ax in fig.axes for t in ax.get_xticklabels() + ax.get_yticklabels())
        return real(fig, *a, **k)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", spy)
    values = [{k: v for k, v in zip(outputs.OBJECTIVES, vals, strict=True)}
              for vals in ((0.5, 0.9, 0.2, 0.6, 1.8), (0.7, 1.1, 0.4, 0.8, 1.2))]  # fmt: skip
    trials = [{"number": i, "params": {"a": 0.1 * i}, "values": v} for i, v in enumerate(values)]
    res = outputs.TuneResult("ck", tmp_path, {"a": (0.0, 1.0)}, trials=trials, pareto=trials, best=trials[0], members=2)
    outputs._pareto_png(res, tmp_path / "pareto.png")
    labels = [t for t in seen if t]
    assert labels and not any("10^" in t or "times" in t or "$" in t for t in labels), labels
