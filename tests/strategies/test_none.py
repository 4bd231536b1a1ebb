"""strategies/none.py and single_motor.py: the reference cases of chapters 4 and 6."""

from __future__ import annotations

import pytest

from dualmotor_cli.strategies import get_strategy


def test_none_feeds_both_motors_tau_totref(stepper):
    assert stepper(get_strategy("none"))(tau_totref=-42.0) == (-42.0, -42.0, 0.0, 0.0)


def test_single_motor_leaves_motor2_at_zero(stepper):
    assert stepper(get_strategy("single-motor"))(tau_totref=42.0) == (42.0, 0.0, 0.0, 0.0)


@pytest.mark.slow
def test_none_is_the_default_and_equals_thesis_without_switching(run):
    ts_none, _ = run("step")
    ts_th, _ = run("step", "strategy.name=thesis", "strategy.thesis.switching=none")
    for col in ("tau_m1_cmd_permille", "tau_m2_cmd_permille", "p_mm"):
        assert (ts_none[col] == ts_th[col]).all()
