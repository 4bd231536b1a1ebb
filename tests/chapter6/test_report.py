"""The chapter-6 report: on simulated results directories and plain run directories, its sections from the
experiment registry, its hints (each one followed, until nothing is missing), and `dualmotor report`."""

import csv
import re
import shlex

import pytest
from typer.testing import CliRunner

from dualmotor_cli import experiments
from dualmotor_cli import run as runner
from dualmotor_cli.chapter6 import report
from dualmotor_cli.chapter6.findings import findings
from dualmotor_cli.chapter6.load import load_results
from dualmotor_cli.cli import app
from dualmotor_cli.reference import thesis_values

ID = ["experiment", "strategy", "lambda", "sign", "initial_sign", "repetition", "overrides", "status", "error"]
ID += ["run_dir"]
cli = CliRunner()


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


LS_AV = ["strategy.name=thesis", "strategy.thesis.switching=s", "strategy.thesis.sign=av"]


@pytest.fixture(scope="module")
def step_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("step-results")
    return make_results(
        root,
        [
            ("step", "none", ["strategy.name=none", "simulation.duration_s=5"]),
            ("step", "lambda_s-av", [*LS_AV, "simulation.duration_s=5"]),
        ],
        failed=[("cosine", "none", "ConfigError: something")],
    )


def missing_notes(md: str) -> list[tuple[str, list[str]]]:
    """The report's "Missing" notes: their text and the commands of their code block."""
    notes = []
    for block in md.split("\n\n"):
        if block.startswith("> **Missing:**"):
            lines = [ln[2:] for ln in block.splitlines()]
            fence = [i for i, ln in enumerate(lines) if ln.strip() == "```"]
            commands = lines[fence[0] + 1 : fence[1]] if len(fence) == 2 else []
            notes.append((lines[0].removeprefix("**Missing:** "), commands))
    return notes


@pytest.mark.slow
def test_report_of_two_runs_has_tables_embedded_figures_and_says_what_is_missing(step_dir):
    md_path, html_path = report.write_report(step_dir, jobs=2)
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
    # every absent experiment says so with the registry's commands, the failed run is listed, every finding
    # has a verdict
    notes = dict(missing_notes(md))
    for experiment in ("limit-cycle", "cosine", "weight", "weight-sweep", "stiffness"):
        text = f"no runs of experiment `{experiment}` in this results directory"
        assert notes[text] == experiments.get(experiment).hint_commands(step_dir)
    assert "ConfigError: something" in md
    verdicts = re.findall(r"\| (agrees|partly agrees|disagrees|not run) \|", md)
    assert len(verdicts) == len(thesis_values()["experiments"]["findings"])
    # ... and the outlook section, without a second velocity-loop structure, says what adds one
    outlook = next(t for t in notes if "structures beyond the PI" in t)
    assert any("controller.velocity_structure=conditional" in c for c in notes[outlook])
    assert html.count("<blockquote>") == len(notes) == 6


def test_findings_of_the_step_report_compare_our_numbers(step_dir):
    found = {f.key: f for f in findings(load_results(step_dir))}
    assert found["step"].verdict in ("agrees", "partly agrees", "disagrees")
    assert any("settles fastest" in claim for claim, _ in found["step"].checks)
    assert found["limit_cycles"].verdict == "not run" and found["weight"].verdict == "not run"


@pytest.mark.slow
def test_report_with_weight_runs_draws_the_backlash_traversal_and_says_what_it_pooled(tmp_path):
    short = ["scenario.t_off_s=5", "simulation.duration_s=7", "scenario.force_sign_relative_to_motor2=same"]
    make_results(
        tmp_path,
        [
            ("weight", "none", ["strategy.name=none", *short, "scenario.seed=0"]),
            ("weight", "none", ["strategy.name=none", *short, "scenario.seed=1"]),
            ("weight", "lambda_s-av", [*LS_AV, *short]),
        ],
    )
    md_path, html_path = report.write_report(tmp_path)
    md = md_path.read_text()
    assert "Figure 6.8 regenerated" in md and "Figure 6.12 regenerated" in md
    assert "fig-6-6-1-s-cosine-edges.png" in md and "sign(τ_m2(0)) = sign(F_D)" in md
    assert "no weight runs with a true step force" in md  # the other variant is missing
    assert "Pooled: 2 runs: 2 repetitions (scenario.seed = 0, 1)." in md
    assert "| no compensation | sign(τ_m2(0)) = sign(F_D) | applied | 2 |" in md
    # 6.6, 6.7, the distribution of the pooled repetitions, 6.8, 6.12
    assert html_path.read_text().count("data:image/png;base64,") == 5


