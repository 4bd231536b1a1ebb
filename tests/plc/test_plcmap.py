"""PLC maps and the offline half of a push: validated on load, values that do not fit the PLC refused (no ADS)."""

from __future__ import annotations

import pytest

from dualmotor_cli.config import ConfigError
from dualmotor_cli.plc import load_map, map_names
from dualmotor_cli.plc.plcmap import IEC_TYPES
from dualmotor_cli.plc.push import check_fit, plan_push, stored_value

MAP = "thesis-rack"


def test_the_packaged_map_loads_and_its_ring_entry_is_packed():
    m = load_map(MAP)
    assert MAP in map_names()
    # pack_mode 1: the cycle count (UDINT) and the channels back to back, no padding
    assert m.sample_size() == 4 + sum(c.type.size for c in m.channels)
    assert {"cart_ticks", "motor1_ticks", "tau_m2_ref"} <= set(m.channel_map())
    p = m.parameter("strategy.contact-keeping.observer_time_constant_ms")
    assert p.to_plc(50.0) == pytest.approx(0.05) and p.from_plc(0.05) == pytest.approx(50.0)


def test_iec_types_have_their_iec_ranges():
    assert (IEC_TYPES["INT"].lo, IEC_TYPES["INT"].hi, IEC_TYPES["INT"].size) == (-32768, 32767, 2)
    assert (IEC_TYPES["UDINT"].lo, IEC_TYPES["UDINT"].hi) == (0, 2**32 - 1)
    assert IEC_TYPES["LREAL"].size == 8 and IEC_TYPES["REAL"].size == 4


@pytest.mark.parametrize(
    ("extra", "key", "says"),
    [
        ("  controller.k_q_per_s: {symbol: MAIN.x, type: LREAL}\n", "controller.k_q_per_s", "not a configuration key"),
        ("  controller.beta_v: {symbol: MAIN.x, type: LONGREAL}\n", "controller.beta_v.type", "unknown IEC type"),
        ("  rack.gap_motor1_um: {symbol: MAIN.fbCtrl.fKp, type: LREAL}\n", "rack.gap_motor1_um", "already used"),
        ("  rack.gap_motor1_um: {symbol: MAIN.g, type: LREAL, scale: 0}\n", "scale", "must be > 0"),
    ],
)
def test_a_bad_map_is_one_line_naming_the_key_and_the_file(tmp_path, extra, key, says):
    text = load_map(MAP).path.read_text().replace("parameters:\n", "parameters:\n" + extra, 1)
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_map(p)
    msg = str(err.value)
    assert "\n" not in msg and str(p) in msg and key in msg and says in msg, msg


def test_a_map_without_a_required_channel_is_refused(tmp_path):
    text = load_map(MAP).path.read_text().replace("  tau_m2_ref: {symbol: MAIN.nTauM2Ref, type: INT}\n", "")
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match="missing channel tau_m2_ref"):
        load_map(p)


def test_values_that_do_not_fit_the_plc_type_are_refused():
    m = load_map(MAP)
    p0 = m.parameter("strategy.contact-keeping.preload_permille")  # INT permille
    assert check_fit(p0, 80.0, "f") == 80
    with pytest.raises(ConfigError, match="beyond the drives' ±1000"):
        check_fit(p0, 1500.0, "f")
    with pytest.raises(ConfigError, match="stored as 73 .* change by 0.4"):
        check_fit(p0, 73.4, "f")
    kp = m.parameter("controller.k_p_per_s")  # LREAL: any float fits
    assert check_fit(kp, 61.23456789, "f") == 61.23456789
    w = m.parameter("strategy.contact-keeping.observer_weight")  # REAL keeps the nearest single
    assert stored_value(w, 0.8) != 0.8 and abs(stored_value(w, 0.8) - 0.8) < 1e-7
    with pytest.raises(ConfigError, match="not a BOOL"):
        check_fit(m.parameter("controller.anti_windup_enabled"), 1.0, "f")


def test_plan_push_takes_only_the_keys_the_file_sets_and_uses_the_one_validator(tmp_path):
    m = load_map(MAP)
    good = tmp_path / "best.yaml"
    good.write_text("strategy:\n  name: contact-keeping\n  contact-keeping:\n    preload_permille: 80\n"
                    "    observer_time_constant_ms: 40\n")  # fmt: skip
    items = plan_push(good, m)
    assert [(it.param.symbol, it.new) for it in items] == [("MAIN.fbComp.nP0", 80), ("MAIN.fbComp.fTobs", 0.04)]
    bad = tmp_path / "bad.yaml"
    bad.write_text("strategy:\n  name: contact-keeping\n  contact-keeping:\n    preload_permille: -5\n")
    with pytest.raises(ConfigError) as err:  # the validator's range (min 0), one line naming key and file
        plan_push(bad, m)
    assert "strategy.contact-keeping.preload_permille" in str(err.value) and str(bad) in str(err.value)
    none = tmp_path / "none.yaml"
    none.write_text("simulation:\n  duration_s: 3\n")
    with pytest.raises(ConfigError, match="sets none of the keys"):
        plan_push(none, m)


def test_a_map_limit_replaces_the_drives_1000_permille():
    m = load_map(MAP)
    h = m.parameter("strategy.contact-keeping.hysteresis_permille")  # on the total demand of both motors
    assert h.limit == 2000 and check_fit(h, 1500.0, "f") == 1500
    with pytest.raises(ConfigError, match="beyond the ±2000 the PLC takes"):
        check_fit(h, 2500.0, "f")
