"""The report's section "Beyond the thesis: outlook items 3 and 4" on a small results directory."""

import csv

from dualmotor_cli import run as runner
from dualmotor_cli.chapter6 import report
from dualmotor_cli.chapter6.load import load_results


def _results(root, runs):
    rows = []
    for experiment, sets in runs:
        cfg = runner.resolve(experiment, sets=sets)
        ts, metrics = runner.simulate_run(cfg)
        path = runner.write_run(runner.RunResult(cfg, ts, metrics), root, figure=False)
        rows.append({"experiment": experiment, "strategy": "none", "status": "ok", "run_dir": path.name, **metrics})
    cols = list(dict.fromkeys(k for r in rows for k in r))
    with open(root / "summary.csv", "w", newline="") as f:
        w = csv.DictWriter(f, cols)
        w.writeheader()
        w.writerows(rows)
    return root


def _section(md: str) -> str:
    return md.split("## Beyond the thesis: outlook items 3 and 4", 1)[1].split("\n## ", 1)[0]


def test_outlook_section_compares_the_structures_and_says_when_one_is_missing(tmp_path):
    vs = ["trajectory.velocity_mm_s=20", "simulation.duration_s=0.6"]
    (tmp_path / "pi").mkdir()
    only_pi = _results(tmp_path / "pi", [("velocity-step", vs)])
    body = _section(report.build_report(load_results(only_pi)).to_markdown())
    assert "**Missing:**" in body and "controller.velocity_structure=conditional" in body

    (tmp_path / "both").mkdir()
    both = _results(
        tmp_path / "both",
        [("velocity-step", vs), ("velocity-step", [*vs, "controller.velocity_structure=conditional"])],
    )
    body = _section(report.build_report(load_results(both)).to_markdown())
    assert "**Missing:**" not in body
    rows = {ln.split(" | ")[0].strip("| "): ln for ln in body.splitlines() if ln.startswith("| ") and " | 20 | " in ln}
    # the PI overshoots at 20 mm/s (its zero), conditional integration does not
    assert float(rows["pi"].split(" | ")[2]) > 3.0
    assert float(rows["conditional"].split(" | ")[2]) < 0.5
    assert "| conditional | 1/1 = 100%" in body and "| pi | 0/1 = 0%" in body
