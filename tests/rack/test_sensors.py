"""Sensors in their raw I/O types (rack/sensors.py, table 2.1): UDINT / DINT encoders, INT torques."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dualmotor_cli.constants import LIN_ENCODER_MM_PER_TICK, MOTOR_ENCODER_MM_PER_TICK
from dualmotor_cli.rack import RackParams, rack_numeric
from dualmotor_cli.rack.sensors import (
    drive_command_permille,
    int_permille,
    linear_encoder_ticks,
    motor_encoder_ticks,
    read_sensors,
    sensor_zero,
    udint_delta_ticks,
)
from dualmotor_cli.rack.state import RackObservation

S_LIN = LIN_ENCODER_MM_PER_TICK * 1e-3
S_MOT = MOTOR_ENCODER_MM_PER_TICK * 1e-3
U32 = 2**32


def test_linear_encoder_is_udint():
    assert linear_encoder_ticks(0.0, S_LIN) == 0
    assert linear_encoder_ticks(10.5 * S_LIN, S_LIN) == 10
    # behind the zero the UDINT wraps to the top of its range
    assert linear_encoder_ticks(-0.5 * S_LIN, S_LIN) == U32 - 1
    assert linear_encoder_ticks(-100.5 * S_LIN, S_LIN) == U32 - 101
    # and past 2^32 ticks (83.9 m) back to 0
    assert linear_encoder_ticks((U32 + 3.5) * S_LIN, S_LIN) == 3
    for x in (-1.0, -1e-3, 0.0, 0.7, 80.0):
        assert 0 <= linear_encoder_ticks(x, S_LIN) < U32


def test_udint_delta_across_wrap():
    assert udint_delta_ticks(3, U32 - 5) == 8
    assert udint_delta_ticks(U32 - 5, 3) == -8
    assert udint_delta_ticks(1000, 10) == 990
    assert udint_delta_ticks(0, 0) == 0
    assert udint_delta_ticks(2**31 - 1, 0) == 2**31 - 1
    assert udint_delta_ticks(2**31, 0) == -(2**31)


@settings(max_examples=200, deadline=None)
@given(x0=st.floats(-2.0, 2.0), dx_ticks=st.integers(-(10**8), 10**8))
def test_position_difference_survives_wrap(x0, dx_ticks):
    """The controller's p from UDINT readings equals the true displacement to one tick, wherever it starts."""
    t0 = linear_encoder_ticks(x0, S_LIN)
    x1 = x0 + dx_ticks * S_LIN
    d = udint_delta_ticks(linear_encoder_ticks(x1, S_LIN), t0)
    assert abs(d - dx_ticks) <= 1


def test_motor_encoder_is_dint():
    assert motor_encoder_ticks(0.0, S_MOT) == 0
    assert motor_encoder_ticks(-0.5 * S_MOT, S_MOT) == -1  # DINT is signed: no wrap at zero
    assert motor_encoder_ticks(5.5 * S_MOT, S_MOT) == 5
    top = 2**31 - 1
    assert motor_encoder_ticks((top + 0.5) * S_MOT, S_MOT) == top
    assert motor_encoder_ticks((top + 1.5) * S_MOT, S_MOT) == -(2**31)  # int32 overflow wraps
    assert motor_encoder_ticks((-(2**31) - 0.5) * S_MOT, S_MOT) == top


@pytest.mark.parametrize(
    "tau, expected",
    [(0.0, 0), (0.49, 0), (0.51, 1), (-0.49, 0), (-0.51, -1), (12.4, 12), (-12.6, -13), (999.6, 1000)],
)
def test_int_permille_rounds_to_nearest(tau, expected):
    assert int_permille(tau, 1000.0) == expected


@pytest.mark.parametrize("tau, limit, expected", [(1000.4, 1000.0, 1000), (1500.0, 1000.0, 1000),
                                                   (-5000.0, 1000.0, -1000), (40000.0, 32767.0, 32767),
                                                   (-40000.0, 32767.0, -32767), (700.0, 500.0, 500)])  # fmt: skip
def test_int_permille_saturates(tau, limit, expected):
    assert int_permille(tau, limit) == expected


@settings(max_examples=200, deadline=None)
@given(tau=st.floats(-1500.0, 1500.0))
def test_int_permille_is_an_integer_within_half(tau):
    t = int_permille(tau, 1000.0)
    assert t == int(t)
    assert abs(t) <= 1000
    if abs(tau) <= 999.5:
        assert abs(t - tau) <= 0.5


