"""``dualmotor outlook``: bad input is one line, exit 2, and nothing written."""

from __future__ import annotations

from typer.testing import CliRunner

from dualmotor_cli.cli import app


def test_an_unknown_structure_is_one_line_exit_2_and_writes_nothing(tmp_path):
    out = tmp_path / "o"
    res = CliRunner().invoke(app, ["outlook", str(out), "--structures", "pi,nosuch"])
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and "nosuch" in lines[0] and "conditional" in lines[0], res.output
    assert not out.exists()
