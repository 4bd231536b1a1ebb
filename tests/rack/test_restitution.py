"""Impact losses at the flanks (rack/restitution.py): the flank's damping from a coefficient of restitution.

Closed form (Schwager and Pöschel 2007), a motor meeting the cart in the real substep at a known speed leaves at
e times it, the flank never pulls, and no impact gains energy.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from dualmotor_cli.rack import RackParams, rack_numeric
from dualmotor_cli.rack.dynamics import rack_substep
from dualmotor_cli.rack.mesh import mesh_contact_side, mesh_force_n
from dualmotor_cli.rack.params import mesh_damping_ratio
from dualmotor_cli.rack.restitution import damping_ratio_of_restitution, restitution_of_damping_ratio
from dualmotor_cli.rack.state import IDX, N_STATE, RackState

XC, VC, X1, V1, V2 = (IDX[k] for k in ("x_c_m", "v_c_m_s", "x_1_m", "v_1_m_s", "v_2_m_s"))
FREE = dict(friction_enabled=False, current_loop_enabled=False, speed_limit_enabled=False)
LIGHT = dict(motor1_mass_kg=12.5, motor2_mass_kg=12.5, cart_mass_kg=358.0)


def _rack(e, **kw):
    return rack_numeric(RackParams(**FREE, **LIGHT, mesh_contact_law="restitution", mesh_restitution=e, **kw))


def _impact(rp, v0_m_s, dt_s, n_max=200_000):
    """Motor 1 meets the resting cart at ``v0_m_s``; returns the states until it has left the flank."""
    head = (0.0, 0.0, rp.half_gap_1 - 1e-9, v0_m_s, rp.half_gap_2, 0.0)
    s = RackState(*(float(h) for h in head), *((0.0,) * (N_STATE - len(head))))
    return _impact_rows(s, rp, float(dt_s), n_max)


@njit(cache=True)
def _impact_rows(s, rp, dt_s, n_max):
    # compiled: from Python each substep would unbox the rack tuple (most of this file's time)
    out = np.empty((n_max + 1, len(s)))  # untouched pages cost nothing
    for j in range(len(s)):
        out[0, j] = s[j]
    touched = False
    k = 0
    while k < n_max:
        s = rack_substep(s, 0.0, 0.0, 0.0, rp, dt_s, 1.0, 0.0)
        k += 1
        for j in range(len(s)):
            out[k, j] = s[j]
        side = mesh_contact_side(s.x_1_m - s.x_c_m, rp.half_gap_1)
        touched |= side == 1
        if touched and side == 0:
            break
    return out[: k + 1].copy()


def _measured_restitution(st_):
    v_in = st_[0, V1] - st_[0, VC]
    return -(st_[-1, V1] - st_[-1, VC]) / v_in


def test_closed_form_at_known_points():
    assert restitution_of_damping_ratio(0.0) == 1.0
    assert restitution_of_damping_ratio(1.0) == pytest.approx(math.exp(-2.0), rel=1e-12)
    # continuous across critical damping from both sides
    assert restitution_of_damping_ratio(1.0 - 1e-7) == pytest.approx(math.exp(-2.0), rel=1e-5)
    assert restitution_of_damping_ratio(1.0 + 1e-7) == pytest.approx(math.exp(-2.0), rel=1e-5)
    # small damping: e ~ exp(-pi zeta), the textbook underdamped limit
    assert restitution_of_damping_ratio(1e-4) == pytest.approx(math.exp(-math.pi * 1e-4), rel=1e-7)
    # heavy damping: e ~ 1 / (4 zeta^2) (atanh(1 - 1/(2 zeta^2)) ~ ln(2 zeta))
    assert restitution_of_damping_ratio(1e3) == pytest.approx(1.0 / (4.0 * 1e6), rel=1e-2)


@pytest.mark.parametrize("e", [1e-3, 0.05, 0.1, 0.135, 0.2, 0.333, 0.5, 0.9, 1.0])
def test_the_inverse_returns_the_restitution(e):
    assert restitution_of_damping_ratio(damping_ratio_of_restitution(e)) == pytest.approx(e, rel=1e-9)


def test_e_falls_monotonically_with_damping():
    z = np.linspace(0.0, 5.0, 2001)
    e = np.array([restitution_of_damping_ratio(float(x)) for x in z])
    assert np.all(np.diff(e) < 0.0)


@pytest.mark.parametrize("bad", [0.0, -0.1, 1.0001, 2.0])
def test_a_restitution_outside_its_range_is_refused(bad):
    with pytest.raises(ValueError):
        damping_ratio_of_restitution(bad)


def test_the_law_off_keeps_the_set_damping_ratio():
    p = RackParams(mesh_damping_ratio=0.7, mesh_contact_law="linear-damped", mesh_restitution=0.05)
    assert mesh_damping_ratio(p) == 0.7
    q = RackParams(mesh_damping_ratio=0.7, mesh_contact_law="restitution", mesh_restitution=0.05)
    assert mesh_damping_ratio(q) == pytest.approx(damping_ratio_of_restitution(0.05))
    k, m1, mc = q.mesh_stiffness_n_per_um * 1e6, q.motor1_mass_kg, q.cart_mass_kg
    mu = m1 * mc / (m1 + mc)
    assert rack_numeric(q).c_mesh_1 == pytest.approx(2.0 * mesh_damping_ratio(q) * math.sqrt(k * mu), rel=1e-12)


# the fast loop takes the ends and the middle; the full suite every coefficient
_SLOW = pytest.mark.slow


@pytest.mark.parametrize(
    "e",
    [0.05, pytest.param(0.1, marks=_SLOW), pytest.param(0.2, marks=_SLOW), 0.333, pytest.param(0.5, marks=_SLOW), 1.0],
)
@pytest.mark.parametrize("v0_mm_s", [2.0, 50.0])
def test_two_bodies_leave_at_e_times_their_approach_speed(e, v0_mm_s):
    """The substep's impact, finely resolved (0.5 us, ~4000 substeps per contact): e within 2 %."""
    rp = _rack(e)
    st_ = _impact(rp, v0_mm_s * 1e-3, 0.5e-6)
    assert np.all(st_[:, V2] == 0.0)  # motor 2 stays in its gap
    assert _measured_restitution(st_) == pytest.approx(e, rel=0.02)
    # momentum is exchanged exactly
    p0 = rp.m_1 * st_[0, V1]
    assert rp.m_1 * st_[-1, V1] + rp.m_c * st_[-1, VC] == pytest.approx(p0, rel=1e-12)


