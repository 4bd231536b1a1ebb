"""One rack substep (rack/dynamics.py): gap crossing, momentum, impact energy, friction at rest, rigid mode."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from dualmotor_cli.rack import RackParams, rack_numeric
from dualmotor_cli.rack._jit import FASTMATH
from dualmotor_cli.rack.dynamics import rack_substep
from dualmotor_cli.rack.mesh import mesh_contact_side
from dualmotor_cli.rack.motor import current_loop_coefficients
from dualmotor_cli.rack.state import IDX, N_STATE, RackState, initial_state

# columns of an array of states
XC, VC, X1, V1, X2, V2, T1 = (
    IDX[k] for k in ("x_c_m", "v_c_m_s", "x_1_m", "v_1_m_s", "x_2_m", "v_2_m_s", "tau_1_permille")
)

DT = 1e-3 / 20
IDEAL = (1.0, 0.0)  # current-loop coefficients of an ideal loop

# a free rack on the linear-damped flank (the tests set its damping ratio)
FREE = dict(
    friction_enabled=False, current_loop_enabled=False, speed_limit_enabled=False, mesh_contact_law="linear-damped"
)


def _start(rp):
    """The rack's initial state: at rest, each pinion on its initial flank."""
    return initial_state(rp)


def _state(*head):
    """A state: the given leading entries (x_c, v_c, x_1, v_1, x_2, v_2, ...), zeros after them."""
    return RackState(*(float(h) for h in head), *((0.0,) * (N_STATE - len(head))))


def _run(s, rp, n, cmd1=0.0, cmd2=0.0, f_ext=0.0, cl=IDEAL):
    states = [s]
    for _ in range(n):
        s = rack_substep(s, cmd1, cmd2, f_ext, rp, DT, cl[0], cl[1])
        states.append(s)
    return np.array(states)


def _momentum(rp, st):
    return rp.m_c * st[..., VC] + rp.m_1 * st[..., V1] + rp.m_2 * st[..., V2]


@pytest.fixture(scope="module")
def crossing():
    """Motor 1 starts on its far flank and drives 200 permille; motor 2 idles on its forward flank."""
    rp = rack_numeric(RackParams(**FREE, initial_flank_m1=-1))
    st = _run(_start(rp), rp, 4000, cmd1=200.0)
    return rp, st


def test_motor_crosses_gap_then_pushes(crossing):
    rp, st = crossing
    f = rp.kf * 200.0
    a1 = f / rp.m_1
    gap = 2.0 * rp.half_gap_1
    d1 = st[:, X1] - st[:, XC]
    side1 = np.array([mesh_contact_side(d, rp.half_gap_1) for d in d1])
    # semi-implicit Euler from rest under a constant force: x_n = a dt^2 n (n+1) / 2; the cart is untouched
    # until the pinion has crossed the whole gap
    n_cross = next(n for n in range(10**6) if a1 * DT * DT * n * (n + 1) / 2 > gap)
    t_cross = math.sqrt(2 * gap / a1)
    assert n_cross * DT == pytest.approx(t_cross, abs=2 * DT)
    before = slice(0, n_cross + 1)
    assert np.all(st[before, XC] == 0.0) and np.all(st[before, VC] == 0.0)
    assert np.all(st[before, V2] == 0.0)
    n = np.arange(n_cross + 1)
    assert np.allclose(st[before, V1], a1 * DT * n, rtol=1e-12, atol=0)
    assert side1[0] == -1 and np.all(side1[1:n_cross] == 0)
    assert st[n_cross + 1, VC] > 0.0  # contact: the cart starts to move
    assert side1[n_cross + 1] == 1
    # then motor 1 pushes the cart forward, and the cart takes motor 2 along by its rear flank
    side2 = np.array([mesh_contact_side(d, rp.half_gap_2) for d in st[:, X2] - st[:, XC]])
    assert side2[0] == 1 and np.any(side2 == 0)
    assert side2[-1] == -1 and side1[-1] == 1
    assert np.all(np.diff(st[n_cross + 1 :, XC]) > 0.0)
    # at the end the three bodies move together, accelerated by the one motor
    v = st[-1, [VC, V1, V2]]
    assert np.ptp(v) < 0.02 * v.mean()
    acc = (st[-1, VC] - st[-401, VC]) / (400 * DT)
    assert acc == pytest.approx(f / rp.m_tot, rel=0.05)


def test_momentum_changes_only_by_motor_impulse(crossing):
    rp, st = crossing
    t = np.arange(st.shape[0]) * DT
    p = _momentum(rp, st)
    assert np.allclose(p, rp.kf * 200.0 * t, rtol=1e-9, atol=1e-12)


