"""``plc push`` over loopback ADS against the twin as a virtual PLC: read back, refused, restored, timed out.

The read-back runs in the fast loop (about 0.3 s); the others need more round trips or a timeout.
"""

from __future__ import annotations

import time

import pytest

from dualmotor_cli.config import ConfigError
from dualmotor_cli.plc import load_map

pytest.importorskip("pyads")

from dualmotor_cli.plc.ads import PlcConnectionError, PlcRefusal, connect  # noqa: E402
from dualmotor_cli.plc.push import PushFailed, apply_push, check_against_plc, plan_push  # noqa: E402

BEST = """\
controller:
  k_p_per_s: 30
strategy:
  name: contact-keeping
  contact-keeping:
    preload_permille: 80
    observer_time_constant_ms: 40
    gap_motor1_um: 250.5
"""


def _values(link, plc_map):
    return {p.symbol: link.read(p.symbol, p.type) for p in plc_map.parameters}


@pytest.fixture
def best(tmp_path):
    p = tmp_path / "best.yaml"
    p.write_text(BEST)
    return p


def test_a_file_that_sets_an_inactive_strategys_key_is_planned_from_it(tmp_path):
    """The base strategy file gives each strategy a ``tunable:`` block of ranges: not a parameter to validate."""
    f = tmp_path / "thesis.yaml"
    f.write_text("strategy:\n  thesis:\n    tau_trqctrl_permille: 140\n")  # the active strategy stays none
    (item,) = plan_push(f, load_map("thesis-rack"))
    assert item.param.key == "strategy.thesis.tau_trqctrl_permille" and item.value == 140 and item.new == 140


def test_a_push_is_read_back_and_changes_the_twin(twin_server, best):
    m = load_map("thesis-rack")
    twin = twin_server(m)
    items = plan_push(best, m)
    with connect(twin.ams_net_id, twin.ip, timeout_s=2) as link:
        check_against_plc(link, items, m)
        # the twin's defaults, in the PLC's units
        assert [it.now for it in items] == pytest.approx([60.0, 73, 0.05, 0.2569])
        before = _values(link, m)
        res = apply_push(link, items)
        after = _values(link, m)
    assert res["verified"] == 4 and len(res["written"]) == 4
    assert after["MAIN.fbCtrl.fKp"] == 30.0 and after["MAIN.fbComp.nP0"] == 80
    assert after["MAIN.fbComp.fTobs"] == pytest.approx(0.04) and after["MAIN.fbComp.fGap1"] == pytest.approx(0.2505)
    untouched = set(before) - {it.param.symbol for it in items}
    assert {s: after[s] for s in untouched} == {s: before[s] for s in untouched}
    # the twin's configuration now has the pushed values, in our units
    assert twin.pushed["strategy.contact-keeping.gap_motor1_um"] == pytest.approx(250.5)
    assert twin.pushed["controller.k_p_per_s"] == 30.0


@pytest.mark.slow
def test_a_refused_push_changes_nothing(twin_server, best, tmp_path):
    m = load_map("thesis-rack")
    twin = twin_server(m)
    typo = tmp_path / "typo.yaml"  # the map names a symbol the PLC does not have
    typo.write_text(m.path.read_text().replace("MAIN.fbComp.nP0", "MAIN.fbComp.nPO"))
    wrong_type = tmp_path / "type.yaml"  # the map says INT where the PLC has REAL
    wrong_type.write_text(
        m.path.read_text().replace("{symbol: MAIN.fbCtrl.fKp, type: LREAL", "{symbol: MAIN.fbCtrl.fKp, type: REAL")
    )
    with connect(twin.ams_net_id, twin.ip, timeout_s=2) as link:
        before = _values(link, m)
        with pytest.raises(PlcRefusal, match=r"no symbol MAIN.fbComp.nPO \(did you mean MAIN.fbComp.nP0"):
            check_against_plc(link, plan_push(best, load_map(typo)), load_map(typo))
        with pytest.raises(PlcRefusal, match="MAIN.fbCtrl.fKp is LREAL on the PLC, REAL on the map"):
            check_against_plc(link, plan_push(best, load_map(wrong_type)), load_map(wrong_type))
        out_of_range = tmp_path / "range.yaml"
        out_of_range.write_text(BEST.replace("preload_permille: 80", "preload_permille: 1200"))
        with pytest.raises(ConfigError, match="beyond the drives' ±1000"):
            plan_push(out_of_range, m)
        assert _values(link, m) == before
    assert twin.pushed == {}


