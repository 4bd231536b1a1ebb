"""Velocity PI (control/pi.py, eqs. 4.3-4.4, table 4.2) and the velocity estimate (eqs. 4.1-4.2)."""

from __future__ import annotations

import math

import pytest

from dualmotor_cli.control import PRESETS, ControllerParams, controller_numeric
from dualmotor_cli.control.pi import integral_gain_permille_per_mm, integral_update_permille, proportional_part_permille
from dualmotor_cli.control.velocity import velocity_lowpass_mm_s, velocity_unfiltered_mm_s


def test_integral_gain_constant_and_scheduled():
    plain = controller_numeric(ControllerParams(pi_variant="plain", k_iv_permille_per_mm=275.0))
    for v in (-300.0, 0.0, 17.0):
        assert integral_gain_permille_per_mm(v, plain) == 275.0
    sched = controller_numeric(ControllerParams(pi_variant="gain_scheduled"))
    for v in (-300.0, -10.0, 0.0, 10.0, 200.0):
        assert integral_gain_permille_per_mm(v, sched) == pytest.approx(0.575 * abs(v) + 38.5, rel=1e-15)


def test_proportional_part_with_reference_weight():
    plain = controller_numeric(ControllerParams(pi_variant="plain", beta_v=0.65))
    assert plain.beta_v == 1.0  # the weight belongs to the reference-weight variant only
    assert proportional_part_permille(10.0, 4.0, plain) == pytest.approx(37.5 * 6.0)
    rw = controller_numeric(ControllerParams(pi_variant="reference_weight", beta_v=0.65))
    assert proportional_part_permille(10.0, 4.0, rw) == pytest.approx(37.5 * (0.65 * 10.0 - 4.0))


def test_integral_forward_euler_and_anti_windup():
    cn = controller_numeric(ControllerParams(k_iv_permille_per_mm=275.0))
    h = cn.h
    assert h == 1e-3
    assert integral_update_permille(10.0, 2.0, 275.0, 500.0, cn) == pytest.approx(10.0 + 275.0 * h * 2.0)
    # held while |τ_totref| is saturated, in both directions
    assert integral_update_permille(10.0, 2.0, 275.0, 1000.0, cn) == 10.0
    assert integral_update_permille(10.0, -2.0, 275.0, -1200.0, cn) == 10.0
    assert integral_update_permille(10.0, 2.0, 275.0, 999.9, cn) == pytest.approx(10.55)
    off = controller_numeric(ControllerParams(anti_windup_enabled=False))
    assert integral_update_permille(10.0, 2.0, 275.0, 5000.0, off) == pytest.approx(10.55)
    # a constant error integrates linearly: I(n) = n K h e
    i = 0.0
    for _ in range(1000):
        i = integral_update_permille(i, 0.4, 275.0, 0.0, cn)
    assert i == pytest.approx(1000 * 275.0 * h * 0.4, rel=1e-12)


def test_velocity_estimate():
    cn = controller_numeric(ControllerParams(velocity_filter_omega_rad_s=2000.0))
    assert cn.alpha_v == pytest.approx(math.exp(-2.0), rel=1e-15)
    assert velocity_unfiltered_mm_s(1.5, 1.0, 1e-3) == pytest.approx(500.0)
    # step response of eq. 4.2: 1 - alpha^n
    v = 0.0
    for n in range(1, 20):
        v = velocity_lowpass_mm_s(v, 100.0, cn.alpha_v)
        assert v == pytest.approx(100.0 * (1.0 - math.exp(-2.0 * n)), rel=1e-12)


def test_presets_match_thesis_tables():
    assert PRESETS["table_4_1"]["k_iv_permille_per_mm"] == 350.0
    assert PRESETS["table_4_2"]["k_iv_slope_permille_s_per_mm2"] == 0.575
    assert PRESETS["table_4_2"]["k_iv_offset_permille_per_mm"] == 38.5
    assert PRESETS["table_4_3"]["beta_v"] == 0.65
    assert PRESETS["table_4_4"]["k_p_per_s"] == 60.0
    t45 = PRESETS["table_4_5"]
    assert (t45["k_v_permille_per_mm_s"], t45["k_iv_permille_per_mm"], t45["k_p_per_s"]) == (37.5, 275.0, 60.0)
    d = ControllerParams()  # defaults are the table 4.5 tuning the thesis used in chapters 5-6
    assert (d.k_v_permille_per_mm_s, d.k_iv_permille_per_mm, d.k_p_per_s) == (37.5, 275.0, 60.0)
