"""strategies/full_preload.py: each motor drives one direction only; no gap is ever crossed."""

from __future__ import annotations

import numpy as np
import pytest

from dualmotor_cli.strategies import full_preload, get_strategy
from dualmotor_cli.strategies.base import param_index

S = get_strategy("full-preload")


def test_parameter_positions_match_the_step_function():
    assert param_index(S.params_cls) == {
        "preload_permille": full_preload.P_BIAS,
    }


@pytest.mark.parametrize(
    ("tau", "expected"),
    [
        (0.0, (143.0, -143.0, 1.0, -1.0)),  # standstill
        (100.0, (343.0, -143.0, 1.0, -1.0)),  # the loaded motor takes the whole demand 2 τ_totref
        (-100.0, (143.0, -343.0, 1.0, -1.0)),
        (450.0, (1000.0, -100.0, 100.0 / 143.0, -1.0)),  # high load: the bias is shed, the sum kept
        (500.0, (1000.0, 0.0, 0.0, 0.0)),  # one motor's limit: all it can give
        (700.0, (1400.0, 0.0, 0.0, 0.0)),  # beyond: the core clips motor 1; motor 2 does not join
    ],
)
def test_torques(stepper, tau, expected):
    assert stepper(S)(tau_totref=tau) == pytest.approx(expected)


def test_each_motor_keeps_its_direction_through_a_reversal(stepper):
    st = stepper(S)
    for tau in np.linspace(-800.0, 800.0, 321):
        t1, t2, lam, sgn = st(tau_totref=tau)
        assert t1 >= 0.0 >= t2
        if abs(2 * tau) <= 1000.0:
            assert t1 + t2 == pytest.approx(2 * tau)


@pytest.mark.slow
@pytest.mark.parametrize("experiment", ["step", "cosine"])
def test_closed_loop_never_crosses_a_gap(run, experiment):
    ts, m = run(experiment, "strategy.name=full-preload")
    # motor 2 starts on its forward flank (rack.initial_flank_m2 = 1) and is pulled to its backward one at once
    later = ts[ts["t_s"] >= 0.1]
    assert (later["contact_m1"] == 1).all() and (later["contact_m2"] == -1).all()
    assert m["gap_crossings_m1"] == 0 and m["gap_crossings_m2"] == 1
