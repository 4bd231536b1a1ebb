"""The thesis's backlash compensation (chapter 5): motor 2 switches between regular and torque control.

Motor 1 always gets τ_totref; motor 2 gets eq. 5.1,

    τ_m2 = τ_totref (1 - λ |sign_trqctrl|) + λ sign_trqctrl τ_trqctrl,

with the switching variable λ ∈ [0, 1] (1: full torque control) and the torque-control sign sign_trqctrl.

Switching variables (section 5.1)
---------------------------------
- ``none``: λ = 0 (both motors identical, the reference case of chapter 6);
- ``v``: λ_v from |v_traj| with the band δ_vmin = 0, δ_vmax = 1 mm/s (eq. 5.3);
- ``s``: λ_s from |e_s| = |s_traj - p|, the distance to the upcoming stationary point, with the band
  δ_pmin = δ_1, δ_pmax = δ_2 of the friction sign (eq. 5.4, eq. 4.8).

**Eqs. 5.3 and 5.4 as printed give λ = 0 at the stationary point** (0 below δ_min, 1 from δ_max on), i.e.
torque control while moving and regular control at rest.  Everything the text says is the opposite: the goal
is "regular control for both motors when following trajectories, except for stationary points where the
motors would work in different directions" (section 1.2, abstract), "λ = 1 meant full torque control"
(after eq. 5.1), "using λ_v resulted in permanent torque control whilst the trajectory was at a stationary
position point" (after eq. 5.3), λ_s gives "torque control relative to the current upcoming stationary
position point" (after eq. 5.4), and in section 6.2 motor 2 "transitioned to regular control" as the cart was
pushed away from the point.  So this module implements the text: λ = 1 - (printed expression), λ = 1 at
the stationary point.  ``lambda_as_printed: true`` gives the printed equations for comparison.

Torque-control sign functions (section 5.2)
-------------------------------------------
- ``av``: sign_trqctrl/av from v_traj and a_traj (eq. 5.5, δ_v = δ_a = 1e-10): -sign(v) while decelerating,
  0 while accelerating, held otherwise (so at a stationary point it keeps the sign of the approach);
- ``s``: sign_trqctrl/s from e_s (eq. 5.6): -1 if e_s > δ_pmin, +1 if e_s < -δ_pmin, held otherwise.

``initial_sign`` (chapter 6, sign(τ_m2(0)) relative to the disturbance F_D): at the first sample the held
sign is set to ±sign(F_D) of the scenario; it takes effect while the sign function holds its value (a cart
at rest), a step's deceleration sets the sign itself.

τ_m2 never exceeds max(|τ_totref|, τ_trqctrl), so this strategy saturates no motor beyond what τ_totref
already would.
"""

from __future__ import annotations

from dataclasses import dataclass

from numba import njit

from ..defaults import from_yaml, param
from ._common import INITIAL_SIGNS, apply_initial_sign, or_default, ramp01
from .base import (
    MEM_LAMBDA,
    MEM_SIGN,
    SIG_A_TRAJ,
    SIG_DELTA1,
    SIG_DELTA2,
    SIG_E_S,
    SIG_TAU_FF,
    SIG_TAU_LIM,
    SIG_TAU_TOTREF,
    SIG_V_TRAJ,
    Strategy,
)

SWITCHINGS = ("none", "v", "s")
SIGNS = ("av", "s")
#: What motor 1 takes over as motor 2 enters torque control (chapter 7's suggestions; docs/control-structures.md).
HANDOVERS = ("none", "total", "feedforward")


@dataclass(frozen=True)
@from_yaml("strategy.thesis")
class ThesisParams:
    """Eq. 5.1 with the switching variables of section 5.1 and the sign functions of section 5.2."""

    switching: str = param(
        "", "λ: none (no compensation), v (λ_v, eq. 5.3) or s (λ_s, eq. 5.4); CLI --lambda", choices=SWITCHINGS
    )
    sign: str = param("", "sign_trqctrl: av (eq. 5.5) or s (eq. 5.6); CLI --sign", choices=SIGNS)
    tau_trqctrl_permille: float = param(
        "permille", "motor 2's torque in full torque control (section 4.4)", min=0, max=1000
    )
    delta_vmin_mm_s: float = param("mm/s", "δ_vmin of λ_v (eq. 5.3)", min=0)
    delta_vmax_mm_s: float = param("mm/s", "δ_vmax of λ_v (eq. 5.3)", gt=0)
    delta_pmin_mm: float | None = param("mm", "δ_pmin of λ_s and eq. 5.6 (null: the controller's δ_1)", min=0)
    delta_pmax_mm: float | None = param("mm", "δ_pmax of λ_s (null: the controller's δ_2)", gt=0)
    delta_v_mm_s: float = param("mm/s", "δ_v of sign_trqctrl/av (eq. 5.5)", min=0)
    delta_a_mm_s2: float = param("mm/s^2", "δ_a of sign_trqctrl/av (eq. 5.5)", min=0)
    initial_sign: str = param(
        "",
        "sign_trqctrl at t=0 relative to the disturbance: none (0), same or opposite; CLI --initial-sign",
        choices=INITIAL_SIGNS,
    )
    lambda_as_printed: bool = param("", "true: eqs. 5.3/5.4 as printed (λ = 0 at rest); see docs")
    handover: str = param(
        "",
        "motor 1 takes over what motor 2 stops giving: none (eq. 5.1), total (τ_m1 = 2 τ_totref - τ_m2) or "
        "feedforward (τ_m1 = τ_totref + λ |sign| τ_ff)",
        choices=HANDOVERS,
    )

    def __post_init__(self):
        if self.delta_vmax_mm_s <= self.delta_vmin_mm_s:
            raise ValueError("delta_vmax_mm_s must be > delta_vmin_mm_s (eq. 5.3)")
        if (
            self.delta_pmin_mm is not None
            and self.delta_pmax_mm is not None
            and self.delta_pmax_mm <= self.delta_pmin_mm
        ):
            raise ValueError("delta_pmax_mm must be > delta_pmin_mm (eq. 5.4)")


