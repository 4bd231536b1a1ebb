"""Velocity PI (control/pi.py, eqs. 4.3-4.4, table 4.2) and the velocity estimate (eqs. 4.1-4.2)."""

from __future__ import annotations

import math
from importlib import resources

import pytest
import yaml

from dualmotor_cli.control import PRESETS, ControllerParams, controller_numeric
from dualmotor_cli.control.pi import integral_gain_permille_per_mm, integral_update_permille, proportional_part_permille
from dualmotor_cli.control.velocity import velocity_lowpass_mm_s, velocity_unfiltered_mm_s


def test_integral_gain_constant_and_scheduled():
    plain = controller_numeric(ControllerParams(pi_variant="plain", k_iv_permille_per_mm=275.0))
    for v in (-300.0, 0.0, 17.0):
        assert integral_gain_permille_per_mm(v, plain) == 275.0
    sched = controller_numeric(ControllerParams(**PRESETS["table_4_2"]))
    for v in (-300.0, -10.0, 0.0, 10.0, 200.0):
        assert integral_gain_permille_per_mm(v, sched) == pytest.approx(0.575 * abs(v) + 38.5, rel=1e-15)
    # the schedule belongs to table 4.2: without one the scheduled variant is refused, not silently made up
    with pytest.raises(ValueError, match="table_4_2"):
        ControllerParams(pi_variant="gain_scheduled")


def test_proportional_part_with_reference_weight():
    plain = controller_numeric(ControllerParams(pi_variant="plain", beta_v=0.65))
    assert plain.beta_v == 1.0  # the weight belongs to the reference-weight variant only
    assert proportional_part_permille(10.0, 4.0, plain) == pytest.approx(37.5 * 6.0)
    rw = controller_numeric(ControllerParams(pi_variant="reference_weight", beta_v=0.65))
    assert proportional_part_permille(10.0, 4.0, rw) == pytest.approx(37.5 * (0.65 * 10.0 - 4.0))


def test_integral_forward_euler_and_anti_windup():
    cn = controller_numeric(ControllerParams(k_iv_permille_per_mm=275.0))
    h = cn.h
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


def _thesis_control():
    text = resources.files("dualmotor_cli").joinpath("reference/thesis_values.yaml").read_text(encoding="utf-8")
    return yaml.safe_load(text)["control"]


@pytest.mark.parametrize(
    ("preset", "table"),
    [
        ("table_4_1", "pi_plain"),
        ("table_4_2", "pi_gain_scheduled"),
        ("table_4_3", "pi_reference_weight"),
        ("table_4_4", "cascade_no_friction_ff"),
        ("table_4_5", "cascade_with_friction_ff"),
    ],
)
def test_presets_are_the_thesis_tables(preset, table):
    """Each preset's gains against the thesis's tables as transcribed in reference/thesis_values.yaml."""
    c = ControllerParams(**PRESETS[preset])
    ref = _thesis_control()[table]
    assert c.k_v_permille_per_mm_s == ref["K_v"]
    if c.pi_variant == "gain_scheduled":
        # the reference writes the schedule as text: "0.575*|v_totref| + 38.5"
        slope, offset = (float(x.split("*")[0]) for x in ref["K_iv"].split("+"))
        assert (c.k_iv_slope_permille_s_per_mm2, c.k_iv_offset_permille_per_mm) == (slope, offset)
    else:
        assert c.k_iv_permille_per_mm == ref["K_iv"]
    assert (c.pi_variant == "reference_weight") == ("beta_v" in ref)
    if "beta_v" in ref:
        assert c.beta_v == ref["beta_v"]
    assert c.position_loop_enabled == ("K_p" in ref)
    if "K_p" in ref:
        assert c.k_p_per_s == ref["K_p"]
    assert c.friction_ff_enabled == (preset == "table_4_5")  # table 4.5 is the cascade with friction feed-forward


def test_default_controller_is_table_4_5_with_the_thesis_filter():
    """The composed default (experiments/controller.yaml) is the tuning the thesis used in chapters 5-6."""
    d, ref = controller_numeric(ControllerParams()), _thesis_control()
    t45 = ref["cascade_with_friction_ff"]
    assert (d.k_v, d.k_iv, d.k_p) == (t45["K_v"], t45["K_iv"], t45["K_p"])
    assert d.alpha_v == pytest.approx(math.exp(-ref["velocity_filter_omega_rad_s"] * 1e-3), rel=1e-15)
    assert d.fric_sign_s == 0.0  # sign_fric/v, eq. 4.9, the thesis's final choice
