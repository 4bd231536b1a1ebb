"""Full preload: each motor only ever drives one direction, around a constant bias.

The classical dual-drive anti-backlash ("counter-torque") arrangement, the limit of the other bias schemes:
motor 1 drives forward only, motor 2 backward only, so neither pinion ever leaves its flank and no gap is
ever crossed.  With τ_totref the torque each motor gets without compensation (total demand 2 τ_totref):

    τ_m1 =  P + 2 max(τ_totref, 0),    τ_m2 = -P + 2 min(τ_totref, 0)    (sum: 2 τ_totref)

The motor on the side of the demand carries all of it; the other holds the bias.  The price: a constant
2P pulling match, and in each direction only one motor's torque is available.

Saturation: the bias is shed as the loaded motor nears the limit, P' = min(P, τ_lim - 2|τ_totref|), so the
sum stays 2 τ_totref up to one motor's limit τ_lim; beyond, the loaded motor saturates (the core clips it)
and the other stays at 0 rather than reversing.  Full preload thus halves the force available (τ_lim instead
of 2 τ_lim).  λ = P'/P; sign_trqctrl = -1 while motor 2 pulls against motor 1.

Default P = 143 permille, the thesis's τ_trqctrl.
"""

from __future__ import annotations

from dataclasses import dataclass

from numba import njit

from ..defaults import from_yaml, param
from ._common import bias_within_limit, opposing_sign
from .base import MEM_LAMBDA, MEM_SIGN, SIG_TAU_LIM, SIG_TAU_TOTREF, Strategy


@dataclass(frozen=True)
@from_yaml("strategy.full-preload")
class FullPreloadParams:
    """Motor 1 forward only (≥ P'), motor 2 backward only (≤ -P'); the loaded motor takes the demand."""

    preload_permille: float = param("permille", "bias P each motor holds at rest", min=0)


P_BIAS = 0


@njit(cache=True)
def full_preload_step(sig, prm, mem):
    u = 2.0 * sig[SIG_TAU_TOTREF]
    bias = prm[P_BIAS]
    b = bias_within_limit(bias, u, sig[SIG_TAU_LIM])
    t1 = b + (u if u > 0.0 else 0.0)
    t2 = -b + (u if u < 0.0 else 0.0)
    mem[MEM_LAMBDA] = b / bias if bias > 0.0 else 0.0
    mem[MEM_SIGN] = opposing_sign(t1, t2)
    return t1, t2


STRATEGY = Strategy(
    "full-preload",
    full_preload_step,
    FullPreloadParams,
    "motor 1 forward only, motor 2 backward only, around a bias P; the loaded motor carries the demand",
    source="classical dual-drive counter-torque arrangement (no vendor parameter; see docs/strategies.md)",
)
