"""The CLI: a thin layer whose errors are one line with exit code 2 (3 for a diverging simulation)."""

import pytest
from typer.testing import CliRunner

from dualmotor_cli.cli import app, resolve_run

cli = CliRunner()


@pytest.mark.slow
def test_run_step_prints_metrics_and_where_the_results_are(tmp_path):
    res = cli.invoke(app, ["run", "step", "--out", str(tmp_path), "--duration", "5"])
    assert res.exit_code == 0, res.output
    assert "iae_um_s" in res.output and str(tmp_path) in res.output  # lengths in um on the terminal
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
        (["--set", "rack.mesh_restitution=0"], "rack.mesh_restitution"),
        (["--set", "rack.mesh_restitution=1.01"], "rack.mesh_restitution"),
        (["--set", "rack.motor_mass_physical_enabled=true", "--set", "rack.motor2_mass_kg=25"], "motor2_mass_kg"),
        (["--set", "rack.motor_mass_physical_enabled=true", "--set", "rack.motor1_mass_kg=8.5"], "motor1_mass_kg"),
    ],
)
def test_bad_input_is_one_line_and_exit_code_2(tmp_path, args, needle):
    res = cli.invoke(app, ["run", "step", "--out", str(tmp_path), *args])
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in res.output
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("sets", "needle"),
    [
        ([], "trajectory.velocity_mm_s: a velocity step needs a reference"),
        (["--set", "trajectory.velocity_mm_s=300"], "at most the top speed 288 mm/s"),
        (["--set", "trajectory.velocity_mm_s=-289"], "at most the top speed 288 mm/s"),
    ],
)
def test_a_velocity_step_without_a_reachable_reference_is_one_line_and_exit_code_2(tmp_path, sets, needle):
    res = cli.invoke(app, ["run", "velocity-step", "--out", str(tmp_path), *sets])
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
    from dualmotor_cli.logs import read_raw_log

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


# ---------------------------------------------------------------------------------------------------------
# help and listings print literally; values as YAML that paste into --set
# ---------------------------------------------------------------------------------------------------------


def test_run_help_keeps_units_and_lists_every_experiment_with_its_doc():
    from dualmotor_cli.experiments import registry

    res = cli.invoke(app, ["run", "--help"], terminal_width=200)
    assert res.exit_code == 0
    assert "simulated time [s]" in res.output
    assert "<none|v|s>" in res.output and "<av|s>" in res.output and "<same|opposite>" in res.output
    text = " ".join(res.output.split())
    for name, rec in registry().items():
        assert f"{name} {rec.doc}" in text, name


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["list", "parameters", "rack"], "rack.gap_motor1_um = 256.9 [um]  full gap width of mesh 1"),
        (["list", "parameters", "controller"], "b = [b1, b2, b3] of eq. 4.12"),
        (["list", "parameters", "controller"], "controller.friction_poly1_permille = [-3.644, 66.8] [permille, v"),
        (["list", "parameters", "strategy"], "strategy.thesis.delta_pmin_mm = null [mm]"),
        (["list", "parameters", "rack"], "rack.backlash_enabled = true  false: rigid meshes"),
        (["list", "parameters", "controller"], "controller.delta_v_mm_s = 1.0e-10 [mm/s]"),
        (["list", "parameters", "scenario"], "scenario.t_off_s = null [s]"),
        (["list", "strategies"], "strategy.thesis.tau_trqctrl_permille = 144.0 [permille]"),
        (["trajectory", "finite-jerk", "--help"], "Step distance p_f [mm]"),
        (["trajectory", "finite-jerk", "--help"], "[default: results/trajectory-<kind>.csv]"),
    ],
)
def test_help_and_listings_print_brackets_and_yaml_values_literally(args, needle):
    res = cli.invoke(app, args, terminal_width=300)
    assert res.exit_code == 0, res.output
    assert " ".join(needle.split()) in " ".join(res.output.split()), res.output
    assert "None" not in res.output.replace("NoneParams", "") and " False" not in res.output


def _listed(output: str) -> dict[str, str]:
    """``key = VALUE [unit]  doc`` lines -> {key: VALUE text}; a value in flow style runs to its closing bracket."""
    out = {}
    for line in output.splitlines():
        if " = " not in line:
            continue
        key, rest = line.split(" = ", 1)
        value = rest[: rest.index("]") + 1] if rest.startswith("[") else rest.split(" ", 1)[0]
        out[key] = value
    return out


