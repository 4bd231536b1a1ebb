"""strategies/thesis.py: eqs. 5.1-5.6 against hand-computed values, and the strategy in the closed loop."""

from __future__ import annotations

from importlib import resources

import numpy as np
import pytest
import yaml

from dualmotor_cli import run as runner
from dualmotor_cli.config import ConfigError
from dualmotor_cli.strategies import get_strategy, thesis
from dualmotor_cli.strategies.base import param_index
from dualmotor_cli.strategies.thesis import (
    ThesisParams,
    lambda_s,
    lambda_v,
    sign_trqctrl_av,
    sign_trqctrl_s,
    tau_m2_eq51,
)
from dualmotor_cli.trajectories import trajectory_end_s

S = get_strategy("thesis")
TAU = 143.0  # the thesis's τ_trqctrl (section 4.4): the hand computations below use it
#: τ_trqctrl of experiments/strategy.yaml (the identified single-motor static friction) for the closed-loop runs
YAML_TAU = runner.resolve("step", sets=["strategy.name=thesis"]).strategy.params.tau_trqctrl_permille


def test_parameter_positions_match_the_step_function():
    idx = param_index(ThesisParams)
    assert [idx[n] for n in ("switching", "sign", "tau_trqctrl_permille", "delta_vmin_mm_s", "delta_vmax_mm_s")] == [
        thesis.P_SWITCHING,
        thesis.P_SIGN,
        thesis.P_TAU,
        thesis.P_VMIN,
        thesis.P_VMAX,
    ]
    assert [idx[n] for n in ("delta_pmin_mm", "delta_pmax_mm", "delta_v_mm_s", "delta_a_mm_s2")] == [
        thesis.P_PMIN,
        thesis.P_PMAX,
        thesis.P_DV,
        thesis.P_DA,
    ]
    assert (idx["initial_sign"], idx["lambda_as_printed"]) == (thesis.P_INIT, thesis.P_PRINTED)
    assert idx["handover"] == thesis.P_HANDOVER
    assert len(idx) == 12


def test_defaults_are_the_thesis_values_with_tau_trqctrl_identified():
    """The composed defaults (experiments/strategy.yaml) against the thesis's values (reference/thesis_values.yaml)."""
    text = resources.files("dualmotor_cli").joinpath("reference/thesis_values.yaml").read_text(encoding="utf-8")
    ref = yaml.safe_load(text)
    comp = ref["compensation"]
    p = ThesisParams()
    assert (p.delta_vmin_mm_s, p.delta_vmax_mm_s) == (
        comp["lambda_v"]["delta_vmin_mm_s"],
        comp["lambda_v"]["delta_vmax_mm_s"],
    )
    assert (p.delta_v_mm_s, p.delta_a_mm_s2) == (comp["sign_av"]["delta_v_mm_s"], comp["sign_av"]["delta_a_mm_s2"])
    assert (p.delta_pmin_mm, p.delta_pmax_mm) == (None, None)  # section 5.1: δ_1, δ_2 of the friction sign
    # τ_trqctrl is the single-motor static friction (section 5.1), as identified on the simulated rack: within the
    # identification's tolerance of the thesis's 143, and whole permille (an INT torque)
    target = ref["calibration_targets"]["static_friction_single_motor_permille"]
    assert comp["tau_trqctrl_permille"] == target["value"]
    assert abs(p.tau_trqctrl_permille - target["value"]) <= 0.01 * target["value"]
    assert p.tau_trqctrl_permille == round(p.tau_trqctrl_permille)
    assert (p.switching, p.sign) == ("s", "av")  # the combination chapter 8 calls most promising


# ------------------------------------------------------------------------------------------------ eq. 5.1/5.2


@pytest.mark.parametrize("tau_totref", [-250.0, 0.0, 37.5, 600.0])
def test_eq_5_2_case_1_no_torque_control_gives_tau_totref(tau_totref):
    for sign in (-1.0, 0.0, 1.0):
        assert tau_m2_eq51(tau_totref, 0.0, sign, TAU) == tau_totref
    for lam in (0.0, 0.3, 1.0):
        assert tau_m2_eq51(tau_totref, lam, 0.0, TAU) == tau_totref


@pytest.mark.parametrize("tau_totref", [-250.0, 0.0, 600.0])
def test_eq_5_2_cases_2_and_3_full_torque_control_gives_plus_minus_tau_trqctrl(tau_totref):
    assert tau_m2_eq51(tau_totref, 1.0, 1.0, TAU) == TAU
    assert tau_m2_eq51(tau_totref, 1.0, -1.0, TAU) == -TAU


