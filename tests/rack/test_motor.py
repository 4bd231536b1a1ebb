"""Drives (rack/motor.py): saturation, back-EMF torque-speed limit, first-order current loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dualmotor_cli.rack.motor import (
    available_torque_permille,
    current_loop_coefficients,
    current_loop_step_permille,
)

LIM = 1000.0
VNL = 0.33


@pytest.mark.parametrize("cmd, expected", [(1500.0, 1000.0), (-2500.0, -1000.0), (999.0, 999.0), (-3.0, -3.0)])
def test_saturation(cmd, expected):
    assert available_torque_permille(cmd, 0.0, LIM, VNL, 1.0) == expected
    assert available_torque_permille(cmd, 0.2, LIM, VNL, 0.0) == expected  # limit off: speed does not matter


@pytest.mark.parametrize("frac", [0.0, 0.1, 0.5, 0.9, 1.0, 1.3])
def test_driving_torque_falls_linearly_to_zero_at_no_load_speed(frac):
    v = frac * VNL
    avail = LIM * max(1.0 - frac, 0.0)
    assert available_torque_permille(1000.0, v, LIM, VNL, 1.0) == pytest.approx(avail, abs=1e-9)
    assert available_torque_permille(-1000.0, -v, LIM, VNL, 1.0) == pytest.approx(-avail, abs=1e-9)
    # a command below the available torque passes unchanged
    small = 0.5 * avail
    assert available_torque_permille(small, v, LIM, VNL, 1.0) == pytest.approx(small)


@pytest.mark.parametrize("v", [0.05, 0.3, 0.5])
def test_braking_torque_untouched(v):
    assert available_torque_permille(-1000.0, v, LIM, VNL, 1.0) == -1000.0
    assert available_torque_permille(800.0, -v, LIM, VNL, 1.0) == 800.0


def test_current_loop_step_response_exact():
    T = 0.3e-3
    dt = 1e-3 / 20
    alpha, avg = current_loop_coefficients(dt, T, True)
    assert alpha == pytest.approx(1.0 - math.exp(-dt / T), rel=1e-15)
    tau = 0.0
    for n in range(1, 101):
        tau = current_loop_step_permille(tau, 700.0, alpha)
        assert tau == pytest.approx(700.0 * (1.0 - math.exp(-n * dt / T)), rel=1e-12)
    # average over a substep of the exact exponential, target + (tau0 - target) avg
    tau0, target = 200.0, -400.0
    s = np.linspace(0.0, dt, 200001)
    exact = np.trapezoid(target + (tau0 - target) * np.exp(-s / T), s) / dt
    assert target + (tau0 - target) * avg == pytest.approx(exact, rel=1e-9)
    assert current_loop_coefficients(dt, T, False) == (1.0, 0.0)  # ideal loop: the command at once
    assert current_loop_step_permille(123.0, 456.0, 1.0) == 456.0
