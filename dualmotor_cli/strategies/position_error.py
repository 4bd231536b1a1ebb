"""Position-error switching with integral action on motor 1 only ([Schiffer, 2009], [Halt, 2009]).

The first of Schiffer's two solutions to the instability of two parallel integrators (thesis section 1.2):
only motor 1 has integral action; motor 2 is proportionally controlled and switches to a constant opposing
torque when the position error is small -- the switching strategy both theses found best.

    τ_m1 = τ_P + τ_FF + k_I τ_I
    τ_m2 = (τ_P + τ_FF)(1 - λ |s|) + λ s τ_trqctrl          (eq. 5.1 with motor 2's share without integral)
    λ    = 1 - ramp(|e|; e_min, e_max)                        (λ = 1 at small error, as λ_s of chapter 5)
    s    = -1 if e > e_min, +1 if e < -e_min, held otherwise  (motor 2 opposes the approach, as eq. 5.6)

τ_P, τ_I, τ_FF are the proportional, integral and feed-forward parts of the controller's τ_totref (per motor).

Choices made here (the predecessors worked on position steps without trajectories or feed-forward):

- ``error: s`` (default) switches on e = s_traj - p, the error to the step's end point -- the error of a
  position step response, which is what Schiffer and Halt switched on.  ``error: p`` uses the tracking error
  p_traj - p instead; while a trajectory is tracked that error stays far below any sensible band, so motor 2
  then opposes throughout the motion.
- The controller has one integrator whose output τ_I goes to each motor in regular control (2 τ_I on the
  cart).  With ``integral_factor_m1 = 2`` (default) motor 1 carries that whole integral action, so the
  integral gain seen by the cart is the tuned one whichever mode motor 2 is in; 1 keeps only motor 1's own
  share (the integral gain on the cart halves).  The controller's anti-windup still looks at τ_totref.
- ``e_min_mm``/``e_max_mm`` default to the controller's δ_1/δ_2 (eq. 4.8), as the thesis did for λ_s.

Saturation: τ_m1 may exceed what τ_totref would ask when the integral is large; the core clips it.
"""

from __future__ import annotations

from dataclasses import dataclass

from numba import njit

from ..defaults import from_yaml, param
from ._common import INITIAL_SIGNS, apply_initial_sign, or_default
from .base import (
    MEM_LAMBDA,
    MEM_SIGN,
    SIG_DELTA1,
    SIG_DELTA2,
    SIG_E_S,
    SIG_P_ERROR,
    SIG_TAU_FF,
    SIG_TAU_I,
    SIG_TAU_P,
    Strategy,
)
from .thesis import lambda_s, sign_trqctrl_s, tau_m2_eq51

ERRORS = ("s", "p")


@dataclass(frozen=True)
@from_yaml("strategy.position-error")
class PositionErrorParams:
    """Motor 2 opposes when the position error is small; motor 1 alone has integral action."""

    error: str = param("", "switch on e_s = s_traj - p (s, the step's error) or p_traj - p (p)", choices=ERRORS)
    tau_trqctrl_permille: float = param("permille", "motor 2's opposing torque at small error", min=0, max=1000)
    e_min_mm: float | None = param("mm", "|e| below which motor 2 fully opposes (null: the controller's δ_1)", min=0)
    e_max_mm: float | None = param("mm", "|e| from which motor 2 is in regular control (null: δ_2)", gt=0)
    integral_factor_m1: float = param(
        "", "motor 1 gets this times τ_I (2: all the integral action of both motors)", min=0
    )
    initial_sign: str = param(
        "", "opposing sign at t=0 relative to the disturbance: none, same, opposite", choices=INITIAL_SIGNS
    )

    def __post_init__(self):
        if self.e_min_mm is not None and self.e_max_mm is not None and self.e_max_mm <= self.e_min_mm:
            raise ValueError("e_max_mm must be > e_min_mm")


P_ERROR, P_TAU, P_EMIN, P_EMAX, P_KI, P_INIT = range(6)


@njit(cache=True)
def position_error_step(sig, prm, mem):
    apply_initial_sign(sig, mem, prm[P_INIT])
    e = sig[SIG_E_S] if prm[P_ERROR] == 0.0 else sig[SIG_P_ERROR]
    emin = or_default(prm[P_EMIN], sig[SIG_DELTA1])
    emax = or_default(prm[P_EMAX], sig[SIG_DELTA2])
    sgn = sign_trqctrl_s(e, emin, mem[MEM_SIGN])
    lam = lambda_s(e, emin, emax, False)
    mem[MEM_LAMBDA] = lam
    mem[MEM_SIGN] = sgn
    regular = sig[SIG_TAU_P] + sig[SIG_TAU_FF]
    return regular + prm[P_KI] * sig[SIG_TAU_I], tau_m2_eq51(regular, lam, sgn, prm[P_TAU])


STRATEGY = Strategy(
    "position-error",
    position_error_step,
    PositionErrorParams,
    "integral action on motor 1 only; motor 2 switches to an opposing torque when the position error is small",
    source="Schiffer 2009, Halt 2009 (thesis section 1.2)",
)
