"""Offline signal processing of the identification experiments (thesis section 4.3).

The thesis processed its logs with MATLAB's ``hampel``, ``lowpass`` and ``filter`` (MathWorks 2019b), offline
and non-causally so that the delays the filters introduce are compensated.  The equivalents here:

- :func:`hampel`: MATLAB's Hampel identifier in plain numpy -- a sample more than ``n_sigmas`` scaled median
  absolute deviations (MAD x 1.4826) from the median of its centred window is an outlier and is replaced by
  that median; the window is truncated at the ends (as MATLAB does);
- :func:`lowpass_zero_phase`: a Butterworth low-pass run forwards and backwards (``scipy.signal.sosfiltfilt``):
  zero phase, so no delay; MATLAB's ``lowpass`` also compensates its filter's delay;
- :func:`moving_average`: the MA filter ``filter(ones(n)/n, 1, x)`` centred (the causal filter's (n-1)/2-sample
  delay compensated), the window shrinking symmetrically at the ends; plain numpy;
- :func:`derivative`: central differences (``numpy.gradient``);
- :func:`first_order_lowpass`: the causal first-order filter of eq. 4.2, which the thesis used, "heavily",
  for the stationary torque of the friction experiment;
- :func:`fit_piecewise_polynomial`: the friction model's two polynomials that switch at their intersection.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy import signal as sps

from ..constants import SAMPLE_TIME_S

__all__ = [
    "PiecewiseFit",
    "derivative",
    "first_order_lowpass",
    "fit_piecewise_polynomial",
    "hampel",
    "lowpass_zero_phase",
    "moving_average",
    "plot_envelope",
]

_MAD_SCALE = 1.4826  # MAD of a Gaussian sample times this estimates its standard deviation


def hampel(x: np.ndarray, half_window: int = 10, n_sigmas: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """Hampel outlier removal; returns the cleaned signal and the mask of replaced samples.

    Parameters
    ----------
    x : array
        Signal.
    half_window : int
        k: the window holds the sample and k neighbours on each side (MATLAB's ``k``).
    n_sigmas : float
        Threshold in scaled MADs (MATLAB's ``nsigma``).
    """
    x = np.asarray(x, dtype=float)
    k = int(half_window)
    if k < 1 or x.size < 3:
        return x.copy(), np.zeros(x.shape, dtype=bool)
    pad = np.concatenate([np.full(k, np.nan), x, np.full(k, np.nan)])
    win = sliding_window_view(pad, 2 * k + 1)
    med = np.nanmedian(win, axis=1)
    mad = _MAD_SCALE * np.nanmedian(np.abs(win - med[:, None]), axis=1)
    out = np.abs(x - med) > n_sigmas * mad
    y = np.where(out, med, x)
    return y, out


def lowpass_zero_phase(x: np.ndarray, cutoff_hz: float, *, fs_hz: float = 1.0 / SAMPLE_TIME_S, order: int = 4):
    """Zero-phase Butterworth low-pass (forward-backward, so the magnitude response is squared).

    Short signals fall back to a shorter padding; a signal of fewer than 3 samples is returned as it is.
    """
    x = np.asarray(x, dtype=float)
    if x.size < 3:
        return x.copy()
    sos = sps.butter(order, cutoff_hz, btype="low", fs=fs_hz, output="sos")
    padlen = min(3 * (2 * len(sos) + 1), x.size - 1)
    return sps.sosfiltfilt(sos, x, padlen=padlen)


def moving_average(x: np.ndarray, n: int) -> np.ndarray:
    """Centred moving average over ``n`` samples (odd; an even n is made odd by adding one).

    The window shrinks symmetrically near the ends, so the result has no delay and no edge transient.
    """
    x = np.asarray(x, dtype=float)
    n = int(n)
    if n <= 1 or x.size == 0:
        return x.copy()
    if n % 2 == 0:
        n += 1
    h = n // 2
    c = np.concatenate([[0.0], np.cumsum(x)])
    i = np.arange(x.size)
    half = np.minimum(np.minimum(i, x.size - 1 - i), h)
    lo = i - half
    hi = i + half + 1
    return (c[hi] - c[lo]) / (hi - lo)


def derivative(x: np.ndarray, h_s: float = SAMPLE_TIME_S) -> np.ndarray:
    """Time derivative by central differences (one-sided at the ends)."""
    x = np.asarray(x, dtype=float)
    if x.size < 2:
        return np.zeros_like(x)
    return np.gradient(x, h_s)


def first_order_lowpass(x: np.ndarray, omega_rad_s: float, h_s: float = SAMPLE_TIME_S) -> np.ndarray:
    """y(k) = y(k-1) e^{-ω h} + x(k) (1 - e^{-ω h}), y(0) = x(0): the filter of eq. 4.2 (causal)."""
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return x.copy()
    a = float(np.exp(-omega_rad_s * h_s))
    zi = sps.lfilter_zi([1.0 - a], [1.0, -a]) * x[0]
    return sps.lfilter([1.0 - a], [1.0, -a], x, zi=zi)[0]


# ------------------------------------------------------------------------------- piece-wise polynomial


@dataclass(frozen=True)
class PiecewiseFit:
    """Two polynomials (coefficients highest power first) that switch at ``breakpoint``.

    ``poly1`` holds below the breakpoint, ``poly2`` at and above it (eq. 4.7's convention).
    """

    poly1: tuple[float, ...]
    poly2: tuple[float, ...]
    breakpoint: float
    consistent: bool  # the breakpoint is an intersection lying between the two groups of data points
    n_low: int  # data points fitted by polynomial 1
    rms_residual: float

    def __call__(self, v: np.ndarray) -> np.ndarray:
        v = np.asarray(v, dtype=float)
        return np.where(v < self.breakpoint, np.polyval(self.poly1, v), np.polyval(self.poly2, v))


def _polyfit(x: np.ndarray, y: np.ndarray, deg: int) -> np.ndarray:
    """Least-squares polynomial, coefficients highest power first; fitted on a scaled domain (well conditioned)."""
    return np.polynomial.Polynomial.fit(x, y, deg).convert().coef[::-1]


def _intersections(p1: np.ndarray, p2: np.ndarray) -> np.ndarray:
    d = np.polysub(p2, p1)
    d = np.trim_zeros(d, "f")
    if d.size < 2:
        return np.array([])
    r = np.roots(d)
    return np.sort(r[np.abs(r.imag) < 1e-9].real)


def fit_piecewise_polynomial(
    x: np.ndarray, y: np.ndarray, deg1: int = 1, deg2: int = 2, *, min_points: tuple[int, int] | None = None
) -> PiecewiseFit:
    """Least-squares fit of polynomial 1 (degree ``deg1``) below a breakpoint and polynomial 2 above it, the
    breakpoint being their intersection.

    Every split of the sorted data between two distinct x values is tried; both polynomials are fitted and
    their intersections computed.  A split is
    *consistent* when an intersection lies between the last point of the lower group and the first of the upper
    one, so that switching at the intersection reproduces the split (a fixed point of "choose a breakpoint, fit
    both, move the breakpoint to their intersection"; each fit is an SVD least squares on a scaled domain,
    ``numpy.polynomial.Polynomial.fit``).  The consistent split with the smallest total squared
    residual wins; if there is none, the split with the smallest residual, with its breakpoint at the
    intersection nearest the gap between the groups (or the gap's middle without a real intersection), and
    ``consistent = False``.

    Raises
    ------
    ValueError
        Too few distinct x values for two polynomials of these degrees (``min_points`` distinct values each,
        default degree + 2).
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    order = np.argsort(x, kind="stable")
    x, y = x[order], y[order]
    m1, m2 = min_points or (deg1 + 2, deg2 + 2)
    # distinct x values below / from each index: a group needs m distinct abscissae, not m points
    new_x = np.concatenate([[True], x[1:] > x[:-1]])
    n_below = np.concatenate([[0], np.cumsum(new_x)])  # distinct values among x[:i]
    n_total = int(n_below[-1])
    splits = [i for i in range(1, x.size) if new_x[i] and n_below[i] >= m1 and n_total - n_below[i] >= m2]
    if not splits:
        raise ValueError(f"need at least {m1 + m2} distinct speeds for the piece-wise fit, got {n_total}")
    best = None
    for i in splits:
        p1 = _polyfit(x[:i], y[:i], deg1)
        p2 = _polyfit(x[i:], y[i:], deg2)
        sse = float(np.sum((np.polyval(p1, x[:i]) - y[:i]) ** 2) + np.sum((np.polyval(p2, x[i:]) - y[i:]) ** 2))
        roots = _intersections(p1, p2)
        inside = roots[(roots >= x[i - 1]) & (roots <= x[i])]
        consistent = inside.size > 0
        gap_mid = 0.5 * (x[i - 1] + x[i])
        if consistent:
            bp = float(inside[np.argmin(np.abs(inside - gap_mid))])
        else:
            near = roots[(roots >= x[0]) & (roots <= x[-1])]
            bp = float(near[np.argmin(np.abs(near - gap_mid))]) if near.size else gap_mid
        key = (0 if consistent else 1, sse)
        if best is None or key < best[0]:
            best = (key, p1, p2, bp, consistent, i)
    (_, sse), p1, p2, bp, consistent, i = best
    return PiecewiseFit(
        poly1=tuple(float(c) for c in p1),
        poly2=tuple(float(c) for c in p2),
        breakpoint=bp,
        consistent=bool(consistent),
        n_low=int(i),
        rms_residual=float(np.sqrt(sse / x.size)),
    )


def plot_envelope(t, y, max_points: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    """A long signal reduced for plotting: in each of ``max_points / 2`` bins its minimum and maximum, in order.

    A line through these points covers the same pixels as the full signal at any figure width below
    ``max_points / 2`` pixels (each bin's extremes are kept), at a fraction of the drawing cost.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    n = t.size
    if n <= max_points:
        return t, y
    k = int(np.ceil(n / (max_points // 2)))
    m = n // k * k
    tb, yb = t[:m].reshape(-1, k), y[:m].reshape(-1, k)
    rows = np.arange(yb.shape[0])
    i_min, i_max = np.argmin(yb, axis=1), np.argmax(yb, axis=1)
    first, second = np.minimum(i_min, i_max), np.maximum(i_min, i_max)
    tt = np.column_stack([tb[rows, first], tb[rows, second]]).ravel()
    yy = np.column_stack([yb[rows, first], yb[rows, second]]).ravel()
    return np.concatenate([tt, t[m:]]), np.concatenate([yy, y[m:]])
