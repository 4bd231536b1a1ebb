"""dualmotor sensitivity: SALib's indices over the uncertainty file's parameters, run through the sweep engine."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from dualmotor_cli import experiments as X
from dualmotor_cli.cli import app
from dualmotor_cli.studies import sensitivity as S
from dualmotor_cli.studies.sweep import Execution

SERIAL = Execution(jobs=1, timeseries="none")

REPO_EXPERIMENTS = Path(__file__).resolve().parents[2] / "experiments"
cli = CliRunner()
# the current loop acts on every run; the Karnopp stick band does nothing under the default LuGre friction
PARAMS = {
    "rack.current_loop_time_constant_ms": {"dist": "loguniform", "low": 0.2, "high": 2.0},
    "rack.friction_stick_velocity_mm_s": {"low": 0.001, "high": 0.01},
}
CASE = S.Case("step", "none", ("strategy.name=none",), (("iae_mm_s", "IAE [um s]", 1e3),))


def _experiments(tmp_path: Path, params=PARAMS) -> Path:
    d = tmp_path / "experiments"
    d.mkdir()
    for name in (*X.BASE_FILES, "step.yaml", "weight.yaml"):
        shutil.copy(REPO_EXPERIMENTS / name, d / name)
    (d / "uncertainty.yaml").write_text(yaml.safe_dump({"parameters": params}, sort_keys=False))
    return d


def _indices(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.slow
@pytest.mark.parametrize(("method", "n", "kinds"), [("morris", 3, {"mu_star", "sigma"}), ("sobol", 4, {"S1", "ST"})])
def test_a_parameter_without_effect_gets_a_zero_index_and_one_with_an_effect_does_not(tmp_path, method, n, kinds):
    d = _experiments(tmp_path)
    out = tmp_path / "out"
    res = S.run(
        out,
        method=method,
        n=n,
        exp_dir=d,
        sets=["simulation.duration_s=0.3"],
        cases=(CASE,),
        execution=Execution(jobs=1, timeseries="none"),
    )
    assert res.outcome.count("ok") == res.points == (n * 3 if method == "morris" else n * 4)
    rows = _indices(out / S.INDICES_FILE)
    assert {r["index"] for r in rows} == kinds
    main = {r["parameter"]: float(r["value"]) for r in rows if r["index"] == res.main_index}
    assert main["rack.friction_stick_velocity_mm_s"] == pytest.approx(0.0, abs=1e-9)
    assert main["rack.current_loop_time_constant_ms"] > 0
    for name in (S.SAMPLES_FILE, S.REPORT_FILE, S.FIGURE_FILE, "summary.csv"):
        assert (out / name).is_file()
    samples = _indices(out / S.SAMPLES_FILE)
    assert len(samples) == res.points and all(0.2 <= float(r["rack.current_loop_time_constant_ms"]) <= 2.0
                                              for r in samples)  # fmt: skip
    assert "current_loop_time_constant_ms" in (out / S.REPORT_FILE).read_text()


def test_morris_samples_the_unit_cube_on_its_grid_and_sobol_needs_d_plus_2_points_per_n():
    from dualmotor_cli.studies.ensemble import Parameter

    params = [Parameter("a", "uniform", low=0.0, high=1.0), Parameter("b", "uniform", low=0.0, high=1.0)]
    u = S.sample(params, "morris", 5, seed=1)
    assert u.shape == (5 * 3, 2)
    assert set(np.round(u.ravel() * 3, 9)) <= {0.0, 1.0, 2.0, 3.0}  # the 4-level grid
    assert (S.sample(params, "morris", 5, seed=1) == u).all()
    assert S.sample(params, "sobol", 8, seed=1).shape == (8 * 4, 2)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--method", "sobol", "--n", "3"], "--n: must be a power of 2 for sobol, got 3"),
        (["--method", "fast"], "'fast' is not one of"),
        (["--set", "novalue"], "expected KEY=VALUE"),
    ],
)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, args, needle):
    out = tmp_path / "out"
    res = cli.invoke(app, ["sensitivity", "--out", str(out), *args])
    assert res.exit_code == 2 and needle in res.output and len(res.output.strip().splitlines()) == 1, res.output
    assert not out.exists()


def test_a_bad_uncertainty_file_names_its_key(tmp_path):
    d = _experiments(tmp_path, {"rack.nope": {"low": 1.0, "high": 2.0}})
    out = tmp_path / "out"
    res = cli.invoke(app, ["sensitivity", "--out", str(out), "--experiments", str(d)])
    assert res.exit_code == 2, res.output
    assert "uncertainty.yaml: parameters.rack.nope: not a configuration key" in res.output
    assert not out.exists()


def test_one_morris_trajectory_gives_its_mu_star_and_an_undefined_sigma_without_a_warning():
    """-n 1 is a quick look: one elementary effect per parameter, so μ* is that effect and σ has no value."""
    import math
    import warnings
    from types import SimpleNamespace

    params = [SimpleNamespace(key="a"), SimpleNamespace(key="b")]
    unit = S.sample(params, "morris", 1)
    y = 2.0 * unit[:, 0]  # only a acts, 2 per full range
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's "invalid value encountered in divide" reached the terminal
        rows = S.analyze(params, "morris", unit, y)
    got = {(k, kind): v for k, kind, v, _ in rows}
    assert got["a", "mu_star"] == pytest.approx(2.0) and got["b", "mu_star"] == 0.0
    assert math.isnan(got["a", "sigma"]) and math.isnan(got["b", "sigma"])