@pytest.mark.parametrize("e", [0.05, 0.2, 0.5])
def test_restitution_at_the_run_substep(e):
    """At the runs' 50 us (20 substeps per sample, ~40 per contact) e stays within 5 % (3 % at 0.05)."""
    rp = _rack(e)
    assert _measured_restitution(_impact(rp, 0.02, 50e-6)) == pytest.approx(e, rel=0.05)


@settings(max_examples=150, deadline=None)
@given(
    e=st.floats(1e-3, 1.0),
    pen=st.floats(0.0, 5e-6),
    rate=st.floats(-1.0, 1.0),
)
def test_the_flank_never_pulls(e, pen, rate):
    rp = _rack(e)
    h = rp.half_gap_1
    assert mesh_force_n(h + pen, rate, h, rp.k_mesh, rp.c_mesh_1) >= 0.0
    assert mesh_force_n(-h - pen, rate, h, rp.k_mesh, rp.c_mesh_1) <= 0.0


@settings(max_examples=40, deadline=None)
@given(e=st.floats(0.01, 0.9), v0_mm_s=st.floats(0.1, 300.0))
def test_an_impact_never_pulls_and_never_gains_energy(e, v0_mm_s):
    """Any lossy flank, any approach speed; the elastic flank (e = 1) is checked below."""
    rp = _rack(e)
    st_ = _impact(rp, v0_mm_s * 1e-3, 50e-6)
    delta = st_[:, X1] - st_[:, XC]
    rate = st_[:, V1] - st_[:, VC]
    f = np.array([mesh_force_n(d, r, rp.half_gap_1, rp.k_mesh, rp.c_mesh_1) for d, r in zip(delta, rate, strict=True)])
    assert np.all(f >= 0.0)
    ke = 0.5 * rp.m_1 * st_[:, V1] ** 2 + 0.5 * rp.m_c * st_[:, VC] ** 2
    assert ke[-1] <= ke[0] * (1.0 + 1e-9)
    # what is lost is the relative motion's energy times 1 - e^2 (the centre of mass keeps its own)
    mu = rp.m_1 * rp.m_c / (rp.m_1 + rp.m_c)
    e_meas = _measured_restitution(st_)
    assert ke[0] - ke[-1] == pytest.approx(0.5 * mu * (v0_mm_s * 1e-3) ** 2 * (1.0 - e_meas**2), rel=1e-6)


