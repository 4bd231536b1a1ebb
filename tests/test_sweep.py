"""Sweeps: expansion of a sweep file into runs, parallel execution, failures, --resume, bad files, the report call."""

from __future__ import annotations

import csv
import importlib.machinery
import shutil
import sys
import types
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from dualmotor_cli import runner
from dualmotor_cli import sweep as sw
from dualmotor_cli.cli import app
from dualmotor_cli.config import ConfigError

cli = CliRunner()
SHORT = ["simulation.duration_s=2"]
REPO_SWEEPS = Path(__file__).resolve().parent.parent / "experiments" / "sweeps"


def write_sweep(tmp_path: Path, data: dict, name: str = "t.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def read_rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def invoke(*args: str):
    return cli.invoke(app, ["sweep", *map(str, args)])


# --- expansion ------------------------------------------------------------------------------------------------

GRID_SWEEP = {
    "name": "grid",
    "experiments": ["step", {"experiment": "cosine", "strategies": ["ls"], "grid": {}, "repetitions": 3}],
    "strategies": {
        "none": ["strategy.name=none"],
        "ls": ["strategy.name=thesis", "strategy.thesis.switching=s", "strategy.thesis.sign=av"],
    },
    "variants": {"load": {"light": ["rack.cart_mass_kg=200"], "heavy": ["rack.cart_mass_kg=300"]}},
    "grid": {"rack.gap_motor1_um": [200, 256.9], "controller.anti_windup_enabled": [True, False]},
    "sets": SHORT,
}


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


@pytest.mark.slow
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


# --- running ---------------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_parallel_sweep_writes_run_dirs_and_one_summary_row_per_run(tmp_path):
    data = {
        "name": "par",
        "experiments": ["step", "cosine"],
        "strategies": {"none": [], "ls-av": ["strategy.name=thesis", "strategy.thesis.switching=s"]},
        "grid": {"rack.gap_motor1_um": [200.0, 256.9]},
        "sets": SHORT,
    }
    out = tmp_path / "out"
    res = invoke(write_sweep(tmp_path, data), "--out", out, "--jobs", "2", "--quiet", "--no-report")
    assert res.exit_code == 0, res.output
    rows = read_rows(out / "summary.csv")
    assert len(rows) == 8 and {r["status"] for r in rows} == {"ok"}
    assert list(rows[0])[:11] == [*sw.ID_COLUMNS, *sw.RUN_COLUMNS]
    assert {"iae_mm_s", "max_abs_error_mm", "settling_time_s", "gap_crossings_m1"} <= set(rows[0])
    assert [(r["experiment"], r["strategy"], r["overrides"]) for r in rows[:2]] == [
        ("step", "none", "rack.gap_motor1_um=200.0"),
        ("step", "none", "rack.gap_motor1_um=256.9"),
    ]
    assert rows[2]["lambda"] == "s" and rows[2]["sign"] == "av"
    for r in rows:
        d = out / r["run_dir"]
        assert (d / "metrics.json").is_file() and (d / "timeseries.csv").is_file()
        assert not (d / "figure.png").exists()  # --no-figures is the default in sweeps
        assert float(r["elapsed_s"]) > 0
    assert len({r["run_dir"] for r in rows}) == 8
    assert (out / "sweep.yaml").is_file()


@pytest.mark.slow
def test_failed_and_diverging_runs_are_reported_and_the_others_complete(tmp_path):
    data = {
        "experiments": ["step"],
        "grid": {"rack.mesh_stiffness_n_per_um": [30.0, 1e5], "rack.gap_motor1_um": [256.9, -3.0]},
        "sets": [*SHORT, "simulation.substeps=1"],
    }
    out = tmp_path / "out"
    res = invoke(write_sweep(tmp_path, data), "--out", out, "--jobs", "2", "--quiet", "--no-report")
    assert res.exit_code == 1, res.output  # a failed run (not only divergence): 1
    rows = {r["overrides"]: r for r in read_rows(out / "summary.csv")}
    assert len(rows) == 4
    ok = rows["rack.mesh_stiffness_n_per_um=30.0 rack.gap_motor1_um=256.9"]
    assert ok["status"] == "ok" and ok["iae_mm_s"] and (out / ok["run_dir"] / "metrics.json").is_file()
    div = rows["rack.mesh_stiffness_n_per_um=100000.0 rack.gap_motor1_um=256.9"]
    assert div["status"] == "diverged" and "diverged" in div["error"] and div["run_dir"] == ""
    bad = rows["rack.mesh_stiffness_n_per_um=30.0 rack.gap_motor1_um=-3.0"]
    assert bad["status"] == "failed" and "rack.gap_motor1_um" in bad["error"]
    assert "diverged: step" in res.output and "failed: step" in res.output
    assert len([p for p in out.iterdir() if p.is_dir()]) == 1  # a failed run writes nothing


@pytest.mark.slow
def test_only_divergence_exits_3(tmp_path):
    data = {"experiments": ["step"], "grid": {"rack.mesh_stiffness_n_per_um": [30.0, 1e5]}}
    path = write_sweep(tmp_path, {**data, "sets": [*SHORT, "simulation.substeps=1"]})
    res = invoke(path, "--out", tmp_path / "o", "--jobs", "1", "--quiet", "--no-report")
    assert res.exit_code == 3, res.output


@pytest.mark.slow
def test_resume_after_a_kill_runs_only_what_is_missing(tmp_path):
    data = {"experiments": ["step"], "grid": {"rack.gap_motor1_um": [150.0, 200.0, 256.9]}, "sets": SHORT}
    path, out = write_sweep(tmp_path, data), tmp_path / "out"
    assert invoke(path, "--out", out, "--jobs", "2", "--quiet", "--no-report").exit_code == 0
    rows = read_rows(out / "summary.csv")
    # what a kill leaves: one run never finished (no directory) and the summary lists only the first run
    victim = out / rows[1]["run_dir"]
    shutil.rmtree(victim)
    (out / ".step-0123456789.tmp-abc").mkdir()  # a half-written run directory of the killed session
    lines = (out / "summary.csv").read_text().splitlines(keepends=True)
    (out / "summary.csv").write_text("".join(lines[:2]))
    mtimes = {r["run_dir"]: (out / r["run_dir"] / "metrics.json").stat().st_mtime_ns for r in (rows[0], rows[2])}

    res = invoke(path, "--out", out, "--no-report", "--resume")
    assert res.exit_code == 0, res.output
    assert "3 of 3 runs, 3 ok, 2 already complete" in res.output
    new = read_rows(out / "summary.csv")
    assert [r["run_dir"] for r in new] == [r["run_dir"] for r in rows] and victim.is_dir()
    for name, mtime in mtimes.items():  # not run again
        assert (out / name / "metrics.json").stat().st_mtime_ns == mtime
    assert new[0]["elapsed_s"] == rows[0]["elapsed_s"]  # carried over from the earlier summary
    assert new[1]["iae_mm_s"] == rows[1]["iae_mm_s"]  # the same run again, deterministic
    assert not list(out.glob(".*.tmp-*"))


@pytest.mark.slow
def test_existing_sweep_is_refused_without_resume_or_force(tmp_path):
    path, out = write_sweep(tmp_path, {"experiments": ["step"], "sets": SHORT}), tmp_path / "out"
    assert invoke(path, "--out", out, "--quiet", "--no-report").exit_code == 0
    res = invoke(path, "--out", out, "--quiet", "--no-report")
    assert res.exit_code == 2 and len(res.output.strip().splitlines()) == 1 and "--resume" in res.output
    assert invoke(path, "--out", out, "--quiet", "--no-report", "--force").exit_code == 0
    assert invoke(path, "--out", out, "--resume", "--force").exit_code == 2


@pytest.mark.slow
def test_interrupt_keeps_a_consistent_summary(tmp_path):
    data = {"experiments": ["step"], "grid": {"rack.gap_motor1_um": [150.0, 200.0, 256.9]}, "sets": SHORT}
    spec = sw.load_sweep(write_sweep(tmp_path, data))
    seen = []

    def on_result(row, done, total):
        seen.append(row)
        raise KeyboardInterrupt  # Ctrl-C after the first run

    outcome = sw.run_sweep(spec, tmp_path / "out", jobs=1, on_result=on_result)
    assert outcome.interrupted and len(outcome.rows) == 1 == len(seen)
    assert len(read_rows(tmp_path / "out" / "summary.csv")) == 1


@pytest.mark.slow
def test_extra_sets_apply_to_every_run(tmp_path):
    path = write_sweep(tmp_path, {"experiments": ["step", "cosine"]})
    out = tmp_path / "out"
    res = invoke(path, "--out", out, "--set", "simulation.duration_s=1", "--quiet", "--no-report", "-j", "1")
    assert res.exit_code == 0, res.output
    assert {r["duration_s"] for r in read_rows(out / "summary.csv")} == {"1.0"}


@pytest.mark.slow
def test_dry_run_lists_the_runs_and_runs_nothing(tmp_path):
    out = tmp_path / "out"
    res = invoke(write_sweep(tmp_path, GRID_SWEEP), "--out", out, "--dry-run")
    assert res.exit_code == 0, res.output
    assert len([ln for ln in res.output.splitlines() if ln.startswith(("step\t", "cosine\t"))]) == 22
    assert not out.exists()


# --- bad sweep files --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("data", "needle"),
    [
        ({"experiments": ["step"], "repetitons": 3}, "repetitons: unknown key"),
        ({"experiments": ["step"], "repetitions": "three"}, "repetitions: expected an int"),
        ({"experiments": ["nope"]}, "experiments[0]: unknown experiment 'nope'"),
        ({"experiments": {"step": {"strategies": ["x"]}}}, "experiments.step.strategies[0]: unknown strategy"),
        ({"experiments": {"step": {"gird": {}}}}, "experiments.step.gird: unknown key"),
        (
            {"experiments": ["step"], "grid": {"rack.gap_motor1_um": 200}},
            "grid.rack.gap_motor1_um: expected a non-empty",
        ),
        ({"experiments": ["step"], "strategies": {"a": "strategy.name=none"}}, "strategies.a: expected a list"),
        ({"experiments": ["step"], "sets": ["novalue"]}, "sets[0]: expected KEY=VALUE"),
        ({"experiments": ["step"], "variants": {"initial_sign": ["same"]}}, "variants.initial_sign: expected a map"),
        ({"strategies": {"a": []}}, "experiments: missing required key"),
    ],
)
def test_bad_sweep_file_is_one_line_naming_key_and_file_exit_2(tmp_path, data, needle):
    path = write_sweep(tmp_path, data)
    res = invoke(path, "--out", tmp_path / "out")
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0] and str(path) in lines[0], res.output
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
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


