"""constants.py: the rack's fixed facts against the thesis's numbers (reference/thesis_values.yaml, section 2.2)."""

from __future__ import annotations

import math
from importlib import resources

import pytest
import yaml

from dualmotor_cli import constants as c
from dualmotor_cli.rack import RackParams


@pytest.fixture(scope="module")
def ref():
    text = resources.files("dualmotor_cli").joinpath("reference/thesis_values.yaml").read_text(encoding="utf-8")
    return yaml.safe_load(text)


def test_io_scales_are_the_thesis_table_2_1(ref):
    s = ref["system"]
    assert c.LIN_ENCODER_MM_PER_TICK == s["linear_encoder_mm_per_tick"]
    assert c.MOTOR_ENCODER_MM_PER_TICK == s["motor_encoder_mm_per_tick"]
    assert c.MOTOR_ENCODER_TICKS_PER_REV == s["motor_encoder_ticks_per_rev"]
    assert c.GEAR_RATIO == s["gear_ratio"]
    assert c.SAMPLE_TIME_S == s["sample_time_s"]
    assert c.TORQUE_LIMIT_PERMILLE == s["torque_limit_permille"]


def test_derived_lengths_are_the_thesis_figures():
    """5.1305 mm of rack per motor revolution, 0.81655 mm per radian, 102.61 mm per pinion turn (eq. 2.1)."""
    assert c.MM_PER_MOTOR_REV == pytest.approx(5.1305, abs=1e-4)  # 5.13056, printed truncated
    assert c.MM_PER_MOTOR_RAD == pytest.approx(0.81655, abs=5e-6)
    assert c.MM_PER_PINION_REV == pytest.approx(102.61, abs=5e-3)
    assert c.MM_PER_MOTOR_RAD * 2.0 * math.pi == pytest.approx(c.MM_PER_MOTOR_REV, rel=1e-15)


def test_one_permille_pushes_the_rack_with_0_388_n():
    """u_max = 316.92 mNm at the motor shaft over 0.81655 mm/rad (section 2.2)."""
    assert c.N_PER_PERMILLE == pytest.approx(0.388, abs=5e-4)
    assert c.N_PER_PERMILLE * c.MM_PER_MOTOR_RAD * 1e-3 * 1000.0 == pytest.approx(c.U_MAX_NM, rel=1e-14)


def test_b3_of_eq_4_12_is_the_default_racks_total_mass(ref):
    """b3 = 0.493 permille per mm/s^2 with both motors fed: M = 2 N_PER_PERMILLE b3 1000 = 383 kg (rack.yaml)."""
    b3 = ref["control"]["dynamic_model_b"][2]
    r = RackParams()
    total = r.cart_mass_kg + r.motor1_mass_kg + r.motor2_mass_kg
    assert total == pytest.approx(2.0 * c.N_PER_PERMILLE * b3 * 1000.0, rel=2e-3)


def test_backlash_angles_of_eq_2_1(ref):
    b = ref["backlash"]
    assert c.backlash_angle_deg(b["gap_motor1_um"]) == pytest.approx(b["angle_motor1_deg"], abs=5e-5)
    assert c.backlash_angle_deg(b["gap_motor2_um"]) == pytest.approx(b["angle_motor2_deg"], abs=5e-5)
