"""The experiment registry: every YAML is an experiment, built-in records, hints that work, rack profiles."""

from __future__ import annotations

import json
import shlex
import shutil
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from dualmotor_cli import experiments as E
from dualmotor_cli import run as runner
from dualmotor_cli.cli import app, resolve_run
from dualmotor_cli.config import ConfigError

REPO_EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"

cli = CliRunner()

STEP100 = """\
# A 100 mm finite-jerk step with the limits of figure 6.2 (a YAML-only experiment).
trajectory:
  kind: finite_jerk
  distance_mm: 100.0
  v_max_mm_s: 200.0
  a_max_mm_s2: 200.0
  j_max_mm_s3: 300.0
simulation:
  duration_s: 4.0
"""


def _base_dir(tmp_path: Path) -> Path:
    d = tmp_path / "experiments"
    d.mkdir()
    for name in E.BASE_FILES:
        shutil.copy(REPO_EXPERIMENTS / name, d / name)
    return d


def test_every_yaml_of_the_directory_is_an_experiment_builtins_first():
    reg = E.registry(REPO_EXPERIMENTS)
    stems = {p.stem for p in REPO_EXPERIMENTS.glob("*.yaml")} - {Path(b).stem for b in E.BASE_FILES}
    stems -= {Path(b).stem for b in E.NOT_EXPERIMENTS}
    assert set(reg) == stems
    assert list(reg)[: len(E.BUILTIN)] == [rec.name for rec in E.BUILTIN]
    for rec in reg.values():
        assert rec.path is not None and rec.path.is_file() and rec.doc


@pytest.mark.slow
def test_a_yaml_only_experiment_runs_with_no_code_change(tmp_path):
    d = _base_dir(tmp_path)
    (d / "step100.yaml").write_text(STEP100)
    assert E.names(d) == ["step100"]  # the built-ins' files are not in this directory
    res = cli.invoke(app, ["list", "experiments", "--experiments", str(d)])
    assert res.exit_code == 0 and "step100" in res.output and "A 100 mm finite-jerk step" in res.output

    res = cli.invoke(app, ["run", "step100", "--experiments", str(d), "--out", str(tmp_path / "out")])
    assert res.exit_code == 0, res.output
    (run_dir,) = (tmp_path / "out").iterdir()
    assert run_dir.name.startswith("step100-")
    ts = pd.read_csv(run_dir / "timeseries.csv", usecols=["t_s", "p_traj_mm", "p_mm"])
    assert ts["t_s"].iloc[-1] == pytest.approx(4.0)
    assert ts["p_traj_mm"].iloc[-1] == 100.0 and abs(ts["p_mm"].iloc[-1] - 100.0) < 1e-3
    # its metrics are those of a 100 mm step: the built-in step experiment with the distance set to 100 mm
    metrics = json.loads((run_dir / "metrics.json").read_text())
    _, ref = runner.simulate_run(
        runner.resolve("step", sets=["trajectory.distance_mm=100.0", "simulation.duration_s=4.0"])
    )
    for key in ("iae_mm_s", "max_abs_error_mm", "overshoot_mm", "settling_time_s", "final_error_mm"):
        assert metrics[key] == ref[key], key


def test_a_file_experiment_without_a_comment_gets_a_doc(tmp_path):
    d = _base_dir(tmp_path)
    (d / "bare.yaml").write_text("simulation:\n  duration_s: 1.0\n")
    assert E.get("bare", d).doc == "experiment defined by bare.yaml"


def test_unknown_experiment_names_the_known_ones(tmp_path):
    with pytest.raises(ConfigError, match="unknown experiment 'nope'; known: limit-cycle, step"):
        E.get("nope", REPO_EXPERIMENTS)
    res = cli.invoke(app, ["run", "nope", "--out", str(tmp_path)])
    assert res.exit_code == 2 and res.output.count("\n") == 1 and "unknown experiment 'nope'" in res.output


