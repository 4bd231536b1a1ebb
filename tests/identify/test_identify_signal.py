"""Offline processing of the identification: Hampel, zero-phase low-pass, moving average, piece-wise fit."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dualmotor_cli.identify.signal import (
    derivative,
    first_order_lowpass,
    fit_piecewise_polynomial,
    hampel,
    lowpass_zero_phase,
    moving_average,
)


def test_hampel_replaces_spikes_by_the_window_median_and_leaves_the_rest():
    rng = np.random.default_rng(0)
    t = np.arange(2000) * 1e-3
    x = np.sin(2 * np.pi * t) + 0.01 * rng.standard_normal(t.size)
    spikes = [100, 700, 1500]
    y = x.copy()
    y[spikes] += 5.0
    clean, out = hampel(y, half_window=10, n_sigmas=3.0)
    assert set(spikes) <= set(np.flatnonzero(out))
    assert out.sum() < 40  # only a few Gaussian tail samples besides the spikes
    assert np.max(np.abs(clean[spikes] - x[spikes])) < 0.05
    np.testing.assert_array_equal(clean[~out], y[~out])


def test_zero_phase_lowpass_has_no_delay_and_removes_high_frequencies():
    t = np.arange(4000) * 1e-3
    slow = np.sin(2 * np.pi * 2.0 * t)
    y = lowpass_zero_phase(slow + 0.5 * np.sin(2 * np.pi * 200.0 * t), 20.0)
    mid = slice(500, 3500)
    assert np.max(np.abs(y[mid] - slow[mid])) < 2e-3  # no lag, 200 Hz gone
    # the peak of the slow sine stays where it was
    assert abs(int(np.argmax(y[:600])) - int(np.argmax(slow[:600]))) <= 1


def test_centred_moving_average_has_no_delay_and_keeps_constants():
    ramp = np.arange(100.0)
    np.testing.assert_allclose(moving_average(ramp, 21), ramp)  # symmetric window: exact on a line
    np.testing.assert_allclose(moving_average(np.full(50, 3.0), 7), 3.0)
    x = np.zeros(41)
    x[20] = 21.0
    y = moving_average(x, 21)
    assert y[10] == pytest.approx(1.0) and y[30] == pytest.approx(1.0) and y[9] == 0.0
    assert moving_average(ramp, 4)[50] == pytest.approx(50.0)  # even n made odd


def test_derivative_and_first_order_lowpass():
    t = np.arange(1000) * 1e-3
    np.testing.assert_allclose(derivative(3 * t**2)[1:-1], 6 * t[1:-1], atol=1e-9)
    x = np.r_[np.zeros(1), np.ones(999)]
    y = first_order_lowpass(x, 100.0)
    a = np.exp(-100.0 * 1e-3)
    ref = np.zeros_like(x)
    for k in range(1, x.size):
        ref[k] = ref[k - 1] * a + x[k] * (1 - a)
    np.testing.assert_allclose(y, ref, atol=1e-12)


def test_piecewise_fit_recovers_two_polynomials_switching_at_their_intersection():
    p1 = (-3.4, 65.1)
    p2 = (-0.000233, 0.345, 47.7)
    v = np.array([0.5, 1, 1.5, 2, 2.5, 3, 3.5, 4, 5, 6, 8, 10, 20, 50, 100, 150, 200.0])
    y = np.where(v < 4.65, np.polyval(p1, v), np.polyval(p2, v))
    fit = fit_piecewise_polynomial(np.r_[v, v], np.r_[y, y])
    np.testing.assert_allclose(fit.poly1, p1, rtol=1e-9)
    np.testing.assert_allclose(fit.poly2, p2, rtol=1e-9)
    roots = np.roots(np.polysub(p2, p1))
    bp = roots[(roots > 4) & (roots < 5)].real[0]
    assert fit.breakpoint == pytest.approx(bp, rel=1e-9)
    assert fit.consistent and fit.n_low == 16
    # continuous at the breakpoint
    assert np.polyval(fit.poly1, fit.breakpoint) == pytest.approx(np.polyval(fit.poly2, fit.breakpoint))


@pytest.mark.slow
@settings(max_examples=40, deadline=None)
@given(
    slope=st.floats(-6.0, -1.0),
    c2=st.floats(-4e-4, 0.0),
    c1=st.floats(0.1, 0.6),
    c0=st.floats(30.0, 60.0),
    bp=st.floats(3.2, 7.5),
)
def test_piecewise_fit_property(slope, c2, c1, c0, bp):
    """For any such continuous model sampled on the grid, the fit gives it back (breakpoint between points)."""
    p2 = (c2, c1, c0)
    p1 = (slope, np.polyval(p2, bp) - slope * bp)
    v = np.array([0.5, 1, 1.5, 2, 2.5, 3, 8, 10, 15, 20, 50, 100, 150, 200.0])
    y = np.where(v < bp, np.polyval(p1, v), np.polyval(p2, v))
    fit = fit_piecewise_polynomial(v, y)
    assert fit.consistent
    np.testing.assert_allclose(fit(v), y, rtol=1e-7, atol=1e-7)


def test_piecewise_fit_needs_enough_distinct_speeds():
    with pytest.raises(ValueError, match="distinct speeds"):
        fit_piecewise_polynomial(np.r_[1.0, 1.0, 2.0, 3.0, 3.0, 4.0], np.ones(6))
