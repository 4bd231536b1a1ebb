"""strategies/_common.py: the numba helpers shared by the strategies."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dualmotor_cli.strategies._common import (
    apply_initial_sign,
    bias_within_limit,
    opposing_sign,
    or_default,
    ramp01,
)
from dualmotor_cli.strategies.base import MEM_SIGN, N_MEM, N_SIG, SIG_F_SIGN, SIG_K


@pytest.mark.parametrize(
    ("x", "expected"),
    [(-1.0, 0.0), (0.19, 0.0), (0.2, 0.0), (0.3, 0.25), (0.5, 0.75), (0.6, 1.0), (7.0, 1.0)],
)
def test_ramp01_is_the_shape_of_eqs_5_3_and_5_4(x, expected):
    # eq. 5.3 with δ_min = 0.2, δ_max = 0.6: 0 below δ_min, (x - δ_min)/(δ_max - δ_min) on [δ_min, δ_max), 1 after
    assert ramp01(x, 0.2, 0.6) == pytest.approx(expected)


def test_ramp01_degenerate_band_is_a_switch():
    assert ramp01(0.49, 0.5, 0.5) == 0.0
    assert ramp01(0.5, 0.5, 0.5) == 1.0
    assert ramp01(0.5, 0.5, 0.1) == 1.0


def test_or_default_replaces_only_nan():
    assert or_default(math.nan, 0.1) == 0.1
    assert or_default(0.0, 0.1) == 0.0
    assert or_default(0.3, 0.1) == 0.3


@pytest.mark.parametrize(
    ("mode", "f_sign", "expected"),
    [(0.0, 1.0, 0.0), (1.0, 1.0, 1.0), (1.0, -1.0, -1.0), (2.0, 1.0, -1.0), (2.0, -1.0, 1.0), (1.0, 0.0, 0.0)],
)
def test_apply_initial_sign_at_the_first_sample(mode, f_sign, expected):
    sig = np.zeros(N_SIG)
    sig[SIG_F_SIGN] = f_sign
    mem = np.zeros(N_MEM)
    apply_initial_sign(sig, mem, mode)
    assert mem[MEM_SIGN] == expected


def test_apply_initial_sign_leaves_later_samples_alone():
    sig = np.zeros(N_SIG)
    sig[SIG_F_SIGN] = 1.0
    sig[SIG_K] = 1.0
    mem = np.zeros(N_MEM)
    mem[MEM_SIGN] = -1.0
    apply_initial_sign(sig, mem, 1.0)
    assert mem[MEM_SIGN] == -1.0


@pytest.mark.parametrize(
    ("t1", "t2", "expected"),
    [(100.0, -50.0, -1.0), (-100.0, 50.0, 1.0), (100.0, 50.0, 0.0), (-1.0, -2.0, 0.0), (0.0, -5.0, 0.0)],
)
def test_opposing_sign(t1, t2, expected):
    assert opposing_sign(t1, t2) == expected


@pytest.mark.parametrize(
    ("tau", "expected"), [(0.0, 143.0), (500.0, 143.0), (-900.0, 100.0), (990.0, 10.0), (1000.0, 0.0), (1200.0, 0.0)]
)
def test_bias_within_limit_leaves_room_for_the_loaded_motor(tau, expected):
    assert bias_within_limit(143.0, tau, 1000.0) == pytest.approx(expected)