@pytest.mark.parametrize("section", ["rack", "controller", "trajectory", "scenario", "simulation", "analysis"])
def test_every_listed_value_pastes_into_set_and_reads_back_the_same(section):
    from dualmotor_cli import run as runner

    res = cli.invoke(app, ["list", "parameters", section, "--experiment", "weight"], terminal_width=300)
    assert res.exit_code == 0, res.output
    listed = _listed(res.output)
    assert listed and all(k.startswith(f"{section}.") for k in listed)
    expected = runner.resolve_section(section, "weight")
    again = runner.resolve_section(section, "weight", sets=[f"{k}={v}" for k, v in listed.items()])
    assert again == expected


def test_listed_values_are_those_in_effect_not_dataclass_defaults(tmp_path):
    def value(key, *args):
        res = cli.invoke(app, ["list", "parameters", key.split(".")[0], *args], terminal_width=300)
        assert res.exit_code == 0, res.output
        return _listed(res.output)[key]

    assert value("scenario.force_n") == "0.0"
    assert value("scenario.force_n", "--experiment", "weight") == "140.0"
    assert value("scenario.force_n", "-e", "weight", "--set", "scenario.force_n=50") == "50.0"
    cfg = tmp_path / "mine.yaml"
    cfg.write_text("rack:\n  gap_motor1_um: 111.0\n")
    assert value("rack.gap_motor1_um", "--config", str(cfg)) == "111.0"
    # the YAML's value where the dataclass default differs (experiments/ is the single source of defaults)
    assert value("controller.feedforward") == "identified"
    res = cli.invoke(app, ["list", "strategies", "--experiment", "weight"], terminal_width=300)
    assert _listed(res.output)["strategy.thesis.initial_sign"] == "same"