def test_a_missing_experiments_directory_is_an_error_not_the_default(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        E.experiments_dir(tmp_path / "nope")
    res = cli.invoke(app, ["list", "experiments", "--experiments", str(tmp_path / "nope")])
    assert res.exit_code == 2 and res.output.startswith("error: ") and res.output.count("\n") == 1


def _hint_args(cmd: str) -> list[str]:
    args = shlex.split(cmd)
    assert args[:2] == ["dualmotor", "run"], cmd
    return args[2:]


def _run_params(args: list[str]) -> dict:
    """The run command's parameters parsed from ``args`` as the CLI parses them."""
    import typer

    group = typer.main.get_command(app)
    ctx = group.get_command(None, "run").make_context("run", list(args))
    return dict(ctx.params)


@pytest.mark.slow
def test_every_builtin_has_hints_that_resolve_and_write_to_the_given_directory(tmp_path):
    out = tmp_path / "my results"
    for rec in E.BUILTIN:
        commands = rec.hint_commands(out)
        assert commands, rec.name
        configs = []
        for cmd in commands:
            args = _hint_args(cmd)
            assert args[0] == rec.name
            params = _run_params(args)
            assert Path(params.pop("out")) == out
            params.pop("raw_log")
            params.pop("timeseries")
            configs.append(resolve_run(**params))
        assert {c.experiment for c in configs} == {rec.name}
        assert len({c.hash() for c in configs}) == len(configs), rec.name  # every hint is a different run


@pytest.mark.slow
def test_weight_hints_cover_both_cases_for_every_setting():
    cases = {}
    for cmd in E.get("weight", REPO_EXPERIMENTS).hint_commands():
        params = _run_params(_hint_args(cmd))
        cfg = resolve_run(**{k: v for k, v in params.items() if k not in ("out", "raw_log", "timeseries")})
        setting = (cfg.strategy.name, getattr(cfg.strategy.params, "switching", None))
        case = getattr(cfg.strategy.params, "initial_sign", None)
        if case in (None, "none"):
            case = cfg.scenario.force_sign_relative_to_motor2
        cases[setting] = cases.get(setting, frozenset()) | {case}
    assert set(cases.values()) == {frozenset({"same", "opposite"})}
    assert len(cases) == 3  # none, λ_v, λ_s (λ_s with both signs)


@pytest.mark.slow
def test_every_hint_really_runs(tmp_path):
    out = tmp_path / "results dir"
    n = 0
    for rec in E.BUILTIN:
        for cmd in rec.hint_commands(out):
            res = cli.invoke(app, ["run", *_hint_args(cmd)])
            assert res.exit_code == 0, (cmd, res.output)
            n += 1
    assert len([p for p in out.iterdir() if (p / "metrics.json").is_file()]) == n


# ---------------------------------------------------------------------------------------------------------
# rack profiles
# ---------------------------------------------------------------------------------------------------------


def test_rack_profiles_are_listed_with_their_first_comment(tmp_path):
    d = _base_dir(tmp_path)
    assert E.racks(d) == {}
    (d / "racks").mkdir()
    (d / "racks" / "wide.yaml").write_text("# Wider gaps.\nrack:\n  gap_motor1_um: 300.0\n")
    (d / "racks" / "plain.yaml").write_text("rack:\n  gap_motor2_um: 100.0\n")
    profiles = E.racks(d)
    assert list(profiles) == ["plain", "wide"]
    assert profiles["wide"].doc == "Wider gaps." and profiles["plain"].doc == "rack profile plain.yaml"
    assert E.get_rack("wide", d).path == d / "racks" / "wide.yaml"
    # the racks directory holds no experiments
    assert "wide" not in E.names(d)
    with pytest.raises(ConfigError, match="unknown rack 'narrow'; known: plain, wide"):
        E.get_rack("narrow", d)
    res = cli.invoke(app, ["list", "racks", "--experiments", str(d)])
    assert res.exit_code == 0 and "wide   Wider gaps." in res.output


def test_unknown_rack_without_profiles_says_where_it_looked(tmp_path):
    d = _base_dir(tmp_path)
    with pytest.raises(ConfigError, match=r"known: none in .*racks"):
        E.get_rack("x", d)


def test_every_experiments_file_is_package_data():
    """A wheel carries experiments/ through the package-data globs of pyproject.toml: every YAML file of the
    directory (profiles, sweeps, the calibration's search space) must match one, or an installed package lacks it."""
    import fnmatch
    import tomllib

    root = REPO_EXPERIMENTS.parent
    globs = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["dualmotor_cli"]
    for path in REPO_EXPERIMENTS.rglob("*.yaml"):
        rel = "_experiments/" + path.relative_to(REPO_EXPERIMENTS).as_posix()
        assert any(fnmatch.fnmatchcase(rel, g) and rel.count("/") == g.count("/") for g in globs), rel


def test_the_readme_lists_every_shipped_experiment():
    """The README's one sentence that lists the experiments names each YAML experiment the repository ships."""
    import re

    text = (REPO_EXPERIMENTS.parent / "README.md").read_text(encoding="utf-8")
    sentence = re.search(r"Experiments are YAML files in `experiments/` \(([^)]*)\)", text)
    assert sentence, "the README's list of experiments"
    listed = set(re.findall(r"`([a-z0-9-]+)`", sentence.group(1)))
    assert listed == set(E.names(REPO_EXPERIMENTS))