def test_momentum_with_varying_torques_and_external_force():
    rp = rack_numeric(RackParams(**FREE))
    rng = np.random.default_rng(1)
    s = _start(rp)
    impulse = 0.0
    p0 = _momentum(rp, np.array(s))
    for _ in range(50):
        c1, c2 = rng.uniform(-600, 600, 2)
        fe = rng.uniform(-100, 100)
        for _ in range(20):
            s = rack_substep(s, c1, c2, fe, rp, DT, 1.0, 0.0)
            impulse += (rp.kf * (c1 + c2) + fe) * DT
    assert _momentum(rp, np.array(s)) - p0 == pytest.approx(impulse, rel=1e-9)
    assert abs(impulse) > 1e-3  # not trivially zero


def test_current_loop_impulse_is_the_exact_integral():
    """With the first-order loop the motor's impulse is kf ∫ c (1 - exp(-t/T)) dt, not a substep late or early."""
    rp = rack_numeric(RackParams(**{**FREE, "current_loop_enabled": True}))
    T = rp.tau_cl
    cl = current_loop_coefficients(DT, T, True)
    c = 500.0
    for n in (1, 3, 10, 40):
        st = _run(_start(rp), rp, n, cmd1=c, cl=cl)
        t = n * DT
        impulse = rp.kf * c * (t - T * (1.0 - math.exp(-t / T)))
        assert _momentum(rp, st[-1]) == pytest.approx(impulse, rel=1e-9)
        assert st[-1, T1] == pytest.approx(c * (1.0 - math.exp(-t / T)), rel=1e-12)


@pytest.mark.parametrize("zeta", [0.0, 0.7])
def test_impact_energy(zeta):
    """Motor 1 hits the cart at 10 mm/s: elastic for an undamped flank, dissipative with damping."""
    rp = rack_numeric(RackParams(**FREE, mesh_damping_ratio=zeta))
    v0 = 0.01
    s = _state(0.0, 0.0, rp.half_gap_1 - 1e-7, v0, rp.half_gap_2, 0.0)
    st = _run(s, rp, 400)  # 20 ms: contact lasts pi sqrt(mu/k) = 4.2 ms; motor 2 is left behind in its gap
    side1 = np.array([mesh_contact_side(d, rp.half_gap_1) for d in st[:, X1] - st[:, XC]])
    assert side1[-1] == 0 and np.any(side1 == 1)  # they touched and separated
    assert np.all(st[:, V2] == 0.0)
    ke0 = 0.5 * rp.m_1 * v0**2
    ke = 0.5 * rp.m_1 * st[-1, V1] ** 2 + 0.5 * rp.m_c * st[-1, VC] ** 2
    assert _momentum(rp, st[-1]) == pytest.approx(rp.m_1 * v0, rel=1e-12)
    if zeta == 0.0:
        assert ke == pytest.approx(ke0, rel=1e-3)
        m1, mc = rp.m_1, rp.m_c
        assert st[-1, V1] == pytest.approx((m1 - mc) / (m1 + mc) * v0, rel=1e-3)
        assert st[-1, VC] == pytest.approx(2 * m1 / (m1 + mc) * v0, rel=1e-3)
    else:
        assert ke < 0.8 * ke0


@pytest.mark.parametrize("model", ["lugre", "karnopp"])
def test_rack_at_rest_with_zero_torque_stays_at_rest(model):
    rp = rack_numeric(RackParams(friction_model=model))
    s0 = _start(rp)
    cl = current_loop_coefficients(DT, rp.tau_cl, True)
    st = _run(s0, rp, 2000, cl=cl)
    assert np.all(st[-1] == np.array(s0))
    assert np.all(st[:, [VC, V1, V2]] == 0.0)


@pytest.mark.slow
def test_friction_holds_below_breakaway_and_slides_above():
    rp = rack_numeric(RackParams())
    cl = current_loop_coefficients(DT, rp.tau_cl, True)
    hold = rp.share_c * rp.f_break  # the cart moves away from both pinions: only its rail friction resists
    st = _run(_start(rp), rp, 10000, f_ext=0.6 * hold, cl=cl)
    # pre-sliding: the rail's bristles deflect by f / σ0_rail (23 um on the default rack), then it holds
    assert st[-1, XC] == pytest.approx(0.6 * hold / (rp.share_c * rp.sigma0), rel=0.1)
    assert abs(st[-1, VC]) < 1e-6
    # it holds: over the last 5 s the overdamped bristles creep by < 1 % of the deflection, ever more slowly
    assert np.max(np.abs(st[5000:, XC] - st[-1, XC])) < 0.01 * st[-1, XC]
    assert abs(st[-1, XC] - st[7500, XC]) < 0.5 * abs(st[7500, XC] - st[5000, XC])
    st = _run(_start(rp), rp, 10000, f_ext=1.3 * hold, cl=cl)
    assert st[-1, XC] > 1e-3 and st[-1, VC] > 1e-3  # breaks away and slides