@pytest.mark.slow
def test_report_uses_the_summary_row_when_a_run_directory_is_gone(tmp_path):
    make_results(tmp_path, [("step", "none", ["strategy.name=none", "simulation.duration_s=4"])])
    for d in tmp_path.glob("step-*"):
        for f in d.iterdir():
            f.unlink()
        d.rmdir()
    (run,) = load_results(tmp_path).runs
    assert run.path is None and run.key == "none" and run.m("region_iae_mm_s") > 0
    md, _ = report.write_report(tmp_path)
    assert "| no compensation | 1 |" in md.read_text()


@pytest.mark.slow
def test_a_directory_of_plain_runs_is_reported(tmp_path):
    for opts in (["--lambda", "none"], ["--lambda", "s", "--sign", "av"]):
        res = cli.invoke(app, ["run", "step", *opts, "--duration", "4", "--out", str(tmp_path)])
        assert res.exit_code == 0, res.output
    res = cli.invoke(app, ["report", str(tmp_path), "--jobs", "1"])
    assert res.exit_code == 0, res.output
    md = (tmp_path / "report.md").read_text()
    assert "(run directories, no summary.csv): 2 successful runs" in md
    assert "| no compensation | 1 |" in md and "| λ_s, sign/av | 1 |" in md


def my_section(doc, res, exp):
    doc.heading(2, f"My section of {exp.name}: {len(res.of(exp.name))} runs")


def test_sections_and_their_order_come_from_the_registry(step_dir, monkeypatch):
    reg = {e.name: e for e in experiments.BUILTIN}
    reg = {
        "step": reg["step"],
        "mine": experiments.Experiment("mine", "doc"),
        "limit-cycle": reg["limit-cycle"],
    }
    monkeypatch.setattr(report, "_registry", lambda exp_dir=None: reg)
    monkeypatch.setitem(report.SECTIONS, "mine", my_section)
    md = report.build_report(load_results(step_dir)).to_markdown()
    headings = [ln for ln in md.splitlines() if ln.startswith("## ")]
    assert headings == [
        "## The thesis's findings beside ours",
        "## Finite-jerk step (figures 6.2, 6.3)",
        "## My section of mine: 0 runs",
        "## Limit cycles (figure 6.1)",
        "## Failed runs",
    ]
    # an experiment the registry gives no section is listed as such
    monkeypatch.delitem(report.SECTIONS, "step")
    md = report.build_report(load_results(step_dir)).to_markdown()
    assert "Runs of experiments outside chapter 6 (not analysed here): step." in md


@pytest.mark.slow
def test_every_hint_of_the_report_adds_what_it_says_is_missing(tmp_path):
    """Start from one run; follow every command of every "Missing" note, report again, until none is left."""
    res = cli.invoke(app, ["run", "cosine", "--lambda", "none", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    followed = set()
    for _ in range(4):
        assert cli.invoke(app, ["report", str(tmp_path)]).exit_code == 0
        notes = missing_notes((tmp_path / "report.md").read_text())
        if not notes:
            break
        for text, commands in notes:
            assert commands, f"a note without commands: {text}"
            assert not followed & {text}, f"still missing after following its commands: {text}"
            followed.add(text)
            for command in commands:
                args = shlex.split(command)
                assert args[0] == "dualmotor"
                res = cli.invoke(app, args[1:])
                assert res.exit_code == 0, (command, res.output)
    assert notes == []
    md = (tmp_path / "report.md").read_text()
    for section in ("Limit cycles", "Finite-jerk step", "Cosine", "140 N weight", "force pulses", "stiffness"):
        heading = next(ln for ln in md.splitlines() if ln.startswith("## ") and section in ln)
        body = md.split(heading, 1)[1].split("\n## ", 1)[0]
        assert "\n| " in body, f"section {heading!r} has no table"
    assert "Variant: true step" in md and "The edge time whose errors come closest" in md


@pytest.mark.slow
def test_cli_report_exit_0(step_dir):
    res = cli.invoke(app, ["report", str(step_dir)])
    assert res.exit_code == 0, res.output
    assert "report.html" in res.output


def test_cli_report_without_runs_is_one_line_and_exit_2(tmp_path):
    res = cli.invoke(app, ["report", str(tmp_path)])
    assert res.exit_code == 2
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and "no runs" in lines[0] and "Traceback" not in res.output
    res = cli.invoke(app, ["report", str(tmp_path / "nope")])
    assert res.exit_code == 2 and len(res.output.strip().splitlines()) == 1
    assert not (tmp_path / "report.md").exists()