def test_eq_5_1_blends_linearly_in_between():
    # 100 (1 - 0.25) + 0.25 (-1) 143 = 75 - 35.75
    assert tau_m2_eq51(100.0, 0.25, -1.0, TAU) == pytest.approx(39.25)


# ------------------------------------------------------------------------------------ switching variables


def test_lambda_v_hand_computed():
    v = [0.0, 0.25, -0.5, 0.999, 1.0, -3.0, 200.0]
    assert [lambda_v(x, 0.0, 1.0, False) for x in v] == pytest.approx([1.0, 0.75, 0.5, 0.001, 0.0, 0.0, 0.0])
    # the printed eq. 5.3 is the complement: torque control while moving
    assert [lambda_v(x, 0.0, 1.0, True) for x in v] == pytest.approx([0.0, 0.25, 0.5, 0.999, 1.0, 1.0, 1.0])


def test_lambda_v_with_a_dead_band():
    v = [0.1, 0.2, 0.4, 0.6]
    assert [lambda_v(x, 0.2, 0.6, False) for x in v] == pytest.approx([1.0, 1.0, 0.5, 0.0])


def test_lambda_s_hand_computed():
    e = [0.0, 0.005, -0.01, 0.055, -0.0775, -0.1, 300.0]
    assert [lambda_s(x, 0.01, 0.1, False) for x in e] == pytest.approx([1.0, 1.0, 1.0, 0.5, 0.25, 0.0, 0.0])
    assert [lambda_s(x, 0.01, 0.1, True) for x in e] == pytest.approx([0.0, 0.0, 0.0, 0.5, 0.75, 1.0, 1.0])


# ------------------------------------------------------------------------------------------- sign functions


def _sequence(fn, inputs, start=0.0):
    out, prev = [], start
    for args in inputs:
        prev = fn(*args, prev)
        out.append(prev)
    return out


def test_sign_trqctrl_av_through_a_forward_and_a_backward_move():
    d = 1e-10
    va = [
        (0.0, 0.0),  # at rest: held (0)
        (1.0, 5.0),  # speeding up forward: 0
        (10.0, 0.0),  # cruising: held
        (10.0, -5.0),  # slowing down forward: -1 (opposes the velocity)
        (0.5, -5.0),
        (0.0, 0.0),  # at the stationary point: held at -1
        (0.0, 5.0),  # |v| <= δ_v: held
        (1e-11, -1.0),  # |v| <= δ_v: held
        (-1.0, -5.0),  # speeding up backward: 0
        (-10.0, 0.0),  # held
        (-10.0, 5.0),  # slowing down backward: +1
        (0.0, 0.0),  # held at +1
        (-1.0, 5e-11),  # |a| <= δ_a: held
    ]
    expected = [0.0, 0.0, 0.0, -1.0, -1.0, -1.0, -1.0, -1.0, 0.0, 0.0, 1.0, 1.0, 1.0]
    assert _sequence(lambda v, a, p: sign_trqctrl_av(v, a, d, d, p), va) == expected


def test_sign_trqctrl_s_hand_computed():
    e = [0.0, 0.5, 0.005, -0.005, -0.0101, 0.0, 0.01, 0.0101]
    expected = [0.0, -1.0, -1.0, -1.0, 1.0, 1.0, 1.0, -1.0]
    assert _sequence(lambda x, p: sign_trqctrl_s(x, 0.01, p), [(x,) for x in e]) == expected


# ------------------------------------------------------------------------------------------ the step function


def test_step_lambda_s_sign_av_through_the_end_of_a_forward_step(stepper):
    st = stepper(S, switching="s", sign="av", tau_trqctrl_permille=TAU)
    rows = [
        # (v, a, e_s, τ_totref) -> (τ_m2, λ, sign)
        (dict(v_traj=0.0, a_traj=0.0, e_s=0.0, tau_totref=0.0), (0.0, 1.0, 0.0)),  # k=0: sign still 0
        (dict(v_traj=10.0, a_traj=5.0, e_s=300.0, tau_totref=100.0), (100.0, 0.0, 0.0)),
        (dict(v_traj=10.0, a_traj=-5.0, e_s=0.2, tau_totref=20.0), (20.0, 0.0, -1.0)),  # |e_s| >= δ_2
        (dict(v_traj=0.5, a_traj=-5.0, e_s=0.055, tau_totref=10.0), (5.0 - 71.5, 0.5, -1.0)),
        (dict(v_traj=0.0, a_traj=0.0, e_s=0.001, tau_totref=30.0), (-143.0, 1.0, -1.0)),  # standstill
        (dict(v_traj=0.0, a_traj=0.0, e_s=-0.003, tau_totref=-40.0), (-143.0, 1.0, -1.0)),
    ]
    for signals, (t2, lam, sgn) in rows:
        t1, got2, got_lam, got_sgn = st(**signals)
        assert t1 == signals["tau_totref"]  # motor 1 always gets τ_totref
        assert (got2, got_lam, got_sgn) == pytest.approx((t2, lam, sgn))


