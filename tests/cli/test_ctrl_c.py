"""Ctrl-C on every long command: a real SIGINT, the one line that says how to go on, exit 130, then resuming.

Each command is started as ``timeout --preserve-status -s INT SECS python -m dualmotor_cli.cli ...``: timeout
runs it in the foreground of timeout's own process group and, when SECS have passed, sends SIGINT to it and to
the group (the pool's workers too), as a terminal's Ctrl-C does.  A job started with ``&`` from a non-interactive
shell ignores SIGINT, so a test written that way would prove nothing.

Every command must then stop within a couple of seconds, keep what finished, print one line
``interrupted: ...; continue with: dualmotor ... --resume`` (identify, which writes all at once: ``start again
with:``), exit 130 and write no report over partial results.  The printed command must then complete.  Each study
is sized so that it cannot finish before the signal even on an idle machine, and the signal comes late enough to
land in the middle of the work under load too: the test accepts any moment, because the command must behave the
same whenever Ctrl-C comes.
"""

from __future__ import annotations

import shlex
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
CLI = [sys.executable, "-m", "dualmotor_cli.cli"]
# A weight experiment that fits into 3.5 s (the 20 mm step rests by 1.3 s), for the runs of a tiny tune
TINY = [
    "--set", "simulation.duration_s=3.5", "--set", "scenario.t_on_s=1.6", "--set", "scenario.t_off_s=2.4",
    "--set", "scenario.rise_s=0.2", "--set", "scenario.fall_s=0.2",
]  # fmt: skip


def _interrupt(
    args: list[str], after_s: float, cwd: Path, limit_s: float = 120.0
) -> tuple[subprocess.CompletedProcess, float]:
    """Run ``dualmotor ARGS``, SIGINT after ``after_s``; the result and how long it took after the signal."""
    t0 = time.monotonic()
    res = subprocess.run(
        ["timeout", "--preserve-status", "-s", "INT", f"{after_s:g}", *CLI, *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=limit_s,
    )
    return res, time.monotonic() - t0 - after_s


def _the_line(res: subprocess.CompletedProcess, verb: str = "continue with") -> list[str]:
    """The one ``interrupted: ...; VERB: dualmotor ...`` line on stderr, as argv without ``dualmotor``."""
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith("interrupted")]
    assert len(lines) == 1, res.stderr
    assert "Traceback" not in res.stderr and "KeyboardInterrupt" not in res.stderr, res.stderr
    head, sep, command = lines[0].partition(f"; {verb}: ")
    assert sep and head.startswith("interrupted: "), lines[0]
    argv = shlex.split(command)
    assert argv[0] == "dualmotor", lines[0]
    return argv[1:]


def _again(argv: list[str], cwd: Path, limit_s: float = 300.0) -> subprocess.CompletedProcess:
    res = subprocess.run([*CLI, *argv], cwd=cwd, capture_output=True, text=True, timeout=limit_s)
    assert res.returncode == 0, res.stderr
    return res


def _interrupted(args, after_s, cwd, verb="continue with"):
    res, stop_s = _interrupt(args, after_s, cwd)
    assert res.returncode == 130, (res.returncode, res.stderr)
    assert stop_s < 10.0, stop_s  # "a second or two" on an idle machine; the shared test machine is loaded
    return _the_line(res, verb)


SWEEP = """name: many
strategies:
  none: [strategy.name=none]
  lambda_s-av: [strategy.name=thesis, strategy.thesis.switching=s, strategy.thesis.sign=av]
experiments:
  step: {}
  weight:
    variants:
      initial_sign:
        same: [scenario.force_sign_relative_to_motor2=same]
        opposite: [scenario.force_sign_relative_to_motor2=opposite]
repetitions: 100
"""  # 600 runs: about 12 s on two idle cores, so the signal lands in the middle


def test_sweep_stops_keeps_what_finished_and_resumes(tmp_path):
    file, out = tmp_path / "many.yaml", tmp_path / "sweep"
    file.write_text(SWEEP)
    argv = _interrupted(["sweep", str(file), "--out", str(out), "--report", "--jobs", "2"], 5, ROOT)
    assert "--resume" in argv
    assert not (out / "report.md").exists()  # no report over a partial sweep
    res = _again(argv, ROOT)
    assert "already complete" in res.stderr and (out / "report.md").is_file()


def test_tune_stops_at_once_and_resumes_the_study(tmp_path):
    out = tmp_path / "tune"
    # 24 trials: with the faster sweep workers 12 finished before 7 s and the signal landed in the writing of
    # the outputs (best.yaml written, report.md not), not in the trials this test is about
    args = ["tune", "contact-keeping", "--trials", "24", "--members", "6", "--out", str(out), *TINY]
    argv = _interrupted(args, 7, ROOT)
    assert "--resume" in argv
    assert not (out / "report.md").exists() and not (out / "best.yaml").exists()
    _again(argv, ROOT)
    assert (out / "report.md").is_file() and (out / "best.yaml").is_file()
    assert "24 complete trials" in (out / "report.md").read_text()


