"""Friction experiment (section 4.3, figs. 4.3-4.4, eq. 4.7) on the simulated rack."""

from __future__ import annotations

import numpy as np
import pytest

from dualmotor_cli.constants import N_PER_PERMILLE
from dualmotor_cli.identify import IdentificationError
from dualmotor_cli.identify.friction import friction_velocity_traj, identify_friction, simulate_friction_log


def rack_curve_permille(rack, v_mm_s):
    """Steady sliding friction of the rack's parameters as the per-motor torque with both motors driving."""
    v = np.abs(v_mm_s)
    f = (
        rack.friction_coulomb_n
        + (rack.friction_breakaway_n - rack.friction_coulomb_n) * np.exp(-v / rack.friction_stribeck_velocity_mm_s)
        + rack.friction_viscous_n_per_mm_s * v
        + rack.friction_quadratic_n_per_mm2_s2 * v * v
    )
    return f / (2.0 * N_PER_PERMILLE)


@pytest.fixture(scope="module")
def result(rack):
    return identify_friction(simulate_friction_log(rack))


@pytest.mark.slow
def test_every_stationary_point_is_the_rack_friction(result, rack):
    pts = result.tables["stationary_points"]
    # 25 speeds, both directions; on the default rack -0.5 mm/s is too short to settle after the soft
    # pre-sliding's reversal (2 x 26 um at 0.5 mm/s), and at -10 mm/s the pinions rattle (left out, counted)
    assert 47 <= len(pts) <= 50
    assert len(pts) + result.values["friction_unsteady_runs"] <= 50
    assert np.unique(np.round(pts["v_mm_s"].abs(), 1)).size == 25  # every speed in at least one direction
    assert (np.sign(pts["v_mm_s"]) == np.sign(pts["tau_permille"])).all()
    np.testing.assert_allclose(pts["tau_permille"].abs(), rack_curve_permille(rack, pts["v_mm_s"]), rtol=0.01)


@pytest.mark.slow
def test_a_steady_speed_with_a_scattering_torque_is_not_a_stationary_point(result):
    """A rattle at a steady speed (torque swinging ±150 permille at 40 Hz) is left out and counted."""
    log = result.log.copy()
    pts = result.tables["stationary_points"]
    row = pts.loc[(pts["v_mm_s"] - 20.0).abs().idxmin()]
    t_s = log["t_ms"].to_numpy() / 1000.0
    window = (t_s >= row["t_start_s"] - 0.5) & (t_s <= row["t_end_s"])
    swing = np.round(150.0 * np.sin(2 * np.pi * 40.0 * t_s[window]))
    for col in ("tau_m1_ref", "tau_m2_ref", "tau_totref"):
        log.loc[window, col] = log.loc[window, col] + swing
    res = identify_friction(log)
    again = res.tables["stationary_points"]
    assert len(again) == len(pts) - 1
    assert (again["v_mm_s"] - 20.0).abs().min() > 1.0
    assert res.values["friction_unsteady_runs"] == result.values["friction_unsteady_runs"] + 1
    assert any("torque scatter" in w for w in res.warnings)


@pytest.mark.slow
def test_identified_curve_within_10_percent_of_the_rack_curve(result, rack):
    v = np.linspace(0.5, 200.0, 400)  # where the grid measured
    from dualmotor_cli.identify.friction import friction_magnitude

    dev = np.abs(friction_magnitude(result.values, v) / rack_curve_permille(rack, v) - 1.0)
    assert dev.max() < 0.10
    assert dev.max() < 0.05  # in fact closer: a straight poly1 vs the exponential Stribeck part, near the kink
    assert result.values["friction_fit_consistent"]
    bp = result.values["friction_breakpoint_mm_s"]
    assert 2.0 < bp < 10.0
    p1, p2 = result.values["friction_poly1"], result.values["friction_poly2"]
    assert np.polyval(p1, bp) == pytest.approx(np.polyval(p2, bp), abs=1e-6)  # switch at the intersection


def test_velocity_steps_go_both_ways_and_return(rack):
    tr = friction_velocity_traj((1.0, 10.0), hold_s=1.0, rest_s=0.5)
    assert tr.shape[1] == 5
    assert tr[:, 1].max() == 10.0 and tr[:, 1].min() == -10.0
    assert abs(tr[-1, 0]) < 1e-9  # back at the start


def test_too_few_steps_is_an_error(rack):
    log = simulate_friction_log(rack, speeds_mm_s=(5.0, 50.0), hold_s=1.0)
    with pytest.raises(IdentificationError, match="distinct speeds"):
        identify_friction(log)
