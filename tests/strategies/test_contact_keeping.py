"""strategies/contact_keeping.py: observer, hysteresis, role hand-over, and what it does on the weight experiment."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dualmotor_cli.strategies import contact_keeping as ck
from dualmotor_cli.strategies import get_strategy
from dualmotor_cli.strategies.base import param_index

S = get_strategy("contact-keeping")
H_S = 1e-3


def test_parameter_positions_match_the_step_function():
    idx = param_index(S.params_cls)
    assert [idx[n] for n in ("preload_permille", "preload_min_permille", "fade_gain", "hysteresis_permille")] == [
        ck.P_P0,
        ck.P_PMIN,
        ck.P_KAPPA,
        ck.P_HYST,
    ]
    assert idx["observer_time_constant_ms"] == ck.P_T_MS and idx["observer_weight"] == ck.P_W
    assert idx["observer_inertia_permille_per_mm_s2"] == ck.P_B3
    assert idx["observer_friction_velocity_mm_s"] == ck.P_VF
    assert (idx["gap_motor1_um"], idx["gap_motor2_um"]) == (ck.P_GAP1, ck.P_GAP2)
    assert idx["disturbance_compensation"] == ck.P_COMP and idx["compensation_time_constant_s"] == ck.P_TC
    assert idx["compensation_deadband_permille"] == ck.P_DB and idx["compensation_gate_s"] == ck.P_GATE
    assert idx["observer_presliding_stiffness_n_per_um"] == ck.P_SIGMA


@pytest.mark.parametrize("band", [0.0, 0.5, 72.0])
def test_dead_zone_shrinks_by_the_band_and_is_exact_at_zero(band):
    xs = [-200.0, -72.5, -1e-9, 0.0, 3.0, 71.9, 200.0]
    got = [ck.dead_zone.py_func(x, band) for x in xs]
    want = [math.copysign(max(abs(x) - band, 0.0), x) if abs(x) > band else 0.0 for x in xs]
    assert got == want
    if band == 0.0:
        assert got == xs  # bit for bit: b = 0 is the strategy as it was


def test_observer_converges_to_a_constant_force_as_the_closed_form():
    """At rest, motors holding τ̄ against a constant force: d̂(k) = d (1 - (1 - α)^k), d = -τ̄, α = 1 - e^(-h/T)."""
    t_s, tau_mean = 0.02, -90.0
    alpha = 1.0 - math.exp(-H_S / t_s)
    v_q, d_hat = 0.0, 0.0
    for k in range(1, 301):
        v_q, d_hat = ck.observer_update(v_q, d_hat, 0.0, 0.0, tau_mean, 0.493, t_s, H_S)
        assert d_hat == pytest.approx(-tau_mean * (1.0 - (1.0 - alpha) ** k), rel=1e-12)
    assert d_hat == pytest.approx(90.0, rel=1e-6)  # 15 time constants


def test_observer_sees_no_force_in_a_free_acceleration():
    """A cart accelerating at a with the motors supplying exactly b_3 a: the observer's estimate stays ~0."""
    t_s, b3, a = 0.02, 0.493, 200.0  # mm/s^2
    v_q = d_hat = 0.0
    worst = 0.0
    for k in range(2000):
        v = a * k * H_S
        v_q, d_hat = ck.observer_update(v_q, d_hat, v, 0.0, b3 * a, b3, t_s, H_S)
        if k > 300:
            worst = max(worst, abs(d_hat))
    # the discrete filter's lag against its exact derivative leaves a bias of order b3 a h / (2 T)
    assert worst < b3 * a * H_S / t_s