def test_quantisation_step_sizes():
    # one tick of the linear encoder is 1.953727e-5 mm, one of a motor encoder 3.131442945e-4 mm of rack travel
    for n in (1, 7, 123456):
        assert linear_encoder_ticks((n + 0.5) * S_LIN, S_LIN) - linear_encoder_ticks(0.5 * S_LIN, S_LIN) == n
        assert motor_encoder_ticks((n + 0.5) * S_MOT, S_MOT) - motor_encoder_ticks(0.5 * S_MOT, S_MOT) == n
    # a displacement below one tick is invisible, one tick is not
    x = 0.25 * S_LIN
    assert linear_encoder_ticks(x + 0.5 * S_LIN, S_LIN) == linear_encoder_ticks(x, S_LIN)
    assert linear_encoder_ticks(x + S_LIN, S_LIN) == linear_encoder_ticks(x, S_LIN) + 1
    assert S_MOT * 1e3 * 16384 == pytest.approx(5.1305, rel=1e-4)  # mm per motor revolution (section 2.2)


def _obs(x_c=0.0, x_1=0.0, x_2=0.0, tau_1=0.0, tau_2=0.0):
    return RackObservation(x_c, x_1, x_2, x_1 - x_c, x_2 - x_c, 0.0, 0.0, tau_1, tau_2, 0.0, 0.0)


@pytest.mark.parametrize("start_mm", [0.0, 123.456, -7.0, (U32 - 3) * LIN_ENCODER_MM_PER_TICK])
def test_readings_are_whole_ticks_relative_to_the_start(start_mm):
    """p and the motor positions in whole ticks from where they were at t = 0, wherever the rack starts on the
    rail (the last start is 3 ticks below the UDINT wrap, so a forward move wraps the linear encoder)."""
    rp = rack_numeric(RackParams(start_position_mm=start_mm))
    h1, h2 = rp.half_gap_1, rp.half_gap_2
    zero = sensor_zero(_obs(0.0, h1, h2), rp)
    for dx_m in (0.0, 3.3 * S_LIN, 1e-3, -0.25e-3, 0.2):
        r = read_sensors(_obs(dx_m, h1 + dx_m + 7.5 * S_MOT, h2 + dx_m), rp, zero)
        x0 = rp.start_m
        ticks = math.floor((x0 + dx_m) / S_LIN) - math.floor(x0 / S_LIN)
        assert r.p_mm == pytest.approx(ticks * LIN_ENCODER_MM_PER_TICK, rel=1e-12, abs=1e-15)
        assert abs(r.p_mm - dx_m * 1e3) < LIN_ENCODER_MM_PER_TICK
        m1 = math.floor((x0 + h1 + dx_m + 7.5 * S_MOT) / S_MOT) - math.floor((x0 + h1) / S_MOT)
        assert r.m1_mm == pytest.approx(m1 * MOTOR_ENCODER_MM_PER_TICK, rel=1e-12, abs=1e-15)
        # the encoder difference m1 - p sees the 7.5 ticks the motor leads by, to a tick of each encoder
        assert abs((r.m1_mm - r.p_mm) - 7.5 * MOTOR_ENCODER_MM_PER_TICK) <= MOTOR_ENCODER_MM_PER_TICK + 1e-12


def test_unquantised_readings_are_exact_and_torques_int_only_when_switched_on():
    rp = rack_numeric(RackParams(quantization_enabled=False, torque_quantization_enabled=False))
    zero = sensor_zero(_obs(0.0, 1e-4, -2e-5), rp)
    r = read_sensors(_obs(1.2345e-3, 1e-4 + 2e-6, -2e-5 - 1e-6, 12.6, -3.4), rp, zero)
    assert r.p_mm == 1.2345 and r.m1_mm == pytest.approx(2e-3, rel=1e-9) and r.m2_mm == pytest.approx(-1e-3, rel=1e-9)
    assert (r.tau1_meas_permille, r.tau2_meas_permille) == (12.6, -3.4)
    rq = rack_numeric(RackParams())
    assert read_sensors(_obs(tau_1=12.6, tau_2=-3.4), rq, sensor_zero(_obs(), rq))[3:] == (13.0, -3.0)


def test_drive_commands_are_int_and_saturated():
    rp = rack_numeric(RackParams(torque_limit_permille=800.0))
    assert [drive_command_permille(t, rp) for t in (12.4, -12.6, 900.0, -1e4)] == [12.0, -13.0, 800.0, -800.0]
    exact = rack_numeric(RackParams(torque_limit_permille=800.0, torque_quantization_enabled=False))
    assert [drive_command_permille(t, exact) for t in (12.4, 900.0, -1e4)] == [12.4, 800.0, -800.0]