def test_rigid_frictionless_is_exact_under_constant_force():
    rp = rack_numeric(RackParams(**FREE, backlash_enabled=False))
    c1, c2, fe = 300.0, -120.0, 25.0
    st = _run(_start(rp), rp, 2000, cmd1=c1, cmd2=c2, f_ext=fe)
    a = (rp.kf * (c1 + c2) + fe) / rp.m_tot
    t = np.arange(st.shape[0]) * DT
    assert np.allclose(st[:, XC], 0.5 * a * t**2, rtol=1e-12, atol=1e-18)
    assert np.allclose(st[:, VC], a * t, rtol=1e-12, atol=1e-18)
    # one body: the motors' positions and speeds are the cart's
    assert np.all(st[1:, X1] == st[1:, XC]) and np.all(st[1:, V2] == st[1:, VC])


@pytest.mark.parametrize(
    "a, b",
    [
        ("motor_friction_enabled", "gearbox_compliance_enabled"),
        ("motor_friction_enabled", "rail_variation_enabled"),
        ("gearbox_compliance_enabled", "rail_variation_enabled"),
    ],
)
def test_two_mechanisms_with_their_own_substep_branch_are_refused_together(a, b):
    from dualmotor_cli import run as runner
    from dualmotor_cli.config import ConfigError

    runner.resolve("step", sets=[f"rack.{a}=true"])  # each alone is fine
    runner.resolve("step", sets=[f"rack.{b}=true"])
    with pytest.raises(ConfigError, match="cannot be combined") as info:
        runner.resolve("step", sets=[f"rack.{a}=true", f"rack.{b}=true"])
    assert "\n" not in str(info.value)


# each mechanism's rack: the advance function the core gets, and rack_substep's branch it must reproduce
MECHANISM_RACKS = {
    "uniform": ({}, "advance_uniform"),
    "rigid": ({"backlash_enabled": False}, "advance_uniform"),
    "karnopp": ({"friction_model": "karnopp"}, "advance_uniform"),
    "gearbox": ({"gearbox_compliance_enabled": True, "gearbox_stiffness_n_per_um": 30.0}, "advance_geared"),
    "motor friction": (
        {"motor_friction_enabled": True, "friction_rail_fraction": 0.8, "motor_friction_stiction_ratio": 2.5},
        "advance_own_friction",
    ),
    "rail variation": ({"rail_variation_enabled": True}, "advance_rail"),
}


@njit(cache=True, fastmath=FASTMATH)
def _rack_substeps(s, cmd1, cmd2, f_ext, rp, dt, alpha_cl, avg_cl, n_sub):
    """The loop the core ran before it took the advance function: rack_substep, compiled with the core's flags."""
    for _ in range(n_sub):
        s = rack_substep(s, cmd1, cmd2, f_ext, rp, dt, alpha_cl, avg_cl)
    return s


@pytest.mark.parametrize("name", list(MECHANISM_RACKS))
def test_a_sample_through_the_racks_advance_function_is_its_substeps_bit_for_bit(name):
    """advance_for(rp) is the branch rack_substep takes for that rack, n substeps at a time: the same bits."""
    from dualmotor_cli.rack import dynamics

    params, fn_name = MECHANISM_RACKS[name]
    rp = rack_numeric(RackParams(**params))
    advance = dynamics.advance_for(rp)
    assert advance is getattr(dynamics, fn_name)
    cl = current_loop_coefficients(DT, rp.tau_cl, rp.cl_on > 0.0)
    s_loop = s_adv = initial_state(rp)
    for k in range(300):  # 300 samples of 20 substeps: a launch through the gap and onto the flank
        cmd1, cmd2 = 150.0 * math.sin(k / 40.0), 60.0 - 0.5 * k
        s_loop = _rack_substeps(s_loop, cmd1, cmd2, 5.0, rp, DT, cl[0], cl[1], 20)
        s_adv = advance(s_adv, cmd1, cmd2, 5.0, rp, DT, cl[0], cl[1], 20)
    a = np.array(s_adv, dtype=np.float64)
    b = np.array(s_loop, dtype=np.float64)
    assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), name
    assert a[XC] != 0.0  # the rack moved


@pytest.mark.slow  # a subprocess: the full suite runs it
def test_a_default_run_compiles_no_mechanisms_substeps():
    """The core takes the rack's substeps as a function, so a run on the default rack leaves the gearbox's, the
    motor friction's and the rail's substeps uncompiled (their compile time is paid only where they are used)."""
    import subprocess
    import sys

    code = (
        "from dualmotor_cli import run as runner; from dualmotor_cli.rack import dynamics as d; "
        "runner.simulate_run(runner.resolve('step', sets=['simulation.duration_s=0.05'])); "
        "print([len(f.signatures) for f in (d.advance_uniform, d.advance_geared, d.advance_own_friction, "
        "d.advance_rail)])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=300)
    assert out.stdout.strip().splitlines()[-1] == "[1, 0, 0, 0]"
