"""The bristles of the pre-sliding (LuGre): σ_0, their damping ratio and elastic fraction, from slow torque ramps
held below breakaway.

The thesis reports no pre-sliding (its outlook, section 8.1, asks for stiffness experiments); the twin's friction
is LuGre (Canudas de Wit, Olsson, Åström and Lischinsky 1995, IEEE TAC 40(3)) in its elasto-plastic form
(Dupont, Hayward, Armstrong and Altpeter 2002, IEEE TAC 47(5)), :mod:`dualmotor_cli.rack.friction`:

    F = f (σ_0 z + F_v v) + σ_1 ż,    ż = v (1 - α(z, v) σ_0 z / g(v)),

with each body's share f of the total (the cart's rail f_c, each motor f_m, f_c + 2 f_m = 1).  Below the elastic
limit |z| < z_ba = κ F_C / σ_0 (κ: ``friction_presliding_elastic_fraction``) α = 0: the bristles move with the body
(ż = v) and the contact is a spring of stiffness f σ_0.  Unloading, and reloading up to the last turning point
(Masing's rule), is elastic too.

**Experiment** (``dualmotor run presliding``: ``experiments/presliding.yaml``, the ``open_loop`` section of
``experiments/scenario.yaml``, :func:`dualmotor_cli.scenarios.open_loop_torque_permille`).  Open loop: both torque
references equal, ramped slowly from rest to a small preload τ_pre (which takes both pinions onto their flanks),
held, then ``cycles`` times up to τ_peak and back to τ_pre, once up to ``limit_peak_permille`` and back (past the
elastic limit, below breakaway, at the cycles' rate), and to zero at the end.  The cycles' force stays well
below the elastic limit: 2 k_f τ_peak = 15.5 N at the default 20 permille a motor, 0.42 of the Coulomb level F_C = 37 N,
where the range of κ (0.5-0.9, ``experiments/uncertainty.yaml``) starts at 0.5.  The linear encoder reads the
cart's deflection (19.5 nm a tick: at σ_0 = 100 N/um a cycle spans ~7 ticks, and the fit over thousands of samples
resolves a fraction of one).

**What the ramp sees: the compliance chain.**  Quasi-statically (the ramp is slow against the bristle mode, ≥ 8 Hz
at σ_0 = 1 N/um on 383 kg), each motor i pushes its pinion into its flank with k_f τ_i and carries its own
bristles, f_m σ_0 x_i; the mesh (stiffness k_m) passes the rest to the cart, whose bristles carry f_c σ_0 x_c:

    k_f τ_i = k_m (x_i - x_c) + f_m σ_0 x_i,      f_c σ_0 x_c = Σ_i k_m (x_i - x_c).

Eliminating the motor positions, the force F = k_f (τ_1 + τ_2) against the cart's deflection x_c is a straight
line of slope

    S = dF / dx_c = σ_0 (1 + f_c f_m σ_0 / k_m),

the *chain stiffness* the fit measures: the motors' share of the bristles sits behind the meshes in series and
stiffens what the cart's encoder sees (with the gearbox's compliance on, k_m is the mesh and the gearbox in
series: the motor's friction acts on the rotor; with the motors' own friction on, f_m is a motor's share of the
breakaway, whose share of σ_0 it is).  σ_0 is the positive root of that quadratic, with f_c and k_m of the
configuration's rack (neither is identified; on the default rack the correction is 3 % at σ_0 = 100 N/um, at the
corner f_c = 0.8, k_m = 10 N/um of ``experiments/uncertainty.yaml`` it would be 80 %, so a wrong f_c or k_m
biases σ_0 there).  The bristle damping σ_1 adds σ_1 Ḟ / S² of lag, a constant offset along a ramp of constant
rate, opposite on the way up and down: each ramp (branch) gets its own intercept, so the damping does not bias
the slope; the first ``settle_s`` of each ramp (the bristle mode's transient after a reversal) is left out.

**Damping and elastic fraction.**  The ramps' intercepts, up against down, give σ_1 and from it ζ
(:func:`_damping_n_s_per_um`, less :func:`drive_lag_s`); the rising ramp past the elastic limit leaves the line
where the bristles flow, and the excess that fits it gives κ (:func:`plastic_excess_um`, :func:`_elastic_fraction`).
Each is reported only where the log resolves it (docs/identification.md).

**Analysis.**  A *ramp* is a stretch where the sum of the torque references rises or falls steadily (over a
centred window of ``rate_window_s``) without changing sign, at least ``min_ramp_s`` long and ``min_span_permille``
wide; the plateaus at its ends are trimmed.  x_c is fitted against F by least squares with one intercept per ramp
(x on F: the encoder carries the quantisation, F is the commanded torque).  Refusals: no ramp, references of the
two motors that differ, and a log in which the cart *slid* -- its speed over ``speed_window_s`` above
``move_speed_mm_s`` (the static-friction experiment's breakaway criterion) anywhere: the ramp crossed breakaway and
the line is no longer the bristles'.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd

from ..constants import LIN_ENCODER_MM_PER_TICK, N_PER_PERMILLE, SAMPLE_TIME_S
from ..control.params import ControllerParams
from ..logs import signals
from ..rack.params import RackParams
from ..scenarios import OpenLoopParams, open_loop_torque_permille
from .common import Identification, refuse, simulate_raw
from .signal import plot_envelope
from .static_friction import DEFAULTS as BREAKAWAY

__all__ = [
    "chain_stiffness_n_per_um",
    "identify_presliding",
    "motor_bristle_share",
    "series_stiffness_n_per_um",
    "simulate_presliding_log",
    "sigma0_from_chain_n_per_um",
]

DEFAULTS = {
    # sliding: the static-friction experiment's breakaway criterion (one definition of "the cart moves")
    "move_speed_mm_s": BREAKAWAY["move_speed_mm_s"],
    "speed_window_s": BREAKAWAY["speed_window_s"],
    "rate_window_s": 0.5,  # holds a 1-permille step of the references at >= 2 permille/s
    "min_ramp_s": 0.5,
    "min_span_permille": 10.0,
    "settle_s": 0.3,
    "max_reference_difference_permille": 1.0,
    # warnings: ramps whose slopes spread, a cart that creeps (does not come back at the same force)
    "max_spread": 0.1,
    "max_drift_fraction": 0.1,
    # the damping ratio is reported only where the ramps resolve σ_1 to this fraction (one standard error)
    "max_damping_error_fraction": 0.05,
    # ... and where the drives' lag (subtracted, :func:`drive_lag_s`) is at most this part of the measured lag
    "max_lag_fraction": 0.5,
    "min_lag_ticks": 0.25,
    # the ramp past the elastic limit: a ramp whose top is this many times the cycles' top; its plastic excess must
    # reach this many linear-encoder ticks above the elastic line for the elastic fraction to be reported
    "limit_factor": 1.25,
    "min_excess_ticks": 5.0,
}

#: What log the experiment needs (appended to every refusal).
NEEDS = (
    "the presliding experiment needs both torque references equal, ramped slowly (~10 permille/s) up and down "
    "between a small preload and a peak below breakaway (~20 permille a motor), with the cart at rest throughout"
)


def simulate_presliding_log(
    rack: RackParams | None = None,
    controller: ControllerParams | None = None,
    *,
    substeps: int = 20,
    **profile,
) -> pd.DataFrame:
    """The ramp on the simulated rack (open-loop torques), pushing the way both pinions start in contact
    (``rack.initial_flank_m1``), so that no gap is crossed.

    ``profile`` overrides fields of :class:`~dualmotor_cli.scenarios.OpenLoopParams`, whose defaults are the
    ``open_loop`` section of ``experiments/scenario.yaml`` (what ``dualmotor run presliding`` runs).
    """
    rack = rack or RackParams()
    profile.setdefault("sign", int(rack.initial_flank_m1))
    over = open_loop_torque_permille(dataclasses.replace(OpenLoopParams(), kind="torque_ramp", **profile))
    raw, _ = simulate_raw(rack, controller or ControllerParams(), over.shape[0], tau_override_permille=over,
                          substeps=substeps)  # fmt: skip
    return raw


def chain_stiffness_n_per_um(sigma0_n_per_um, motor_share: float, mesh_n_per_um: float):
    """S = σ_0 (1 + f_c f_m σ_0 / k_m), f_c = 1 - 2 f_m: the stiffness the cart's encoder sees under both motors
    (module docstring); ``motor_share`` is f_m (:func:`motor_bristle_share`)."""
    return sigma0_n_per_um * (1.0 + (1.0 - 2.0 * motor_share) * motor_share * sigma0_n_per_um / mesh_n_per_um)


def motor_bristle_share(rack: RackParams) -> float:
    """f_m, each motor's share of σ_0: its share of the friction, or with the motors' own friction on
    (:mod:`dualmotor_cli.rack.motor_friction`) its share of the breakaway, r (1 - f) F_C / (2 F_S)."""
    f_m = 0.5 * (1.0 - rack.friction_rail_fraction)
    if rack.motor_friction_enabled and rack.friction_breakaway_n > 0:
        f_m *= rack.motor_friction_stiction_ratio * rack.friction_coulomb_n / rack.friction_breakaway_n
    return float(f_m)


def series_stiffness_n_per_um(rack: RackParams) -> float:
    """k_m of the chain: the mesh, in series with the gearbox when its compliance is on (the motor's friction acts
    on the rotor, :mod:`dualmotor_cli.rack.gearbox`)."""
    k = rack.mesh_stiffness_n_per_um
    if rack.gearbox_compliance_enabled:
        k = 1.0 / (1.0 / k + 1.0 / rack.gearbox_stiffness_n_per_um)
    return float(k)


def sigma0_from_chain_n_per_um(chain_n_per_um: float, motor_share: float, mesh_n_per_um: float) -> float:
    """σ_0 from the chain stiffness S: the positive root of (f_c f_m / k_m) σ_0² + σ_0 - S = 0, f_c = 1 - 2 f_m."""
    a = (1.0 - 2.0 * motor_share) * motor_share / mesh_n_per_um
    if a <= 0.0:
        return float(chain_n_per_um)
    return float(2.0 * chain_n_per_um / (1.0 + math.sqrt(1.0 + 4.0 * a * chain_n_per_um)))  # no cancellation


def _split_limit_ramps(tau, ramps, cfg):
    """The elastic cycles' ramps and the ramps past the elastic limit (top above ``limit_factor`` x the cycles')."""
    tops = [float(np.max(np.abs(tau[a:b]))) for a, b, _ in ramps]
    cycles_top = min(tops)
    limit = [r for r, t in zip(ramps, tops, strict=True) if t > cfg["limit_factor"] * cycles_top]
    elastic = [r for r, t in zip(ramps, tops, strict=True) if t <= cfg["limit_factor"] * cycles_top]
    return elastic, limit


def plastic_excess_um(force_n, kappa: float, sigma0_n_per_um: float, f_s_n: float, f_c_n: float):
    """What the virgin loading curve of the elasto-plastic bristles adds to the elastic line F / σ_0 [um].

    Quasi-statically every body deflects alike and F = σ_0 z (the shares sum to 1); the body moves by
    dx = dz / (1 - α(z) σ_0 z / F_S), α the smoothstep from 0 at z_ba = κ F_C / σ_0 to 1 at z_ss = F_S / σ_0
    (:func:`dualmotor_cli.rack.friction.lugre_alpha`, v -> 0).  ``force_n`` ascending from 0 or above.
    """
    f = np.asarray(force_n, dtype=float)
    z = f / sigma0_n_per_um
    z_ba, z_ss = kappa * f_c_n / sigma0_n_per_um, f_s_n / sigma0_n_per_um
    u = np.clip((z - z_ba) / (z_ss - z_ba), 0.0, 1.0)
    alpha = u * u * (3.0 - 2.0 * u)
    extra = 1.0 / np.maximum(1.0 - alpha * z / z_ss, 1e-9) - 1.0
    return np.concatenate([[0.0], np.cumsum(0.5 * (extra[1:] + extra[:-1]) * np.diff(z))])


def _elastic_fraction(limit, tau, force_n, x_um, sigma0, rack, settle, cfg):
    """κ from the rising ramp past the elastic limit: the excess over the elastic line that fits best.

    Returns (κ or None, the ramp's top force [N], the measured excess at the top [um], a warning or "", the
    samples fitted).
    """
    rising = [(a, b) for a, b, d in limit if d * np.sign(tau[(a + b) // 2]) > 0]
    if not rising:
        return None, math.nan, math.nan, "the ramp past the elastic limit has no rising part: κ is not identified", []
    a, b = rising[0]
    sgn = float(np.sign(tau[(a + b) // 2]))
    seg = np.arange(min(a + settle, b - 2), b)
    f, x = sgn * force_n[seg], sgn * x_um[seg]
    order = np.argsort(f, kind="stable")
    f, x = f[order], x[order]
    line = x - f / sigma0  # the elastic line's intercept plus the plastic excess
    low = f < f[0] + 0.25 * (f[-1] - f[0])
    excess_top = float(np.mean(line[-20:]) - np.mean(line[low]))
    top = float(f[-1])
    tick_um = LIN_ENCODER_MM_PER_TICK * 1e3
    if excess_top < cfg["min_excess_ticks"] * tick_um:
        why = (f"the ramp to {top:.3g} N stays on the elastic line (excess {excess_top:.3g} um): κ is not identified "
               "(raise open_loop.limit_peak_permille, below breakaway)")  # fmt: skip
        return None, top, excess_top, why, seg
    f_s, f_c = rack.friction_breakaway_n, rack.friction_coulomb_n

    def misfit(k):
        r = line - plastic_excess_um(f, k, sigma0, f_s, f_c)
        return float(np.mean((r - r.mean()) ** 2))

    grid = np.linspace(0.02, 0.99, 195)
    cost = np.array([misfit(k) for k in grid])
    i = int(np.argmin(cost))
    if i in (0, grid.size - 1):
        return None, top, excess_top, (f"the ramp past the elastic limit fits no elastic fraction in (0, 1) (best at "
                                       f"{grid[i]:.2f}): κ is not identified"), seg  # fmt: skip
    lo, hi = grid[i - 1], grid[i + 1]
    for _ in range(40):  # golden section inside the bracket
        m1, m2 = hi - 0.618 * (hi - lo), lo + 0.618 * (hi - lo)
        if misfit(m1) < misfit(m2):
            hi = m2
        else:
            lo = m1
    return float(0.5 * (lo + hi)), top, excess_top, "", seg


def _damping_n_s_per_um(intercepts_um, segments, force_n, t_s, chain_n_per_um) -> tuple[float, float, float]:
    """σ_1 [N s/um], its standard error and the ramps' mean |Ḟ| [N/s]: c_j = c_0 + d t_j - σ_1 Ḟ_j / S².

    On a ramp of constant rate Ḟ the bristles' damping holds the deflection back by σ_1 ẋ / S = σ_1 Ḟ / S²
    (F = S x + σ_1 ẋ, quasi-static), behind on the way up and ahead on the way down; the drift d takes up a
    creep between the ramps.  NaN where the ramps cannot separate the two (fewer than three, or one direction).
    """
    rates = np.array([np.polyfit(t_s[seg], force_n[seg], 1)[0] for seg in segments])
    times = np.array([float(np.mean(t_s[seg])) for seg in segments])
    c = np.asarray(intercepts_um, dtype=float)
    if c.size < 3 or not (np.any(rates > 0) and np.any(rates < 0)):
        return math.nan, math.nan, math.nan
    design = np.column_stack([np.ones_like(c), times - times.mean(), -rates / chain_n_per_um**2])
    coef, *_ = np.linalg.lstsq(design, c, rcond=None)
    dof = c.size - design.shape[1]
    rate = float(np.mean(np.abs(rates)))
    if dof <= 0:
        return float(coef[2]), math.nan, rate
    resid = c - design @ coef
    cov = np.linalg.pinv(design.T @ design) * float(resid @ resid) / dof
    return float(coef[2]), float(math.sqrt(max(cov[2, 2], 0.0))), rate


def drive_lag_s(rack: RackParams) -> float:
    """How late the logged torque reference acts on the rack [s]: the command delay, half a sample of the held
    command, and the current loop's time constant (when on).  On a ramp of rate Ḟ the cart then lags by
    t_lag Ḟ / S, which the ramps' intercepts would read as a damping of S t_lag (0.0026 N s/um on the default
    rack, 4 % of its bristles' σ_1; 55 % at the damping ratio 0.1)."""
    lag = (rack.command_delay_samples + 0.5) * SAMPLE_TIME_S
    if rack.current_loop_enabled:
        lag += rack.current_loop_time_constant_ms * 1e-3
    return float(lag)