def test_step_lambda_v_and_sign_s(stepper):
    st = stepper(S, switching="v", sign="s", tau_trqctrl_permille=TAU)
    # moving at 0.25 mm/s, 0.5 mm before the point: λ_v = 0.75, sign_s = -1
    t1, t2, lam, sgn = st(v_traj=0.25, a_traj=-1.0, e_s=0.5, tau_totref=40.0)
    assert (lam, sgn) == (0.75, -1.0)
    assert t2 == pytest.approx(40.0 * 0.25 - 0.75 * 143.0)
    # pushed past the point (overshoot beyond δ_pmin) at rest: sign_s follows, λ_v = 1
    t1, t2, lam, sgn = st(v_traj=0.0, a_traj=0.0, e_s=-0.02, tau_totref=-60.0)
    assert (t1, t2, lam, sgn) == (-60.0, 143.0, 1.0, 1.0)


def test_step_switching_none_is_no_compensation(stepper):
    st = stepper(S, switching="none")
    for sig in (dict(tau_totref=55.0), dict(v_traj=3.0, a_traj=-2.0, e_s=0.5, tau_totref=-80.0)):
        t1, t2, lam, _ = st(**sig)
        assert t1 == t2 == sig["tau_totref"] and lam == 0.0


def test_delta_p_defaults_to_the_controllers_delta1_delta2_and_can_be_set(stepper):
    # e_s = 0.055 is the middle of [δ_1, δ_2] = [0.01, 0.1] but beyond an explicit δ_pmax = 0.05
    assert stepper(S)(e_s=0.055)[2] == pytest.approx(0.5)
    assert stepper(S)(e_s=0.055, delta1=0.05, delta2=0.06)[2] == pytest.approx(0.5)
    assert stepper(S, delta_pmin_mm=0.0, delta_pmax_mm=0.05)(e_s=0.055)[2] == 0.0


def test_lambda_as_printed_puts_torque_control_on_the_move(stepper):
    st = stepper(S, switching="v", lambda_as_printed=True, tau_trqctrl_permille=TAU)
    assert st(v_traj=0.0, tau_totref=20.0)[:3] == (20.0, 20.0, 0.0)
    st(v_traj=100.0, a_traj=-5.0, tau_totref=20.0)
    assert st(v_traj=100.0, a_traj=-5.0, tau_totref=20.0)[1:] == (-143.0, 1.0, -1.0)


@pytest.mark.parametrize(
    ("mode", "f_sign", "sign"), [("same", 1.0, 1.0), ("opposite", 1.0, -1.0), ("same", -1.0, -1.0)]
)
def test_initial_sign_relative_to_the_disturbance(stepper, mode, f_sign, sign):
    st = stepper(S, initial_sign=mode, tau_trqctrl_permille=TAU)
    for _ in range(3):  # at rest: set at k = 0, then held by eq. 5.5
        t1, t2, lam, sgn = st(f_sign=f_sign, tau_totref=10.0)
        assert (t2, lam, sgn) == (sign * 143.0, 1.0, sign)


def test_initial_sign_without_a_disturbance_stays_zero(stepper):
    assert stepper(S, initial_sign="same")(tau_totref=10.0)[1:] == (10.0, 1.0, 0.0)


def test_params_validation():
    with pytest.raises(ConfigError, match=r"strategy\.thesis\.switching"):
        runner.resolve("step", sets=["strategy.thesis.switching=x"])
    with pytest.raises(ConfigError, match="delta_vmax_mm_s must be > delta_vmin_mm_s"):
        runner.resolve("step", sets=["strategy.thesis.delta_vmin_mm_s=2"])
    with pytest.raises(ConfigError, match="delta_pmax_mm must be > delta_pmin_mm"):
        runner.resolve("step", sets=["strategy.thesis.delta_pmin_mm=0.2", "strategy.thesis.delta_pmax_mm=0.1"])


# --------------------------------------------------------------------------------------- in the closed loop


def _end(experiment="step"):
    return trajectory_end_s(runner.resolve(experiment).trajectory)


