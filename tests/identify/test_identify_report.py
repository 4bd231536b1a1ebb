"""The identification pipeline's report, on the project's document model; finding logs in a directory."""

from __future__ import annotations

import pytest

from dualmotor_cli import run as runner
from dualmotor_cli.identify import EXPERIMENTS, IdentificationError, document, pipeline
from dualmotor_cli.logs import write_raw_log


@pytest.fixture(scope="module")
def two(tmp_path_factory):
    """The logs of two experiments in a directory, with a file that is no log and one named after none."""
    d = tmp_path_factory.mktemp("logs")
    cfg = runner.resolve("step")
    write_raw_log(pipeline.simulate_log("backlash", cfg.rack, cfg.controller, quick=True), d / "backlash-2026-01.csv")
    write_raw_log(pipeline.simulate_log("top-speed", cfg.rack, cfg.controller), d / "top-speed.csv")
    (d / "notes.txt").write_text("not a log\n")
    (d / "top-speed.png").write_bytes(b"")
    return d


def test_find_logs_matches_files_named_after_experiments(two, tmp_path):
    found = pipeline.find_logs(two)
    assert {k: p.name for k, p in found.items()} == {"backlash": "backlash-2026-01.csv", "top-speed": "top-speed.csv"}
    (tmp_path / "static-friction.csv").write_text("x")
    assert list(pipeline.find_logs(tmp_path)) == ["static-friction"]  # not "friction"
    (tmp_path / "static-friction-2.csv").write_text("x")
    with pytest.raises(IdentificationError, match="two logs of the static-friction experiment"):
        pipeline.find_logs(tmp_path)
    with pytest.raises(IdentificationError, match="no logs: name each log after its experiment"):
        pipeline.find_logs(two / "..")


def test_logs_mode_compares_and_never_fails(two):
    res = pipeline.identify_logs(two, command="dualmotor identify all --from-logs x")
    assert set(res.results) == {"backlash", "top-speed"} and res.mode == "logs"
    assert all(c["pass"] is None for c in res.checks) and res.all_pass
    md = document.report_document(res, figures=False).to_markdown()
    assert "# Identification of the logs in" in md and "(comparison)" in md and "FAIL" not in md
    assert "Not in the directory: friction, static-friction, dynamic, presliding." in md
    assert "## What the logs showed" in md and "no warnings, nothing repaired" in md


@pytest.mark.slow
def test_report_document_tables_figures_and_html(two):
    res = pipeline.identify_logs(two)
    doc = document.report_document(res)
    md = doc.to_markdown(figure_dir="")
    assert "| Δp_1 gap motor 1" in md and "(backlash/fig_2_4_backlash.png)" in md and "(top-speed/top_speed.png)" in md
    html = doc.to_html(figure_dir="")
    assert html.count("data:image/png;base64,") == 2 and "<td>(comparison)</td>" in html


@pytest.mark.slow
def test_write_all_writes_data_figures_report_and_json(two, tmp_path):
    import json

    res = pipeline.identify_logs(two)
    out = document.write_all(res, tmp_path / "id")
    assert (out / "backlash" / "fig_2_4_backlash.png").stat().st_size > 5_000
    assert (out / "backlash" / "raw_log.csv").is_file() and (out / "report.html").is_file()
    data = json.loads((out / "identified.json").read_text())
    assert data["mode"] == "logs" and data["calibration_pass"] is None
    assert data["sources"]["top-speed"].endswith("top-speed.csv") and data["logs"]["backlash"]["format"] == "raw"
    assert set(EXPERIMENTS) > set(data["sources"])