def damping_ratio_of_sigma1(sigma1_n_s_per_um: float, sigma0_n_per_um: float, rack: RackParams) -> float:
    """ζ of the rack's bristles from the chain's damping σ_1.

    Each body carries 2 ζ sqrt(σ_0 f m) of it (:func:`dualmotor_cli.rack.params.rack_numeric`), the cart with its
    rail share f_c, each motor with f_m, and behind the stiff meshes they move together, so
    σ_1 = 2 ζ sqrt(σ_0) (sqrt(f_c m_c) + sqrt(f_m m_1) + sqrt(f_m m_2)).
    """
    f_m = motor_bristle_share(rack)  # the shares of σ_0 the chain stiffness uses
    root_m = (
        math.sqrt((1.0 - 2.0 * f_m) * rack.cart_mass_kg)
        + math.sqrt(f_m * rack.motor1_mass_kg)
        + math.sqrt(f_m * rack.motor2_mass_kg)
    )
    return float(sigma1_n_s_per_um * 1e6 / (2.0 * math.sqrt(sigma0_n_per_um * 1e6) * root_m))


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(), strict=True))


def _ramps(tau: np.ndarray, cfg: dict) -> list[tuple[int, int, float]]:
    """[start, stop, direction) of the steady ramps of the summed torque reference (module docstring)."""
    w = max(int(round(cfg["rate_window_s"] * 500)), 1)  # half the window, in 1 ms samples
    n = tau.size
    rate = np.zeros(n)
    if n > 2 * w:
        rate[w : n - w] = tau[2 * w :] - tau[: n - 2 * w]
    out = []
    for direction in (1.0, -1.0):
        for a, b in _runs(direction * rate > 0):
            a, b = a + w, b - w  # trim the plateaus the centred window reaches into
            for sgn in (1.0, -1.0):  # one sign of the torque: the pinions stay on their flanks
                for c, d in _runs(sgn * tau[a:b] > 0):
                    c, d = a + c, a + d
                    if d - c >= cfg["min_ramp_s"] * 1000 and np.ptp(tau[c:d]) >= cfg["min_span_permille"]:
                        out.append((c, d, direction))
    return sorted(out)


