"""Metrics computed from a run's time series (thesis chapter 6): a DataFrame, or the core's record by column name
(:class:`dualmotor_cli.sim.Record`, which spares a run pandas); either is read only as ``ts[name]``.

Every function here is pure: it reads the columns documented in ``docs/ARCHITECTURE.md`` (one row per
controller sample) and returns plain Python values that can be written to JSON as they are: ``float``,
``int``, ``bool`` or ``None`` where a metric is undefined.  A NaN or infinite result (e.g. from a run that
diverged) is reported as ``None``, never as NaN.

Time is always taken from the ``t_s`` column; no sample step is assumed.  Integrals use the trapezoid rule
on ``t_s``.  The precise definition of every metric is in ``docs/metrics.md``.

Conventions shared by all functions:

- an empty frame raises :class:`ValueError`, a missing column raises :class:`KeyError` naming it, a ``t_s``
  column that decreases somewhere raises :class:`ValueError`;
- a *mask* is a boolean array (or Series, taken by position) with one entry per sample; a region integral
  integrates only over the sampling intervals whose *both* end samples are in the mask, so a mask made of
  several separate stretches integrates each stretch and skips the gaps between them;
- "within the band" means ``|p_error_mm| <= band`` (inclusive).

(One topic, ~680 lines: the metrics of one time series, which share these conventions and their private
helpers -- column checks, masks, the trapezoid, settling; the chapter-6 metrics of a run that compose them are
:mod:`.run_metrics`.)
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # a frame is read by column name only: a run's metrics need no pandas (sim.Record)
    import pandas as pd

from dualmotor_cli import constants as _constants
from dualmotor_cli.analysis.numbers import finite_or_none
from dualmotor_cli.constants import N_PER_PERMILLE

__all__ = [
    "COMPUTE_METRICS_COLUMNS",
    "THESIS_SETTLING_BAND_MM",
    "compute_metrics",
    "copper_loss_proxy",
    "copper_loss_proxy_permille2_s",
    "backlash_traversal_metrics",
    "column",
    "disturbance_metrics",
    "gap_crossings",
    "high_frequency_error_rms_mm",
    "iae_mm_s",
    "limit_cycle_metrics",
    "mechanical_work_j",
    "overshoot_mm",
    "pushback_mm",
    "require_columns",
    "settling_time_s",
    "stiffness_metrics",
    "switching_region_mask",
    "torque_reversals",
]

#: Columns :func:`compute_metrics` reads.
COMPUTE_METRICS_COLUMNS: tuple[str, ...] = (
    "t_s",
    "p_traj_mm",
    "v_traj_mm_s",
    "p_mm",
    "p_error_mm",
    "tau_m1_cmd_permille",
    "tau_m2_cmd_permille",
    "tau_m1_applied_permille",
    "tau_m2_applied_permille",
    "enc_diff_m1_um",
    "enc_diff_m2_um",
    "contact_m1",
    "contact_m2",
    "v_m1_mm_s",
    "v_m2_mm_s",
)

_MOTORS = (1, 2)

# The thesis's settling band (section 6.2) lives in constants; runs take theirs from analysis.settling_band_mm.
THESIS_SETTLING_BAND_MM = _constants.THESIS_SETTLING_BAND_MM


# ----------------------------------------------------------------------------------------------- helpers


def require_columns(ts: pd.DataFrame, columns: Iterable[str]) -> None:
    """Check that ``ts`` is a non-empty frame holding ``columns``.

    Raises
    ------
    ValueError
        If ``ts`` has no rows.
    KeyError
        Naming the first missing column.
    """
    for col in columns:
        if col not in ts.columns:
            raise KeyError(f"time series lacks column {col!r}")
    if len(ts) == 0:
        raise ValueError("time series is empty (no samples)")


def _time(ts: pd.DataFrame) -> np.ndarray:
    t = _col(ts, "t_s")
    if t.size > 1 and np.any(np.diff(t) < 0):
        raise ValueError("t_s is not non-decreasing")
    return t


def column(ts: pd.DataFrame, name: str) -> np.ndarray:
    """The column ``name`` of a DataFrame or a :class:`~dualmotor_cli.sim.Record` as a float array (a view)."""
    return np.asarray(ts[name], dtype=float)


_col = column


def _as_mask(mask: Any, n: int) -> np.ndarray:
    if mask is None:
        return np.ones(n, dtype=bool)
    m = np.asarray(mask)
    if m.dtype != bool:
        raise TypeError(f"mask must be boolean, got dtype {m.dtype}")
    if m.shape != (n,):
        raise ValueError(f"mask has shape {m.shape}, expected ({n},)")
    return m


def _trapezoid(t: np.ndarray, y: np.ndarray, mask: np.ndarray | None = None) -> float:
    """∫ y dt by the trapezoid rule over intervals whose both end samples are in ``mask``."""
    if t.size < 2:
        return 0.0
    seg = 0.5 * (y[:-1] + y[1:]) * np.diff(t)
    if mask is not None:
        seg = seg[mask[:-1] & mask[1:]]
    return float(np.sum(seg))


def _max_abs(y: np.ndarray) -> float | None:
    return finite_or_none(np.max(np.abs(y))) if y.size else None


def _settling(
    t: np.ndarray, err: np.ndarray, t_start: float, t_stop: float | None, band: float
) -> tuple[float | None, bool]:
    """Settling time of ``err`` into ``|err| <= band`` within the window ``t_start <= t < t_stop``.

    ``t*`` is the first sample time in the window from which every later sample of the window is within
    the band.  Returns ``(t* - t_start, True)``, ``(0.0, True)`` when every sample of the window is within
    the band, and ``(None, False)`` when the last sample of the window is outside the band, the window has
    no samples, or the error is not finite.
    """
    win = t >= t_start
    if t_stop is not None:
        win &= t < t_stop
    idx = np.flatnonzero(win)
    if idx.size == 0:
        return None, False
    e = err[idx]
    outside = ~(np.abs(e) <= band)  # NaN counts as outside
    if not outside.any():
        return 0.0, True
    last_out = int(np.flatnonzero(outside)[-1])
    if last_out == idx.size - 1:
        return None, False
    return float(t[idx[last_out + 1]] - t_start), True


def _rms_diff(y: np.ndarray) -> float | None:
    if y.size < 2:
        return None
    return finite_or_none(np.sqrt(np.mean(np.diff(y) ** 2)))


# ------------------------------------------------------------------------------------ reusable metrics


def iae_mm_s(ts: pd.DataFrame, mask: Sequence[bool] | np.ndarray | pd.Series | None = None) -> float:
    """Integrated absolute position error ∫|p_error_mm| dt [mm·s].

    Parameters
    ----------
    ts : DataFrame
        Time series with ``t_s`` [s] and ``p_error_mm`` [mm].
    mask : boolean array-like, optional
        Samples of the region to integrate over (by position).  Only sampling intervals whose both end
        samples are in the mask count, so non-contiguous masks integrate each stretch separately.
        ``None`` integrates the whole run.

    Returns
    -------
    float
        Trapezoid integral of ``|p_error_mm|`` over ``t_s`` [mm·s]; 0.0 for a single sample.
    """
    require_columns(ts, ("t_s", "p_error_mm"))
    t = _time(ts)
    m = _as_mask(mask, t.size)
    return _trapezoid(t, np.abs(_col(ts, "p_error_mm")), m)


def copper_loss_proxy_permille2_s(
    ts: pd.DataFrame, mask: Sequence[bool] | np.ndarray | pd.Series | None = None
) -> float:
    """Copper-loss proxy ∫(τ_m1,applied² + τ_m2,applied²) dt [permille²·s].

    Proportional to the resistive loss in both motors (torque ∝ current).  ``mask`` as in
    :func:`iae_mm_s`.
    """
    require_columns(ts, ("t_s", "tau_m1_applied_permille", "tau_m2_applied_permille"))
    t = _time(ts)
    m = _as_mask(mask, t.size)
    y = _col(ts, "tau_m1_applied_permille") ** 2 + _col(ts, "tau_m2_applied_permille") ** 2
    return _trapezoid(t, y, m)


#: Alias of :func:`copper_loss_proxy_permille2_s`.
copper_loss_proxy = copper_loss_proxy_permille2_s


def mechanical_work_j(
    ts: pd.DataFrame,
    motor: int,
    *,
    positive_only: bool = False,
    mask: Sequence[bool] | np.ndarray | pd.Series | None = None,
) -> float:
    """Mechanical work of one motor on the rack ∫F·v dt [J].

    ``F = tau_m<motor>_applied_permille · N_PER_PERMILLE`` [N] and ``v = v_m<motor>_mm_s / 1000`` [m/s]
    (rack-equivalent motor speed).  With ``positive_only`` the integrand is ``max(0, F·v)``: the energy
    the motor delivers, counting no regeneration.  ``mask`` as in :func:`iae_mm_s`.
    """
    if motor not in _MOTORS:
        raise ValueError(f"motor must be 1 or 2, got {motor!r}")
    tau_col, v_col = f"tau_m{motor}_applied_permille", f"v_m{motor}_mm_s"
    require_columns(ts, ("t_s", tau_col, v_col))
    t = _time(ts)
    m = _as_mask(mask, t.size)
    power_w = _col(ts, tau_col) * N_PER_PERMILLE * _col(ts, v_col) * 1e-3
    if positive_only:
        power_w = np.maximum(power_w, 0.0)
    return _trapezoid(t, power_w, m)


def gap_crossings(contact: Sequence[float] | np.ndarray | pd.Series) -> int:
    """Number of flank changes in a ``contact_m*`` sequence.

    Zeros (pinion free in the gap) are dropped, then the changes of sign between consecutive remaining
    values are counted: ``+1, 0, 0, -1`` is one crossing, ``+1, 0, +1`` is none.
    """
    s = np.sign(np.asarray(contact, dtype=float))
    s = s[np.isfinite(s) & (s != 0)]
    if s.size < 2:
        return 0
    return int(np.count_nonzero(s[1:] != s[:-1]))


def overshoot_mm(ts: pd.DataFrame, *, delta_v_mm_s: float = 1e-10) -> float:
    """Largest excursion past the reference at a stationary point of the trajectory [mm].

    A sample is *stationary after a motion* when ``|v_traj_mm_s| < delta_v_mm_s`` and some earlier sample
    had ``|v_traj_mm_s| >= delta_v_mm_s``; for it, ``d`` is the sign of ``v_traj_mm_s`` at the latest such
    earlier (moving) sample.  The overshoot is ``max(0, max d·(p_mm - p_traj_mm))`` over these samples;
    0.0 if the trajectory never moves.  For a repeating trajectory every turning point that is sampled as
    stationary contributes.
    """
    require_columns(ts, ("t_s", "v_traj_mm_s", "p_mm", "p_traj_mm"))
    v = _col(ts, "v_traj_mm_s")
    moving = np.abs(v) >= delta_v_mm_s
    idx = np.where(moving, np.arange(v.size), -1)
    last_moving = np.maximum.accumulate(idx)
    cand = ~moving & (last_moving >= 0)
    if not cand.any():
        return 0.0
    d = np.sign(v[last_moving[cand]])
    exc = d * (_col(ts, "p_mm")[cand] - _col(ts, "p_traj_mm")[cand])
    val = finite_or_none(np.max(exc))
    return 0.0 if val is None else max(0.0, val)


def settling_time_s(
    ts: pd.DataFrame, t_from_s: float, *, band_mm: float = THESIS_SETTLING_BAND_MM, t_to_s: float | None = None
) -> float | None:
    """Settling time of ``p_error_mm`` into ``|p_error_mm| <= band_mm`` measured from ``t_from_s`` [s].

    Considers the samples with ``t_from_s <= t_s < t_to_s`` (to the end of the run if ``t_to_s`` is None).
    ``t*`` is the first of them from which every later one is within the band; the result is
    ``t* - t_from_s``, 0.0 if all of them are within the band, None if the last of them is outside (the
    error has not settled inside the window) or the window holds no sample.
    """
    require_columns(ts, ("t_s", "p_error_mm"))
    return _settling(_time(ts), _col(ts, "p_error_mm"), t_from_s, t_to_s, band_mm)[0]


# ------------------------------------------------------------------------------------------- summaries


def compute_metrics(
    ts: pd.DataFrame,
    *,
    trajectory_end_s: float | None,
    settling_band_mm: float = THESIS_SETTLING_BAND_MM,
    delta_v_mm_s: float = 1e-10,
) -> dict:
    """All scalar metrics of one run.

    Parameters
    ----------
    ts : DataFrame
        Time series with at least :data:`COMPUTE_METRICS_COLUMNS`.
    trajectory_end_s : float or None
        Time [s] the trajectory reaches its final point; enables the settling metrics and restricts the
        chatter index to the part of the run after it.  None for runs without an end (cosine, hold).
    settling_band_mm : float
        Settling band on ``|p_error_mm|`` [mm] (thesis section 6.2: 1e-4 mm).
    delta_v_mm_s : float
        Speed [mm/s] below which the trajectory counts as stationary (the thesis's δ_v).

    Returns
    -------
    dict
        ``samples`` (int), ``duration_s`` = last − first ``t_s``;
        ``iae_mm_s`` = ∫|p_error_mm| dt over the run; ``max_abs_error_mm``; ``final_error_mm``
        (``p_error_mm`` at the last sample); ``overshoot_mm`` (see :func:`overshoot_mm`);
        ``settling_time_s`` (None without ``trajectory_end_s`` or if not settled) and ``settled`` (bool,
        False without ``trajectory_end_s``), see :func:`settling_time_s` from ``trajectory_end_s``;
        ``max_abs_torque_permille``, ``max_abs_torque_m1_permille``, ``max_abs_torque_m2_permille``
        (commanded torques); ``gap_crossings_m1``, ``gap_crossings_m2`` (ints, see
        :func:`gap_crossings`); ``copper_loss_proxy_permille2_s`` and its alias ``copper_loss_proxy``;
        ``mechanical_work_m1_j``, ``mechanical_work_m2_j`` (∫F·v dt) and ``mechanical_energy_m1_j``,
        ``mechanical_energy_m2_j`` (∫max(0, F·v) dt); ``max_abs_enc_diff_m1_um``,
        ``max_abs_enc_diff_m2_um``; ``chatter_index`` (RMS of the sample-to-sample difference of
        ``tau_m1_cmd_permille`` [permille per sample] over the samples with ``t_s >= trajectory_end_s``,
        or the whole run) and ``chatter_index_m2`` (the same for motor 2); None when fewer than two
        samples are available.
    """
    require_columns(ts, COMPUTE_METRICS_COLUMNS)
    t = _time(ts)
    err = _col(ts, "p_error_mm")

    out: dict[str, Any] = {
        "samples": int(t.size),
        "duration_s": finite_or_none(t[-1] - t[0]),
        "iae_mm_s": finite_or_none(_trapezoid(t, np.abs(err))),
        "max_abs_error_mm": _max_abs(err),
        "final_error_mm": finite_or_none(err[-1]),
        "overshoot_mm": finite_or_none(overshoot_mm(ts, delta_v_mm_s=delta_v_mm_s)),
    }

    if trajectory_end_s is None:
        out["settling_time_s"], out["settled"] = None, False
    else:
        st, settled = _settling(t, err, float(trajectory_end_s), None, settling_band_mm)
        out["settling_time_s"], out["settled"] = finite_or_none(st), bool(settled)

    tau_cmd = {m: _col(ts, f"tau_m{m}_cmd_permille") for m in _MOTORS}
    for m in _MOTORS:
        out[f"max_abs_torque_m{m}_permille"] = _max_abs(tau_cmd[m])
    peaks = [out[f"max_abs_torque_m{m}_permille"] for m in _MOTORS]
    out["max_abs_torque_permille"] = None if None in peaks else max(peaks)

    for m in _MOTORS:
        out[f"gap_crossings_m{m}"] = gap_crossings(_col(ts, f"contact_m{m}"))

    copper = finite_or_none(copper_loss_proxy_permille2_s(ts))
    out["copper_loss_proxy_permille2_s"] = copper
    out["copper_loss_proxy"] = copper
    for m in _MOTORS:
        out[f"mechanical_work_m{m}_j"] = finite_or_none(mechanical_work_j(ts, m))
        out[f"mechanical_energy_m{m}_j"] = finite_or_none(mechanical_work_j(ts, m, positive_only=True))

    for m in _MOTORS:
        out[f"max_abs_enc_diff_m{m}_um"] = _max_abs(_col(ts, f"enc_diff_m{m}_um"))

    tail = np.ones(t.size, dtype=bool) if trajectory_end_s is None else t >= float(trajectory_end_s)
    out["chatter_index"] = _rms_diff(tau_cmd[1][tail])
    out["chatter_index_m2"] = _rms_diff(tau_cmd[2][tail])
    return out


def limit_cycle_metrics(ts: pd.DataFrame, t_from_s: float | None = None) -> dict:
    """Size and frequency of the oscillation of the measured position ``p_mm`` (thesis figure 6.1).

    Uses the samples with ``t_s >= t_from_s`` (all if None).

    Returns
    -------
    dict
        ``samples`` (int), ``duration_s``; ``p_peak_to_peak_mm`` = max − min of ``p_mm``;
        ``p_mean_mm``; ``p_rms_mm`` = RMS of ``p_mm`` about its mean; ``dominant_frequency_hz``: the
        frequency of the largest non-DC bin of ``|rfft(w · detrend(p_mm))|`` with a Hann window ``w``
        and a least-squares linear detrend, on a uniform grid of step (last − first ``t_s``)/(n − 1)
        (resolution one bin, 1/(n·step)); None if the detrended signal is constant (e.g. all zero or a
        pure ramp) or fewer than 4 samples are used.  ``line_power_fraction``: the share of the windowed
        spectrum's non-DC power within ±2 bins of that dominant bin (the Hann main lobe), 1 for a pure sine,
        about 5/(n/2) for white noise; None when the frequency is.  No samples after ``t_from_s`` raises
        ValueError.
    """
    require_columns(ts, ("t_s", "p_mm"))
    t = _time(ts)
    p = _col(ts, "p_mm")
    if t_from_s is not None:
        sel = t >= t_from_s
        t, p = t[sel], p[sel]
    if t.size == 0:
        raise ValueError(f"no samples at or after t_from_s={t_from_s}")

    out: dict[str, Any] = {
        "samples": int(t.size),
        "duration_s": finite_or_none(t[-1] - t[0]),
        "p_peak_to_peak_mm": finite_or_none(np.ptp(p)),
        "p_mean_mm": finite_or_none(np.mean(p)),
        "p_rms_mm": finite_or_none(np.sqrt(np.mean((p - np.mean(p)) ** 2))),
        "dominant_frequency_hz": None,
        "line_power_fraction": None,
    }
    n = t.size
    span = t[-1] - t[0]
    if n < 4 or not (span > 0) or not np.all(np.isfinite(p)):
        return out
    x = p - np.polyval(np.polyfit(t - t[0], p, 1), t - t[0])
    scale = max(float(np.max(np.abs(p))), np.finfo(float).tiny)
    if float(np.max(np.abs(x))) <= 1e-9 * scale:
        return out
    spec = np.abs(np.fft.rfft(x * np.hanning(n)))
    freqs = np.fft.rfftfreq(n, d=span / (n - 1))
    k = 1 + int(np.argmax(spec[1:]))
    out["dominant_frequency_hz"] = finite_or_none(freqs[k])
    power = spec[1:] ** 2  # bin j + 1 at index j
    total = float(np.sum(power))
    if total > 0:
        # a sine's Hann-windowed power falls within ±2 bins of its peak whatever its offset from the bin grid
        out["line_power_fraction"] = finite_or_none(np.sum(power[max(0, k - 3) : k + 2]) / total)
    return out


def torque_reversals(tau: Sequence[float] | np.ndarray | pd.Series, deadband: float = 0.0) -> int:
    """Number of sign changes of a torque, values within ``±deadband`` dropped (as :func:`gap_crossings`).

    Applied to the feedforward torque ``tau_ff_permille`` (eqs. 4.7, 4.12: what the trajectory itself needs,
    without feedback), it counts the torque reversals the trajectory demands: each one takes the pinions of
    a regular-controlled rack once through their gaps.
    """
    s = np.asarray(tau, dtype=float)
    s = np.sign(s[np.isfinite(s) & (np.abs(s) > deadband)])
    if s.size < 2:
        return 0
    return int(np.count_nonzero(s[1:] != s[:-1]))


def velocity_overshoot_pct(ts: pd.DataFrame, v_ref_mm_s: float) -> float | None:
    """Overshoot of a velocity step response [% of the reference]: ``100 max(0, max_t sign(v) v_flt(t) - |v|) / |v|``.

    ``v_flt_mm_s`` is the filtered velocity the loop controls (eqs. 4.1-4.2), as the thesis's velocity step
    responses show it (section 4.1).  0 when it never passes the reference; None for a zero reference or
    without samples.
    """
    require_columns(ts, ("v_flt_mm_s",))
    v = _col(ts, "v_flt_mm_s")
    v = v[np.isfinite(v)]
    if v.size == 0 or v_ref_mm_s == 0 or not math.isfinite(v_ref_mm_s):
        return None
    peak = float(np.max(np.sign(v_ref_mm_s) * v))
    return 100.0 * max(0.0, peak - abs(v_ref_mm_s)) / abs(v_ref_mm_s)


#: The launch window after motion starts, and the arrival window centred on arrival [s] (figure 4.13: the
#: regulator works as the cart launches and as it stops).
LAUNCH_WINDOW_S = 0.3
ARRIVAL_WINDOW_S = 0.5


def regulator_torque_windows_permille(ts: pd.DataFrame, *, delta_v_mm_s: float = 1e-10) -> dict:
    """RMS of the torque the regulator adds, τ_totref − τ_ff [‰], at launch and at arrival (figure 4.13).

    Motion starts at the first sample with |v_traj| ≥ δ_v and arrives at the last one.  ``launch`` is the RMS over
    the samples in [t_start, t_start + 0.3 s], ``arrival`` over [t_arrive − 0.25 s, t_arrive + 0.25 s].  Each is
    None without a moving sample; ``arrival`` is None as well while the trajectory still moves at the end.
    """
    require_columns(ts, ("t_s", "v_traj_mm_s", "tau_totref_permille", "tau_ff_permille"))
    t = _time(ts)
    moving = np.abs(_col(ts, "v_traj_mm_s")) >= delta_v_mm_s
    reg = _col(ts, "tau_totref_permille") - _col(ts, "tau_ff_permille")
    out = {"launch_regulator_torque_rms_permille": None, "arrival_regulator_torque_rms_permille": None}
    if not moving.any():
        return out

    def rms(lo, hi):
        sel = (t >= lo - 1e-12) & (t <= hi + 1e-12)
        return finite_or_none(np.sqrt(np.mean(reg[sel] ** 2))) if sel.any() else None

    k0 = int(np.argmax(moving))
    k1 = moving.size - 1 - int(np.argmax(moving[::-1]))
    out["launch_regulator_torque_rms_permille"] = rms(t[k0], t[k0] + LAUNCH_WINDOW_S)
    if k1 < moving.size - 1:
        out["arrival_regulator_torque_rms_permille"] = rms(t[k1] - ARRIVAL_WINDOW_S / 2, t[k1] + ARRIVAL_WINDOW_S / 2)
    return out


def high_frequency_error_rms_mm(ts: pd.DataFrame, window_s: float = 0.05) -> float | None:
    """RMS of ``p_error_mm`` minus its centred moving average over ``window_s`` [mm]: the error's oscillation.

    The moving average (a boxcar of ``round(window_s / step)`` samples, odd) passes what the trajectory and
    the slow loop do and takes out the content above ~1/window_s (20 Hz for 50 ms, half of 10 Hz), where a
    rattling pinion or an oscillating loop shows.  The half-window at each end is left out.  None with fewer
    than three windows of samples.
    """
    require_columns(ts, ("t_s", "p_error_mm"))
    t = _time(ts)
    e = _col(ts, "p_error_mm")
    if t.size < 2 or not (t[-1] > t[0]):
        return None
    w = max(3, int(round(window_s / ((t[-1] - t[0]) / (t.size - 1)))) | 1)
    if e.size < 3 * w:
        return None
    ma = np.convolve(e, np.ones(w) / w, mode="valid")
    h = w // 2
    return finite_or_none(np.sqrt(np.mean((e[h : e.size - h] - ma) ** 2)))


def pushback_mm(ts: pd.DataFrame, window_s: float, *, delta_v_mm_s: float = 1e-10) -> float | None:
    """How far the cart is pushed back when torque control starts [mm] (thesis section 6.1, figure 6.2).

    Torque control starts where ``lambda`` rises from 0 after the trajectory has begun to move
    (``|v_traj_mm_s| >= delta_v_mm_s``): the first sample with ``lambda > 0`` whose predecessor had
    ``lambda == 0``. A rising edge, not merely ``lambda > 0``, because λ_v is 1 at rest and still fading
    out as the trajectory launches (eq. 5.3); that fade is not the start of torque control. ``d`` is the sign
    of ``v_traj_mm_s`` at the last moving sample before it.  Over ``t0 <= t_s <= t0 + window_s`` the push-back
    is the largest retreat of the measured position against ``d`` from its furthest point so far:
    ``max_t (max_{t0<=s<=t} d·p_mm(s) - d·p_mm(t))``, 0.0 if the cart never moves backwards.  None if torque
    control never starts after a motion.
    """
    require_columns(ts, ("t_s", "v_traj_mm_s", "p_mm", "lambda"))
    t = _time(ts)
    v = _col(ts, "v_traj_mm_s")
    moving = np.abs(v) >= delta_v_mm_s
    if not moving.any():
        return None
    first_move = int(np.argmax(moving))
    lam = _col(ts, "lambda")
    rises = np.flatnonzero((lam[1:] > 0) & (lam[:-1] <= 0)) + 1
    rises = rises[rises > first_move]
    if rises.size == 0:
        return None
    k0 = int(rises[0])
    before = np.flatnonzero(moving[: k0 + 1])
    d = float(np.sign(v[before[-1]]))
    sel = (t >= t[k0]) & (t <= t[k0] + window_s)
    x = d * _col(ts, "p_mm")[sel]
    return finite_or_none(np.max(np.maximum.accumulate(x) - x)) if x.size else None


def disturbance_metrics(
    ts: pd.DataFrame, t_on_s: float, t_off_s: float, band_mm: float = THESIS_SETTLING_BAND_MM
) -> dict:
    """Response to an external force applied at ``t_on_s`` and removed at ``t_off_s`` (thesis 6.2).

    Two windows: *applied* = ``t_on_s <= t_s < t_off_s`` and *removed* = ``t_s >= t_off_s``.

    Returns
    -------
    dict
        For each prefix ``applied_`` and ``removed_``: ``max_abs_error_mm`` (max |p_error_mm| in the
        window, None if empty), ``settling_time_s`` (see :func:`settling_time_s`, measured from
        ``t_on_s`` resp. ``t_off_s`` within the window; None if not settled inside the window),
        ``settled`` (bool), and ``gap_crossings_m1``/``gap_crossings_m2`` (flank changes within the
        window, the thesis's backlash traversal).
    """
    if not t_on_s < t_off_s:
        raise ValueError(f"t_on_s ({t_on_s}) must be before t_off_s ({t_off_s})")
    require_columns(ts, ("t_s", "p_error_mm", "contact_m1", "contact_m2"))
    t = _time(ts)
    err = _col(ts, "p_error_mm")
    out: dict[str, Any] = {}
    for prefix, start, stop in (("applied_", t_on_s, t_off_s), ("removed_", t_off_s, None)):
        win = t >= start
        if stop is not None:
            win &= t < stop
        out[prefix + "max_abs_error_mm"] = _max_abs(err[win])
        st, settled = _settling(t, err, start, stop, band_mm)
        out[prefix + "settling_time_s"] = finite_or_none(st)
        out[prefix + "settled"] = bool(settled)
        for m in _MOTORS:
            out[f"{prefix}gap_crossings_m{m}"] = gap_crossings(_col(ts, f"contact_m{m}")[win])
    return out


# ------------------------------------------------------------------------------- chapter-6 analyses


def switching_region_mask(
    ts: pd.DataFrame,
    *,
    delta_v_mm_s: float = 1.0,
    delta_p_mm: float = 0.1,
    margin_s: float = 0.0,
    delta_sign: float = 1e-10,
) -> np.ndarray:
    """Samples of the region where the thesis's switching functions are active (figures 6.2-6.5).

    The region is a property of the *reference trajectory* alone, so it is the same for every strategy run on
    the same trajectory, and an IAE over it can be normalised against the no-compensation run.  A sample k is
    in the core region when both

    - λ_v (eq. 5.3 with δ_vmax = ``delta_v_mm_s``) or λ_s (eq. 5.4 with δ_pmax = ``delta_p_mm``), evaluated on
      the reference (p = p_traj), is non-zero: ``|v_traj| < delta_v_mm_s`` or ``|s_traj - p_traj| < delta_p_mm``;
    - sign_trqctrl/av (eq. 5.5 with δ_v = δ_a = ``delta_sign``) of the reference is non-zero: the trajectory
      is slowing down towards, or resting at, a stationary point it approached (it is 0 from the start until
      the first deceleration and while speeding up), so eq. 5.1 would give τ_m2 ≠ τ_totref.

    The core region is then widened by ``margin_s`` on both sides (every sample within ``margin_s`` of a core
    sample).  A step's region runs from where p_traj comes within δ_pmax of p_f (0.126 s before the end of the
    figure 6.2 step) to the end of the run; a cosine's is the last stretch before each turning point (22 ms for
    A = 90 mm, T = 3 s, δ_pmax = 0.1 mm), ending at the turning point.
    """
    require_columns(ts, ("t_s", "v_traj_mm_s", "a_traj_mm_s2", "p_traj_mm", "s_traj_mm"))
    t = _time(ts)
    v = _col(ts, "v_traj_mm_s")
    a = _col(ts, "a_traj_mm_s2")
    near = (np.abs(v) < delta_v_mm_s) | (np.abs(_col(ts, "s_traj_mm") - _col(ts, "p_traj_mm")) < delta_p_mm)
    fwd, bwd = v > delta_sign, v < -delta_sign
    acc, dec = a > delta_sign, a < -delta_sign
    active = (fwd & dec) | (bwd & acc)
    idle = (fwd & acc) | (bwd & dec)
    decided = np.flatnonzero(active | idle)
    # sign_trqctrl/av held between decisions (0 before the first): non-zero where the last decision was active
    last = np.full(t.size, -1)
    last[decided] = decided
    last = np.maximum.accumulate(last)
    core = near & (last >= 0) & active[np.maximum(last, 0)]
    if margin_s <= 0 or not core.any():
        return core
    tc = t[core]
    i = np.clip(np.searchsorted(tc, t), 0, tc.size - 1)
    j = np.clip(i - 1, 0, tc.size - 1)
    dist = np.minimum(np.abs(tc[i] - t), np.abs(t - tc[j]))
    return dist <= margin_s + 1e-12


def backlash_traversal_metrics(ts: pd.DataFrame, t_on_s: float, t_off_s: float, gap_um: Sequence[float]) -> dict:
    """Where the pinions went in their gaps while a force was applied and removed (figures 6.8-6.15).

    The encoder differences are taken relative to their value at the last sample before ``t_on_s`` (the thesis
    reset them to zero once the cart rested after its step).  For each window (``applied_``: t_on..t_off,
    ``removed_``: from t_off) and motor i:

    - ``<prefix>enc_diff_m<i>_excursion_um``: max |enc_diff - enc_diff(t_on)| in the window,
    - ``<prefix>enc_diff_m<i>_end_um``: enc_diff - enc_diff(t_on) at the window's last sample,
    - ``<prefix>traversed_m<i>``: True when the excursion exceeds half of the motor's gap ``gap_um[i-1]`` (the
      pinion went to the other side of its gap at some point in the window).

    Also ``lambda_min_applied`` / ``lambda_min_removed`` (the least λ in the window: 0 means motor 2 went fully
    to regular control) and ``sign_trqctrl_changes`` (changes of sign_trqctrl from t_on on).
    """
    if not t_on_s < t_off_s:
        raise ValueError(f"t_on_s ({t_on_s}) must be before t_off_s ({t_off_s})")
    require_columns(ts, ("t_s", "enc_diff_m1_um", "enc_diff_m2_um", "lambda", "sign_trqctrl"))
    t = _time(ts)
    before = np.flatnonzero(t < t_on_s)
    k0 = int(before[-1]) if before.size else 0
    out: dict[str, Any] = {}
    for prefix, start, stop in (("applied_", t_on_s, t_off_s), ("removed_", t_off_s, None)):
        win = t >= start
        if stop is not None:
            win &= t < stop
        for m in _MOTORS:
            e = _col(ts, f"enc_diff_m{m}_um")
            d = e[win] - e[k0]
            exc = _max_abs(d)
            out[f"{prefix}enc_diff_m{m}_excursion_um"] = exc
            out[f"{prefix}enc_diff_m{m}_end_um"] = finite_or_none(d[-1]) if d.size else None
            out[f"{prefix}traversed_m{m}"] = bool(exc is not None and exc > 0.5 * float(gap_um[m - 1]))
        lam = _col(ts, "lambda")[win]
        out[f"lambda_min_{prefix.rstrip('_')}"] = finite_or_none(lam.min()) if lam.size else None
    sgn = _col(ts, "sign_trqctrl")[t >= t_on_s]
    out["sign_trqctrl_changes"] = int(np.count_nonzero(np.diff(sgn) != 0)) if sgn.size > 1 else 0
    return out


def stiffness_metrics(ts: pd.DataFrame, t_from_s: float, t_to_s: float) -> dict:
    """Deflection of the cart under a slow force ramp at standstill (section 8.1, as Halt 2009 measured).

    The deflection is x = (p_mm - p_traj_mm) - (the same at the last sample before ``t_from_s``) [um], the
    measured cart position relative to where it rested before the load; F = ``f_ext_n`` [N].  Over the samples
    ``t_from_s <= t_s <= t_to_s`` (the ramp):

    - ``stiffness_n_per_um`` = sum F^2 / sum (F x): the inverse of the least-squares slope of x against F through
      the origin (the compliance), i.e. the stiffness that best explains the deflections seen during the ramp;
    - ``stiffness_secant_n_per_um`` = max |F| / max |x|: the worst case, from the largest deflection;
    - ``stiffness_max_deflection_um`` (signed, the x of largest |x|), ``stiffness_end_deflection_um`` (at the
      ramp's end), ``stiffness_ramp_rate_n_per_s`` (mean dF/dt), ``stiffness_gap_crossings_m1``/``_m2``.

    With integral action a held force is eventually taken up completely (the static stiffness of the loop is
    infinite); under a ramp the deflection tends to a value proportional to the ramp rate, so the stiffness is
    quoted with its ramp rate.  None where undefined (no force or no deflection).
    """
    require_columns(ts, ("t_s", "p_mm", "p_traj_mm", "f_ext_n", "contact_m1", "contact_m2"))
    t = _time(ts)
    before = np.flatnonzero(t < t_from_s)
    k0 = int(before[-1]) if before.size else 0
    x_all = (_col(ts, "p_mm") - _col(ts, "p_traj_mm")) * 1e3
    win = (t >= t_from_s) & (t <= t_to_s)
    x = x_all[win] - x_all[k0]
    f = _col(ts, "f_ext_n")[win]
    out: dict[str, Any] = {
        "stiffness_n_per_um": None,
        "stiffness_secant_n_per_um": None,
        "stiffness_max_deflection_um": None,
        "stiffness_end_deflection_um": None,
        "stiffness_ramp_rate_n_per_s": None,
        "stiffness_gap_crossings_m1": gap_crossings(_col(ts, "contact_m1")[win]),
        "stiffness_gap_crossings_m2": gap_crossings(_col(ts, "contact_m2")[win]),
    }
    if x.size < 2:
        return out
    fx = float(np.sum(f * x))
    if fx > 0:
        out["stiffness_n_per_um"] = finite_or_none(float(np.sum(f * f)) / fx)
    k = int(np.argmax(np.abs(x)))
    if abs(x[k]) > 0:
        out["stiffness_secant_n_per_um"] = finite_or_none(float(np.max(np.abs(f))) / abs(x[k]))
    out["stiffness_max_deflection_um"] = finite_or_none(x[k])
    out["stiffness_end_deflection_um"] = finite_or_none(x[-1])
    tw = t[win]
    if tw[-1] > tw[0]:
        out["stiffness_ramp_rate_n_per_s"] = finite_or_none((f[-1] - f[0]) / (tw[-1] - tw[0]))
    return out