@pytest.mark.slow
def test_a_write_failing_halfway_is_restored(twin_server, best):
    m = load_map("thesis-rack")
    twin = twin_server(m)
    twin.handler.write_protected.add("MAIN.fbComp.fTobs")  # the third of four writes is refused by the PLC
    items = plan_push(best, m)
    with connect(twin.ams_net_id, twin.ip, timeout_s=2) as link:
        before = _values(link, m)
        check_against_plc(link, items, m)
        with pytest.raises(PushFailed) as err:
            apply_push(link, items)
        assert _values(link, m) == before
    msg = str(err.value)
    assert "writing MAIN.fbComp.fTobs" in msg and "1796" in msg
    assert "restored the 2 values already written (MAIN.fbCtrl.fKp, MAIN.fbComp.nP0)" in msg


@pytest.mark.slow
def test_a_wrong_ams_net_id_times_out_within_5_s_naming_the_address(twin_server):
    twin = twin_server()
    wrong = twin.ip + ".1.2"
    t0 = time.monotonic()
    with pytest.raises(PlcConnectionError) as err:
        with connect(wrong, twin.ip, timeout_s=1):
            pass
    assert time.monotonic() - t0 < 5
    assert f"AMS net ID {wrong}" in str(err.value) and twin.ip in str(err.value) and "\n" not in str(err.value)


@pytest.mark.slow
def test_the_command_shows_the_table_and_its_refusals_are_one_line_with_their_exit_codes(twin_server, best, tmp_path):
    from typer.testing import CliRunner

    from dualmotor_cli.cli import app

    m = load_map("thesis-rack")
    twin = twin_server(m)
    cli = CliRunner()
    base = ["plc", "push", str(best), "--map", "thesis-rack", "--ams-net-id", twin.ams_net_id, "--ip", twin.ip]
    res = cli.invoke(app, [*base, "--dry-run"])
    assert res.exit_code == 0, res.output
    assert "MAIN.fbComp.fTobs" in res.output and "nothing was written" in res.output and twin.pushed == {}
    # not a terminal (a log): whole keys and symbols, not cut at 80 columns
    assert "strategy.contact-keeping.observer_time_constant_ms" in res.output, res.output
    res = cli.invoke(app, base, input="n\n")  # not confirmed: nothing written
    assert res.exit_code == 1 and twin.pushed == {}
    bad = tmp_path / "bad.yaml"
    bad.write_text(BEST.replace("preload_permille: 80", "preload_permille: 73.4"))
    res = cli.invoke(app, ["plc", "push", str(bad), *base[3:], "--yes"])
    errors = [ln for ln in res.output.splitlines() if ln.startswith("error:")]
    assert res.exit_code == 2 and len(errors) == 1 and "stored as 73" in errors[0] and twin.pushed == {}
    twin.handler.write_protected.add("MAIN.fbComp.fGap1")
    res = cli.invoke(app, [*base, "--yes"])
    assert res.exit_code == 3 and "restored the 3 values already written" in res.output, res.output
    res = cli.invoke(app, [*base[:-4], "--ams-net-id", twin.ip + ".9.9", "--ip", twin.ip, "--timeout", "0.5"])
    assert res.exit_code == 3 and "no answer within 0.5 s" in res.output, res.output