def test_hysteresis_holds_the_direction_for_a_signal_inside_the_band():
    s, flips = 1.0, 0
    for k in range(2000):
        z = 25.0 * math.sin(2 * math.pi * k / 37.0)  # inside ±h = 30
        new = ck.direction_with_hysteresis(s, z, 30.0)
        flips += new != s
        s = new
    assert flips == 0
    # the same oscillation through a band of 10 switches every half period
    s, flips = 1.0, 0
    for k in range(2000):
        new = ck.direction_with_hysteresis(s, 25.0 * math.sin(2 * math.pi * k / 37.0), 10.0)
        flips += new != s
        s = new
    assert flips >= 2000 // 37


def test_hysteresis_switches_once_the_band_is_crossed():
    assert ck.direction_with_hysteresis(1.0, -30.1, 30.0) == -1.0
    assert ck.direction_with_hysteresis(1.0, -29.9, 30.0) == 1.0
    assert ck.direction_with_hysteresis(-1.0, 30.1, 30.0) == 1.0
    assert ck.direction_with_hysteresis(0.0, -1.0, 30.0) == -1.0


#: Round numbers for the hand-made signals (not the tuned defaults): P_0 = τ_trqctrl, fade κ = 1, h = 30, and the
#: compensation off (each compensation test turns on what it checks).
TEST_PARAMS = dict(
    preload_permille=143.0,
    preload_min_permille=40.0,
    fade_gain=1.0,
    hysteresis_permille=30.0,
    observer_time_constant_ms=20.0,
    observer_weight=0.5,
    disturbance_compensation=0.0,
    compensation_time_constant_s=0.5,
    compensation_deadband_permille=0.0,
    compensation_gate_s=0.0,
    observer_presliding_stiffness_n_per_um=0.0,
)


def _steps(stepper, forces, **params):
    """The step function at rest, the motors holding against ``forces`` (per-motor permille), motor 1 on its
    forward flank and motor 2 on its backward one (x_1 = 1, x_2 = 0)."""
    st = stepper(S, **{**TEST_PARAMS, **params})
    out = []
    for d in forces:
        out.append(st(tau_totref=-d, tau1_meas=-d, tau2_meas=-d, enc_diff1=0.0, enc_diff2=-0.1634, tau_lim=1000.0))
    return st, out


def test_role_follows_the_sign_of_the_force(stepper):
    """A force pushing backward (needs forward torque): motor 1, on its forward flank, controls.
    The force reversed: motor 2, on its backward flank, controls and motor 1 holds its forward flank."""
    st, out = _steps(stepper, [-100.0] * 300)
    t1, t2, _, _ = out[-1]
    assert st.mem[ck.M_S] == 1.0 and st.mem[ck.M_CTRL] == 1.0
    assert t1 > 0.0 and t1 >= t2 and t1 + t2 == pytest.approx(200.0)  # 200 > P_0: the load is shared
    st, out = _steps(stepper, [100.0] * 300)
    t1, t2, _, _ = out[-1]
    assert st.mem[ck.M_S] == -1.0 and st.mem[ck.M_CTRL] == 2.0
    assert t2 < 0.0 and t2 <= t1 and t1 + t2 == pytest.approx(-200.0)


def test_controlling_motor_keeps_its_sign_through_a_slow_reversal(stepper):
    """The demand ramps from +120 to -120 (total, below P_0): the torque of the motor on each flank keeps that
    flank's sign whichever motor controls, and the sum is the demand."""
    forces = np.linspace(-60.0, 60.0, 3000)
    _, out = _steps(stepper, forces)
    t1 = np.array([o[0] for o in out])
    t2 = np.array([o[1] for o in out])
    assert np.all(t1 > 0.0)  # motor 1 stays pressed on its forward flank
    assert np.all(t2 < 0.0)  # motor 2 on its backward one
    assert t1 + t2 == pytest.approx(-2.0 * forces)


@pytest.mark.parametrize("d", [-400.0, -100.0, 0.0, 50.0, 300.0])
def test_sum_is_the_demand_and_the_limit_holds(stepper, d):
    _, out = _steps(stepper, [d] * 50)
    t1, t2, lam, _ = out[-1]
    assert t1 + t2 == pytest.approx(-2.0 * d)
    assert max(abs(t1), abs(t2)) <= 1000.0 + 1e-9
    assert 0.0 <= lam <= 1.0


