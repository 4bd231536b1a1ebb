"""Dynamic model τ_dyn = b1 p_globtraj + b2 v_traj + b3 a_traj (thesis eqs. 4.10-4.12, figures 4.7-4.12).

Experiment (section 4.3): the cascade of table 4.5 with the friction model active and v_traj fed forward (the
dynamic feed-forward being identified is off) follows four trajectories; the global position p_global and the
velocity PI's output τ_ref are recorded.  On the simulated rack the four run back to back with a rest between
them: a finite-jerk step of +300 mm with the limits of fig. 6.2, the same step back, two periods of the cosine
of fig. 6.4 (A = 90 mm, T = 3 s) and two of a faster one (A = 45 mm, T = 1.5 s, up to 790 mm/s^2).  An
infinite-jerk step is left out: its jumps in acceleration make the motors rattle through their gaps and the
fitted b sensitive to small changes of the friction model.

Offline, non-causal processing (the thesis used MATLAB's hampel, lowpass and filter; here numpy/scipy, see
:mod:`.signal`):

- position: zero-phase low-pass (``lowpass_hz``) then centred moving average (``ma_samples``) -- fig. 4.7;
- velocity: central difference of the processed position, low-pass, moving average -- fig. 4.8;
- acceleration: central difference of the processed velocity, low-pass, moving average -- fig. 4.9;
- τ_ref: Hampel outlier removal (``hampel_half_window``, ``hampel_sigmas``), low-pass, moving average --
  fig. 4.10;
- least squares y = X b with X = [p_global, v, a], y = τ_ref over all samples (``numpy.linalg.lstsq``, an
  SVD solver; no normal equations, no explicit inverse) -- figs. 4.11-4.12.

τ_ref is read from the log's optional ``tau_ref`` column.  A log without it gets τ_ref reconstructed as the
motors' mean torque reference minus the friction feed-forward of eqs. 4.6-4.9 recomputed from the log:
|v_flt| by eqs. 4.1-4.2 from the linear encoder, the sign from ``v_traj_mm_s`` if logged (eq. 4.9, held at
rest) else from the direction of motion (held at rest), with the controller's friction model.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..constants import N_PER_PERMILLE, SAMPLE_TIME_S
from ..control.params import ControllerParams
from ..rack.params import RackParams
from ..rawlog import signals
from ..trajectories import cosine_profile, step_finite_jerk, upcoming_stationary_point_mm
from .common import Identification, IdentificationError, controller_with_preset, simulate_raw
from .signal import derivative, hampel, lowpass_zero_phase, moving_average

__all__ = ["b3_from_mass", "dynamic_traj", "identify_dynamic", "simulate_dynamic_log"]

DEFAULTS = {
    "lowpass_hz": 20.0,
    "ma_samples": 21,
    "hampel_half_window": 10,
    "hampel_sigmas": 3.0,
    "sign_deadband_mm_s": 0.2,
}


def b3_from_mass(total_mass_kg: float) -> float:
    """b3 [permille per mm/s^2] of a rigid mass driven by both motors: M a = 2 k_f τ, so b3 = M / (2 k_f 1000)."""
    return total_mass_kg / (2.0 * N_PER_PERMILLE * 1000.0)


def _piece(profile, t_s: np.ndarray, p0: float) -> np.ndarray:
    d = profile.sample(t_s)
    j = np.nan_to_num(d["j_mm_s3"], nan=0.0)
    return np.column_stack([p0 + d["p_mm"], d["v_mm_s"], d["a_mm_s2"], j])


def dynamic_traj(rest_s: float = 1.0) -> np.ndarray:
    """(N, 5) trajectory of the four pieces (p relative to the start), with ``rest_s`` before and after each."""
    h = SAMPLE_TIME_S
    rest = int(round(rest_s / h))
    pieces = [
        step_finite_jerk(300.0, 200.0, 200.0, 300.0),
        step_finite_jerk(-300.0, 200.0, 200.0, 300.0),
        cosine_profile(90.0, 3.0),
        cosine_profile(45.0, 1.5),
    ]
    rows = [np.zeros((rest, 4))]
    p = 0.0
    for prof in pieces:
        duration = 2 * prof.period_s if hasattr(prof, "period_s") else prof.duration_s
        t = np.arange(int(math.ceil(duration / h - 1e-9)) + 1) * h
        seg = _piece(prof, t, p)
        seg[-1, 1:] = 0.0
        p = float(seg[-1, 0])
        rows += [seg, np.column_stack([np.full(rest, p), np.zeros((rest, 3))])]
    tr = np.vstack(rows)
    s = upcoming_stationary_point_mm(tr[:, 0], tr[:, 1])
    return np.column_stack([tr, s])


def simulate_dynamic_log(
    rack: RackParams | None = None,
    controller: ControllerParams | None = None,
    *,
    friction: dict | None = None,
    rest_s: float = 1.0,
    substeps: int = 20,
) -> pd.DataFrame:
    """The data gathering of section 4.3 on the simulated rack: table 4.5, friction model on, τ_dyn off.

    ``friction``: the friction model to feed forward (``friction_poly1``, ``friction_poly2``,
    ``friction_breakpoint_mm_s``, e.g. the identified one); default the controller's.
    """
    ctrl = controller_with_preset(
        controller or ControllerParams(), "table_4_5", dynamic_ff_enabled=False, velocity_feedforward_enabled=True
    )
    if friction is not None:
        from dataclasses import replace

        ctrl = replace(
            ctrl,
            friction_poly1_permille=tuple(friction["friction_poly1"]),
            friction_poly2_permille=tuple(friction["friction_poly2"]),
            friction_breakpoint_mm_s=float(friction["friction_breakpoint_mm_s"]),
        )
    traj = dynamic_traj(rest_s)
    raw, _ = simulate_raw(rack or RackParams(), ctrl, traj.shape[0], traj=traj, substeps=substeps)
    return raw


def _friction_ff(v_flt: np.ndarray, sign: np.ndarray, c: ControllerParams) -> np.ndarray:
    va = np.abs(v_flt)
    mag = np.where(
        va < c.friction_breakpoint_mm_s,
        np.polyval(c.friction_poly1_permille, va),
        np.polyval(c.friction_poly2_permille, va),
    )
    return sign * mag


def _held_sign(x: np.ndarray, deadband: float) -> np.ndarray:
    """sign(x) outside ±deadband, the previous value inside it (0 before the first departure), as eq. 4.9."""
    s = np.where(x > deadband, 1.0, np.where(x < -deadband, -1.0, np.nan))
    return pd.Series(s).ffill().fillna(0.0).to_numpy()


def reconstruct_tau_ref(log: pd.DataFrame, controller: ControllerParams, deadband_mm_s: float) -> np.ndarray:
    """τ_ref = mean motor torque reference - τ_fric (eqs. 4.1-4.2, 4.6-4.9 recomputed from the log)."""
    from scipy.signal import lfilter

    s = signals(log)
    alpha = math.exp(-controller.velocity_filter_omega_rad_s * SAMPLE_TIME_S)
    v_flt = lfilter([1.0 - alpha], [1.0, -alpha], s.v_uflt_mm_s)  # eq. 4.2 from v_flt = 0, as the controller
    if "v_traj_mm_s" in log.columns:
        sign = _held_sign(log["v_traj_mm_s"].to_numpy(dtype=float), controller.delta_v_mm_s)
    else:
        sign = _held_sign(lowpass_zero_phase(s.v_uflt_mm_s, 10.0), deadband_mm_s)
    tau_fric = _friction_ff(v_flt, sign, controller) if controller.friction_ff_enabled else 0.0
    return 0.5 * (s.tau_m1_ref + s.tau_m2_ref) - tau_fric


def identify_dynamic(
    log: pd.DataFrame,
    *,
    controller: ControllerParams | None = None,
    source: str = "simulated rack",
    **settings,
) -> Identification:
    """Least-squares b = [b1, b2, b3] of eq. 4.10 from a trajectory-following raw log.

    ``controller`` is only needed for a log without ``tau_ref`` (its friction model is subtracted).

    Raises
    ------
    IdentificationError
        The cart did not move, or the regressors are rank-deficient (e.g. no acceleration in the log).
    """
    cfg = {**DEFAULTS, **settings}
    s = signals(log)
    if "tau_ref" in log.columns:
        tau_raw = log["tau_ref"].to_numpy(dtype=float)
        tau_source = "logged tau_ref"
    else:
        tau_raw = reconstruct_tau_ref(log, controller or ControllerParams(), cfg["sign_deadband_mm_s"])
        tau_source = "reconstructed: motor references minus the friction feed-forward"
    if np.ptp(s.p_mm) < 1.0:
        raise IdentificationError(
            f"the cart moved only {np.ptp(s.p_mm) * 1e3:.0f} um: follow trajectories to identify the dynamics",
            None,
            source,
        )
    fc, ma = cfg["lowpass_hz"], cfg["ma_samples"]
    p = moving_average(lowpass_zero_phase(s.p_global_mm, fc), ma)
    v = moving_average(lowpass_zero_phase(derivative(p), fc), ma)
    a = moving_average(lowpass_zero_phase(derivative(v), fc), ma)
    tau_h, outliers = hampel(tau_raw, cfg["hampel_half_window"], cfg["hampel_sigmas"])
    tau_lp = lowpass_zero_phase(tau_h, fc)
    tau = moving_average(tau_lp, ma)
    X = np.column_stack([p, v, a])
    b, _, rank, sv = np.linalg.lstsq(X, tau, rcond=None)
    if rank < 3:
        raise IdentificationError(
            "the regressors p, v, a are linearly dependent in this log (rank "
            f"{rank}): it needs motion with acceleration",
            None,
            source,
        )
    fit = X @ b
    resid = tau - fit
    values = {
        "b": [float(x) for x in b],
        "b_rms_residual_permille": float(np.sqrt(np.mean(resid**2))),
        "b_r2": float(1.0 - np.sum(resid**2) / np.sum((tau - tau.mean()) ** 2)),
        "b_condition_number": float(sv[0] / sv[-1]),
        "hampel_outliers": int(outliers.sum()),
    }
    processed = pd.DataFrame(
        {
            "t_s": s.t_s,
            "p_global_raw_mm": s.p_global_mm,
            "p_global_mm": p,
            "v_raw_mm_s": derivative(p),
            "v_mm_s": v,
            "a_raw_mm_s2": derivative(v),
            "a_mm_s2": a,
            "tau_ref_raw_permille": tau_raw,
            "tau_ref_hampel_permille": tau_h,
            "tau_ref_lowpass_permille": tau_lp,
            "tau_ref_permille": tau,
            "tau_ref_fit_permille": fit,
        }
    )
    return Identification(
        experiment="dynamic",
        values=values,
        log=log,
        processed=processed,
        settings={**cfg, "tau_ref_source": tau_source, "lstsq": "numpy.linalg.lstsq (SVD)"},
        figures=figures_dynamic,
        source=source,
    )


def figures_dynamic(result: Identification) -> dict:
    """Figures 4.7-4.12: the processing of p, v, a and τ_ref on the first step, and the final data with the fit."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    d = result.processed
    t = d["t_s"].to_numpy()
    v = d["v_mm_s"].to_numpy()
    moving = np.flatnonzero(np.abs(v) > 1.0)
    # the first trajectory: from its start to the first rest after it, plus margins
    if moving.size:
        k0 = moving[0]
        breaks = np.flatnonzero(np.diff(moving) > 500)
        k1 = moving[breaks[0]] if breaks.size else moving[-1]
        sel = slice(max(k0 - 300, 0), min(k1 + 700, t.size))
    else:
        sel = slice(0, t.size)

    def one(name, title, ylabel, raw_col, cols):
        fig = Figure(figsize=(9.0, 4.5), layout="tight")
        FigureCanvasAgg(fig)
        ax = fig.subplots()
        ax.plot(t[sel], d[raw_col].to_numpy()[sel], color="0.6", lw=0.8, label="raw")
        for col, label in cols:
            ax.plot(t[sel], d[col].to_numpy()[sel], lw=1.2, label=label)
        ax.set_title(title)
        ax.set_xlabel("time t [s]")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
        return name, fig

    figs = dict(
        [
            one("fig_4_7_position", "Position, finite-jerk step (fig. 4.7)", "p_global [mm]", "p_global_raw_mm",
                [("p_global_mm", "low-pass + MA")]),
            one("fig_4_8_velocity", "Velocity by differentiation (fig. 4.8)", "v [mm/s]", "v_raw_mm_s",
                [("v_mm_s", "low-pass + MA")]),
            one("fig_4_9_acceleration", "Acceleration by differentiation (fig. 4.9)", "a [mm/s²]", "a_raw_mm_s2",
                [("a_mm_s2", "low-pass + MA")]),
            one("fig_4_10_torque", "Torque reference τ_ref (fig. 4.10)", "τ_ref [‰]", "tau_ref_raw_permille",
                [("tau_ref_hampel_permille", "Hampel"), ("tau_ref_lowpass_permille", "+ low-pass"),
                 ("tau_ref_permille", "+ MA")]),
        ]
    )  # fmt: skip

    fig = Figure(figsize=(10.0, 7.0), layout="tight")
    FigureCanvasAgg(fig)
    axs = fig.subplots(3, 1, sharex=True)
    for ax, col, lab in zip(
        axs, ("p_global_mm", "v_mm_s", "a_mm_s2"), ("p_global [mm]", "v [mm/s]", "a [mm/s²]"), strict=True
    ):
        ax.plot(t, d[col], lw=1.0)
        ax.set_ylabel(lab)
        ax.grid(True, alpha=0.3)
    axs[0].set_title("Final position, velocity and acceleration data (fig. 4.11)")
    axs[-1].set_xlabel("time t [s]")
    figs["fig_4_11_final_data"] = fig

    b = result.values["b"]
    fig = Figure(figsize=(10.0, 4.5), layout="tight")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.plot(t, d["tau_ref_permille"], color="k", lw=1.0, label="τ_ref (processed)")
    ax.plot(t, d["tau_ref_fit_permille"], color="tab:red", lw=1.0, label="least-squares fit")
    ax.set_title(f"Torque data and fit (fig. 4.12): b = [{b[0]:.5f}, {b[1]:.4f}, {b[2]:.4f}]")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("τ_ref [‰]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    figs["fig_4_12_fit"] = fig
    return figs
