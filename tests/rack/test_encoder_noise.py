"""Tick-level noise of the linear encoder (rack/encoder_noise.py, read_sensors): statistics, purity, switch."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit
from scipy import stats

from dualmotor_cli import run as runner
from dualmotor_cli.constants import LIN_ENCODER_MM_PER_TICK
from dualmotor_cli.rack import RackParams, rack_numeric
from dualmotor_cli.rack.encoder_noise import counter_hash, splitmix64, standard_normal, uniform_open
from dualmotor_cli.rack.sensors import read_sensors, sensor_zero
from dualmotor_cli.rack.state import RackObservation

S_LIN = LIN_ENCODER_MM_PER_TICK * 1e-3
N = 20000


def _obs(x_c=0.0):
    return RackObservation(x_c, x_c, x_c, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def _readings_ticks(rp, x_c_m, n=N):
    """p [ticks] the encoder reports for a cart standing at ``x_c_m`` over samples 0..n-1."""
    zero = sensor_zero(_obs(0.0), rp)
    return _readings_mm(_obs(float(x_c_m)), rp, zero, n) / LIN_ENCODER_MM_PER_TICK


@njit(cache=True)
def _readings_mm(obs, rp, zero, n):
    # compiled: from Python each sample would unbox the rack tuple
    out = np.empty(n)
    for k in range(n):
        out[k] = read_sensors(obs, rp, zero, k).p_mm
    return out


def test_splitmix64_reference_values():
    """splitmix64 seeded with 0 emits 0xe220a8397b1dcdaf first: its finaliser of the golden-ratio increment."""
    assert int(splitmix64(np.uint64(0x9E3779B97F4A7C15))) == 0xE220A8397B1DCDAF
    assert int(splitmix64(np.uint64(0))) == 0


def test_hash_is_pure_and_separates_seed_sample_and_channel():
    h = counter_hash(3, 17, 0)
    assert counter_hash(3, 17, 0) == h  # no state: the same arguments, the same draw
    others = {counter_hash(4, 17, 0), counter_hash(3, 18, 0), counter_hash(3, 17, 1)}
    assert h not in others and len(others) == 3
    u = uniform_open(np.uint64(0))
    assert 0.0 < u <= 1.0 and uniform_open(np.uint64(2**64 - 1)) == 1.0


def test_standard_normal_is_standard_normal_and_uncorrelated():
    z = np.array([standard_normal(0, k, 0) for k in range(N)])
    se = 1.0 / math.sqrt(N)
    assert abs(z.mean()) < 4 * se
    assert abs(z.std() - 1.0) < 4 * se / math.sqrt(2.0)  # standard error of a normal sample's sd
    assert stats.kstest(z, "norm").pvalue > 1e-3
    assert abs(np.corrcoef(z[:-1], z[1:])[0, 1]) < 4 * se  # sample to sample independent
    w = np.array([standard_normal(1, k, 0) for k in range(N)])
    assert abs(np.corrcoef(z, w)[0, 1]) < 4 * se  # another seed, another sequence


@pytest.mark.parametrize(
    "rms", [0.3, pytest.param(1.0, marks=pytest.mark.slow), pytest.param(2.5, marks=pytest.mark.slow)]
)
def test_readings_of_a_standing_cart_have_the_floored_gaussian_statistics(rms):
    """At 0.37 ticks from a tick edge the reading is floor(0.37 + rms Z): its mean and sd in closed form."""
    rp = rack_numeric(RackParams(encoder_noise_enabled=True, encoder_noise_ticks_rms=rms))
    u = 0.37
    r = _readings_ticks(rp, (1000 + u) * S_LIN) - 1000
    assert np.allclose(r, np.round(r), rtol=0.0, atol=1e-6)  # whole ticks still
    j = np.arange(-20, 21)
    pj = stats.norm.cdf((j + 1 - u) / rms) - stats.norm.cdf((j - u) / rms)  # P(floor(u + rms Z) = j)
    mean = (j * pj).sum()
    sd = math.sqrt((j * j * pj).sum() - mean**2)
    assert abs(r.mean() - mean) < 4 * sd / math.sqrt(N)
    assert abs(r.std() - sd) < 4 * sd / math.sqrt(2 * N)
    if rms >= 1.0:
        assert sd == pytest.approx(math.sqrt(rms**2 + 1.0 / 12.0), rel=0.01)  # Sheppard's correction


@pytest.mark.slow
def test_unquantised_readings_carry_the_set_rms():
    rp = rack_numeric(RackParams(encoder_noise_enabled=True, encoder_noise_ticks_rms=0.5, quantization_enabled=False))
    r = _readings_ticks(rp, 12.3 * S_LIN) - 12.3
    assert abs(r.std() - 0.5) < 4 * 0.5 / math.sqrt(2 * N)
    assert abs(r.mean()) < 4 * 0.5 / math.sqrt(N)


def test_same_seed_same_readings_other_seed_others_and_off_is_noise_free():
    x = 5.5 * S_LIN
    on = dict(encoder_noise_enabled=True, encoder_noise_ticks_rms=1.0)
    a = _readings_ticks(rack_numeric(RackParams(**on, encoder_noise_seed=7)), x, 500)
    b = _readings_ticks(rack_numeric(RackParams(**on, encoder_noise_seed=7)), x, 500)
    c = _readings_ticks(rack_numeric(RackParams(**on, encoder_noise_seed=8)), x, 500)
    np.testing.assert_array_equal(a, b)
    assert np.mean(a != c) > 0.5
    off = _readings_ticks(rack_numeric(RackParams(encoder_noise_ticks_rms=1.0)), x, 500)
    np.testing.assert_allclose(off, 5.0, rtol=1e-12)  # switched off, the magnitude does nothing


def _record(*sets):
    cfg = runner.resolve("limit-cycle", sets=["simulation.duration_s=6", *sets])
    return runner.simulate_run(cfg)[0]


@pytest.mark.slow
def test_closed_loop_off_is_bit_for_bit_on_differs_and_reproduces():
    base = _record()
    bits = base.to_numpy(dtype=float).view(np.int64)
    off = _record("rack.encoder_noise_ticks_rms=1.3", "rack.encoder_noise_seed=5")
    np.testing.assert_array_equal(off.to_numpy(dtype=float).view(np.int64), bits)
    on = _record("rack.encoder_noise_enabled=true")
    assert not np.array_equal(on["p_mm"].to_numpy(), base["p_mm"].to_numpy())
    again = _record("rack.encoder_noise_enabled=true")
    np.testing.assert_array_equal(again.to_numpy(dtype=float).view(np.int64), on.to_numpy(dtype=float).view(np.int64))


@pytest.mark.slow
def test_halving_the_substep_with_noise_on_changes_the_step_metrics_by_less_than_1_percent():
    """The noise is drawn per sample, not per substep, so the integrator still converges (INT rounding off, as in
    tests/test_convergence.py; with it on the settling time moves as it does without noise)."""
    sets = ["rack.encoder_noise_enabled=true", "rack.torque_quantization_enabled=false"]
    m = {n: runner.simulate_run(runner.resolve("step", sets=[f"simulation.substeps={n}", *sets]))[1] for n in (20, 40)}
    for name in ("iae_mm_s", "max_abs_error_mm", "overshoot_mm", "settling_time_s"):
        a, b = m[20][name], m[40][name]
        scale = max(abs(a), abs(b), LIN_ENCODER_MM_PER_TICK if name == "overshoot_mm" else 0.0)
        assert abs(a - b) <= 0.01 * scale, f"{name}: {a} vs {b}"
