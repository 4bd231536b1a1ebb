"""Run directories: both time-series formats read back bit for bit, none re-simulated, rerun byte for byte."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from dualmotor_cli import run as runner
from dualmotor_cli.cli import app
from dualmotor_cli.config import ConfigError
from dualmotor_cli.run import rundir

cli = CliRunner()
SHORT = ["simulation.duration_s=1.5"]


@pytest.fixture(scope="module")
def weight_result():
    """A short weight run with a thesis strategy: NaN-free floats, whole-number columns and constant ones."""
    cfg = runner.resolve(
        "weight",
        sets=["simulation.duration_s=3", "scenario.t_on_s=0.5", "scenario.t_off_s=2", "strategy.name=thesis"],
    )
    ts, metrics = runner.simulate_run(cfg)
    return runner.RunResult(cfg, ts, metrics)


def bits(df: pd.DataFrame) -> np.ndarray:
    return np.ascontiguousarray(df.to_numpy(dtype=float)).view(np.int64)


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_both_formats_read_back_bit_for_bit(tmp_path, weight_result, fmt):
    d = runner.write_run(weight_result, tmp_path, figure=False, timeseries=fmt)
    assert (d / rundir.TIMESERIES_FILES[fmt]).is_file() and rundir.timeseries_path(d).suffix == f".{fmt}"
    ts = rundir.read_timeseries(d)
    assert list(ts.columns) == list(weight_result.timeseries.columns)
    assert (ts.dtypes == np.float64).all()
    np.testing.assert_array_equal(bits(ts), bits(weight_result.timeseries))
    part = rundir.read_timeseries(d, ["p_mm", "t_s"])
    assert list(part.columns) == ["p_mm", "t_s"]
    np.testing.assert_array_equal(bits(part), bits(weight_result.timeseries[["p_mm", "t_s"]]))
    with pytest.raises(KeyError, match="nope"):
        rundir.read_timeseries(d, ["t_s", "nope"])


def test_parquet_keeps_negative_zero_nan_and_large_values_exactly(tmp_path):
    df = pd.DataFrame(
        {
            "t_s": [0.0, 1e-3, 2e-3, 3e-3],
            "whole": [1.0, -2.0, 3.0, 4.0],  # int32 on disk
            "neg_zero": [0.0, -0.0, 1.0, 2.0],  # whole numbers, but -0.0 must survive: stays float
            "nan": [1.0, np.nan, 2.0, 3.0],
            "big": [2.0**40, 1.0, 2.0, 3.0],  # whole, beyond int32
        }
    )
    import io

    import pyarrow.parquet as pq

    data = rundir.parquet_bytes(df)
    schema = pq.read_schema(io.BytesIO(data))
    assert str(schema.field("whole").type) == "int32" and str(schema.field("neg_zero").type) == "double"
    assert str(schema.field("big").type) == "double"
    (tmp_path / "a.parquet").write_bytes(data)
    back = rundir.read_parquet_timeseries(tmp_path / "a.parquet", None)  # t_s, k h here, is rebuilt on reading
    np.testing.assert_array_equal(bits(back), bits(df))
    assert rundir.parquet_bytes(df) == data  # deterministic


def test_timeseries_none_keeps_metrics_and_config_and_regenerates_on_read(tmp_path, weight_result):
    d = runner.write_run(weight_result, tmp_path, figure=False, timeseries="none")
    assert sorted(p.name for p in d.iterdir()) == ["config.yaml", "metrics.json"]
    assert rundir.timeseries_path(d) is None
    with pytest.raises(FileNotFoundError):
        rundir.read_timeseries(d, regenerate=False)
    ts = rundir.read_timeseries(d, ["t_s", "p_mm", "tau_m2_cmd_permille"])
    np.testing.assert_array_equal(bits(ts), bits(weight_result.timeseries[["t_s", "p_mm", "tau_m2_cmd_permille"]]))
    assert rundir.load_config(d) == weight_result.config  # config.yaml alone is the whole configuration
    assert rundir.read_metrics(d) == json.loads(json.dumps(rundir.read_metrics(d)))


@pytest.mark.slow  # three CLI runs each; test_a_changed_metric_is_reported_by_rerun is the quick one
@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_rerun_rewrites_the_time_series_byte_for_byte(tmp_path, fmt):
    res = cli.invoke(
        app, ["run", "cosine", "--out", str(tmp_path), "--timeseries", fmt, *sum((["--set", s] for s in SHORT), [])]
    )
    assert res.exit_code == 0, res.output
    (d,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    f = d / rundir.TIMESERIES_FILES[fmt]
    original = f.read_bytes()
    f.unlink()
    res = cli.invoke(app, ["rerun", str(d)])  # no file left: the default format is csv
    assert res.exit_code == 0, res.output
    res = cli.invoke(app, ["rerun", str(d), "--timeseries", fmt])
    assert res.exit_code == 0, res.output
    assert f.read_bytes() == original
    other = "parquet" if fmt == "csv" else "csv"
    assert cli.invoke(app, ["rerun", str(d), "--timeseries", other]).exit_code == 0
    readers = {"csv": rundir.read_csv_timeseries, "parquet": rundir.read_parquet_timeseries}
    a, b = readers[fmt], readers[other]
    np.testing.assert_array_equal(bits(a(f, None)), bits(b(d / rundir.TIMESERIES_FILES[other], None)))


@pytest.mark.slow
def test_rerun_of_a_run_kept_without_time_series_writes_what_run_would_have(tmp_path):
    sets = sum((["--set", s] for s in SHORT), [])
    assert cli.invoke(app, ["run", "step", "--out", str(tmp_path / "a"), "--timeseries", "none", *sets]).exit_code == 0
    assert (
        cli.invoke(app, ["run", "step", "--out", str(tmp_path / "b"), "--timeseries", "parquet", *sets]).exit_code == 0
    )
    (a,), (b,) = (list((tmp_path / x).iterdir()) for x in "ab")
    assert cli.invoke(app, ["rerun", str(a), "--timeseries", "parquet"]).exit_code == 0
    assert (a / "timeseries.parquet").read_bytes() == (b / "timeseries.parquet").read_bytes()


def test_rerun_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path):
    res = cli.invoke(app, ["rerun", str(tmp_path)])
    assert res.exit_code == 2 and len(res.output.strip().splitlines()) == 1 and "config.yaml" in res.output
    (tmp_path / "config.yaml").write_text("rack:\n  gap_motor1_um: -3\n")
    res = cli.invoke(app, ["rerun", str(tmp_path)])
    assert res.exit_code == 2 and "rack.gap_motor1_um" in res.output and len(res.output.strip().splitlines()) == 1
    for bad in ("none", "xml"):
        res = cli.invoke(app, ["rerun", str(tmp_path), "--timeseries", bad])
        assert res.exit_code == 2 and "--timeseries" in res.output and len(res.output.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["config.yaml"]


def test_run_with_a_bad_timeseries_format_is_one_line_exit_2(tmp_path):
    res = cli.invoke(app, ["run", "step", "--out", str(tmp_path / "o"), "--timeseries", "xml"])
    assert res.exit_code == 2 and len(res.output.strip().splitlines()) == 1 and "--timeseries" in res.output
    assert not (tmp_path / "o").exists()


def test_a_changed_metric_is_reported_by_rerun(tmp_path, weight_result):
    d = runner.write_run(weight_result, tmp_path, figure=False, timeseries="none")
    m = rundir.read_metrics(d)
    m["iae_mm_s"] = 1.0
    (d / "metrics.json").write_text(json.dumps(m))
    res = cli.invoke(app, ["rerun", str(d)])
    assert res.exit_code == 1 and "differ" in res.output
    with pytest.raises(ConfigError):
        rundir.check_timeseries_format("hdf5")


@pytest.mark.slow
def test_config_yaml_by_cached_sections_is_dump_yaml_of_the_whole(tmp_path):
    from pathlib import Path

    from dualmotor_cli import config as cfgmod
    from dualmotor_cli.studies import sweep

    spec = sweep.load_sweep(Path(__file__).resolve().parents[2] / "experiments" / "sweeps" / "thesis.yaml")
    planned, _ = sweep.plan(sweep.expand(spec), tmp_path)

    def extreme(g: float) -> list[str]:
        return [f"rack.gap_motor1_um={g}", "controller.dynamic_b=[1e-12, 2, 3]", "strategy.name=thesis",
                f"strategy.thesis.tau_trqctrl_permille={min(g, 999.0) / 3}"]  # fmt: skip

    grid = [runner.resolve("step", sets=extreme(g)) for g in (1e-7, 150.0, 1e300, 333.33)]
    for cfg, d in [(run.cfg, run.run_dir) for run in planned] + [(cfg, tmp_path) for cfg in grid]:
        text = rundir.config_text(cfg, d)
        assert text.split("\n", 2)[2] == cfgmod.dump_yaml(cfg.plain())
        assert rundir.config_text(cfg, d) == text  # from the cache, the same


def test_config_yaml_of_a_pickled_configuration_comes_from_the_cache_and_keeps_signed_zeros(tmp_path):
    # a sweep's worker receives each configuration pickled (new objects): its entries must still be found
    import pickle

    from dualmotor_cli import config as cfgmod

    cfg = runner.resolve("step", sets=["rack.gap_motor1_um=171.5"])
    text = rundir.config_text(cfg, tmp_path)
    size = len(rundir._ENTRY_YAML)
    copy = pickle.loads(pickle.dumps(cfg))
    assert rundir.config_text(copy, tmp_path) == text
    assert len(rundir._ENTRY_YAML) == size  # every entry found by value
    zero = runner.resolve("step", sets=["scenario.force_n=-0.0"])
    assert rundir.config_text(zero, tmp_path).split("\n", 2)[2] == cfgmod.dump_yaml(zero.plain())


def test_parquet_leaves_out_the_columns_a_sum_rebuilds_bit_for_bit_and_keeps_the_others(tmp_path, weight_result):
    import pyarrow.parquet as pq

    ts = weight_result.timeseries
    path = tmp_path / "a.parquet"
    path.write_bytes(rundir.parquet_bytes(ts))
    stored = set(pq.read_schema(path).names)
    assert {"t_s", "p_error_mm", "tau_ff_permille", "tau_totref_permille"}.isdisjoint(stored)
    np.testing.assert_array_equal(bits(rundir.read_parquet_timeseries(path, None)), bits(ts))
    part = rundir.read_parquet_timeseries(path, ["tau_totref_permille", "t_s"])
    np.testing.assert_array_equal(bits(part), bits(ts[["tau_totref_permille", "t_s"]]))
    # a column its sum does not give back to the last bit is kept
    odd = ts.copy()
    odd.loc[5, "tau_ff_permille"] = np.nextafter(odd.loc[5, "tau_ff_permille"], np.inf)
    path.write_bytes(rundir.parquet_bytes(odd))
    assert "tau_ff_permille" in pq.read_schema(path).names and "p_error_mm" not in pq.read_schema(path).names
    np.testing.assert_array_equal(bits(rundir.read_parquet_timeseries(path, None)), bits(odd))


def test_a_run_directory_names_its_experiment_by_its_header_else_its_name(tmp_path):
    d = tmp_path / "weight-0123456789"
    d.mkdir()
    assert rundir.experiment_of(d) == "weight" and not rundir.is_run_dir(d)
    assert rundir.read_run_files(d) == ({}, {})
    (d / rundir.CONFIG_FILE).write_text("# dualmotor resolved configuration of experiment 'step'\nrack: {}\n")
    (d / rundir.METRICS_FILE).write_text('{"iae_mm_s": 1.5}')
    assert rundir.experiment_of(d) == "step" and rundir.is_run_dir(d)
    assert rundir.read_run_files(d) == ({"iae_mm_s": 1.5}, {"rack": {}})
    assert rundir.experiment_of(tmp_path / "not-a-hash") == "not-a-hash"