# --- the report --------------------------------------------------------------------------------------------------


def fake_report_module(monkeypatch, write_report):
    mod = types.ModuleType("dualmotor_cli.report")
    mod.__spec__ = importlib.machinery.ModuleSpec("dualmotor_cli.report", None)
    mod.write_report = write_report
    monkeypatch.setitem(sys.modules, "dualmotor_cli.report", mod)
    import dualmotor_cli

    monkeypatch.setattr(dualmotor_cli, "report", mod, raising=False)


@pytest.mark.slow
def test_report_is_written_after_the_runs(tmp_path, monkeypatch):
    calls = []

    def write_report(results_dir):
        calls.append(Path(results_dir))
        assert (Path(results_dir) / "summary.csv").is_file()
        md, html = Path(results_dir) / "report.md", Path(results_dir) / "report.html"
        md.write_text("# r\n")
        html.write_text("<p>r</p>\n")
        return md, html

    fake_report_module(monkeypatch, write_report)
    out = tmp_path / "out"
    res = invoke(write_sweep(tmp_path, {"experiments": ["step"], "sets": SHORT}), "--out", out, "-q", "-j", "1")
    assert res.exit_code == 0, res.output
    assert calls == [out] and "report.md" in res.output


@pytest.mark.slow
def test_a_report_that_cannot_be_built_fails_the_sweep(tmp_path, monkeypatch):
    def write_report(results_dir):
        raise ValueError("no figures")

    fake_report_module(monkeypatch, write_report)
    res = invoke(write_sweep(tmp_path, {"experiments": ["step"], "sets": SHORT}), "--out", tmp_path / "o", "-q")
    assert res.exit_code == 1 and "report: ValueError: no figures" in res.output


# --- the repository's sweep files ----------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["example", "ci", "thesis"])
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


@pytest.mark.slow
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
def test_report_required_but_missing_fails_and_auto_skips(tmp_path, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name.endswith(".report") else real(name, *a)
    )
    path = write_sweep(tmp_path, {"experiments": ["step"], "sets": SHORT})
    res = invoke(path, "--out", tmp_path / "a", "-q", "-j", "1", "--report")
    assert res.exit_code == 1 and "error: report" in res.output
    res = invoke(path, "--out", tmp_path / "b", "-q", "-j", "1")
    assert res.exit_code == 0 and "report skipped" in res.output
