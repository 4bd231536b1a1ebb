"""Friction (rack/friction.py) against its closed forms: Stribeck curve, LuGre steady state and pre-sliding, Karnopp."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from dualmotor_cli.rack import RackParams, rack_numeric
from dualmotor_cli.rack.friction import (
    below_sliding_deflection,
    karnopp_friction_n,
    lugre_alpha,
    lugre_force_n,
    lugre_peak_update,
    lugre_z_update,
    sliding_friction_n,
    stribeck_n,
)

#: The closed forms below are written for a pre-sliding of 10 N/um with elastic fraction 0.9 (z_ba = 3.33 um) and a
#: rail share of 0.9, the default rack's values before the calibrated defaults of 2026-12-20: pinned here.
REFERENCE = dict(
    friction_presliding_stiffness_n_per_um=10.0,
    friction_presliding_damping_ratio=1.0,
    friction_presliding_elastic_fraction=0.9,
    friction_stribeck_velocity_mm_s=2.0,
    friction_rail_fraction=0.9,
)
RP = rack_numeric(RackParams(**REFERENCE))
DT = 1e-3 / 20  # the simulator's default substep


@njit(cache=True)
def lugre_step(v, z, share, sigma1, rp, dt, zp=0.0):
    """One body's friction over a substep at speed v, composed as rack.dynamics does.

    Returns (force [N], new z [m], new turning-point deflection [m]); callers that ignore the memory pass none
    and start from a virgin bristle (zp = 0).  Compiled, like the loops below: from Python each call would
    unbox the 80-field rack tuple (25 us a step, most of this file's time).
    """
    alpha, g = lugre_alpha(v, z, zp, rp)
    z_new = lugre_z_update(z, v, alpha, g, rp, dt)
    return lugre_force_n(v, z, share, sigma1, alpha, g, rp), z_new, lugre_peak_update(zp, z, z_new, alpha)


@njit(cache=True)
def _slide_loop(v, share, sigma1, n, z, zp, rp, dt):
    forces = np.empty(n)
    for i in range(n):
        forces[i], z, zp = lugre_step(v, z, share, sigma1, rp, dt, zp)
    return forces, z, zp


@njit(cache=True)
def _drive(vs, z, zp, share, sigma1, rp, dt):
    """The bristles driven through the speeds ``vs``: (z, zp, the largest |z| on the way)."""
    z_max = 0.0
    for v in vs:
        _, z, zp = lugre_step(v, z, share, sigma1, rp, dt, zp)
        z_max = max(z_max, abs(z))
    return z, zp, z_max


def _curve(v_abs: float) -> float:
    """F(v) = F_C + (F_S - F_C) exp(-|v|/v_S) + F_v |v| + F_q v^2 from the defaults in their user units."""
    p = RackParams(**REFERENCE)
    v_mm = v_abs * 1e3
    return (
        p.friction_coulomb_n
        + (p.friction_breakaway_n - p.friction_coulomb_n) * math.exp(-v_mm / p.friction_stribeck_velocity_mm_s)
        + p.friction_viscous_n_per_mm_s * v_mm
        + p.friction_quadratic_n_per_mm2_s2 * v_mm**2
    )


@pytest.mark.parametrize("v", [0.0, 1e-9, 1e-7, 1e-4, 1e-3, 2e-3, 5e-3, 0.02, 0.08, 0.1, 0.2, 0.3])
def test_sliding_friction_matches_formula(v):
    assert sliding_friction_n(v, RP) == pytest.approx(_curve(v), rel=1e-12, abs=1e-12)


def test_stribeck_limits():
    # v -> 0: the breakaway force; beyond the Stribeck region: Coulomb plus viscous and quadratic
    assert sliding_friction_n(0.0, RP) == pytest.approx(55.5, rel=1e-15)
    assert stribeck_n(0.0, RP.f_break, RP.f_coulomb, RP.v_stribeck) == 55.5
    for v in (0.1, 0.2, 0.3):
        assert sliding_friction_n(v, RP) == pytest.approx(37.0 + 267.8 * v - 180.8 * v * v, rel=1e-12)
    # monotone decay through the Stribeck region, continuous at the shortcuts' thresholds
    vs = np.linspace(0.0, 50 * RP.v_stribeck, 2001)
    g = np.array([stribeck_n(v, RP.f_break, RP.f_coulomb, RP.v_stribeck) for v in vs])
    assert np.all(np.diff(g) <= 0.0)
    for x in (1e-4, 40.0):
        lo = stribeck_n(x * RP.v_stribeck * (1 - 1e-12), RP.f_break, RP.f_coulomb, RP.v_stribeck)
        hi = stribeck_n(x * RP.v_stribeck * (1 + 1e-12), RP.f_break, RP.f_coulomb, RP.v_stribeck)
        assert abs(lo - hi) < 1e-11


def _slide(v, share, sigma1, n, z0=0.0, zp0=0.0, with_peak=False):
    forces, z, zp = _slide_loop(float(v), share, sigma1, int(n), float(z0), float(zp0), RP, DT)
    if with_peak:
        return forces, z, zp
    return forces, z


# creeping speeds need long slides to reach steady state (seconds of substeps): in the slow suite
_SLOW = pytest.mark.slow


@pytest.mark.parametrize(
    "v", [pytest.param(1e-4, marks=_SLOW), pytest.param(1e-3, marks=_SLOW), 5e-3, 0.05, 0.2, -0.002, -0.1]
)
@pytest.mark.parametrize("body", ["cart", "motor"])
def test_lugre_steady_sliding_gives_share_of_curve(v, body):
    share, sigma1 = (RP.share_c, RP.sigma1_c) if body == "cart" else (RP.share_m, RP.sigma1_1)
    # the bristles approach their sliding deflection g(v)/σ0 exponentially with the distance slid, on the
    # scale of that deflection: slide 40 times it
    n = int(math.ceil(40 * (RP.f_break / RP.sigma0) / (abs(v) * DT))) + 50
    forces, z = _slide(v, share, sigma1, n)
    expected = -math.copysign(share * sliding_friction_n(abs(v), RP), v)
    assert forces[-1] == pytest.approx(expected, rel=1e-9)
    g = stribeck_n(abs(v), RP.f_break, RP.f_coulomb, RP.v_stribeck)
    assert z == pytest.approx(math.copysign(g / RP.sigma0, v), rel=1e-9)
    # slow enough that the bristles cannot jump past their sliding deflection in one substep: the friction
    # opposes the motion all along
    if abs(v) * DT < 0.25 * RP.z_ba:
        assert np.all(forces * v <= 0.0)


def test_lugre_presliding_is_a_spring():
    share, sigma1 = RP.share_c, RP.sigma1_c
    assert RP.z_ba == pytest.approx(REFERENCE["friction_presliding_elastic_fraction"] * 37.0 / 1e7)
    v = 1e-4  # 5 nm per substep: 400 substeps (2 um) stay below z_ba = 3.33 um
    z = 0.0
    for _ in range(400):
        z_before = z
        f, z, _ = lugre_step(v, z, share, sigma1, RP, DT)
        # elastic region: the bristles follow the body (dz/dt = v), F = -(share (σ0 z + F_v v + F_q v|v|) + σ1 v)
        assert z - z_before == pytest.approx(v * DT, rel=1e-6)
        assert f == pytest.approx(
            -(share * (RP.sigma0 * z_before + RP.f_viscous * v + RP.f_quadratic * v * v) + sigma1 * v), rel=1e-12
        )
    assert z == pytest.approx(400 * v * DT, rel=1e-12)
    assert z < RP.z_ba
    # at rest the force is the pure spring σ0 share z, and nothing moves
    f0, z0, _ = lugre_step(0.0, z, share, sigma1, RP, DT)
    assert z0 == z
    assert f0 == pytest.approx(-share * RP.sigma0 * z, rel=1e-14)


def test_lugre_unloading_is_elastic():
    share, sigma1 = RP.share_c, RP.sigma1_c
    v = 0.01
    _, z_slide = _slide(v, share, sigma1, 2000)
    z_ss = stribeck_n(v, RP.f_break, RP.f_coulomb, RP.v_stribeck) / RP.sigma0
    assert z_slide == pytest.approx(z_ss, rel=1e-12)
    f_before, _, _ = lugre_step(0.0, z_slide, share, sigma1, RP, DT)
    # reverse by 1 um in small steps: the force falls with the bristle stiffness, no sliding on the way
    n = 200
    vb = -1e-6 / (n * DT)
    _, z, _ = _slide_loop(vb, share, sigma1, n, z_slide, 0.0, RP, DT)
    assert z == pytest.approx(z_slide - 1e-6, rel=1e-12)
    f_after, _, _ = lugre_step(0.0, z, share, sigma1, RP, DT)
    stiffness = (f_after - f_before) / 1e-6  # force [N] on the body per metre moved back
    assert stiffness == pytest.approx(share * RP.sigma0, rel=1e-9)


def test_lugre_no_drift_under_zero_mean_oscillation():
    share, sigma1 = RP.share_c, RP.sigma1_c
    z0 = 0.3 * RP.z_ba
    n_per = 400  # 20 ms period
    amp_m = 0.3 * RP.z_ba  # stays inside the elastic region: |z| <= 0.9 z_ba
    k = np.arange(20 * n_per)
    # speeds whose sum is zero over each period: displacement amp (1 - cos)
    x = amp_m * (1.0 - np.cos(2 * np.pi * (k + 1) / n_per))
    x_prev = amp_m * (1.0 - np.cos(2 * np.pi * k / n_per))
    vs = (x - x_prev) / DT
    z, _, zmax = _drive(vs, z0, 0.0, share, sigma1, RP, DT)
    assert zmax < RP.z_ba
    assert z == pytest.approx(z0 + x[-1], abs=1e-18)  # back where it started: no creep
    assert abs(z - z0) < 1e-15


def test_lugre_no_drift_after_sliding():
    """Unload-reload cycles from the sliding deflection return to it (turning-point memory): no ratcheting."""
    share, sigma1 = RP.share_c, RP.sigma1_c
    _, z_s, zp = _slide(0.01, share, sigma1, 2000, with_peak=True)
    assert z_s > RP.z_ba and zp == pytest.approx(z_s)
    n_per = 200
    amp_m = 0.4e-6  # back and forth by 0.8 um, beyond the elastic limit measured from the sliding state
    k = np.arange(10 * n_per)
    x = amp_m * (np.cos(2 * np.pi * (k + 1) / n_per) - 1.0)  # first backward, then forward to the start
    x_prev = amp_m * (np.cos(2 * np.pi * k / n_per) - 1.0)
    z, zp, _ = _drive((x - x_prev) / DT, z_s, zp, share, sigma1, RP, DT)
    assert z == pytest.approx(z_s, rel=1e-9)


def test_lugre_plastic_beyond_elastic_limit():
    """Past z_ba in the direction of motion the bristles slip: z grows less than the displacement."""
    share, sigma1 = RP.share_c, RP.sigma1_c
    v = 1e-3
    n = int(2 * RP.f_break / RP.sigma0 / (v * DT))
    _, z = _slide(v, share, sigma1, n)
    assert z < n * v * DT
    assert z <= RP.f_break / RP.sigma0 + 1e-18


def test_karnopp_sticks_below_breakaway_and_slides_above():
    share = RP.share_c
    limit = share * RP.f_break
    for f_other in (0.0, 10.0, -30.0, 0.999 * limit, -limit):
        f, stuck = karnopp_friction_n(0.0, f_other, share, RP)
        assert stuck
        assert f == -f_other  # holds the body exactly
    for f_other in (1.001 * limit, 200.0, -1.001 * limit):
        f, stuck = karnopp_friction_n(0.5 * RP.v_stick, f_other, share, RP)
        assert not stuck
        assert f == pytest.approx(-math.copysign(limit, f_other), rel=1e-12)
        assert abs(f) < abs(f_other)  # the net force accelerates the body: it breaks away
    for v in (2 * RP.v_stick, 0.05, -0.05):
        f, stuck = karnopp_friction_n(v, 1e6, share, RP)
        assert not stuck
        assert f == pytest.approx(-math.copysign(share * sliding_friction_n(abs(v), RP), v), rel=1e-12)


@pytest.mark.parametrize(
    "z0_v",
    [(0.0, 0.05), (0.0, -0.05), ("sliding+", -0.03)],
    ids=["start-forward", "start-backward", "reversal"],
)
def test_lugre_friction_never_pushes_along_the_motion(z0_v):
    """dz/dt = v (1 - α σ0 z / g(v)) keeps |z| <= max(|z0|, g/σ0): friction never does positive work at constant v."""
    z0, v = z0_v
    if z0 == "sliding+":
        z0 = stribeck_n(0.01, RP.f_break, RP.f_coulomb, RP.v_stribeck) / RP.sigma0
    forces, _ = _slide(v, RP.share_c, RP.sigma1_c, 20, z0)
    assert np.all(forces * v <= 0.0), forces


def test_bristles_at_the_sliding_deflection_slide_even_below_an_older_turning_point():
    """Masing's elastic reload ends at the current speed's sliding deflection g(|v|)/σ0, not only at z_peak.

    A turning point left at breakaway (where g was higher) must not keep a faster body on the elastic line: it
    would then be clamped at g/σ0 while σ1·v acted as a spurious damping force (found by the identification).
    """
    v = 0.05
    z_lim = stribeck_n(v, RP.f_break, RP.f_coulomb, RP.v_stribeck) / RP.sigma0
    alpha, _ = lugre_alpha(v, z_lim, RP.f_break / RP.sigma0, RP)
    assert alpha == 1.0
    # below the current sliding deflection the reload stays elastic
    alpha, _ = lugre_alpha(v, 0.9 * z_lim, RP.f_break / RP.sigma0, RP)
    assert alpha == 0.0


@njit(cache=True)
def _map_stribeck(v, rp):
    out = np.empty(v.size)
    for i in range(v.size):
        out[i] = stribeck_n(v[i], rp.f_break, rp.f_coulomb, rp.v_stribeck)
    return out


@njit(cache=True)
def _map_below(z, v, rp):
    out = np.empty(v.size, dtype=np.bool_)
    for i in range(v.size):
        out[i] = below_sliding_deflection(z[i], v[i], rp)
    return out


@pytest.mark.parametrize("f_break_n", [55.5, 37.0, 20.0])
def test_the_cheap_bound_never_claims_a_deflection_below_the_sliding_one_that_is_not(f_break_n):
    """below_sliding_deflection (which spares the exponential) agrees with z < g(|v|)/sigma0 whenever it says so,
    and says so for most deflections below it at creeping speeds, where the bound is tight."""
    rp = rack_numeric(RackParams(**REFERENCE, friction_breakaway_n=f_break_n, friction_coulomb_n=37.0))
    rng = np.random.default_rng(0)
    v = rng.uniform(0.0, 60.0, 20_000) * rp.v_stribeck * rng.uniform(0.0, 1.0, 20_000) ** 4
    z_ss = _map_stribeck(v, rp) * rp.inv_sigma0
    z = z_ss * rng.uniform(0.5, 1.5, v.size)
    z[::7] = z_ss[::7]  # exactly at the sliding deflection: never below it
    claims = _map_below(z, v, rp)
    assert not np.any(claims & (z >= z_ss))
    creeping = (v < 0.1 * rp.v_stribeck) & (z < 0.999 * z_ss)
    assert claims[creeping].mean() > 0.95


def _z_update_by_division(z, v, alpha, g, rp, dt):
    """The plastic bristle step as first written, r = α σ0 |v| dt / g and z' = (z + v dt) / (1 + r): the reference
    for lugre_z_update, which forms the same quotient with one division, (z + v dt) g / (g + r g)."""
    z_ss = g / rp.sigma0
    r = alpha * rp.sigma0 * abs(v) * dt / g
    z_new = z + v * dt - r * z if r < 1e-4 else (z + v * dt) / (1.0 + r)
    if alpha == 1.0 and abs(z_new) > z_ss:
        z_new = math.copysign(z_ss, v)
    return z_new


def test_the_plastic_bristle_step_is_the_backward_euler_quotient_to_rounding():
    rng = np.random.default_rng(7)
    z_ss = RP.f_break / RP.sigma0
    worst = 0.0
    for _ in range(2000):
        v = float(rng.choice([-1, 1]) * 10 ** rng.uniform(-6, -0.5))
        z = float(rng.uniform(-1.2, 1.2) * z_ss)
        alpha = float(rng.choice([1.0, rng.uniform(0.01, 1.0)]))
        g = stribeck_n(abs(v), RP.f_break, RP.f_coulomb, RP.v_stribeck)
        ref = _z_update_by_division(z, v, alpha, g, RP, DT)
        got = lugre_z_update(z, v, alpha, g, RP, DT)
        # relative to the terms of z + v dt (which may cancel): a few ulps, the two forms differ only in rounding
        worst = max(worst, abs(got - ref) / (abs(z) + abs(v) * DT))
    assert worst < 8 * np.finfo(float).eps


def test_lugre_alpha_with_the_reciprocal_stribeck_velocity_is_the_division_form_to_rounding():
    # α and g read the speed ratio as |v| times 1/v_S (one multiplication) instead of |v| / v_S
    rng = np.random.default_rng(3)
    z_ss = RP.f_break / RP.sigma0
    for _ in range(2000):
        v = float(rng.choice([-1, 1]) * 10 ** rng.uniform(-6, -0.5))
        z = float(rng.uniform(-1.2, 1.2) * z_ss)
        zp = float(rng.choice([0.0, rng.uniform(0.0, 1.2) * z_ss]))
        alpha, g = lugre_alpha(v, z, zp, RP)
        assert 0.0 <= alpha <= 1.0
        if alpha > 0.0:
            assert g == pytest.approx(stribeck_n(abs(v), RP.f_break, RP.f_coulomb, RP.v_stribeck), rel=4e-16, abs=0)
