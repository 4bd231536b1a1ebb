"""Friction and gaps varying along the rail (rack/rail.py and its branch of the substep): closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from dualmotor_cli import run as runner
from dualmotor_cli.constants import MM_PER_PINION_REV
from dualmotor_cli.rack import RackParams, rack_numeric
from dualmotor_cli.rack.dynamics import rack_substep
from dualmotor_cli.rack.rail import half_gap_at_m, rail_friction_share, rigid_friction_share, sinusoidal_factor
from dualmotor_cli.rack.state import initial_state, observe

DT = 1e-3 / 20
LAM_M = 0.08  # a wavelength for the tests [m]
ON = dict(
    rail_variation_enabled=True,
    rail_friction_variation_fraction=0.2,
    rail_friction_wavelength_mm=LAM_M * 1e3,
    rail_friction_phase_deg=30.0,
    gap_variation_fraction=0.15,
    gap_variation_wavelength_mm=LAM_M * 1e3,
    gap_variation_phase_motor1_deg=0.0,
    gap_variation_phase_motor2_deg=90.0,
)


def test_defaults_put_one_gap_period_on_one_pinion_revolution():
    p = RackParams()
    assert not p.rail_variation_enabled
    assert p.gap_variation_wavelength_mm == pytest.approx(MM_PER_PINION_REV, rel=1e-4)
    assert MM_PER_PINION_REV == pytest.approx(16384 * 20 * 3.131442945e-4, rel=1e-12)  # section 2.2: 102.61 mm


@pytest.mark.parametrize("x_m", [0.0, 0.013, -0.4, 1.7])
def test_rail_friction_follows_the_sinusoid(x_m):
    rp = rack_numeric(RackParams(**ON))
    k = 2 * math.pi / LAM_M
    expect = 1.0 + 0.2 * math.sin(k * x_m + math.radians(30.0))
    assert rail_friction_share(0.9, x_m, rp) == pytest.approx(0.9 * expect, rel=1e-12)
    # with rigid meshes only the rail's 0.9 of the friction varies, the motors' 0.1 stays
    assert rigid_friction_share(0.9, x_m, rp) == pytest.approx(0.1 + 0.9 * expect, rel=1e-12)
    assert half_gap_at_m(1e-4, x_m, 0.5, rp) == pytest.approx(1e-4 * (1 + 0.15 * math.sin(k * x_m + 0.5)), rel=1e-12)


@njit(cache=True)
def _along(x, rp):
    """The rail's friction share (of 0.9) and half gap (of 0.1 mm) at each position ``x`` [m] (compiled: from Python
    each call would unbox the rack tuple)."""
    share, gap = np.empty(x.size), np.empty(x.size)
    for i in range(x.size):
        share[i] = rail_friction_share(0.9, x[i], rp)
        gap[i] = half_gap_at_m(1e-4, x[i], 1.0, rp)
    return share, gap


def test_mean_over_a_wavelength_is_the_nominal_value():
    """The identified curve (a long run's average) stays: the factor averages to one over any whole wavelength."""
    rp = rack_numeric(RackParams(**ON))
    for x0 in (0.0, 0.0371, -1.2):
        x = x0 + LAM_M * (np.arange(4096) + 0.5) / 4096
        share, gap = _along(x, rp)
        assert share.mean() == pytest.approx(0.9, rel=1e-12)
        assert gap.mean() == pytest.approx(1e-4, rel=1e-12)
        assert share.max() == pytest.approx(0.9 * 1.2, rel=1e-6) and share.min() == pytest.approx(0.9 * 0.8, rel=1e-6)
    assert sinusoidal_factor(LAM_M / 4, 0.3, 2 * math.pi / LAM_M, 0.0) == pytest.approx(1.3, rel=1e-14)


def _karnopp_rigid(start_mm, f_ext_n):
    """A rigid, standing rack under a constant push: does the Karnopp stick hold it (speed after 20 substeps)?"""
    rp = rack_numeric(
        RackParams(
            **ON,
            backlash_enabled=False,
            friction_model="karnopp",
            current_loop_enabled=False,
            start_position_mm=start_mm,
        )
    )
    s = initial_state(rp)
    for _ in range(20):
        s = rack_substep(s, 0.0, 0.0, f_ext_n, rp, DT, 1.0, 0.0)
    return s.v_c_m_s, rp


@pytest.mark.parametrize("start_mm, factor", [(20.0 - 80.0 / 12, 1.2), (60.0 - 80.0 / 12, 0.8)])
def test_breakaway_force_at_a_position_follows_the_sinusoid(start_mm, factor):
    """At x = λ/4 - φ/k (the crest) the rail's breakaway is 1.2 times nominal, at the trough 0.8 times."""
    rp = rack_numeric(RackParams())
    f_hold = (
        1.0 - rp.share_c + rp.share_c * factor
    ) * rp.f_break  # rigid: motors' share nominal, the rail's times the factor
    v_below, _ = _karnopp_rigid(start_mm, 0.99 * f_hold)
    v_above, _ = _karnopp_rigid(start_mm, 1.01 * f_hold)
    assert v_below == 0.0 and v_above > 0.0


def test_initial_contact_is_on_the_local_flank_and_the_gap_is_free_inside_it():
    rp = rack_numeric(RackParams(**ON, start_position_mm=20.0, friction_enabled=False, current_loop_enabled=False))
    s = initial_state(rp)
    k = 2 * math.pi / LAM_M
    h1 = rp.half_gap_1 * (1 + 0.15 * math.sin(k * (s.x_1_m + rp.start_m)))
    assert s.x_1_m == pytest.approx(h1, rel=1e-12)  # touching, not pressed into the narrower/wider local gap
    # no force at rest: one substep leaves the cart standing
    s1 = rack_substep(s, 0.0, 0.0, 0.0, rp, DT, 1.0, 0.0)
    assert abs(s1.v_c_m_s) < 1e-12
    o = observe(s, rp, 0.0)
    assert o.side_1 == 1.0 and o.side_2 == 1.0
    # a pinion halfway between the nominal and the (wider, at the crest) local flank is free in its gap
    wide = RackParams(**ON, start_position_mm=20.0, friction_enabled=False, current_loop_enabled=False)
    rw = rack_numeric(wide)
    hw = rw.half_gap_1 * 1.15
    s = s._replace(x_1_m=0.5 * (rw.half_gap_1 + hw), x_2_m=0.0)
    s1 = rack_substep(s, 0.0, 0.0, 0.0, rw, DT, 1.0, 0.0)
    assert s1.v_c_m_s == 0.0 and observe(s, rw, 0.0).side_1 == 0.0
    # switched off, the same pinion presses into the nominal flank and pushes the cart
    off = rack_numeric(RackParams(start_position_mm=20.0, friction_enabled=False, current_loop_enabled=False))
    assert rack_substep(s, 0.0, 0.0, 0.0, off, DT, 1.0, 0.0).v_c_m_s > 0.0


def _record(*sets):
    cfg = runner.resolve("step", sets=["simulation.duration_s=3", *sets])
    return runner.simulate_run(cfg)[0]


@pytest.mark.slow
def test_closed_loop_off_is_bit_for_bit_and_on_differs():
    base = _record()
    bits = base.to_numpy(dtype=float).view(np.int64)
    off = _record("rack.rail_friction_variation_fraction=0.5", "rack.gap_variation_fraction=0.5")
    np.testing.assert_array_equal(off.to_numpy(dtype=float).view(np.int64), bits)
    zero = _record(
        "rack.rail_variation_enabled=true", "rack.rail_friction_variation_fraction=0", "rack.gap_variation_fraction=0"
    )
    np.testing.assert_allclose(zero["p_mm"], base["p_mm"], rtol=0, atol=1e-12)  # on with no variation: the same rack
    on = _record("rack.rail_variation_enabled=true")
    assert np.max(np.abs(on["p_mm"].to_numpy() - base["p_mm"].to_numpy())) > 1e-4