# --- the motors' physical inertia (constants.MOTOR_MASS_RANGE_KG, the one bound) ---------------------------------


def test_the_physical_motor_mass_range_is_the_inertia_range_through_the_pinion():
    from dualmotor_cli.constants import MOTOR_INERTIA_RANGE_KG_M2, MOTOR_MASS_RANGE_KG, rack_equivalent_mass_kg

    assert rack_equivalent_mass_kg(6.0e-6) == pytest.approx(9.0, rel=1e-3)  # J / (0.81655 mm/rad)^2
    lo, hi = (rack_equivalent_mass_kg(j) for j in MOTOR_INERTIA_RANGE_KG_M2)
    assert MOTOR_MASS_RANGE_KG == pytest.approx((lo, hi), abs=0.05) and MOTOR_MASS_RANGE_KG == (9.0, 20.0)


@pytest.mark.parametrize("m", [8.99, 20.01, 68.35])
def test_a_motor_mass_outside_the_physical_range_is_refused_with_the_check_on(m):
    with pytest.raises(ValueError, match="physical range"):
        RackParams(motor_mass_physical_enabled=True, motor1_mass_kg=m, motor2_mass_kg=12.5, cart_mass_kg=358.0)
    RackParams(motor_mass_physical_enabled=False, motor1_mass_kg=m)  # a fitted rack outside it, on purpose


def test_the_uncertainty_and_calibration_ranges_are_the_physical_range():
    import yaml

    from dualmotor_cli.constants import MOTOR_MASS_RANGE_KG
    from dualmotor_cli.experiments import experiments_dir

    unc = yaml.safe_load((experiments_dir() / "uncertainty.yaml").read_text())["parameters"]["rack.motor1_mass_kg"]
    assert (unc["low"], unc["high"]) == MOTOR_MASS_RANGE_KG
    assert unc["derived"]["rack.cart_mass_kg"] == {"scale": -2.0, "offset": 383.0}
    for name in ("thesis.yaml", "thesis-mechanisms.yaml"):
        cal = yaml.safe_load((experiments_dir() / "calibration" / name).read_text())["mass_split"]
        assert (cal["motor_mass_kg"]["low"], cal["motor_mass_kg"]["high"]) == MOTOR_MASS_RANGE_KG
        assert cal["total_kg"] == 383.0


def test_the_elastic_flank_keeps_the_energy_to_the_integrators_order():
    """e = 1 at the run substep: semi-implicit Euler's discrete contact returns +0.13 % of the energy (first order
    in the substep: it halves with the substep); finely resolved it is exact to 1e-5."""
    rp = _rack(1.0)
    for dt, tol in ((50e-6, 2e-3), (25e-6, 1e-3), (0.5e-6, 1e-5)):
        st_ = _impact(rp, 1e-3, dt)
        ke = 0.5 * rp.m_1 * st_[:, V1] ** 2 + 0.5 * rp.m_c * st_[:, VC] ** 2
        assert ke[-1] == pytest.approx(ke[0], rel=tol)


def test_the_physical_candidate_is_physical_and_keeps_the_total():
    from dualmotor_cli import run as runner

    rack = runner.resolve("step", rack="physical-candidate").rack
    assert rack.motor_mass_physical_enabled and rack.mesh_contact_law == "restitution"
    assert rack.cart_mass_kg + rack.motor1_mass_kg + rack.motor2_mass_kg == pytest.approx(383.0)
