"""The chapter-6 report on small hand-made results directories, and `dualmotor report`."""

import csv
import re

import pytest
from typer.testing import CliRunner

from dualmotor_cli import report, runner, suite
from dualmotor_cli.cli import app

ID = ["experiment", "strategy", "lambda", "sign", "initial_sign", "repetition", "overrides", "status", "error"]
ID += ["run_dir"]


def make_results(root, runs, failed=()):
    """Write each (experiment, label, sets) run as `dualmotor sweep` does, and summary.csv beside them."""
    rows = []
    for experiment, label, sets in runs:
        cfg = runner.resolve(experiment, sets=sets)
        ts, metrics = runner.simulate_run(cfg)
        path = runner.write_run(runner.RunResult(cfg, ts, metrics), root, figure=False)
        rows.append({"experiment": experiment, "strategy": label, "status": "ok", "run_dir": path.name, **metrics})
    rows += [{"experiment": e, "strategy": s, "status": "failed", "error": err} for e, s, err in failed]
    cols = ID + [k for k in rows[0] if k not in ID]
    with open(root / "summary.csv", "w", newline="") as f:
        w = csv.DictWriter(f, cols, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: "" if r.get(k) is None else r.get(k) for k in cols})
    return root


@pytest.fixture(scope="module")
def step_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("step-results")
    return make_results(
        root,
        [
            ("step", "none", ["strategy.name=none", "simulation.duration_s=5"]),
            ("step", "lambda_s-av", ["strategy.name=thesis", "strategy.thesis.switching=s", "simulation.duration_s=5"]),
        ],
        failed=[("cosine", "none", "ConfigError: something")],
    )


@pytest.mark.slow
def test_report_of_two_runs_has_tables_embedded_figures_and_says_what_is_missing(step_dir):
    md_path, html_path = report.write_report(step_dir)
    md, html = md_path.read_text(), html_path.read_text()
    assert md_path == step_dir / "report.md" and html_path == step_dir / "report.html"
    # figures 6.2 and 6.3, as files for the Markdown and embedded in the HTML
    assert "report-figures/fig-6-2.png" in md and (step_dir / "report-figures" / "fig-6-3.png").is_file()
    pngs = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', html)
    assert len(pngs) == 2 and all(len(p) > 1000 for p in pngs)
    assert "report-figures" not in html  # self-contained
    # the step table: normalised IAE 1 for no compensation, the switching region defined
    row = next(ln for ln in md.splitlines() if ln.startswith("| no compensation | 1 |"))
    assert row.split("|")[4].strip() == "1"
    assert "Switching region" in md and "sign_trqctrl/av of the reference is non-zero" in md
    # every absent experiment says so, the failed run is listed, every finding has a verdict
    for experiment in ("limit-cycle", "weight", "weight-sweep", "stiffness"):
        assert f"no runs of experiment `{experiment}`" in md
    assert "no runs of experiment `cosine`" in md and "ConfigError: something" in md
    verdicts = re.findall(r"\| (agrees|partly agrees|disagrees|not run) \|", md)
    assert len(verdicts) == len(suite.thesis_values()["experiments"]["findings"])
    assert md.count("**Missing:**") >= 5 and html.count('class="missing"') == md.count("**Missing:**")


@pytest.mark.slow
def test_findings_of_the_step_report_compare_our_numbers(step_dir):
    found = {f.key: f for f in suite.findings(suite.load_results(step_dir))}
    assert found["step"].verdict in ("agrees", "partly agrees", "disagrees")
    assert any("settles fastest" in claim for claim, _ in found["step"].checks)
    assert found["limit_cycles"].verdict == "not run" and found["weight"].verdict == "not run"


@pytest.mark.slow
def test_report_with_weight_runs_draws_the_backlash_traversal(tmp_path):
    short = ["scenario.t_off_s=5", "simulation.duration_s=7", "scenario.force_sign_relative_to_motor2=same"]
    make_results(
        tmp_path,
        [
            ("weight", "none", ["strategy.name=none", *short]),
            ("weight", "lambda_s-av", ["strategy.name=thesis", "strategy.thesis.switching=s", *short]),
        ],
    )
    md_path, html_path = report.write_report(tmp_path)
    md = md_path.read_text()
    assert "Figure 6.8 regenerated" in md and "Figure 6.12 regenerated" in md
    assert "fig-6-6-1-s-cosine-edges.png" in md and "sign(τ_m2(0)) = sign(F_D)" in md
    assert "no weight runs with a true step force" in md  # the other variant is missing
    res = suite.load_results(tmp_path)
    cells = {(r["key"], r["event"]): r for r in suite.weight_table(res)}
    assert cells[("none", "applied")]["max_error"].mean > 0 and cells[("none", "applied")]["traversed_m1"] == 1
    assert html_path.read_text().count("data:image/png;base64,") == 4  # 6.6, 6.7, 6.8, 6.12


@pytest.mark.slow
def test_report_uses_the_summary_row_when_a_run_directory_is_gone(tmp_path):
    make_results(tmp_path, [("step", "none", ["strategy.name=none", "simulation.duration_s=4"])])
    for d in tmp_path.glob("step-*"):
        for f in d.iterdir():
            f.unlink()
        d.rmdir()
    (run,) = suite.load_results(tmp_path).runs
    assert run.path is None and run.key == "none" and run.m("region_iae_mm_s") > 0
    md, _ = report.write_report(tmp_path)
    assert "| no compensation | 1 |" in md.read_text()


cli = CliRunner()


@pytest.mark.slow
def test_cli_report_exit_0(step_dir):
    res = cli.invoke(app, ["report", str(step_dir)])
    assert res.exit_code == 0, res.output
    assert "report.html" in res.output


@pytest.mark.slow
def test_cli_report_without_summary_is_one_line_and_exit_2(tmp_path):
    res = cli.invoke(app, ["report", str(tmp_path)])
    assert res.exit_code == 2
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and "summary.csv" in lines[0] and "Traceback" not in res.output
    res = cli.invoke(app, ["report", str(tmp_path / "nope")])
    assert res.exit_code == 2 and len(res.output.strip().splitlines()) == 1
