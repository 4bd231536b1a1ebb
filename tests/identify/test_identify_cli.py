"""``dualmotor identify``: each experiment, the raw-log round trip, ``all``, and bad input (exit 2, nothing written)."""

from __future__ import annotations

import json

import pandas as pd
import pytest
from typer.testing import CliRunner

from dualmotor_cli import runner
from dualmotor_cli.commands.identify import app
from dualmotor_cli.identify import EXPERIMENTS, analyse, simulate_log
from dualmotor_cli.rawlog import read_raw_log

cli = CliRunner()
REQUIRED = (
    "gap_motor1_um", "gap_motor2_um", "alpha_motor1_deg", "alpha_motor2_deg", "friction_poly1", "friction_poly2",
    "friction_breakpoint_mm_s", "static_friction_permille", "b", "top_speed_mm_s",
)  # fmt: skip


def _run(*args):
    return cli.invoke(app, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("logs")
    out = {}
    for exp in EXPERIMENTS:
        p = d / f"{exp}.csv"
        r = _run("simulate-log", exp, "--out", p)
        assert r.exit_code == 0, r.output
        out[exp] = p
    return out


@pytest.mark.slow
@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_raw_log_round_trip_gives_the_same_values(experiment, logs, tmp_path):
    """simulate -> raw CSV -> --from-log: the same identified values as the in-memory analysis of that log."""
    out = tmp_path / "res"
    r = _run(experiment, "--from-log", logs[experiment], "--out", out, "--no-figures")
    assert r.exit_code == 0, r.output
    got = json.loads((out / "identified.json").read_text())
    cfg = runner.resolve("step")  # the configuration simulate-log used
    mem = analyse(experiment, simulate_log(experiment, cfg.rack, cfg.controller)).values
    for k, v in mem.items():
        assert got[k] == pytest.approx(v, rel=1e-12, abs=1e-12), k
    assert {"raw_log.csv", "processed.csv", "identified.json"} <= {p.name for p in out.iterdir()}
    pd.testing.assert_frame_equal(read_raw_log(out / "raw_log.csv"), read_raw_log(logs[experiment]))


@pytest.mark.slow
def test_simulated_experiment_writes_figures(tmp_path):
    r = _run("backlash", "--out", tmp_path / "bl")
    assert r.exit_code == 0, r.output
    assert (tmp_path / "bl" / "fig_2_4_backlash.png").stat().st_size > 10_000
    assert "gap_motor1_um" in r.output


@pytest.mark.slow
def test_dynamic_figures_mirror_the_thesis(tmp_path, logs):
    r = _run("dynamic", "--from-log", logs["dynamic"], "--out", tmp_path / "dy")
    assert r.exit_code == 0, r.output
    names = {p.name for p in (tmp_path / "dy").glob("*.png")}
    assert names == {f"fig_4_{i}_{s}.png" for i, s in ((7, "position"), (8, "velocity"), (9, "acceleration"),
                                                        (10, "torque"), (11, "final_data"), (12, "fit"))}  # fmt: skip


@pytest.mark.slow
def test_log_without_the_optional_columns_still_identifies(tmp_path):
    p = tmp_path / "bare.csv"
    assert _run("simulate-log", "dynamic", "--out", p, "--no-extras").exit_code == 0
    assert "tau_ref" not in read_raw_log(p).columns
    r = _run("dynamic", "--from-log", p, "--out", tmp_path / "o", "--no-figures")
    assert r.exit_code == 0, r.output
    b3 = json.loads((tmp_path / "o" / "identified.json").read_text())["b"][2]
    cfg = runner.resolve("step")
    full = analyse("dynamic", simulate_log("dynamic", cfg.rack, cfg.controller)).values["b"][2]
    assert b3 == pytest.approx(full, rel=0.02)


def _bad(tmp_path, name, mutate, logs, experiment="backlash"):
    df = pd.read_csv(logs[experiment])
    p = tmp_path / name
    mutate(df).to_csv(p, index=False)
    return p


@pytest.mark.slow
@pytest.mark.parametrize(
    ("mutate", "words"),
    [
        (lambda d: d.drop(columns=["motor1_ticks"]), ["missing column", "motor1_ticks"]),
        (lambda d: d.assign(motor1_ticks=d["motor1_ticks"] * 3.131442945e-4), ["motor1_ticks", "millimetres"]),
        (lambda d: d.assign(tau_m1_ref=d["tau_m1_ref"] + 0.25), ["tau_m1_ref", "non-integer"]),
        (lambda d: d.drop(index=range(500, 520)), ["t_ms", "gap"]),
        (lambda d: d.iloc[:20], ["too short"]),
        (lambda d: d.iloc[:1500], ["motor 1", "push the cart"]),
    ],
)
def test_bad_logs_exit_2_name_the_problem_and_leave_output_untouched(tmp_path, logs, mutate, words):
    out = tmp_path / "res"
    out.mkdir()
    (out / "identified.json").write_text("previous result\n")
    p = _bad(tmp_path, "bad.csv", mutate, logs)
    r = _run("backlash", "--from-log", p, "--out", out)
    assert r.exit_code == 2
    msg = r.stderr if hasattr(r, "stderr") and r.stderr else r.output
    assert str(p) in msg
    for w in words:
        assert w in msg, msg
    assert "nothing was written" in msg
    assert [x.name for x in out.iterdir()] == ["identified.json"]
    assert (out / "identified.json").read_text() == "previous result\n"


@pytest.mark.slow
def test_a_log_of_another_experiment_is_a_clear_error(tmp_path, logs):
    r = _run("top-speed", "--from-log", logs["backlash"], "--out", tmp_path / "x")
    assert r.exit_code == 2
    assert "full-torque" in r.output or "both torque references" in r.output
    assert not (tmp_path / "x").exists()


@pytest.mark.slow
def test_bad_configuration_and_unknown_experiment_exit_2(tmp_path):
    r = _run("backlash", "--set", "rack.gap_motor1_um=-3", "--out", tmp_path / "x")
    assert r.exit_code == 2 and "rack.gap_motor1_um" in r.output
    r = _run("simulate-log", "nonsense", "--out", tmp_path / "x.csv")
    assert r.exit_code == 2 and "unknown experiment" in r.output
    assert not (tmp_path / "x").exists() and not (tmp_path / "x.csv").exists()


@pytest.mark.slow
def test_identify_all_writes_the_report(tmp_path):
    out = tmp_path / "identification"
    out.mkdir()
    (out / "from-log-result").mkdir()  # a foreign entry survives
    r = _run("all", "--quick", "--no-figures", "--out", out)
    assert r.exit_code == 0, r.output
    data = json.loads((out / "identified.json").read_text())
    assert set(REQUIRED) <= set(data)
    assert data["calibration_pass"] is True
    text = (out / "report.md").read_text()
    assert "| Δp_1 gap motor 1 |" in text and "PASS" in text and "140 N weight" in text
    assert (out / "from-log-result").is_dir()
    assert {p.name for p in out.iterdir()} >= {*EXPERIMENTS, "report.md", "identified.json"}


@pytest.mark.slow
def test_export_raw_converts_a_run_result(tmp_path):
    from dualmotor_cli.rawlog import raw_log_from_timeseries

    res = runner.run_experiment("step", sets=["simulation.duration_s=2"], out_root=tmp_path, figure=False)
    r = _run("export-raw", res.path, "--out", tmp_path / "raw.csv")
    assert r.exit_code == 0, r.output
    got = read_raw_log(tmp_path / "raw.csv")
    want = raw_log_from_timeseries(res.timeseries, res.config.rack)
    pd.testing.assert_frame_equal(got[list(want.columns[:8])], want[list(want.columns[:8])])
    r = _run("export-raw", tmp_path / "nothing", "--out", tmp_path / "x.csv")
    assert r.exit_code == 2 and "no such file" in r.output and not (tmp_path / "x.csv").exists()