def identify_presliding(
    log: pd.DataFrame,
    *,
    rack: RackParams | None = None,
    source: str = "simulated rack",
    **settings,
) -> Identification:
    """The chain stiffness S of the cart's deflection against the force, and σ_0 from it.

    Parameters
    ----------
    log : DataFrame
        A validated raw log of the experiment (:mod:`dualmotor_cli.logs`).
    rack : RackParams, optional
        The configuration's rack: its rail fraction f_c and mesh stiffness k_m turn S into σ_0 (module docstring).
    source : str
        Where the log came from.
    **settings
        Overrides of :data:`DEFAULTS`.

    Raises
    ------
    IdentificationError
        No ramp, the two references differ, or the cart slid (the ramp crossed breakaway); each refusal says what
        log the experiment needs (:data:`NEEDS`).
    """
    rack = rack or RackParams()
    cfg = {**DEFAULTS, **settings}
    s = signals(log)
    tau = s.tau_m1_ref + s.tau_m2_ref
    ramps = _ramps(tau, cfg)
    if not ramps:
        raise refuse("no slow ramp of the torque references", NEEDS, source)
    ramps, limit = _split_limit_ramps(tau, ramps, cfg)
    warnings: list[str] = []
    idx = np.concatenate([np.arange(a, b) for a, b, _ in ramps])
    diff = np.abs(s.tau_m1_ref[idx] - s.tau_m2_ref[idx])
    if diff.max() > cfg["max_reference_difference_permille"]:
        k = int(idx[np.argmax(diff)])
        msg = (f"the two torque references differ by {diff.max():.0f} permille during a ramp (t = {s.t_s[k]:.3f} s): "
               "the chain is the one of both motors pushing alike")  # fmt: skip
        raise refuse(msg, NEEDS, source)
    w = max(int(round(cfg["speed_window_s"] * 1000)), 1)
    v_trail = np.zeros(len(s))
    v_trail[w:] = (s.p_mm[w:] - s.p_mm[:-w]) / (w * 1e-3)
    fast = np.flatnonzero(np.abs(v_trail) > cfg["move_speed_mm_s"])
    if fast.size and limit and fast[0] >= limit[0][0]:
        k = int(fast[0])
        warnings.append(f"the cart slid at t = {s.t_s[k]:.3f} s on the ramp past the elastic limit (torque references "
                        f"{s.tau_m1_ref[k]:.0f} + {s.tau_m2_ref[k]:.0f} permille, above breakaway): the elastic "
                        "fraction is not identified (lower open_loop.limit_peak_permille)")  # fmt: skip
        limit = []
    elif fast.size:
        k = int(fast[0])
        raise refuse(
            f"the cart slid at t = {s.t_s[k]:.3f} s ({abs(v_trail[k]):.2f} mm/s over {w} ms, torque references "
            f"{s.tau_m1_ref[k]:.0f} + {s.tau_m2_ref[k]:.0f} permille): the ramp crossed breakaway, so the deflection "
            "is no longer the bristles' (lower the peak)",
            NEEDS,
            source,
        )
    settle = int(round(cfg["settle_s"] * 1000))
    force_n = N_PER_PERMILLE * tau
    x_um = s.p_mm * 1e3
    rows, cols, used = [], [], np.zeros(len(s), dtype=int)
    for j, (a, b, direction) in enumerate(ramps):
        a2 = a + settle if b - a - settle >= cfg["min_ramp_s"] * 500 else a
        seg = np.arange(a2, b)
        used[seg] = j + 1
        slope_um_n = np.polyfit(force_n[seg], x_um[seg], 1)[0]
        rows.append({"t_start_s": s.t_s[a2], "t_end_s": s.t_s[b - 1], "direction": direction,
                     "force_from_n": force_n[a2], "force_to_n": force_n[b - 1],
                     "chain_stiffness_n_per_um": 1.0 / slope_um_n if slope_um_n != 0 else math.inf})  # fmt: skip
        cols.append(seg)
    # x = c_j + F / S with one intercept per ramp (the damping's lag), by least squares
    all_idx = np.concatenate(cols)
    design = np.zeros((all_idx.size, len(cols) + 1))
    design[:, 0] = force_n[all_idx]
    row = 0
    for j, seg in enumerate(cols):
        design[row : row + seg.size, j + 1] = 1.0
        row += seg.size
    coef, *_ = np.linalg.lstsq(design, x_um[all_idx], rcond=None)
    if not coef[0] > 0:
        raise refuse(f"the cart's deflection does not follow the force (slope {coef[0]:.3g} um/N)", NEEDS, source)
    chain = float(1.0 / coef[0])
    resid = x_um[all_idx] - design @ coef
    k_series = series_stiffness_n_per_um(rack)
    f_m = motor_bristle_share(rack)
    sigma0 = sigma0_from_chain_n_per_um(chain, f_m, k_series)
    table = pd.DataFrame(rows)
    each = table["chain_stiffness_n_per_um"].to_numpy()
    if each.size > 1 and np.std(each, ddof=1) > cfg["max_spread"] * chain:
        warnings.append(f"the ramps' stiffnesses spread by {100 * np.std(each, ddof=1) / chain:.0f} % "
                        f"({', '.join(f'{v:.3g}' for v in each)} N/um)")  # fmt: skip
    # creep: the cart does not come back at the same force (rising ramps compared at their common force)
    up = [(c, seg) for c, seg, (_, _, d) in zip(coef[1:], cols, ramps, strict=True) if d > 0]
    span_um = float(np.ptp(x_um[all_idx]))
    drift_um = float(up[-1][0] - up[0][0]) if len(up) > 1 else 0.0
    if span_um > 0 and abs(drift_um) > cfg["max_drift_fraction"] * span_um:
        warnings.append(f"the cart crept {drift_um:+.3g} um between the first and last rising ramp ({span_um:.3g} um "
                        "span): the peak is near the elastic limit, the bristles flow (lower the peak)")  # fmt: skip
    sigma1, sigma1_se, rate_n_s = _damping_n_s_per_um(coef[1:], cols, force_n, s.t_s, chain)
    lag = chain * drive_lag_s(rack)  # the drives' lag holds the deflection back as a damper of S t_lag would
    sigma1 -= lag
    zeta = damping_ratio_of_sigma1(sigma1, sigma0, rack)
    zeta_ok = (
        math.isfinite(sigma1_se)
        and sigma1 > 0
        and sigma1_se <= cfg["max_damping_error_fraction"] * sigma1
        and lag <= cfg["max_lag_fraction"] * (sigma1 + lag)  # on stiff bristles the drives' lag is most of it
        # and the lag itself is a measurable part of a tick (a sub-tick offset of the staircase is not damping)
        and sigma1 * rate_n_s / chain**2 >= cfg["min_lag_ticks"] * LIN_ENCODER_MM_PER_TICK * 1e3
    )
    if not zeta_ok:
        shown = f"{sigma1:.3g} ± {sigma1_se:.2g}" if math.isfinite(sigma1_se) else f"{sigma1:.3g}"
        warnings.append(f"the bristles' damping lags the deflection by less than the ramps resolve (σ_1 = {shown} "
                        "N s/um): the damping ratio is not identified (slower ramps or softer bristles resolve "
                        "it)")  # fmt: skip
    kappa = None
    limit_top_n = excess_um = math.nan
    if limit:
        kappa, limit_top_n, excess_um, why, seg = _elastic_fraction(
            limit, tau, force_n, x_um, sigma0, rack, settle, cfg
        )
        used[seg] = -1
        if why:
            warnings.append(why)
    correction = chain / sigma0 - 1.0
    if correction > 0.1:
        warnings.append(f"the motors' bristles behind the meshes stiffen the chain by {100 * correction:.0f} %: σ_0 "
                        f"rests on the configuration's rail fraction {rack.friction_rail_fraction:g} and mesh "
                        f"(and gearbox) stiffness {k_series:.4g} N/um")  # fmt: skip
    values = {
        "presliding_stiffness_n_per_um": sigma0,
        "presliding_chain_stiffness_n_per_um": chain,
        "presliding_fit_rms_um": float(np.sqrt(np.mean(resid**2))),
        "presliding_ramps": len(ramps),
        "presliding_each_chain_n_per_um": [float(v) for v in each],
        "presliding_peak_force_n": float(np.max(np.abs(force_n[all_idx]))),  # the elastic ramps' top
        "presliding_creep_um": drift_um,
        "presliding_rail_fraction": float(rack.friction_rail_fraction),
        "presliding_motor_share": f_m,
        "presliding_series_stiffness_n_per_um": float(k_series),
        "presliding_damping_n_s_per_um": float(sigma1) if zeta_ok else None,
        "presliding_damping_se_n_s_per_um": float(sigma1_se) if math.isfinite(sigma1_se) else None,
        "presliding_damping_ratio": float(zeta) if zeta_ok else None,
        "presliding_elastic_fraction": kappa,
        "presliding_limit_force_n": float(limit_top_n) if math.isfinite(limit_top_n) else None,
        "presliding_plastic_excess_um": float(excess_um) if math.isfinite(excess_um) else None,
        # the forces κ is read against: the configuration's (an identified profile's, with identify all)
        "presliding_breakaway_n": float(rack.friction_breakaway_n),
        "presliding_coulomb_n": float(rack.friction_coulomb_n),
    }
    processed = pd.DataFrame(
        {
            "t_s": s.t_s,
            "p_um": x_um,
            "force_n": force_n,
            "tau_m1_ref_permille": s.tau_m1_ref,
            "tau_m2_ref_permille": s.tau_m2_ref,
            "ramp": used,  # j + 1 on the elastic ramp j fitted, -1 on the rising ramp past the elastic limit
        }
    )
    return Identification(
        experiment="presliding",
        values=values,
        log=log,
        processed=processed,
        tables={"ramps": table},
        settings=cfg,
        figures=figures_presliding,
        source=source,
        warnings=warnings,
    )