# positions in prm (declaration order of ThesisParams; tests/strategies/test_thesis.py checks them)
P_SWITCHING, P_SIGN, P_TAU, P_VMIN, P_VMAX, P_PMIN, P_PMAX, P_DV, P_DA, P_INIT, P_PRINTED, P_HANDOVER = range(12)


# ----------------------------------------------------------------------------------- the equations


@njit(cache=True, inline="always")
def tau_m2_eq51(tau_totref, lam, sign_trqctrl, tau_trqctrl):
    """Eq. 5.1: τ_m2 = τ_totref (1 - λ |sign|) + λ sign τ_trqctrl [permille]."""
    return tau_totref * (1.0 - lam * abs(sign_trqctrl)) + lam * sign_trqctrl * tau_trqctrl


@njit(cache=True, inline="always")
def lambda_v(v_traj_mm_s, delta_vmin, delta_vmax, as_printed):
    """λ_v (eq. 5.3): 1 at rest, 0 from |v_traj| >= δ_vmax on (the text's intent; printed: the complement)."""
    r = ramp01(abs(v_traj_mm_s), delta_vmin, delta_vmax)
    return r if as_printed else 1.0 - r


@njit(cache=True, inline="always")
def lambda_s(e_s_mm, delta_pmin, delta_pmax, as_printed):
    """λ_s (eq. 5.4): 1 within δ_pmin of the stationary point, 0 from |e_s| >= δ_pmax on (text's intent)."""
    r = ramp01(abs(e_s_mm), delta_pmin, delta_pmax)
    return r if as_printed else 1.0 - r


@njit(cache=True, inline="always")
def sign_trqctrl_av(v_traj_mm_s, a_traj_mm_s2, delta_v, delta_a, previous):
    """sign_trqctrl/av (eq. 5.5): opposes the velocity while the cart slows down, 0 while it speeds up."""
    fwd = v_traj_mm_s > delta_v
    bwd = v_traj_mm_s < -delta_v
    acc = a_traj_mm_s2 > delta_a
    dec = a_traj_mm_s2 < -delta_a
    if (fwd and dec) or (bwd and acc):
        return -1.0 if fwd else 1.0
    if (fwd and acc) or (bwd and dec):
        return 0.0
    return previous


@njit(cache=True, inline="always")
def sign_trqctrl_s(e_s_mm, delta_pmin, previous):
    """sign_trqctrl/s (eq. 5.6): -1 if e_s > δ_pmin, +1 if e_s < -δ_pmin, held otherwise."""
    if e_s_mm > delta_pmin:
        return -1.0
    if e_s_mm < -delta_pmin:
        return 1.0
    return previous


@njit(cache=True, inline="always")
def tau_m1_handover(tau_totref, tau_m2, lam, sign_trqctrl, tau_ff, mode, tau_lim):
    """Motor 1's torque: τ_totref (mode 0, eq. 5.1); 2 τ_totref - τ_m2, so the sum stays the two motors' regular
    demand (mode 1, chapter 7: motor 1 gets the torque motor 2 stops giving); τ_totref + λ |sign| τ_ff, motor 2's
    share of the feed-forward only (mode 2).  Modes 1-2 are clipped to ±τ_lim."""
    if mode == 1.0:
        t = 2.0 * tau_totref - tau_m2
    elif mode == 2.0:
        t = tau_totref + lam * abs(sign_trqctrl) * tau_ff
    else:
        return tau_totref
    if t > tau_lim:
        return tau_lim
    if t < -tau_lim:
        return -tau_lim
    return t


# ---------------------------------------------------------------------------------------- the step


@njit(cache=True)
def thesis_step(sig, prm, mem):
    apply_initial_sign(sig, mem, prm[P_INIT])
    pmin = or_default(prm[P_PMIN], sig[SIG_DELTA1])
    pmax = or_default(prm[P_PMAX], sig[SIG_DELTA2])
    printed = prm[P_PRINTED] != 0.0
    e_s = sig[SIG_E_S]

    if prm[P_SIGN] == 0.0:
        sgn = sign_trqctrl_av(sig[SIG_V_TRAJ], sig[SIG_A_TRAJ], prm[P_DV], prm[P_DA], mem[MEM_SIGN])
    else:
        sgn = sign_trqctrl_s(e_s, pmin, mem[MEM_SIGN])

    sw = prm[P_SWITCHING]
    if sw == 1.0:
        lam = lambda_v(sig[SIG_V_TRAJ], prm[P_VMIN], prm[P_VMAX], printed)
    elif sw == 2.0:
        lam = lambda_s(e_s, pmin, pmax, printed)
    else:
        lam = 0.0

    mem[MEM_LAMBDA] = lam
    mem[MEM_SIGN] = sgn
    t = sig[SIG_TAU_TOTREF]
    t2 = tau_m2_eq51(t, lam, sgn, prm[P_TAU])
    return tau_m1_handover(t, t2, lam, sgn, sig[SIG_TAU_FF], prm[P_HANDOVER], sig[SIG_TAU_LIM]), t2


STRATEGY = Strategy(
    "thesis",
    thesis_step,
    ThesisParams,
    "motor 1 τ_totref; motor 2 eq. 5.1 with λ_v/λ_s (λ = 1 at stationary points) and sign_trqctrl/av or /s",
    source="thesis chapter 5, eqs. 5.1-5.6",
)