@pytest.mark.slow
def test_weight_never_takes_both_motors_off_their_flanks(run):
    """The thesis's failure (section 6.2): without compensation a 140 N weight that reverses the demand takes both
    motors across their gaps together, and the error grows while the cart has no flank to hold it.  With contact
    keeping (tuned defaults) at most one motor -- the one that does not control -- crosses in any window, so the
    cart is held throughout; its worst error of the four cases is well below none's."""
    per_window, worst = {}, {}
    for name in ("none", "contact-keeping"):
        w = 0.0
        for case in ("same", "opposite"):
            _, m = run("weight", f"strategy.name={name}", f"scenario.force_sign_relative_to_motor2={case}")
            for win in ("applied", "removed"):
                per_window[name, case, win] = [m[f"{win}_gap_crossings_m{i}"] for i in (1, 2)]
                w = max(w, m[f"{win}_max_abs_error_mm"])
        worst[name] = w
    assert any(min(c) >= 1 for (name, _, _), c in per_window.items() if name == "none")
    assert all(min(c) == 0 for (name, _, _), c in per_window.items() if name == "contact-keeping")
    assert worst["contact-keeping"] < 0.5 * worst["none"]


def test_the_gate_holds_the_compensation_off_until_the_reference_has_rested(stepper):
    """c = 1, T_g = 0.2 s: while the reference moves and for 0.2 s after, the motors sum to 2 τ_totref exactly
    (nothing countered, the baseline follows d̂); a force that then grows is countered (the sum departs)."""
    st = stepper(S, **{**TEST_PARAMS, "disturbance_compensation": 1.0, "compensation_gate_s": 0.2})
    sums = []
    for k in range(1000):
        moving = k < 300
        d = 0.0 if k < 600 else min(90.0, 0.9 * (k - 600))  # per-motor permille, growing from t = 0.6 s
        ref = dict(v_traj=50.0, a_traj=0.0) if moving else {}
        t1, t2, _, _ = st(tau_totref=-d, tau1_meas=-d, tau2_meas=-d, enc_diff1=0.0, enc_diff2=-0.1634,
                          tau_fric=65.0, v_flt=50.0 if moving else 0.0, **ref)  # fmt: skip
        sums.append(t1 + t2 + 2.0 * d)
    assert max(abs(x) for x in sums[:495]) < 1e-9  # moving, then the first 0.2 s at rest: nothing countered
    assert abs(sums[520]) > 0.0  # the gate opens after 0.2 s: the friction change still in d̂ is countered
    assert max(abs(x) for x in sums[650:]) > 10.0  # the growing force is countered beyond the PI's demand
    # without the gate the observer's friction change at the stop (65 -> 0 permille) is countered at once
    st0 = stepper(S, **{**TEST_PARAMS, "disturbance_compensation": 1.0})
    for k in range(400):
        moving = k < 300
        t1, t2, _, _ = st0(tau_totref=0.0, tau1_meas=0.0, tau2_meas=0.0, enc_diff1=0.0, enc_diff2=-0.1634,
                           tau_fric=65.0, v_flt=50.0 if moving else 0.0, v_traj=50.0 if moving else 0.0)  # fmt: skip
    assert abs(t1 + t2) > 10.0


