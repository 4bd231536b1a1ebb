"""metrics.py: metrics on synthetic time series whose answers are known in closed form, and on simulated runs."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dualmotor_cli import run as runner
from dualmotor_cli.analysis import metrics
from dualmotor_cli.analysis.metrics import (
    THESIS_SETTLING_BAND_MM,
    compute_metrics,
    copper_loss_proxy,
    disturbance_metrics,
    gap_crossings,
    iae_mm_s,
    limit_cycle_metrics,
    mechanical_work_j,
    overshoot_mm,
    settling_time_s,
)
from dualmotor_cli.constants import N_PER_PERMILLE
from dualmotor_cli.trajectories import trajectory_end_s

#: The time-series columns of docs/ARCHITECTURE.md.
COLUMNS = (
    "t_s p_traj_mm v_traj_mm_s a_traj_mm_s2 j_traj_mm_s3 s_traj_mm p_mm p_true_mm p_error_mm v_flt_mm_s "
    "v_totref_mm_s tau_ref_permille tau_fric_permille tau_dyn_permille tau_ff_permille tau_totref_permille "
    "tau_m1_cmd_permille tau_m2_cmd_permille tau_m1_applied_permille tau_m2_applied_permille "
    "tau_m1_meas_permille tau_m2_meas_permille enc_diff_m1_um enc_diff_m2_um gap_pos_m1_um gap_pos_m2_um "
    "contact_m1 contact_m2 in_contact v_m1_mm_s v_m2_mm_s f_ext_n lambda sign_trqctrl"
).split()

H = 1e-3


def frame(duration_s: float = 1.0, h: float = H, **cols) -> pd.DataFrame:
    """A full frame (all documented columns zero) on t = 0, h, ..., duration; ``cols`` override columns.

    Values may be arrays or callables of t.
    """
    n = round(duration_s / h) + 1
    t = np.arange(n) * h
    df = pd.DataFrame({c: np.zeros(n) for c in COLUMNS})
    df["t_s"] = t
    for name, val in cols.items():
        assert name in COLUMNS, name
        df[name] = val(t) if callable(val) else np.broadcast_to(val, t.shape).copy()
    return df


# ------------------------------------------------------------------------------------------------ IAE


def test_iae_constant_error():
    ts = frame(2.0, p_error_mm=0.3)
    assert iae_mm_s(ts) == pytest.approx(0.6, rel=1e-12)
    assert compute_metrics(ts, trajectory_end_s=None)["iae_mm_s"] == pytest.approx(0.6, rel=1e-12)


def test_iae_uses_absolute_value_and_triangle():
    # triangle |e| peaking at 2 at t=1 on [0, 2]: area 2; sign of the error irrelevant
    ts = frame(2.0, p_error_mm=lambda t: -2.0 * (1.0 - np.abs(t - 1.0)))
    assert iae_mm_s(ts) == pytest.approx(2.0, rel=1e-9)


def test_iae_non_uniform_step_uses_t_s():
    t = np.array([0.0, 0.5, 0.6, 2.0])
    ts = frame(0.003, p_error_mm=np.ones(4))
    ts["t_s"] = t
    assert iae_mm_s(ts) == pytest.approx(2.0)


def test_iae_mask_contiguous_and_non_contiguous():
    ts = frame(2.0, p_error_mm=1.0)
    t = ts["t_s"].to_numpy()
    # contiguous [0.5, 1.5]
    assert iae_mm_s(ts, (t >= 0.5 - 1e-9) & (t <= 1.5 + 1e-9)) == pytest.approx(1.0)
    # two stretches [0, 0.5] and [1.5, 2]: the gap between them is not integrated
    mask = (t <= 0.5 + 1e-9) | (t >= 1.5 - 1e-9)
    assert iae_mm_s(ts, mask) == pytest.approx(1.0)
    # an isolated sample contributes nothing
    one = np.zeros(len(ts), dtype=bool)
    one[100] = True
    assert iae_mm_s(ts, one) == 0.0
    # a Series mask works by position
    assert iae_mm_s(ts, pd.Series(mask)) == pytest.approx(1.0)


def test_iae_mask_validation():
    ts = frame(0.01, p_error_mm=1.0)
    with pytest.raises(ValueError):
        iae_mm_s(ts, np.ones(3, dtype=bool))
    with pytest.raises(TypeError):
        iae_mm_s(ts, np.ones(len(ts)))


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.floats(-10, 10, allow_nan=False), min_size=3, max_size=60),
    st.integers(0, 1000),
)
def test_iae_split_is_additive(errors, k_seed):
    ts = frame((len(errors) - 1) * H, p_error_mm=np.array(errors))
    k = k_seed % len(errors)
    idx = np.arange(len(errors))
    left, right = idx <= k, idx >= k  # both contain the boundary sample
    assert iae_mm_s(ts, left) + iae_mm_s(ts, right) == pytest.approx(iae_mm_s(ts), abs=1e-12)


# ---------------------------------------------------------------------------------- errors, settling


def test_max_and_final_error():
    ts = frame(1.0, p_error_mm=lambda t: np.sin(2 * np.pi * t) * 0.5 - 0.1)
    m = compute_metrics(ts, trajectory_end_s=None)
    assert m["max_abs_error_mm"] == pytest.approx(0.6, rel=1e-6)
    assert m["final_error_mm"] == pytest.approx(-0.1, abs=1e-12)
    assert m["samples"] == 1001
    assert m["duration_s"] == pytest.approx(1.0)


@pytest.mark.parametrize("tau", [0.05, 0.2])
def test_settling_exponential(tau):
    e0, band, t_end = 1e-2, 1e-4, 0.5
    ts = frame(3.0, p_error_mm=lambda t: np.where(t < t_end, e0, e0 * np.exp(-(t - t_end) / tau)))
    m = compute_metrics(ts, trajectory_end_s=t_end, settling_band_mm=band)
    assert m["settled"] is True
    assert m["settling_time_s"] == pytest.approx(tau * math.log(e0 / band), abs=H + 1e-12)
    assert m["settling_time_s"] >= tau * math.log(e0 / band) - 1e-12


def test_settling_zero_when_already_inside():
    ts = frame(1.0, p_error_mm=lambda t: np.where(t < 0.5, 1.0, 5e-5))
    m = compute_metrics(ts, trajectory_end_s=0.5)
    assert m["settled"] is True and m["settling_time_s"] == 0.0


def test_settling_never():
    ts = frame(1.0, p_error_mm=lambda t: 1e-3 * np.cos(40 * t))
    m = compute_metrics(ts, trajectory_end_s=0.2)
    assert m["settled"] is False and m["settling_time_s"] is None


def test_settling_leaving_band_again_counts_last_exit():
    # inside from 0.3, a spike at 0.7 s, then inside: settles right after the spike
    def e(t):
        out = np.where(t < 0.3, 1.0, 0.0)
        return np.where(np.isclose(t, 0.7), 1.0, out)

    ts = frame(1.0, p_error_mm=e)
    assert settling_time_s(ts, 0.1) == pytest.approx(0.701 - 0.1)


def test_settling_without_trajectory_end():
    m = compute_metrics(frame(0.1), trajectory_end_s=None)
    assert m["settling_time_s"] is None and m["settled"] is False


def test_settling_end_after_run():
    m = compute_metrics(frame(0.1), trajectory_end_s=5.0)
    assert m["settling_time_s"] is None and m["settled"] is False


# ------------------------------------------------------------------------------------------ overshoot


def _step_trajectory(t, t0=0.2, t1=0.7, p_f=10.0):
    s = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
    p = p_f * s
    v = np.where((t > t0) & (t < t1), p_f / (t1 - t0), 0.0)
    return p, v


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_overshoot_after_step(direction):
    t = np.arange(1501) * H
    p_traj, v = _step_trajectory(t, p_f=10.0 * direction)
    bump = 0.02 * np.exp(-(((t - 0.9) / 0.05) ** 2))  # peak 0.02 mm past the target at t=0.9
    p = p_traj + direction * bump
    ts = frame(1.5, p_traj_mm=p_traj, v_traj_mm_s=v, p_mm=p, p_error_mm=p_traj - p)
    assert overshoot_mm(ts) == pytest.approx(0.02, rel=1e-6)
    assert compute_metrics(ts, trajectory_end_s=0.7)["overshoot_mm"] == pytest.approx(0.02, rel=1e-6)


def test_overshoot_undershoot_is_zero():
    t = np.arange(1501) * H
    p_traj, v = _step_trajectory(t)
    p = p_traj - 0.05 * (t > 0.7)  # stays short of the target
    ts = frame(1.5, p_traj_mm=p_traj, v_traj_mm_s=v, p_mm=p, p_error_mm=p_traj - p)
    assert overshoot_mm(ts) == 0.0


def test_overshoot_ignores_before_first_motion_and_no_motion():
    t = np.arange(1501) * H
    p_traj, v = _step_trajectory(t)
    p = p_traj + 0.5 * (t < 0.2)  # offset only before the motion starts
    ts = frame(1.5, p_traj_mm=p_traj, v_traj_mm_s=v, p_mm=p)
    assert overshoot_mm(ts) == 0.0
    assert overshoot_mm(frame(1.0, p_mm=0.3)) == 0.0


def test_overshoot_each_turning_point_of_back_and_forth():
    # forward to 10 (t 0.1-0.3), hold, back to 0 (t 0.5-0.7), hold
    t = np.arange(1001) * H
    v = np.where((t > 0.1) & (t < 0.3), 50.0, 0.0) + np.where((t > 0.5) & (t < 0.7), -50.0, 0.0)
    p_traj = np.cumsum(v) * H
    p = p_traj.copy()
    p[(t > 0.35) & (t < 0.36)] += 0.01  # forward overshoot 0.01
    p[(t > 0.8) & (t < 0.81)] -= 0.03  # backward overshoot 0.03
    p[(t > 0.9) & (t < 0.91)] += 0.5  # excursion against the last motion: not an overshoot
    ts = frame(1.0, p_traj_mm=p_traj, v_traj_mm_s=v, p_mm=p)
    assert overshoot_mm(ts) == pytest.approx(0.03)


# ------------------------------------------------------------------------------------ torques, gaps


def test_torque_maxima():
    ts = frame(1.0, tau_m1_cmd_permille=lambda t: 300 * np.sin(2 * np.pi * t), tau_m2_cmd_permille=-420.0)
    m = compute_metrics(ts, trajectory_end_s=None)
    assert m["max_abs_torque_m1_permille"] == pytest.approx(300.0, rel=1e-6)
    assert m["max_abs_torque_m2_permille"] == 420.0
    assert m["max_abs_torque_permille"] == 420.0


@pytest.mark.parametrize(
    "seq, expected",
    [
        ([1, 0, 0, -1], 1),
        ([1, 0, 1], 0),
        ([0, 0, 0], 0),
        ([], 0),
        ([-1, -1, 1, 1, 0, -1, 0, 0, 1], 3),
        ([0, 1, 1, 0], 0),
        ([1.0, -1.0, 1.0, -1.0], 3),
    ],
)
def test_gap_crossings(seq, expected):
    assert gap_crossings(seq) == expected


@settings(max_examples=50, deadline=None)
@given(st.lists(st.sampled_from([-1, 1]), max_size=30), st.lists(st.integers(0, 3), max_size=30))
def test_gap_crossings_ignore_inserted_zeros(flanks, zeros):
    plain = gap_crossings(flanks)
    assert plain == sum(a != b for a, b in zip(flanks, flanks[1:], strict=False))
    padded = []
    for i, f in enumerate(flanks):
        padded += [0] * (zeros[i] if i < len(zeros) else 0) + [f]
    assert gap_crossings(padded) == plain


def test_gap_crossings_in_compute_metrics():
    ts = frame(0.005, contact_m1=np.array([1, 0, -1, 0, 1, 1]), contact_m2=np.array([-1, 0, 0, -1, 0, 0]))
    m = compute_metrics(ts, trajectory_end_s=None)
    assert (m["gap_crossings_m1"], m["gap_crossings_m2"]) == (2, 0)
    assert isinstance(m["gap_crossings_m1"], int)


def test_enc_diff_maxima():
    ts = frame(1.0, enc_diff_m1_um=lambda t: -40 * t, enc_diff_m2_um=12.5)
    m = compute_metrics(ts, trajectory_end_s=None)
    assert m["max_abs_enc_diff_m1_um"] == pytest.approx(40.0)
    assert m["max_abs_enc_diff_m2_um"] == 12.5


# ----------------------------------------------------------------------------------- energy proxies


def test_copper_loss_constant_torques():
    ts = frame(2.5, tau_m1_applied_permille=100.0, tau_m2_applied_permille=-30.0)
    expected = (100.0**2 + 30.0**2) * 2.5
    m = compute_metrics(ts, trajectory_end_s=None)
    assert m["copper_loss_proxy_permille2_s"] == pytest.approx(expected)
    assert m["copper_loss_proxy"] == m["copper_loss_proxy_permille2_s"]
    assert copper_loss_proxy(ts) == pytest.approx(expected)


def test_mechanical_work_constant_force_and_speed():
    T, tau1, v1 = 2.0, 200.0, 50.0  # permille, mm/s
    ts = frame(T, tau_m1_applied_permille=tau1, v_m1_mm_s=v1, tau_m2_applied_permille=-100.0, v_m2_mm_s=50.0)
    m = compute_metrics(ts, trajectory_end_s=None)
    w1 = tau1 * N_PER_PERMILLE * v1 / 1000.0 * T
    w2 = -100.0 * N_PER_PERMILLE * 50.0 / 1000.0 * T
    assert m["mechanical_work_m1_j"] == pytest.approx(w1)
    assert m["mechanical_energy_m1_j"] == pytest.approx(w1)
    assert m["mechanical_work_m2_j"] == pytest.approx(w2)  # braking: negative work
    assert m["mechanical_energy_m2_j"] == 0.0  # no regeneration counted


def test_mechanical_energy_positive_part_only():
    # power alternates sign: half the time +P, half -P (piecewise constant, switch at 1 s)
    ts = frame(2.0, tau_m1_applied_permille=100.0, v_m1_mm_s=lambda t: np.where(t < 1.0, 10.0, -10.0))
    p = 100.0 * N_PER_PERMILLE * 0.01
    assert mechanical_work_j(ts, 1) == pytest.approx(0.0, abs=2 * p * H)
    assert mechanical_work_j(ts, 1, positive_only=True) == pytest.approx(p * 1.0, abs=2 * p * H)
    with pytest.raises(ValueError):
        mechanical_work_j(ts, 3)


# ------------------------------------------------------------------------------------------- chatter


def test_chatter_index_after_trajectory_end():
    # smooth before 0.5 s, alternating +-5 (diff magnitude 10) after
    def tau(t):
        k = np.round(t / H).astype(int)
        return np.where(t < 0.5, 100 * t, np.where(k % 2 == 0, 5.0, -5.0))

    ts = frame(1.0, tau_m1_cmd_permille=tau)
    m = compute_metrics(ts, trajectory_end_s=0.5)
    assert m["chatter_index"] == pytest.approx(10.0)
    assert m["chatter_index_m2"] == 0.0
    whole = compute_metrics(ts, trajectory_end_s=None)["chatter_index"]
    assert 0 < whole < 10.0


def test_chatter_none_when_too_few_samples():
    m = compute_metrics(frame(1.0), trajectory_end_s=1.0)  # one sample at/after the end
    assert m["chatter_index"] is None


# ------------------------------------------------------------------------------------------- summary


def test_compute_metrics_json_and_no_nan():
    ts = frame(1.0, p_error_mm=lambda t: 1e-3 * np.exp(-t))
    m = compute_metrics(ts, trajectory_end_s=0.0)
    json.dumps(m, allow_nan=False)
    for k, v in m.items():
        assert v is None or isinstance(v, bool | int | float), k
        assert not (isinstance(v, float) and not math.isfinite(v)), k


def test_non_finite_becomes_none():
    ts = frame(0.01, p_error_mm=np.nan)
    m = compute_metrics(ts, trajectory_end_s=None)
    json.dumps(m, allow_nan=False)
    assert m["iae_mm_s"] is None and m["max_abs_error_mm"] is None


def test_empty_frame_raises():
    ts = frame(1.0).iloc[0:0]
    with pytest.raises(ValueError):
        compute_metrics(ts, trajectory_end_s=None)
    with pytest.raises(ValueError):
        limit_cycle_metrics(ts)
    with pytest.raises(ValueError):
        iae_mm_s(ts)


@pytest.mark.parametrize("missing", ["p_error_mm", "contact_m2", "v_m1_mm_s", "t_s"])
def test_missing_column_raises_keyerror_naming_it(missing):
    ts = frame(0.1).drop(columns=[missing])
    with pytest.raises(KeyError, match=missing):
        compute_metrics(ts, trajectory_end_s=None)


def test_decreasing_time_raises():
    ts = frame(0.003)
    ts["t_s"] = [0.0, 0.002, 0.001, 0.003]
    with pytest.raises(ValueError):
        compute_metrics(ts, trajectory_end_s=None)


# --------------------------------------------------------------------------------------- limit cycle


@pytest.mark.parametrize("amp, freq", [(2e-4, 3.0), (0.05, 17.3)])
def test_limit_cycle_sine(amp, freq):
    ts = frame(4.0, p_mm=lambda t: 1.0 + amp * np.sin(2 * np.pi * freq * t))
    m = limit_cycle_metrics(ts)
    assert m["p_peak_to_peak_mm"] == pytest.approx(2 * amp, rel=1e-3)
    assert m["p_rms_mm"] == pytest.approx(amp / math.sqrt(2), rel=1e-2)
    bin_hz = 1.0 / 4.0
    assert abs(m["dominant_frequency_hz"] - freq) <= bin_hz


def test_limit_cycle_t_from_and_drift():
    # a transient before t=1 and a slow ramp afterwards must not dominate
    def p(t):
        return np.where(t < 1.0, 5.0, 0.01 * t + 1e-3 * np.sin(2 * np.pi * 8.0 * t))

    m = limit_cycle_metrics(frame(5.0, p_mm=p), t_from_s=1.0)
    assert m["samples"] == 4001
    assert abs(m["dominant_frequency_hz"] - 8.0) <= 0.25


def test_limit_cycle_constant_signal():
    for value in (0.0, 3.0):
        m = limit_cycle_metrics(frame(1.0, p_mm=value))
        assert m["p_peak_to_peak_mm"] == 0.0
        assert m["p_rms_mm"] == 0.0
        assert m["dominant_frequency_hz"] is None
        json.dumps(m, allow_nan=False)


def test_limit_cycle_no_samples_after_t_from():
    with pytest.raises(ValueError):
        limit_cycle_metrics(frame(1.0), t_from_s=2.0)


def test_limit_cycle_line_power_of_a_sine_is_one_and_of_noise_small():
    # a sine off the bin grid (3.1 Hz over 4 s = 12.4 bins): its Hann main lobe stays within ±2 bins
    m = limit_cycle_metrics(frame(4.0, p_mm=lambda t: 2e-4 * np.sin(2 * np.pi * 3.1 * t)))
    assert m["line_power_fraction"] == pytest.approx(1.0, abs=2e-3)
    # white noise spreads over the n/2 = 2000 bins: 5 of them hold ~5/2000 of its power (a peak bin a bit more)
    rng = np.random.default_rng(0)
    m = limit_cycle_metrics(frame(4.0, p_mm=rng.normal(0.0, 1e-4, 4001)))
    assert m["line_power_fraction"] < 0.02
    # two lines of equal power: neither holds most of it
    m = limit_cycle_metrics(frame(4.0, p_mm=lambda t: np.sin(2 * np.pi * 3.0 * t) + np.sin(2 * np.pi * 11.0 * t)))
    assert m["line_power_fraction"] == pytest.approx(0.5, abs=0.01)
    assert limit_cycle_metrics(frame(1.0, p_mm=3.0))["line_power_fraction"] is None


def test_torque_reversals_count_sign_changes_outside_the_deadband():
    assert metrics.torque_reversals([5.0, 3.0, -2.0, -4.0, 6.0]) == 2
    assert metrics.torque_reversals([5.0, 0.5, -0.5, 4.0], deadband=1.0) == 0  # a dip through zero is no reversal
    assert metrics.torque_reversals([5.0, 0.0, 0.0, -5.0], deadband=1.0) == 1
    assert metrics.torque_reversals([np.nan, 1.0]) == 0 and metrics.torque_reversals([]) == 0


def test_high_frequency_error_rms_passes_a_rattle_and_not_a_slow_error():
    # a 100 Hz oscillation of amplitude A: a 51 ms moving average keeps ~nothing of it, the RMS is ~A/sqrt(2)
    ts = frame(2.0, p_error_mm=lambda t: 1e-2 * np.sin(2 * np.pi * 100.0 * t))
    assert metrics.high_frequency_error_rms_mm(ts) == pytest.approx(1e-2 / math.sqrt(2), rel=0.03)
    # a 0.5 Hz error of the same amplitude is the loop following, not an oscillation: nearly all of it removed
    ts = frame(2.0, p_error_mm=lambda t: 1e-2 * np.sin(2 * np.pi * 0.5 * t))
    assert metrics.high_frequency_error_rms_mm(ts) < 1e-2 * 0.01
    ramp = frame(2.0, p_error_mm=lambda t: 3.0 * t)  # a straight line: the moving average is exact
    assert metrics.high_frequency_error_rms_mm(ramp) == pytest.approx(0.0, abs=1e-12)
    assert metrics.high_frequency_error_rms_mm(frame(0.1)) is None  # shorter than three windows


def test_pushback_is_the_largest_retreat_against_the_motion_after_torque_control_starts():
    # moves forwards until t = 1, lambda rises at t = 1.2; the cart creeps on to +5 um then falls back to +2 um
    def v(t):
        return np.where(t < 1.0, 10.0, 0.0)

    def p(t):
        return 10.0 + np.where(
            t < 1.5, 5e-3 * np.clip(t - 1.2, 0, None) / 0.3, 5e-3 - 3e-3 * np.clip(t - 1.5, 0, 0.1) / 0.1
        )

    ts = frame(3.0, v_traj_mm_s=v, p_mm=p, **{"lambda": lambda t: (t >= 1.2).astype(float)})
    assert metrics.pushback_mm(ts, 0.5) == pytest.approx(3e-3, rel=1e-6)
    assert metrics.pushback_mm(ts, 0.2) == 0.0  # within 0.2 s of the switch it only moved on
    backwards = frame(3.0, v_traj_mm_s=lambda t: -v(t), p_mm=lambda t: -p(t), **{"lambda": lambda t: (t >= 1.2) * 1.0})
    assert metrics.pushback_mm(backwards, 0.5) == pytest.approx(3e-3, rel=1e-6)  # the motion's sign is taken
    assert metrics.pushback_mm(frame(3.0, v_traj_mm_s=v), 0.5) is None  # torque control never starts
    # λ_v is 1 at rest and fades out as the trajectory launches: torque control starts at its rise at t = 1.2,
    # not at the launch (where the cart only moves on)
    fading = frame(
        3.0, v_traj_mm_s=v, p_mm=p, **{"lambda": lambda t: np.where(t < 0.05, 1.0 - t / 0.05, 0.0) + (t >= 1.2)}
    )
    assert metrics.pushback_mm(fading, 0.5) == pytest.approx(3e-3, rel=1e-6)


# --------------------------------------------------------------------------------------- disturbance


def test_disturbance_bump():
    # force on at 1 s: error jumps to 0.02 and decays with tau_a; off at 3 s: error -0.01, tau_r
    t_on, t_off, band = 1.0, 3.0, 1e-4
    tau_a, tau_r, e_a, e_r = 0.1, 0.05, 0.02, -0.01

    def err(t):
        applied = np.where((t >= t_on) & (t < t_off), e_a * np.exp(-(t - t_on) / tau_a), 0.0)
        removed = np.where(t >= t_off, e_r * np.exp(-(t - t_off) / tau_r), 0.0)
        return applied + removed

    ts = frame(5.0, p_error_mm=err, contact_m1=lambda t: np.where((t > t_off) & (t < t_off + 0.01), -1, 1))
    m = disturbance_metrics(ts, t_on, t_off, band_mm=band)
    assert m["applied_max_abs_error_mm"] == pytest.approx(e_a)
    assert m["removed_max_abs_error_mm"] == pytest.approx(abs(e_r))
    assert m["applied_settled"] and m["removed_settled"]
    assert m["applied_settling_time_s"] == pytest.approx(tau_a * math.log(e_a / band), abs=H)
    assert m["removed_settling_time_s"] == pytest.approx(tau_r * math.log(abs(e_r) / band), abs=H)
    assert (m["applied_gap_crossings_m1"], m["removed_gap_crossings_m1"]) == (0, 2)
    json.dumps(m, allow_nan=False)


def test_disturbance_not_settled_within_window():
    t_on, t_off = 0.5, 1.0
    ts = frame(2.0, p_error_mm=lambda t: np.where(t >= t_on, 0.01 * np.exp(-(t - t_on) / 1.0), 0.0))
    m = disturbance_metrics(ts, t_on, t_off)
    assert m["applied_settled"] is False and m["applied_settling_time_s"] is None
    assert m["removed_settled"] is False and m["removed_settling_time_s"] is None


def test_disturbance_bad_window():
    with pytest.raises(ValueError):
        disturbance_metrics(frame(1.0), 0.5, 0.5)


# ------------------------------------------------------------------------------- the switching region


def _simulate(experiment, *sets):
    return runner.simulate_run(runner.resolve(experiment, sets=list(sets)))


def synthetic_frame():
    """A reference that launches, moves, decelerates onto s_traj = 10 mm and rests there (1 ms samples)."""
    v = [0.0, 0.5, 5.0, 4.0, 3.0, 2.0, 0.8, 0.3, 0.0, 0.0, 0.0]
    a = [1.0, 1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, 0.0, 0.0, 0.0]
    p = [0.0, 0.0, 9.5, 9.7, 9.85, 9.95, 9.98, 9.99, 10.0, 10.0, 10.0]
    e = [0.0, 1.0, -2.0, 3.0, -4.0, 5.0, -6.0, 7.0, -8.0, 9.0, -10.0]
    return pd.DataFrame(
        {
            "t_s": np.arange(11) * 1e-3,
            "v_traj_mm_s": v,
            "a_traj_mm_s2": a,
            "p_traj_mm": p,
            "s_traj_mm": [10.0] * 11,
            "p_error_mm": e,
        }
    )


def test_switching_region_is_where_lambda_and_sign_av_of_the_reference_are_nonzero():
    ts = synthetic_frame()
    mask = metrics.switching_region_mask(ts, delta_v_mm_s=1.0, delta_p_mm=0.1)
    # sample 0-1: |v| < 1 but launching (sign/av 0); 2: decelerating but 0.5 mm away and at 5 mm/s;
    # 3: |s - p| = 0.3; 4: 0.15; 5: 0.05 -> in; 6-7: |v| < 1 too; 8-10: at rest, sign/av held -> in
    assert mask.tolist() == [False] * 5 + [True] * 6


def test_region_iae_matches_a_hand_computation():
    ts = synthetic_frame()
    mask = metrics.switching_region_mask(ts)
    e = np.abs(ts["p_error_mm"].to_numpy())
    hand = sum(0.5 * (e[k] + e[k + 1]) * 1e-3 for k in range(5, 10))
    assert metrics.iae_mm_s(ts, mask) == pytest.approx(hand, rel=1e-12)
    # widening by 2 ms on both sides takes samples 3 and 4 in (and nothing beyond the run's end)
    wide = metrics.switching_region_mask(ts, margin_s=2e-3)
    assert wide.tolist() == [False] * 3 + [True] * 8


@pytest.mark.slow
def test_region_of_the_figure_6_2_step_starts_where_p_traj_is_within_delta2_of_p_f():
    ts, m = _simulate("step", "simulation.duration_s=4")
    end = 3.2052577  # the step's duration (trajectories: case 3)
    assert end - 0.13 < m["region_start_s"] < end - 0.12
    assert m["region_duration_s"] == pytest.approx(4.0 - m["region_start_s"], abs=1e-9)
    mask = metrics.switching_region_mask(ts)
    assert m["region_iae_mm_s"] == pytest.approx(metrics.iae_mm_s(ts, mask))


@pytest.mark.slow
def test_region_of_the_cosine_is_the_approach_to_each_turning_point():
    ts, m = _simulate("cosine", "simulation.duration_s=3.2")
    mask = metrics.switching_region_mask(ts)
    t = ts["t_s"].to_numpy()
    starts, ends = t[1:][np.diff(mask.astype(int)) == 1], t[:-1][np.diff(mask.astype(int)) == -1]
    assert starts.tolist() == pytest.approx([1.478, 2.978])
    assert ends.tolist() == pytest.approx([1.500, 3.000])  # the turning point is the last sample of each stretch


# ---------------------------------------------------------------------------- stiffness, backlash traversal


def test_stiffness_metrics_on_a_linear_spring():
    t = np.arange(0, 2.001, 1e-3)
    f = np.clip(t - 1.0, 0, None) * 100.0
    ts = pd.DataFrame(
        {"t_s": t, "f_ext_n": f, "p_traj_mm": 0.0, "p_mm": f / 20.0 * 1e-3, "contact_m1": 1, "contact_m2": -1}
    )
    m = metrics.stiffness_metrics(ts, 1.0, 2.0)
    assert m["stiffness_n_per_um"] == pytest.approx(20.0)
    assert m["stiffness_secant_n_per_um"] == pytest.approx(20.0)
    assert m["stiffness_max_deflection_um"] == pytest.approx(5.0)
    assert m["stiffness_gap_crossings_m1"] == 0


def test_backlash_traversal_metrics_reset_at_t_on():
    t = np.arange(0, 3.0, 1e-3)
    e1 = np.where(t < 1.0, 7.0, np.where(t < 2.0, 7.0 + 250.0, 7.0 + 1.0))
    ts = pd.DataFrame({"t_s": t, "enc_diff_m1_um": e1, "enc_diff_m2_um": 3.0, "lambda": 1.0, "sign_trqctrl": -1.0})
    m = metrics.backlash_traversal_metrics(ts, 1.0, 2.0, (256.9, 163.4))
    assert m["applied_enc_diff_m1_excursion_um"] == pytest.approx(250.0)
    assert m["applied_traversed_m1"] and not m["applied_traversed_m2"]
    assert m["removed_enc_diff_m1_end_um"] == pytest.approx(1.0) and m["sign_trqctrl_changes"] == 0


# ------------------------------------------------------------------------------- the configured band


def _settling_by_hand(t, err, t_from, band):
    """First sample from t_from on after which |err| stays within band, minus t_from (None if the last is out)."""
    after = t >= t_from
    outside = np.flatnonzero(after & (np.abs(err) > band))
    if outside.size == 0:
        return 0.0
    if outside[-1] == t.size - 1:
        return None
    return float(t[outside[-1] + 1] - t_from)


@pytest.mark.slow
def test_the_configured_settling_band_reaches_the_step_settling_time():
    """analysis.settling_band_mm sets settling_time_s (it used to be 1e-4 mm whatever the configuration said)."""
    ts, m_thesis = runner.simulate_run(runner.resolve("step", sets=["simulation.duration_s=5"]))
    t, err = ts["t_s"].to_numpy(), ts["p_error_mm"].to_numpy()
    t_end = trajectory_end_s(runner.resolve("step").trajectory)
    assert m_thesis["settling_time_s"] == _settling_by_hand(t, err, t_end, THESIS_SETTLING_BAND_MM)
    seen = {THESIS_SETTLING_BAND_MM: m_thesis["settling_time_s"]}
    for band in (2e-5, 4e-4):
        cfg = runner.resolve("step", sets=[f"analysis.settling_band_mm={band}", "simulation.duration_s=5"])
        ts_b, m = runner.simulate_run(cfg)
        assert ts_b.equals(ts)  # the band is analysis only: the run is the same
        assert m["settled"] and m["settling_time_s"] == _settling_by_hand(t, err, t_end, band)
        seen[band] = m["settling_time_s"]
    # a narrower band is reached later: 2e-5 mm (about one encoder tick) > 1e-4 mm > 4e-4 mm, all after the step's end
    assert seen[2e-5] > seen[1e-4] > seen[4e-4] > 0.0


def test_velocity_overshoot_is_the_peak_past_the_reference_in_percent():
    """A second-order step response v(t) = v (1 - e^{-ζωt}(cos ω_d t + ζ/sqrt(1-ζ²) sin ω_d t)) overshoots by
    exp(-π ζ / sqrt(1 - ζ²)) in closed form; a first-order one (and a negative step's mirror image) by nothing."""
    t = np.arange(0.0, 1.0, 1e-4)
    zeta, omega = 0.3, 60.0
    wd = omega * math.sqrt(1 - zeta**2)
    shape = 1 - np.exp(-zeta * omega * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t))
    closed = 100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    for v in (20.0, -150.0):
        ts = pd.DataFrame({"t_s": t, "v_flt_mm_s": v * shape})
        assert metrics.velocity_overshoot_pct(ts, v) == pytest.approx(closed, rel=1e-3)
    first_order = pd.DataFrame({"t_s": t, "v_flt_mm_s": -50.0 * (1 - np.exp(-30 * t))})
    assert metrics.velocity_overshoot_pct(first_order, -50.0) == 0.0
    assert metrics.velocity_overshoot_pct(first_order, 0.0) is None


