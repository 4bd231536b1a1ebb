"""The CLI: a thin layer whose errors are one line with exit code 2 (3 for a diverging simulation)."""

import pytest
from typer.testing import CliRunner

from dualmotor_cli.cli import app

cli = CliRunner()


@pytest.mark.slow
def test_run_step_prints_metrics_and_where_the_results_are(tmp_path):
    res = cli.invoke(app, ["run", "step", "--out", str(tmp_path), "--duration", "5"])
    assert res.exit_code == 0, res.output
    assert "iae_mm_s" in res.output and str(tmp_path) in res.output
    (run_dir,) = tmp_path.iterdir()
    assert (run_dir / "timeseries.csv").exists()


@pytest.mark.slow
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


@pytest.mark.slow
def test_diverging_simulation_exits_3_and_writes_nothing(tmp_path):
    res = cli.invoke(
        app,
        ["run", "step", "--out", str(tmp_path), "--set", "rack.mesh_stiffness_n_per_um=1e5", "--substeps", "1"],
    )
    assert res.exit_code == 3 and "diverged" in res.output
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_list_commands():
    for args in (["list", "strategies"], ["list", "parameters", "rack"], ["list", "experiments"]):
        res = cli.invoke(app, args)
        assert res.exit_code == 0, res.output
    assert "gap_motor1_um" in cli.invoke(app, ["list", "parameters", "rack"]).output
    assert cli.invoke(app, ["list", "parameters", "nope"]).exit_code == 2


@pytest.mark.slow
def test_raw_log_is_the_rack_io_in_table_2_1_units_and_identify_reads_it(tmp_path):
    import pandas as pd

    from dualmotor_cli.constants import LIN_ENCODER_MM_PER_TICK
    from dualmotor_cli.rawlog import read_raw_log

    res = cli.invoke(app, ["run", "step", "--out", str(tmp_path / "runs"), "--duration", "5", "--raw-log"])
    assert res.exit_code == 0, res.output
    (run_dir,) = (tmp_path / "runs").iterdir()
    log = read_raw_log(run_dir / "raw_log.csv")  # validates columns, integer types, 1 ms steps
    ts = pd.read_csv(run_dir / "timeseries.csv")
    ticks = (log["cart_ticks"] - log["cart_ticks"].iloc[0]).to_numpy()
    assert abs(ticks * LIN_ENCODER_MM_PER_TICK - ts["p_mm"].to_numpy()).max() < 1e-9
    assert (log["tau_m1_ref"].to_numpy() == ts["tau_m1_cmd_permille"].to_numpy()).all()
    res = cli.invoke(
        app, ["identify", "dynamic", "--from-log", str(run_dir / "raw_log.csv"), "--out", str(tmp_path / "id")]
    )
    # identify reads it, and refuses it for the dynamic model: the run fed tau_dyn forward (issue 11)
    assert res.exit_code == 2 and "dynamic feed-forward was on" in res.output, res.output