@pytest.mark.slow
@pytest.mark.parametrize(("switching", "sign"), [("s", "av"), ("s", "s"), ("v", "av")])
def test_motor2_opposes_at_standstill_and_stays_on_its_flank(run, switching, sign):
    ts, m = run(
        "step", "strategy.name=thesis", f"strategy.thesis.switching={switching}", f"strategy.thesis.sign={sign}"
    )
    rest = ts[ts["t_s"] >= _end() + 0.5]
    assert (rest["lambda"] == 1.0).all()  # full torque control at the stationary point (the text's intent)
    assert (rest["sign_trqctrl"] == -1.0).all()  # opposes the approach of the forward step
    assert (rest["tau_m2_cmd_permille"] == -YAML_TAU).all()
    assert (rest["tau_m1_cmd_permille"] > 0).all()  # motor 1 holds against it
    # both pinions in contact, on opposite flanks, and they never move in their gaps
    assert (rest["contact_m2"] == -1).all() and (rest["contact_m1"] == 1).all()
    assert (rest["in_contact"] == 3).all()
    assert m["settled"]


@pytest.mark.slow
def test_regular_control_along_the_trajectory(run):
    ts, _ = run("step", "strategy.name=thesis", "strategy.thesis.switching=v")
    moving = ts[ts["v_traj_mm_s"].abs() >= 1.0]
    assert (moving["lambda"] == 0.0).all()
    assert (moving["tau_m1_cmd_permille"] == moving["tau_m2_cmd_permille"]).all()


@pytest.mark.slow
def test_lambda_s_switches_by_distance_to_the_end_point(run):
    ts, _ = run("step", "strategy.name=thesis")
    e_s = (ts["s_traj_mm"] - ts["p_mm"]).abs()
    lam = ts["lambda"]
    assert (lam[e_s >= 0.1] == 0.0).all() and (lam[e_s <= 0.01] == 1.0).all()
    mid = (e_s > 0.01) & (e_s < 0.1)
    assert mid.any()
    assert np.allclose(lam[mid], 1.0 - (e_s[mid] - 0.01) / 0.09, atol=1e-9)


@pytest.mark.slow
def test_full_torque_control_at_rest_with_a_weight_keeps_motor2_on_its_flank(run):
    """Chapter 6 weight test at rest: motor 2's pinion stays on the flank its torque pushes it to."""
    for mode, flank in (("same", 1.0), ("opposite", -1.0)):
        ts, _ = run(
            "step",
            "trajectory.kind=hold",
            "simulation.duration_s=3.0",
            "scenario.force_n=140",
            "scenario.t_on_s=1.5",
            "strategy.name=thesis",
            "strategy.thesis.sign=av",
            f"strategy.thesis.initial_sign={mode}",
        )
        # motor 2's torque nudges the resting cart at t = 0 (~20 um, λ_s dips) until motor 1's integral answers
        before = ts[(ts["t_s"] >= 0.05) & (ts["t_s"] < 1.5)]
        assert (before["sign_trqctrl"] == flank).all()
        assert (before["contact_m2"] == flank).all()
        held = ts[(ts["t_s"] >= 1.0) & (ts["t_s"] < 1.5)]
        assert (held["lambda"] == 1.0).all()
        assert (held["tau_m2_cmd_permille"] == flank * YAML_TAU).all()
        assert (held["tau_m1_cmd_permille"] * flank < 0).all()


@pytest.mark.slow
def test_energy_price_of_holding_the_gap(run):
    _, none = run("step", "strategy.name=none")
    _, th = run("step", "strategy.name=thesis")
    assert th["copper_loss_proxy"] > 2 * none["copper_loss_proxy"]
    assert th["mechanical_energy_m1_j"] >= none["mechanical_energy_m1_j"] * 0.9


def test_handover_total_keeps_the_sum_and_feedforward_takes_motor_2s_share():
    from dualmotor_cli.strategies.thesis import tau_m1_handover, tau_m2_eq51

    t, lam, sgn, trq, ff = 80.0, 0.7, -1.0, 144.0, 60.0
    t2 = tau_m2_eq51(t, lam, sgn, trq)
    assert tau_m1_handover(t, t2, lam, sgn, ff, 0.0, 1000.0) == t  # eq. 5.1
    assert tau_m1_handover(t, t2, lam, sgn, ff, 1.0, 1000.0) + t2 == pytest.approx(2 * t)  # the regular demand
    assert tau_m1_handover(t, t2, lam, sgn, ff, 2.0, 1000.0) == pytest.approx(t + lam * ff)
    assert tau_m1_handover(900.0, -300.0, 1.0, -1.0, ff, 1.0, 1000.0) == 1000.0  # clipped at the drives' limit
    # λ = 0: no torque control, nothing to hand over
    assert tau_m1_handover(t, tau_m2_eq51(t, 0.0, sgn, trq), 0.0, sgn, ff, 1.0, 1000.0) == pytest.approx(t)
