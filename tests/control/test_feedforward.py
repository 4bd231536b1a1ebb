"""Torque feed-forward (control/feedforward.py): friction model eqs. 4.6-4.9, dynamic model eq. 4.10."""

from __future__ import annotations

import pytest

from dualmotor_cli.control import ControllerParams, controller_numeric
from dualmotor_cli.control.feedforward import friction_magnitude_permille, sign_fric_s, sign_fric_v, tau_dyn_permille

CN = controller_numeric(ControllerParams(feedforward="thesis"))  # eq. 4.7 as printed


@pytest.mark.parametrize("v", [0.0, 1.0, 4.0, 4.64])
def test_friction_magnitude_polynomial_1(v):
    assert friction_magnitude_permille(v, CN) == pytest.approx(-3.40 * v + 65.1, rel=1e-14)


@pytest.mark.parametrize("v", [4.65, 10.0, 100.0, 200.0])
def test_friction_magnitude_polynomial_2(v):
    assert friction_magnitude_permille(v, CN) == pytest.approx(-0.000233 * v * v + 0.345 * v + 47.7, rel=1e-14)


def test_friction_magnitude_switches_near_the_intersection():
    """Eq. 4.7 switches where the polynomials meet: no jump larger than the printed digits explain."""
    below = friction_magnitude_permille(4.65 - 1e-9, CN)
    at = friction_magnitude_permille(4.65, CN)
    assert abs(at - below) < 0.02
    assert friction_magnitude_permille(0.0, CN) == pytest.approx(65.1)


def test_sign_fric_v_holds_inside_delta():
    d = 0.5
    assert sign_fric_v(1.0, 0.0, d) == 1.0
    assert sign_fric_v(-1.0, 1.0, d) == -1.0
    # inside ±δ_v the previous sign is held (initially 0)
    assert sign_fric_v(0.2, 0.0, d) == 0.0
    assert sign_fric_v(0.0, 1.0, d) == 1.0
    assert sign_fric_v(-0.5, 1.0, d) == 1.0
    assert sign_fric_v(0.5, -1.0, d) == -1.0
    # a trajectory: accelerating forward, stopping, going back, stopping
    seq = [0.0, 2.0, 5.0, 0.0, 0.0, -3.0, 0.0]
    s = 0.0
    out = []
    for v in seq:
        s = sign_fric_v(v, s, d)
        out.append(s)
    assert out == [0.0, 1.0, 1.0, 1.0, 1.0, -1.0, -1.0]


@pytest.mark.parametrize(
    "e, expected",
    [(0.0, 0.0), (0.005, 0.0), (-0.0099, 0.0), (0.01, 0.0), (0.055, 0.5), (0.1, 1.0), (0.5, 1.0),
     (-0.01, 0.0), (-0.055, -0.5), (-0.1, -1.0), (-3.0, -1.0), (0.0775, 0.75)],
)  # fmt: skip
def test_sign_fric_s_ramp(e, expected):
    assert sign_fric_s(e, 0.01, 0.1) == pytest.approx(expected, abs=1e-12)


def test_sign_fric_s_is_continuous_and_monotone():
    import numpy as np

    es = np.linspace(-0.2, 0.2, 40001)
    s = np.array([sign_fric_s(e, 0.01, 0.1) for e in es])
    assert np.all(np.diff(s) >= 0.0)
    assert np.max(np.abs(np.diff(s))) < 1e-3
    assert np.allclose(s, -s[::-1])  # odd


def test_tau_dyn():
    b1, b2, b3 = -0.00244, -0.0120, 0.493
    assert tau_dyn_permille(100.0, 50.0, 1000.0, b1, b2, b3) == pytest.approx(b1 * 100 + b2 * 50 + b3 * 1000)
    assert tau_dyn_permille(0.0, 0.0, 0.0, b1, b2, b3) == 0.0
    assert (CN.b1, CN.b2, CN.b3) == (b1, b2, b3)  # eq. 4.12
