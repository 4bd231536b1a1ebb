"""The CLI: a thin layer whose errors are one line with exit code 2 (3 for a diverging simulation)."""

import pytest
from typer.testing import CliRunner

from dualmotor_cli.cli import app

cli = CliRunner()


def test_run_step_prints_metrics_and_where_the_results_are(tmp_path):
    res = cli.invoke(app, ["run", "step", "--out", str(tmp_path), "--duration", "5"])
    assert res.exit_code == 0, res.output
    assert "iae_mm_s" in res.output and str(tmp_path) in res.output
    (run_dir,) = tmp_path.iterdir()
    assert (run_dir / "timeseries.csv").exists()


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--set", "rack.gap_motor1_um=-3"], "rack.gap_motor1_um"),
        (["--set", "trajectory.period_s=0"], "trajectory.period_s"),
        (["--set", "rack.unknown=1"], "unknown key"),
        (["--config", "no/such/file.yaml"], "no/such/file.yaml"),
        (["--set", "novalue"], "novalue"),
    ],
)
def test_bad_input_is_one_line_and_exit_code_2(tmp_path, args, needle):
    res = cli.invoke(app, ["run", "step", "--out", str(tmp_path), *args])
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in res.output
    assert list(tmp_path.iterdir()) == []


def test_diverging_simulation_exits_3_and_writes_nothing(tmp_path):
    res = cli.invoke(
        app,
        ["run", "step", "--out", str(tmp_path), "--set", "rack.mesh_stiffness_n_per_um=1e5", "--substeps", "1"],
    )
    assert res.exit_code == 3 and "diverged" in res.output
    assert list(tmp_path.iterdir()) == []


def test_list_commands():
    for args in (["list", "strategies"], ["list", "parameters", "rack"], ["list", "experiments"]):
        res = cli.invoke(app, args)
        assert res.exit_code == 0, res.output
    assert "gap_motor1_um" in cli.invoke(app, ["list", "parameters", "rack"]).output
    assert cli.invoke(app, ["list", "parameters", "nope"]).exit_code == 2