def test_list_parameters_with_a_rack_profile(tmp_path):
    import shutil
    from pathlib import Path

    d = tmp_path / "experiments"
    shutil.copytree(Path(__file__).resolve().parents[2] / "experiments", d, ignore=shutil.ignore_patterns("racks"))
    (d / "racks").mkdir(exist_ok=True)
    (d / "racks" / "wide.yaml").write_text("# Wider gaps.\nrack:\n  gap_motor1_um: 300.0\n")
    args = ["list", "parameters", "rack", "--experiments", str(d)]
    res = cli.invoke(app, [*args, "--rack", "wide"], terminal_width=300)
    assert res.exit_code == 0 and _listed(res.output)["rack.gap_motor1_um"] == "300.0"
    res = cli.invoke(app, ["list", "racks", "--experiments", str(d)])
    assert res.exit_code == 0 and "wide" in res.output and "Wider gaps." in res.output
    res = cli.invoke(app, [*args, "--rack", "narrow"])
    assert res.exit_code == 2 and res.output == "error: --rack: unknown rack 'narrow'; known: wide\n"


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["run", "step", "--lambda", "x"], "'x' is not one of 'none', 'v', 's'"),
        (["run", "step", "--sign", "q"], "'q' is not one of 'av', 's'"),
        (["run", "step", "--initial-sign", "up"], "'up' is not one of 'same', 'opposite'"),
        (["list", "parameters", "nope"], "'nope' is not one of 'rack', 'controller'"),
        (["run", "step", "--rack", "nope"], "unknown rack 'nope'"),
        (["run", "step", "--experiments", "no/such/dir"], "no/such/dir"),
        (["run", "step", "--bogus"], "No such option: --bogus"),
        (["--bogus"], "No such option: --bogus"),
    ],
)
def test_bad_choices_are_one_line_and_exit_code_2(tmp_path, args, needle):
    res = cli.invoke(app, [*args, *(["--out", str(tmp_path)] if args[0] == "run" else [])])
    assert res.exit_code == 2, res.output
    assert res.output.count("\n") == 1 and res.output.startswith("error: ") and needle in res.output
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------------------------------------------
# feedback: warnings, -v, --log-file
# ---------------------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_a_duration_shorter_than_the_trajectory_warns_on_one_line(tmp_path):
    res = cli.invoke(app, ["run", "step", "--duration", "2", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    (line,) = res.stderr.splitlines()
    assert line.startswith("warning: the run ends mid-motion: simulation.duration_s = 2 s")
    res = cli.invoke(app, ["run", "step", "--duration", "4", "--out", str(tmp_path)])
    assert res.exit_code == 0 and res.stderr == ""


@pytest.mark.slow
def test_verbose_and_log_file_are_global_options(tmp_path):
    log = tmp_path / "dualmotor.log"
    res = cli.invoke(
        app, ["-v", "--log-file", str(log), "run", "step", "--duration", "4", "--out", str(tmp_path / "r")]
    )
    assert res.exit_code == 0, res.output
    assert "info: experiment step: " in res.stderr and "debug:" not in res.stderr
    text = log.read_text()
    assert " INFO dualmotor_cli.cli: experiment step: " in text and " DEBUG dualmotor_cli.cli: resolved in " in text
    res = cli.invoke(app, ["-vv", "list", "experiments"])
    assert res.exit_code == 0
    res = cli.invoke(app, ["--log-file", str(tmp_path), "list", "experiments"])
    assert res.exit_code == 2 and res.output.startswith("error: ")


# ---------------------------------------------------------------------------------------------------------
# a fast CLI: nothing heavy is imported for help and listings; sub-apps load on use
# ---------------------------------------------------------------------------------------------------------

HEAVY = ("numpy", "pandas", "numba", "scipy", "matplotlib", "dualmotor_cli.sim", "dualmotor_cli.run", "yaml")


@pytest.mark.slow
@pytest.mark.parametrize(
    ("argv", "allowed"),
    [
        (["--help"], ()),
        pytest.param(["run", "--help"], (), marks=pytest.mark.slow),  # a subprocess each: a few stay fast
        (["list", "experiments"], ()),
        pytest.param(["list", "racks"], (), marks=pytest.mark.slow),
        (["list", "parameters", "rack"], ("dualmotor_cli.run", "yaml")),
        pytest.param(
            ["list", "parameters", "simulation", "-e", "weight"],
            ("dualmotor_cli.run", "yaml"),
            marks=pytest.mark.slow,
        ),
    ],
)
def test_help_and_listings_import_nothing_heavy(argv, allowed):
    import subprocess
    import sys

    code = (
        "import sys\n"
        f"sys.argv = ['dualmotor', *{argv!r}]\n"
        "from dualmotor_cli.cli import app\n"
        "try:\n"
        "    app()\n"
        "except SystemExit as exc:\n"
        "    assert not exc.code, exc.code\n"
        f"print(sorted(m for m in {HEAVY!r} if m in sys.modules), file=sys.stderr)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert sorted(set(eval(res.stderr.strip().splitlines()[-1])) - set(allowed)) == []


@pytest.mark.slow
def test_sub_apps_load_on_use_and_their_one_line_help_is_theirs():
    import typer

    from dualmotor_cli.cli import LAZY_SUBAPPS

    root = typer.main.get_command(app)
    for name, (_, short) in LAZY_SUBAPPS.items():
        res = cli.invoke(app, [name, "--help"])
        assert res.exit_code == 0, res.output
        assert root.get_command(None, name).get_short_help_str(limit=500) == short


def test_shell_completion_completes_experiments_and_choices():
    env = {"_DUALMOTOR_COMPLETE": "complete_bash", "COMP_WORDS": "dualmotor run st", "COMP_CWORD": "2"}
    res = cli.invoke(app, [], env=env, prog_name="dualmotor")
    from dualmotor_cli.experiments import registry

    # every experiment starting with "st", in the registry's order: a YAML-only one dropped into experiments/ too
    assert res.output.split() == [n for n in registry() if n.startswith("st")]
    assert {"step", "step-infinite-jerk", "stiffness"} <= set(res.output.split())
    env.update(COMP_WORDS="dualmotor run step --lambda ", COMP_CWORD="4")
    assert cli.invoke(app, [], env=env, prog_name="dualmotor").output.split() == ["none", "v", "s"]
    assert "--install-completion" in cli.invoke(app, ["--help"]).output


def _readme_commands(doc: str = "README.md") -> list[list[str]]:
    """The ``dualmotor ...`` lines of a document's indented command blocks, comments stripped, as argv."""
    import shlex
    from pathlib import Path

    out = []
    for line in (Path(__file__).resolve().parents[2] / doc).read_text().splitlines():
        if line.startswith("    dualmotor "):
            out.append(shlex.split(line, comments=True))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("doc", ["README.md", "docs/usage.md"])
def test_readme_gives_one_command_per_line_and_they_resolve(doc):
    from dualmotor_cli.experiments import registry

    commands = _readme_commands(doc)
    assert len(commands) > 15
    for argv in commands:
        assert "|" not in argv, argv  # an alternative written with | would run as a shell pipe
    for argv in commands:
        if argv[1] == "list":
            res = cli.invoke(app, argv[1:])
            assert res.exit_code == 0, (argv, res.output)
        elif argv[1] == "run" and not any(a.startswith(("my-", "results/")) for a in argv):  # user files, outputs
            assert argv[2] in registry()
            params = {k: v for k, v in _parse_run(argv[2:]).items() if k not in ("out", "raw_log", "timeseries")}
            assert resolve_run(**params).experiment == argv[2], argv


def _parse_run(args):
    import typer

    return dict(typer.main.get_command(app).get_command(None, "run").make_context("run", list(args)).params)


def test_the_section_choices_are_the_sections_of_the_schema():
    from dualmotor_cli import run as runner
    from dualmotor_cli.cli.listing import Section

    assert [s.value for s in Section] == list(runner.SCHEMA)


def test_a_global_option_after_the_command_says_where_it_goes():
    res = cli.invoke(app, ["list", "experiments", "-v"])
    assert res.exit_code == 2
    assert res.output.startswith("error: No such option: -v (global options go before the command: ")
    assert res.output.endswith(" -v list experiments ...)\n") and res.output.count("\n") == 1


def _main(*args, cwd=None):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "dualmotor_cli.cli", *args], capture_output=True, text=True, cwd=cwd)


@pytest.mark.slow
def test_the_entry_point_keeps_exit_codes_and_flushes_its_output():
    from dualmotor_cli.experiments import registry

    res = _main("list", "experiments")
    assert res.returncode == 0 and res.stdout.splitlines()[-1].startswith(f"{list(registry())[-1]} ")  # all flushed
    res = _main("run", "nope")
    assert res.returncode == 2 and res.stderr.startswith("error: unknown experiment 'nope'") and res.stdout == ""
    res = _main("run", "step", "--lambda", "x")
    assert res.returncode == 2 and res.stderr.count("\n") == 1


@pytest.mark.slow
def test_the_entry_point_flushes_the_log_file_of_a_run(tmp_path):
    log = tmp_path / "run.log"
    res = _main("-v", "--log-file", str(log), "run", "step", "--duration", "0.5", "--out", str(tmp_path / "out"))
    assert res.returncode == 0, res.stderr
    assert "results: " in res.stdout and "warning: the run ends mid-motion" in res.stderr
    text = log.read_text()
    assert "WARNING dualmotor_cli.run: the run ends mid-motion" in text
    assert "DEBUG dualmotor_cli.run: wrote" in text


@pytest.mark.parametrize("command", ["report", "calibrate", "export-log", "replay", "tune", "rerun", "sweep"])
def test_a_single_command_shows_no_sub_commands_and_no_completion_install(command):
    res = cli.invoke(app, [command, "--help"], terminal_width=200)
    assert res.exit_code == 0, res.output
    usage = res.output.splitlines()[0]
    assert "COMMAND [ARGS]" not in usage and "--install-completion" not in res.output
    args = [w for w in usage.split() if w.startswith("{")]
    assert all(a == a.upper() for a in args), usage  # one way to write an argument: {RUN_DIR}, {FILE}, ...


def test_identify_help_keeps_each_description_past_its_equation_number():
    res = cli.invoke(app, ["identify", "--help"], terminal_width=200)
    assert "Friction model of eq. 4.7 from velocity steps" in res.output
    assert "Dynamic model b1, b2, b3 of eqs. 4.10-4.12 by least squares" in res.output


def test_set_and_tune_complete():
    from dualmotor_cli.cli._common import _complete_sets
    from dualmotor_cli.cli.tune import _complete_strategies

    assert ("rack.gap_motor1_um=", "default 256.9") in _complete_sets("rack.gap")
    assert _complete_sets("rack.gap_motor1_um=2") == []
    assert {name for name, _ in _complete_strategies("")} == {"thesis", "contact-keeping"}


@pytest.mark.parametrize("command", [["run", "step"], ["sweep", "experiments/sweeps/ci.yaml"], ["sensitivity"],
                                     ["tune", "thesis"], ["identify", "all"]])  # fmt: skip
def test_an_out_that_is_a_file_names_the_option(tmp_path, command):
    f = tmp_path / "file"
    f.write_text("")
    res = cli.invoke(app, [*command, "--out", str(f)])
    assert res.exit_code == 2 and res.output == f"error: --out {f}: is a file, not a directory; nothing was written\n"


def test_report_on_one_run_and_export_log_of_several_say_what_to_give(tmp_path):
    for name in ("weight-a", "weight-b"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "config.yaml").write_text("{}\n")
        (tmp_path / name / "metrics.json").write_text("{}\n")
    res = cli.invoke(app, ["report", str(tmp_path / "weight-a")])
    assert res.exit_code == 2 and f"give the directory that holds it (dualmotor report {tmp_path})" in res.output
    res = cli.invoke(app, ["export-log", str(tmp_path / "weight-a"), str(tmp_path / "weight-b"), "--out", "x.csv"])
    assert res.exit_code == 2 and "RUN_DIR matched 2:" in res.output and "weight-b" in res.output
    assert res.output.count("\n") == 1