def test_outlook_stops_keeps_its_runs_and_the_same_command_finishes(tmp_path):
    out = tmp_path / "outlook"
    # 7 structures x 32 members: about 25 s on two idle cores, so the signal at 5 s lands in the runs
    argv = _interrupted(["outlook", str(out), "--members", "32", "-j", "2"], 5, ROOT)
    assert "--resume" not in argv and argv[:2] == ["outlook", str(out)]  # it always resumes: the same command
    assert not (out / "outlook.md").exists()
    _again(argv, ROOT)
    assert (out / "outlook.md").is_file()


def test_tune_refuses_to_resume_with_other_members(tmp_path):
    import optuna

    out = tmp_path / "tune"
    out.mkdir()
    study = optuna.create_study(study_name="tune-contact-keeping", storage=f"sqlite:///{out / 'study.db'}",
                                directions=["minimize"] * 5)  # fmt: skip
    study.set_user_attr("members", 4)
    study.set_user_attr("seed", 0)
    res = subprocess.run([*CLI, "tune", "contact-keeping", "--members", "8", "--out", str(out), "--resume"],
                         cwd=ROOT, capture_output=True, text=True, timeout=60)  # fmt: skip
    assert res.returncode == 2, res.stderr
    assert res.stderr.count("\n") == 1 and "--members 4" in res.stderr, res.stderr


def test_calibrate_stops_without_a_traceback_and_resumes(tmp_path):
    out = tmp_path / "cal"
    # 24 trials: 8 finished before the signal at 6 s on a quiet machine (2026-12-22, about 0.7 s a trial)
    args = ["calibrate", "--out", str(out), "--trials", "24", "--members", "2", "--no-validate", "--no-constrain",
            "--identification-tries", "1"]  # fmt: skip
    argv = _interrupted(args, 6, ROOT)  # a trial takes 0.7-2 s: the signal lands among them
    assert "--resume" in argv
    assert not (out / "calibration.md").exists() and not (out / "thesis-calibrated.yaml").exists()
    res = _again(argv, ROOT)
    assert (out / "calibration.md").is_file()
    assert "calibrate: 24 trials" in res.stdout


def test_calibrate_refuses_to_resume_with_other_members(tmp_path):
    import optuna

    out = tmp_path / "cal"
    out.mkdir()
    study = optuna.create_study(study_name="calibrate", storage=f"sqlite:///{out / 'study.db'}", direction="maximize")
    study.set_user_attr("members", 2)
    res = subprocess.run([*CLI, "calibrate", "--members", "4", "--out", str(out), "--resume"],
                         cwd=ROOT, capture_output=True, text=True, timeout=60)  # fmt: skip
    assert res.returncode == 2, res.stderr
    assert res.stderr.count("\n") == 1 and "--members 2" in res.stderr, res.stderr


def test_sensitivity_writes_no_report_over_partial_runs_and_resumes(tmp_path):
    out = tmp_path / "sens"
    # n = 12 (660 runs): n = 4 (220 runs) took 9.3 s in all at a load of 1.6 (2026-12-22), too close to the signal
    argv = _interrupted(["sensitivity", "--n", "12", "--out", str(out)], 6, ROOT)
    assert "--resume" in argv
    assert not (out / "report.md").exists() and not (out / "indices.csv").exists()
    res = _again(argv, ROOT)
    assert (out / "report.md").is_file()
    assert "already complete" in res.stderr


def test_identify_all_stops_and_writes_nothing_half_done(tmp_path):
    out = tmp_path / "ident"
    argv = _interrupted(["identify", "all", "--out", str(out)], 4, ROOT, verb="start again with")
    assert not out.exists()  # identify writes its directory at once, at the end
    argv += ["--quick", "--no-figures"]
    res = subprocess.run([*CLI, *argv], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode in (0, 1), res.stderr  # 1: a calibration target of the quick experiments missed
    assert (out / "report.md").is_file()
    from dualmotor_cli.identify.pipeline import SIMULATED_STEPS

    # off a terminal the progress is one line per step, each step once and in order
    steps = [ln for ln in res.stderr.splitlines() if ln.startswith("[") and "/" in ln.split("]")[0]]
    assert steps == [f"[{i}/{len(SIMULATED_STEPS)}] {name}" for i, name in enumerate(SIMULATED_STEPS, 1)], res.stderr


@pytest.mark.parametrize(
    ("command", "verb"), [(["run", "step"], "start again with"), (["tune", "thesis"], "continue with")]
)
def test_a_ctrl_c_during_start_up_still_says_how_to_go_on(tmp_path, command, verb):
    # at 0.3 s the command is still importing: Typer alone would exit 130 without a word
    argv = _interrupted([*command, "--out", str(tmp_path / "out")], 0.3, ROOT, verb=verb)
    assert argv[: len(command)] == command and (("--resume" in argv) == (verb == "continue with"))