def test_regulator_torque_windows_are_the_rms_of_tau_ref_in_each_window():
    from dualmotor_cli.analysis.metrics import regulator_torque_windows_permille

    t = np.arange(0, 3.0, 0.001)
    v = np.where((t >= 0.5) & (t <= 2.0), 10.0, 0.0)  # moves from 0.5 s to 2.0 s
    reg = np.where(t < 0.65, 3.0, -4.0)  # 3 for the launch window's first half, -4 after
    ff = 50.0 * np.sin(t)
    ts = pd.DataFrame({"t_s": t, "v_traj_mm_s": v, "tau_totref_permille": ff + reg, "tau_ff_permille": ff})
    m = regulator_torque_windows_permille(ts)
    sel = (t >= 0.5 - 1e-12) & (t <= 0.8 + 1e-12)
    assert m["launch_regulator_torque_rms_permille"] == pytest.approx(np.sqrt(np.mean(reg[sel] ** 2)), rel=1e-9)
    assert 3.0 < m["launch_regulator_torque_rms_permille"] < 4.0
    assert m["arrival_regulator_torque_rms_permille"] == pytest.approx(4.0, rel=1e-9)
    still = ts.assign(v_traj_mm_s=np.where(t >= 0.5, 10.0, 0.0))  # never arrives
    assert regulator_torque_windows_permille(still)["arrival_regulator_torque_rms_permille"] is None
    rest = ts.assign(v_traj_mm_s=0.0)
    assert regulator_torque_windows_permille(rest) == {
        "launch_regulator_torque_rms_permille": None,
        "arrival_regulator_torque_rms_permille": None,
    }
