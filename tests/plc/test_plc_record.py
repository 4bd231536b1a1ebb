"""``plc record`` over loopback ADS from the twin as a virtual PLC: a backlash run recorded block by block
identifies the twin's gaps; lost cycles repaired or refused as ``--repair`` does; a server that stops mid-record
leaves a cut log (exit 3); Ctrl-C keeps what was read (exit 130)."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest

from dualmotor_cli.plc import load_map

pytest.importorskip("pyads")

from dualmotor_cli.plc.ads import connect  # noqa: E402
from dualmotor_cli.plc.record import meta_path, record, write_recording  # noqa: E402

pytestmark = pytest.mark.slow

CLI = [sys.executable, "-m", "dualmotor_cli.cli"]
LOST = (3000, 3001, 6500)  # cycles the twin's PLC task "overran": never written to the ring


def test_a_recorded_run_identifies_the_twins_gaps_within_the_identification_tolerance(twin_server, tmp_path):
    from dualmotor_cli.identify.backlash import identify_backlash
    from dualmotor_cli.identify.targets import calibration_targets
    from dualmotor_cli.logs import read_log

    m = load_map("thesis-rack")
    twin = twin_server(m, speed=20, quick=True, drop_cycles=LOST)
    with connect(twin.ams_net_id, twin.ip, timeout_s=2) as link:
        rec = record(link, m, 8.0, experiment="backlash")
    assert rec.status == "complete" and twin.last_run["experiment"] == "backlash"
    assert len(rec.rows) == 8000 - len(LOST) and rec.overrun_entries == 0
    # without --repair the lost cycles are refused as any log's are, and the log is kept as recorded
    refused = write_recording(rec, m, tmp_path / "asis.csv", repair=False, meta={})
    assert refused["lost_cycles"] == 3 and "--repair" in refused["refused"]
    info = write_recording(rec, m, tmp_path / "backlash.csv", repair=True, meta={})
    assert info["refused"] is None and len(info["repairs"]) == 2 and info["samples"] == 8000
    assert json.loads(meta_path(tmp_path / "backlash.csv").read_text())["status"] == "complete"
    frame, _ = read_log(tmp_path / "backlash.csv")  # what every --from-log reads
    got = identify_backlash(frame).values
    target = calibration_targets()["backlash_gap_um"]
    for motor in ("motor1", "motor2"):
        dev_pct = 100 * abs(got[f"gap_{motor}_um"] / target[motor] - 1)
        assert dev_pct <= target["tolerance_pct"], (motor, got)
    # the log holds what the twin's raw log holds, sample for sample where nothing was lost
    raw = twin.last_run["raw"]
    keep = ~frame["t_ms"].isin(LOST).to_numpy()
    for col in ("cart_ticks", "motor1_ticks", "tau_m1_ref"):
        assert (frame[col].to_numpy()[keep] == raw[col].to_numpy()[: len(frame)][keep]).all(), col


def _recording(twin, out, *extra, after_s=None, stop_twin_at=None, limit_s=120):
    """``dualmotor plc record`` in a subprocess against ``twin``: SIGINT after ``after_s`` (timeout, the
    foreground of its own process group), or the twin stopped once ``stop_twin_at`` samples were written."""
    args = [*CLI, "plc", "record", "--map", "thesis-rack", "--ams-net-id", twin.ams_net_id, "--ip", twin.ip,
            "--duration", "8", "--experiment", "backlash", "--out", str(out), "--timeout", "1", *extra]  # fmt: skip
    if after_s is not None:
        args = ["timeout", "--preserve-status", "-s", "INT", f"{after_s:g}", *args]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if stop_twin_at is not None:
        t0 = time.monotonic()
        while int.from_bytes(bytes(twin._counter.value), "little") < stop_twin_at:
            assert time.monotonic() - t0 < limit_s and proc.poll() is None, proc.communicate()
            time.sleep(0.05)
        twin.stop()
    out_text, err_text = proc.communicate(timeout=limit_s)
    return proc.returncode, out_text, err_text


def test_a_server_stopping_mid_record_leaves_a_cut_log_and_exit_3(twin_server, tmp_path):
    twin = twin_server(speed=2, quick=True)
    twin.simulate("backlash")  # simulated before: the recording starts at once
    code, _, err = _recording(twin, tmp_path / "cut.csv", stop_twin_at=1500)
    assert code == 3, err
    line = [ln for ln in err.splitlines() if ln.startswith("error:")]
    assert len(line) == 1 and "marked as cut" in line[0] and twin.ip in line[0], err
    meta = json.loads(meta_path(tmp_path / "cut.csv").read_text())
    assert meta["status"] == "cut" and 1000 <= meta["samples"] < 8000
    from dualmotor_cli.logs import read_log

    frame, _ = read_log(tmp_path / "cut.csv")
    assert len(frame) == meta["samples"] and frame["t_ms"].iloc[0] == 0


def test_ctrl_c_keeps_what_was_recorded(twin_server, tmp_path):
    # a slow ring (8 s of samples take 80 s) and a late signal: under load the command may need seconds to start
    # (at 10 s, one run in four under a load of 2 had recorded nothing yet). timeout signals the command and then
    # its process group, and util.interrupt takes that burst as one Ctrl-C: before it, about one run in five to
    # eight ended "nothing was recorded"; since, none in 16 runs of this directory, several beside ensemble sweeps
    twin = twin_server(speed=0.1, quick=True)
    twin.simulate("backlash")
    out = tmp_path / "int.csv"
    code, _, err = _recording(twin, out, after_s=20)
    assert code == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    lines = [ln for ln in err.splitlines() if ln.startswith("interrupted")]
    assert len(lines) == 1 and "record again with: dualmotor plc record" in lines[0], err
    assert lines[0].endswith("--force"), err  # the kept partial log would refuse the same command
    assert "the log so far is kept" in lines[0], err
    meta = json.loads(meta_path(out).read_text())
    assert meta["status"] == "interrupted" and 0 < meta["samples"] < 8000


def test_a_step_recorded_from_the_twin_replays_on_the_twin_without_a_residual(twin_server, tmp_path):
    """The link loses nothing: the twin's step, through the ring, the block reads and the raw log, is what
    ``replay`` (the twin driven as the log's rack was) reproduces to the encoder tick and the permille."""
    from dualmotor_cli.identify.replay import replay
    from dualmotor_cli.logs import read_log
    from dualmotor_cli.run.config import resolve

    m = load_map("thesis-rack")
    twin = twin_server(m, speed=20)
    with connect(twin.ams_net_id, twin.ip, timeout_s=2) as link:
        rec = record(link, m, 3.0, experiment="step")
    assert rec.status == "complete" and len(rec.rows) == 3000
    write_recording(rec, m, tmp_path / "step.csv", repair=False, meta={})
    frame, _ = read_log(tmp_path / "step.csv")
    res = replay(frame, resolve("step"), source="plc")
    for signal in ("p_um", "enc_diff_m1_um", "tau_m1_ref", "tau_m2_meas"):
        assert res.residuals[signal]["max_abs"] == 0.0, (signal, res.residuals[signal])


@pytest.mark.parametrize("existing", ["log", "record"])
def test_an_existing_log_is_not_overwritten_without_force(tmp_path, existing):
    """A recording cannot be run again at will: an existing log (or its record) is refused before any connection,
    in one line with exit 2, and left as it was."""
    from typer.testing import CliRunner

    from dualmotor_cli.cli import app

    out = tmp_path / "backlash.csv"
    kept = out if existing == "log" else meta_path(out)
    kept.write_text("a recording\n")
    args = ["plc", "record", "--map", "thesis-rack", "--ams-net-id", "127.0.0.213.1.1", "--ip", "127.0.0.213",
            "--duration", "1", "--out", str(out), "--timeout", "0.2"]  # fmt: skip
    res = CliRunner().invoke(app, args)
    errors = [ln for ln in res.output.splitlines() if ln.startswith("error:")]
    assert res.exit_code == 2 and len(errors) == 1 and "--force overwrites it" in errors[0], res.output
    assert kept.read_text() == "a recording\n"
    res = CliRunner().invoke(app, [*args, "--force"])  # past the check: no PLC there, exit 3 naming the address
    assert res.exit_code == 3 and "AMS net ID 127.0.0.213.1.1" in res.output, res.output
