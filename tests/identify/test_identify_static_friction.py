"""Single-motor static friction (section 4.4) on the simulated rack."""

from __future__ import annotations

import numpy as np
import pytest

from dualmotor_cli.constants import N_PER_PERMILLE
from dualmotor_cli.identify import IdentificationError
from dualmotor_cli.identify.static_friction import identify_static_friction, simulate_static_friction_log


@pytest.mark.slow
def test_breakaway_with_motor2_dragged_is_the_whole_rack_breakaway(rack):
    res = identify_static_friction(simulate_static_friction_log(rack))
    v = res.values
    assert v["static_friction_repetitions"] == 5
    assert v["static_friction_motor2_dragged"] == [True] * 5
    expected = rack.friction_breakaway_n / N_PER_PERMILLE  # rail and both motors
    for each in v["static_friction_each_permille"]:
        # detected by displacement: the ramp moves on by ~1 permille while the cart gets going, and the soft
        # pre-sliding's creep (1.4 N/um on the default rack) can reach the threshold ~1 permille early
        assert expected - 2.0 <= each <= expected + 2.0
    assert v["static_friction_permille"] == pytest.approx(np.mean(v["static_friction_each_permille"]))


@pytest.mark.slow
def test_first_ramp_away_from_motor2_overcomes_the_rail_and_motor1_only(rack):
    res = identify_static_friction(simulate_static_friction_log(rack, drag_motor2=False, repetitions=2))
    tab = res.tables["breakaways"]
    assert list(tab["motor2_dragged"]) == [0.0, 1.0]  # motor 2 runs ahead when the cart coasts to rest
    share = rack.friction_rail_fraction + 0.5 * (1.0 - rack.friction_rail_fraction)
    expected = share * rack.friction_breakaway_n / N_PER_PERMILLE
    assert expected - 2.0 <= tab["tau_m1_permille"].iloc[0] <= expected + 2.0  # as above


def test_ramps_below_breakaway_or_no_ramp_are_errors(rack):
    with pytest.raises(IdentificationError, match="never moved"):
        identify_static_friction(simulate_static_friction_log(rack, repetitions=1, cap_permille=100.0))
    from dualmotor_cli.identify.top_speed import simulate_top_speed_log

    with pytest.raises(IdentificationError, match="no torque ramp"):
        identify_static_friction(simulate_top_speed_log(rack))