def _rest_sums(stepper, sigma_hat, tau_hold, p_error_mm, n=2000):
    """c = 1, no gate, no dead zone, T_c = 100 s (d̂_slow stays near 0): at rest the motors hold ``tau_hold``
    (per motor) with the position error ``p_error_mm``; returns the last sample's t1 + t2 - 2 τ_totref."""
    st = stepper(S, **{**TEST_PARAMS, "disturbance_compensation": 1.0, "compensation_time_constant_s": 100.0,
                       "observer_presliding_stiffness_n_per_um": sigma_hat})  # fmt: skip
    for k in range(n):
        h = tau_hold * min(1.0, k / 500.0)  # the holding torque grows over 0.5 s
        t1, t2, _, _ = st(tau_totref=h, tau1_meas=h, tau2_meas=h, enc_diff1=0.0, enc_diff2=-0.1634,
                          p_error=p_error_mm * h / tau_hold)  # fmt: skip
    return t1 + t2 - 2.0 * tau_hold


def test_presliding_term_leaves_the_friction_holding_a_resting_cart_alone(stepper):
    """Pre-sliding friction (LuGre, σ_0): a resting cart pushed with τ_h per motor and no external force deflects
    by Δp = 2 k_F τ_h / σ_0.  The observer alone reads -τ_h (the whole holding load) and the compensation counters
    it (the sum departs by ~2 τ_h); with σ̂_0 = σ_0 the estimate is the closed form 0 and nothing is countered.
    An external force that leaves the cart where it is (Δp = 0) is countered alike with and without the term."""
    from dualmotor_cli.constants import N_PER_PERMILLE

    sigma0, tau_h = 5.0, 40.0
    dp_um = 2.0 * N_PER_PERMILLE * tau_h / sigma0
    without = _rest_sums(stepper, 0.0, tau_h, -dp_um * 1e-3)
    with_term = _rest_sums(stepper, sigma0, tau_h, -dp_um * 1e-3)
    assert without == pytest.approx(2.0 * tau_h, rel=0.05)  # fights the friction: the PI's holding torque doubled
    assert abs(with_term) < 0.02 * tau_h
    # a force held at the reference (no deflection): the term adds nothing, the force is countered either way
    assert _rest_sums(stepper, sigma0, tau_h, 0.0) == _rest_sums(stepper, 0.0, tau_h, 0.0)


def test_presliding_term_is_off_at_zero_and_fades_with_speed(stepper):
    """The YAML default is σ̂_0 = 0 (off); moving faster than v_f the term is 0 even at σ̂_0 = 50 N/um."""
    base = {**TEST_PARAMS, "disturbance_compensation": 0.8}
    a = stepper(S, **base)
    b = stepper(S, **{**base, "observer_presliding_stiffness_n_per_um": 0.0})
    c = stepper(S, **{**base, "observer_presliding_stiffness_n_per_um": 50.0})
    for _ in range(600):
        sig = dict(tau_totref=30.0, tau1_meas=30.0, tau2_meas=30.0, enc_diff1=0.0, enc_diff2=-0.1634,
                   p_error=0.002, v_flt=5.0, v_traj=5.0, tau_fric=40.0)  # fmt: skip
        ra, rb, rc = a(**sig), b(**sig), c(**sig)
        assert ra == rb == rc  # |v_flt| = 5 mm/s > v_f = 1 mm/s: the term is off
    assert c.mem[ck.M_SPRING] == 0.0


@pytest.mark.slow
def test_default_compensation_halves_none_s_error_in_every_weight_window(run):
    """Issue 12's weight target on the default rack: with its defaults (the compensation on, the pre-sliding term
    σ̂_0 = 5 N/um) contact keeping's max error is below half of none's in each of the four windows (measured:
    3.3 / 4.5 / 3.8 / 2.9 um against 51 / 15 / 14 / 16 um); over 32-member ensembles it beats none in 32/32
    (docs/tuning.md)."""
    for case in ("same", "opposite"):
        _, none = run("weight", "strategy.name=none", f"scenario.force_sign_relative_to_motor2={case}")
        _, ck_m = run("weight", "strategy.name=contact-keeping", f"scenario.force_sign_relative_to_motor2={case}")
        for win in ("applied", "removed"):
            key = f"{win}_max_abs_error_mm"
            assert ck_m[key] < 0.5 * none[key], (case, win, ck_m[key], none[key])