def figures_presliding(result: Identification) -> dict:
    """The cart's deflection against the force, with the fitted chain stiffness, and both over time."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    d = result.processed
    v = result.values
    fig = Figure(figsize=(10.0, 7.0), layout="tight")
    FigureCanvasAgg(fig)
    ax_x, ax_t = fig.subplots(2, 1)
    used = d[d["ramp"] > 0]
    ax_x.plot(d["force_n"], d["p_um"], color="0.75", lw=0.8, label="whole log")
    ax_x.plot(used["force_n"], used["p_um"], ".", ms=1.5, color="tab:blue", label="ramps fitted")
    f = np.linspace(float(used["force_n"].min()), float(used["force_n"].max()), 2)
    x0 = float(np.mean(used["p_um"] - used["force_n"] / v["presliding_chain_stiffness_n_per_um"]))
    ax_x.plot(f, x0 + f / v["presliding_chain_stiffness_n_per_um"], "--", color="tab:red",
              label=f"S = {v['presliding_chain_stiffness_n_per_um']:.3g} N/µm")  # fmt: skip
    kappa = v.get("presliding_elastic_fraction")
    past = d[d["ramp"] < 0]
    if len(past):
        ax_x.plot(past["force_n"], past["p_um"], ".", ms=1.5, color="tab:orange", label="ramp past the elastic limit")
    if kappa is not None and len(past):
        sgn = float(np.sign(past["force_n"].iloc[-1]))
        f = np.sort(sgn * past["force_n"].to_numpy())
        s0 = v["presliding_stiffness_n_per_um"]
        ex = plastic_excess_um(f, kappa, s0, v["presliding_breakaway_n"], v["presliding_coulomb_n"])
        x = np.sort(sgn * past["p_um"].to_numpy())
        c = float(np.mean(x - f / s0 - ex))
        ax_x.plot(sgn * f, sgn * (c + f / s0 + ex), "--", color="tab:green", label=f"fitted flow, κ = {kappa:.3g}")
    ax_x.set_xlabel("force k_f (τ_1 + τ_2) [N]")
    ax_x.set_ylabel("cart deflection [µm]")
    extra = "".join(
        f", {sym} = {v[k]:.3g}"
        for sym, k in (("ζ", "presliding_damping_ratio"), ("κ", "presliding_elastic_fraction"))
        if v.get(k) is not None
    )
    ax_x.set_title(f"Pre-sliding: σ_0 = {v['presliding_stiffness_n_per_um']:.3g} N/µm{extra} — {result.source}")
    ax_t.plot(*plot_envelope(d["t_s"], d["tau_m1_ref_permille"]), lw=1.0, label="τ_m1 ref")
    ax_t.plot(*plot_envelope(d["t_s"], d["tau_m2_ref_permille"]), lw=1.0, ls="--", label="τ_m2 ref")
    ax_t.set_ylabel("torque [‰]")
    ax_t.set_xlabel("time t [s]")
    ax_p = ax_t.twinx()
    ax_p.plot(*plot_envelope(d["t_s"], d["p_um"]), color="k", lw=0.8)
    ax_p.set_ylabel("cart position p [µm]")
    for ax in (ax_x, ax_t):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    return {"presliding_deflection": fig}
