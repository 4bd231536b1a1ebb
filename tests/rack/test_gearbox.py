"""Gearbox torsional compliance (rack/gearbox.py): conversion, free mode, static wind-up, energy, switch, substep."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from dualmotor_cli import config
from dualmotor_cli.rack import RackParams, rack_numeric
from dualmotor_cli.rack.dynamics import rack_substep
from dualmotor_cli.rack.gearbox import (
    PINION_RADIUS_M,
    check_substep,
    gearbox_force_n,
    mode_frequency_rad_s,
    pinion_substep_stable,
    rack_stiffness_n_per_um,
)
from dualmotor_cli.rack.state import IDX, STATUS_OK, STATUS_RUNAWAY, RackState, check_state, initial_state, observe

DT = 1e-3 / 20
IDEAL = (1.0, 0.0)
FREE = dict(friction_enabled=False, current_loop_enabled=False, speed_limit_enabled=False)
GEAR = dict(gearbox_compliance_enabled=True, gearbox_stiffness_n_per_um=30.0, gearbox_pinion_mass_kg=0.5)


def _rp(**kw):
    return rack_numeric(RackParams(**{**FREE, **GEAR, **kw}))


@njit(cache=True)
def _run_rows(s, rp, n, cmd1, cmd2, f_ext, dt, alpha_cl, avg_cl):
    out = np.empty((n + 1, len(s)))
    for j in range(len(s)):
        out[0, j] = s[j]
    for i in range(n):
        s = rack_substep(s, cmd1, cmd2, f_ext, rp, dt, alpha_cl, avg_cl)
        for j in range(len(s)):
            out[i + 1, j] = s[j]
    return out


def _run(s, rp, n, cmd1=0.0, cmd2=0.0, f_ext=0.0):
    """The states of ``n`` substeps from ``s`` (compiled: from Python each substep would unbox the rack tuple)."""
    rows = _run_rows(RackState(*(float(v) for v in s)), rp, n, float(cmd1), float(cmd2), float(f_ext), DT, *IDEAL)
    return [RackState(*row) for row in rows.tolist()]


def _mid_gap(rp, wind_1_m=0.0, vp_1=0.0):
    """Both motors' rotors and pinions in the middle of their gaps, motor 1's gearbox wound by ``wind_1_m``."""
    return initial_state(rp)._replace(
        x_1_m=wind_1_m, xp_1_m=0.0, x_2_m=0.0, xp_2_m=0.0, vp_1_m_s=vp_1, v_1_m_s=-vp_1 * rp.m_p / (rp.m_1 - rp.m_p)
    )


def test_catalogue_stiffness_converts_through_the_pinion_radius():
    """1 N m/arcmin at the output over r_p = 20 x 0.81655 mm: (10800/π) / r_p^2 = 12.9 N/um."""
    assert PINION_RADIUS_M == pytest.approx(16.331e-3, rel=1e-4)
    assert rack_stiffness_n_per_um(1.0) == pytest.approx(10800 / math.pi / 0.016331**2 * 1e-6, rel=1e-4)
    assert rack_stiffness_n_per_um(1.0) == pytest.approx(12.89, abs=0.01)
    # the same seen from the motor: c_t1 = c_t2 / N^2 over (0.81655 mm/rad)^2
    c_t1 = 10800 / math.pi / 20**2
    assert rack_stiffness_n_per_um(1.0) == pytest.approx(c_t1 / 0.81655e-3**2 * 1e-6, rel=1e-4)
    assert gearbox_force_n(2e-6, -1e-3, 3e7, 100.0) == pytest.approx(60.0 - 0.1)


def test_switch_needs_backlash_and_a_pinion_lighter_than_the_motor():
    assert rack_numeric(RackParams(gearbox_compliance_enabled=True)).gear_on == 1.0
    assert rack_numeric(RackParams(gearbox_compliance_enabled=True, backlash_enabled=False)).gear_on == 0.0
    assert rack_numeric(RackParams()).gear_on == 0.0
    with pytest.raises(config.ConfigError, match="gearbox_pinion_mass_kg"):
        config.validate_section(
            {"gearbox_compliance_enabled": True, "gearbox_pinion_mass_kg": 80.0}, RackParams, prefix="rack"
        )


def test_unwound_start_and_observation_reads_rotor_and_pinion_gap():
    rp = _rp(initial_flank_m1=-1)
    s = initial_state(rp)
    assert (s.xp_1_m, s.xp_2_m) == (s.x_1_m, s.x_2_m) == (-rp.half_gap_1, rp.half_gap_2)
    wound = s._replace(x_1_m=s.x_1_m + 5e-6)  # the rotor 5 um ahead of its pinion
    obs = observe(wound, rp, 0.0)
    assert obs.x_1_m == wound.x_1_m  # the encoder reads the rotor ...
    assert obs.gap_1_m == -rp.half_gap_1 and obs.side_1 == -1.0  # ... the gap is pinion minus cart
    assert check_state(wound._replace(x_1_m=rp.half_gap_1 + 2e-3), rp) == STATUS_OK  # the rotor may wind past
    assert check_state(wound._replace(xp_1_m=rp.half_gap_1 + 2e-3), rp) == STATUS_RUNAWAY


def test_free_rotor_pinion_mode_has_the_two_mass_frequency():
    """In the gap, no friction, no drive: the wind-up oscillates at ω = sqrt(k (1/m_r + 1/m_p)).

    Semi-implicit Euler turns ω into ω_d with cos(ω_d dt) = 1 - (ω dt)^2 / 2 (the measured one, to 1e-3);
    the momentum of rotor + pinion stays zero and the cart does not move.
    """
    rp = _rp(gearbox_damping_ratio=0.0)
    m_r = rp.m_1 - rp.m_p
    omega = mode_frequency_rad_s(rp.k_gear, m_r, rp.m_p)
    assert omega == pytest.approx(math.sqrt(3e7 * (1 / (RackParams().motor1_mass_kg - 0.5) + 1 / 0.5)))
    states = np.array(_run(_mid_gap(rp, wind_1_m=1e-6), rp, 4000))
    wind = states[:, IDX["x_1_m"]] - states[:, IDX["xp_1_m"]]
    crossings = np.flatnonzero(np.diff(np.sign(wind)) != 0)
    # linear interpolation of the crossing instants; half a period between successive ones
    t = [(i + wind[i] / (wind[i] - wind[i + 1])) * DT for i in crossings]
    omega_meas = math.pi / np.mean(np.diff(t))
    omega_d = math.acos(1.0 - 0.5 * (omega * DT) ** 2) / DT
    assert omega_meas == pytest.approx(omega_d, rel=1e-3)
    assert omega_meas == pytest.approx(omega, rel=0.01)
    assert np.max(np.abs(m_r * states[:, IDX["v_1_m_s"]] + rp.m_p * states[:, IDX["vp_1_m_s"]])) < 1e-12
    assert np.all(states[:, IDX["x_c_m"]] == 0.0)
    assert np.max(np.abs(wind)) == pytest.approx(1e-6, rel=0.25)  # undamped: no growth, no decay


def test_held_torque_against_a_held_cart_winds_the_gearbox_by_force_over_stiffness():
    """Motor 1 pushes with F against an external force -F on the cart: wind-up F / k, flank pressed by F / k_m.

    The motor encoder minus the cart then reads the half gap plus both compressions: the wind-up is seen as
    extra gap, as it is by the controller's backlash traversal from encoder differences.
    """
    rp = _rp(gearbox_damping_ratio=1.0, gearbox_stiffness_n_per_um=10.0, initial_flank_m2=-1)
    cmd = 400.0
    force = rp.kf * cmd
    s = _run(initial_state(rp), rp, 20000, cmd1=cmd, f_ext=-force)[-1]
    assert s.x_1_m - s.xp_1_m == pytest.approx(force / rp.k_gear, rel=1e-6)
    assert s.xp_1_m - s.x_c_m - rp.half_gap_1 == pytest.approx(force / rp.k_mesh, rel=1e-6)
    obs = observe(s, rp, 0.5 * DT)
    assert obs.x_1_m - obs.x_c_m == pytest.approx(rp.half_gap_1 + force / rp.k_mesh + force / rp.k_gear, rel=1e-6)
    assert force / rp.k_gear == pytest.approx(15.5e-6, rel=0.01)  # 155 N on 10 N/um


def _modified_energy(s, rp):
    """Energy the kick-drift step conserves exactly for the free linear rack: the physical energy minus
    (dt/2) k w (v_r - v_p) per gearbox (w the wind-up); it equals the physical one to O(dt)."""
    e = 0.5 * rp.m_c * s.v_c_m_s**2
    for x, v, xp, vp in ((s.x_1_m, s.v_1_m_s, s.xp_1_m, s.vp_1_m_s), (s.x_2_m, s.v_2_m_s, s.xp_2_m, s.vp_2_m_s)):
        w = x - xp
        e += 0.5 * (rp.m_1 - rp.m_p) * v**2 + 0.5 * rp.m_p * vp**2 + 0.5 * rp.k_gear * w * w
        e -= 0.5 * DT * rp.k_gear * w * (v - vp)
    return e


@pytest.mark.parametrize("zeta", [0.0, 0.005, 0.05, 0.5])
def test_energy_of_the_free_gearbox_is_conserved_undamped_and_falls_with_damping(zeta):
    rp = _rp(gearbox_damping_ratio=zeta)
    states = _run(_mid_gap(rp, wind_1_m=2e-6, vp_1=1e-3), rp, 2000)
    e = np.array([_modified_energy(s, rp) for s in states])
    if zeta == 0.0:
        assert np.ptp(e) < 1e-12 * e[0]
        return
    # the dampers are implicit (not part of the conserved form), so within a period the form may rise a little:
    # its maximum over each window of ~2 periods falls from window to window
    peaks = e[:1984].reshape(-1, 32).max(axis=1)
    assert np.all(np.diff(peaks[peaks > 1e-20 * e[0]]) < 0.0)
    assert e[-1] < 1e-6 * e[0]
    # the ratio is of the motor-on-cart mode; of the free rotor-pinion mode it is c / (2 sqrt(k mu_rp))
    m_r = rp.m_1 - rp.m_p
    zeta_mode = rp.c_gear_1 / (2.0 * math.sqrt(rp.k_gear * m_r * rp.m_p / (m_r + rp.m_p)))
    assert zeta_mode == pytest.approx(
        zeta * math.sqrt(rp.m_1 * rp.m_c / (rp.m_1 + rp.m_c) / (m_r * rp.m_p / (m_r + rp.m_p)))
    )
    if zeta_mode < 0.1:  # a lightly damped mode loses energy as exp(-2 ζ ω t) (over ~6 periods here)
        decay = math.exp(-2 * zeta_mode * mode_frequency_rad_s(rp.k_gear, m_r, rp.m_p) * 100 * DT)
        assert e[100] / e[0] == pytest.approx(decay, rel=0.15)


@pytest.mark.slow
def test_impacts_with_gearbox_and_mesh_damping_never_add_energy():
    """A pinion flying into its flank (no drive, no friction): physical energy at rest-to-rest does not grow."""
    rp = _rp(gearbox_damping_ratio=0.05)
    s = initial_state(rp)._replace(v_1_m_s=0.05, vp_1_m_s=0.05)  # motor 1 flies forward onto the cart
    states = _run(s, rp, 20000)
    e = [
        0.5 * rp.m_c * q.v_c_m_s**2
        + 0.5 * (rp.m_1 - rp.m_p) * (q.v_1_m_s**2 + q.v_2_m_s**2)
        + 0.5 * rp.m_p * (q.vp_1_m_s**2 + q.vp_2_m_s**2)
        for q in (states[0], states[-1])
    ]
    assert e[1] < e[0]
    total_p = [
        rp.m_c * q.v_c_m_s + (rp.m_1 - rp.m_p) * (q.v_1_m_s + q.v_2_m_s) + rp.m_p * (q.vp_1_m_s + q.vp_2_m_s)
        for q in (states[0], states[-1])
    ]
    assert total_p[1] == pytest.approx(total_p[0], rel=1e-9)


def test_substep_bound_follows_jury_and_is_checked_before_a_run():
    # undamped: stable iff ω dt < 2 (with the margin 0.9: b < 3.6)
    assert pinion_substep_stable(3.5, 0.0, 1.0, 1.0) and not pinion_substep_stable(3.7, 0.0, 1.0, 1.0)
    # implicit damping widens it: b < 0.9 (4 + 2a)
    assert pinion_substep_stable(5.3, 1.0, 1.0, 1.0) and not pinion_substep_stable(5.5, 1.0, 1.0, 1.0)
    check_substep(_rp(), DT)  # the defaults at 20 substeps: fine
    check_substep(rack_numeric(RackParams(gearbox_pinion_mass_kg=1e-3)), DT)  # off: nothing to check
    light = _rp(gearbox_pinion_mass_kg=0.02, gearbox_stiffness_n_per_um=100.0, gearbox_damping_ratio=0.0)
    with pytest.raises(ValueError, match="too light"):
        check_substep(light, DT)
    # and the bound is real: the light pinion does blow up at that substep
    s = _run(initial_state(light), light, 400, cmd1=300.0)[-1]
    assert not np.all(np.isfinite(np.array(s))) or check_state(s, light) != STATUS_OK


def test_switched_off_the_gearbox_parameters_change_nothing_and_on_they_do():
    """The switch really gates the effect: off, any stiffness/mass gives the same substeps; on, they differ."""
    a = rack_numeric(RackParams(gearbox_stiffness_n_per_um=5.0, gearbox_pinion_mass_kg=3.0))
    b = rack_numeric(RackParams())
    sa, sb = initial_state(a), initial_state(b)
    for _ in range(2000):
        sa = rack_substep(sa, 300.0, -200.0, 10.0, a, DT, 0.15, 0.9)
        sb = rack_substep(sb, 300.0, -200.0, 10.0, b, DT, 0.15, 0.9)
    assert tuple(sa) == tuple(sb)
    on = rack_numeric(RackParams(gearbox_compliance_enabled=True))
    so = initial_state(on)
    for _ in range(2000):
        so = rack_substep(so, 300.0, -200.0, 10.0, on, DT, 0.15, 0.9)
    assert so.x_c_m != sb.x_c_m and so.xp_1_m != 0.0 and sb.xp_1_m == 0.0


@pytest.mark.slow
def test_with_the_gearbox_on_halving_the_substep_changes_the_step_metrics_by_less_than_1_percent():
    """tests/test_convergence.py's criterion (torque rounding off) with the default gearbox switched on."""
    from dualmotor_cli import run as runner

    sets = ["rack.torque_quantization_enabled=false", "rack.gearbox_compliance_enabled=true"]
    r = {n: runner.simulate_run(runner.resolve("step", sets=[f"simulation.substeps={n}", *sets]))[1] for n in (20, 40)}
    for name in ("iae_mm_s", "settling_time_s"):
        assert abs(r[20][name] - r[40][name]) <= 0.01 * abs(r[20][name]), name
    # With the gearbox on, the physical default's peak error is sensitive to rounding itself: a motor mass nudged
    # by 1e-12 moves it between 12.7 and 13.4 um (at 20 and 40 substeps alike). Halving the substep must move it
    # by no more than 1 % or that rounding spread, whichever is larger: it is then not a discretisation error.
    mass = runner.resolve("step").rack.motor1_mass_kg
    nudged = [
        runner.simulate_run(runner.resolve("step", sets=[*sets, f"rack.motor1_mass_kg={mass * (1 + k * 1e-12)!r}"]))[1][
            "max_abs_error_mm"
        ]
        for k in (-2, -1, 1, 2)
    ]
    spread = max(nudged) - min(nudged)
    assert abs(r[20]["max_abs_error_mm"] - r[40]["max_abs_error_mm"]) <= max(0.01 * r[20]["max_abs_error_mm"], spread)
    # the overshoot is read through the linear encoder: at most one tick (1.95e-5 mm) apart -- on the physical
    # default rack (10.32 kg motors) 1.717 against 1.697 um, one tick; on the heavy-motor rack it was the same tick
    assert abs(r[20]["overshoot_mm"] - r[40]["overshoot_mm"]) <= 1.96e-5


@pytest.mark.slow
@pytest.mark.parametrize(
    ("experiment", "sets"),
    [
        ("step", []),
        ("cosine", ["strategy.name=thesis", "strategy.thesis.switching=s"]),
        ("weight", ["strategy.name=thesis", "strategy.thesis.switching=v"]),
        ("limit-cycle", []),
        ("step", ["rack.friction_model=karnopp"]),
    ],
)
def test_switched_off_whole_runs_ignore_the_gearbox_parameters_and_switched_on_they_change(experiment, sets):
    from dualmotor_cli import run as runner
    from dualmotor_cli import sim

    def record(*extra):
        cfg = runner.resolve(experiment, sets=[*sets, "simulation.duration_s=2", *extra])
        return sim.run_prepared(runner.prepare_run(cfg))

    off = record()
    assert np.array_equal(
        off, record("rack.gearbox_stiffness_n_per_um=3", "rack.gearbox_pinion_mass_kg=2"), equal_nan=True
    )
    assert not np.array_equal(off, record("rack.gearbox_compliance_enabled=true"), equal_nan=True)
