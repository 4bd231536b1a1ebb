"""Sweeps: expansion of a sweep file into runs, parallel execution, failures, --resume, bad files, the report call."""

from __future__ import annotations

import importlib.machinery
import shutil
import sys
import types
from pathlib import Path

from sweep_helpers import GRID_SWEEP, SHORT, invoke, read_rows, write_sweep

from dualmotor_cli import sweep as sw

# --- running ---------------------------------------------------------------------------------------------------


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
    assert list(rows[0])[:13] == [*sw.ID_COLUMNS, "rack.gap_motor1_um", *sw.RUN_COLUMNS]
    assert [r["rack.gap_motor1_um"] for r in rows] == ["200.0", "256.9"] * 4  # the varied key's value
    assert {"iae_mm_s", "max_abs_error_mm", "settling_time_s", "gap_crossings_m1"} <= set(rows[0])
    assert [(r["experiment"], r["strategy"], r["overrides"]) for r in rows[:2]] == [
        ("step", "none", "rack.gap_motor1_um=200.0"),
        ("step", "none", "rack.gap_motor1_um=256.9"),
    ]
    assert rows[2]["lambda"] == "s" and rows[2]["sign"] == "av"
    for r in rows:
        d = out / r["run_dir"]
        assert (d / "metrics.json").is_file() and (d / "timeseries.parquet").is_file()  # a sweep's default
        assert not (d / "figure.png").exists()  # --no-figures is the default in sweeps
        assert float(r["elapsed_s"]) > 0
    assert len({r["run_dir"] for r in rows}) == 8
    assert (out / "sweep.yaml").is_file()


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
    assert [p.name for p in out.iterdir() if p.is_dir() and p.name != "logs"] == [ok["run_dir"]]  # nothing else
    # each failed run keeps its traceback in logs/, and its row points at it
    assert ok["log"] == "" and div["log"] and bad["log"]
    div_log = (out / div["log"]).read_text()
    assert "Traceback (most recent call last)" in div_log and "SimulationDiverged" in div_log
    assert "rack.gap_motor1_um" in (out / bad["log"]).read_text()
    assert f"[traceback: {div['log']}]" in res.output


def test_only_divergence_exits_3(tmp_path):
    data = {"experiments": ["step"], "grid": {"rack.mesh_stiffness_n_per_um": [30.0, 1e5]}}
    path = write_sweep(tmp_path, {**data, "sets": [*SHORT, "simulation.substeps=1"]})
    res = invoke(path, "--out", tmp_path / "o", "--jobs", "1", "--quiet", "--no-report")
    assert res.exit_code == 3, res.output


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


def test_existing_sweep_is_refused_without_resume_or_force(tmp_path):
    path, out = write_sweep(tmp_path, {"experiments": ["step"], "sets": SHORT}), tmp_path / "out"
    assert invoke(path, "--out", out, "--quiet", "--no-report").exit_code == 0
    res = invoke(path, "--out", out, "--quiet", "--no-report")
    assert res.exit_code == 2 and len(res.output.strip().splitlines()) == 1 and "--resume" in res.output
    assert invoke(path, "--out", out, "--quiet", "--no-report", "--force").exit_code == 0
    assert invoke(path, "--out", out, "--resume", "--force").exit_code == 2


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


def test_extra_sets_apply_to_every_run(tmp_path):
    path = write_sweep(tmp_path, {"experiments": ["step", "cosine"]})
    out = tmp_path / "out"
    res = invoke(path, "--out", out, "--set", "simulation.duration_s=1", "--quiet", "--no-report", "-j", "1")
    assert res.exit_code == 0, res.output
    assert {r["duration_s"] for r in read_rows(out / "summary.csv")} == {"1.0"}


def test_dry_run_lists_the_runs_and_runs_nothing(tmp_path):
    out = tmp_path / "out"
    res = invoke(write_sweep(tmp_path, GRID_SWEEP), "--out", out, "--dry-run")
    assert res.exit_code == 0, res.output
    assert len([ln for ln in res.output.splitlines() if ln.startswith(("step\t", "cosine\t"))]) == 22
    assert not out.exists()


# --- the report --------------------------------------------------------------------------------------------------


def fake_report_module(monkeypatch, write_report):
    mod = types.ModuleType("dualmotor_cli.report")
    mod.__spec__ = importlib.machinery.ModuleSpec("dualmotor_cli.report", None)
    mod.write_report = write_report
    monkeypatch.setitem(sys.modules, "dualmotor_cli.report", mod)
    import dualmotor_cli

    monkeypatch.setattr(dualmotor_cli, "report", mod, raising=False)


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


def test_a_report_that_cannot_be_built_fails_the_sweep(tmp_path, monkeypatch):
    def write_report(results_dir):
        raise ValueError("no figures")

    fake_report_module(monkeypatch, write_report)
    res = invoke(write_sweep(tmp_path, {"experiments": ["step"], "sets": SHORT}), "--out", tmp_path / "o", "-q")
    assert res.exit_code == 1 and "report: ValueError: no figures" in res.output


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
