"""Load-dependent bias: the preload fades as the demand grows, until both motors push the same way.

Kollmorgen's rack-drive (dual-pinion anti-backlash) set-up: a bias current of typically 10-25 % of the
motor's continuous current keeps the motors opposed at small demand and is reduced as the commanded current
grows, so at high load both motors drive together without the bias's extra loss.  With τ_totref the torque
each motor gets without compensation (total demand 2 τ_totref):

    P(τ) = P_0 max(0, 1 - |τ_totref| / τ_end)
    τ_m1 = τ_totref + P(τ),    τ_m2 = τ_totref - P(τ)        (sum unchanged: 2 τ_totref)

The unloaded motor reverses (crosses its gap) at |τ_totref| = P_0 τ_end / (τ_end + P_0), below τ_end; from
τ_end on the motors are identical (no bias, no extra copper loss, unlike the constant preload).

Saturation: as for the constant preload the bias is also capped at τ_lim - |τ_totref|, so the sum stays
2 τ_totref.  λ = P/P_0; sign_trqctrl = -1 while motor 2 pulls against motor 1.

Defaults: P_0 = 143 permille (the thesis's τ_trqctrl, for comparison with the other strategies) and
τ_end = 2 P_0 (our choice; Kollmorgen leaves both to the commissioning engineer).
"""

from __future__ import annotations

from dataclasses import dataclass

from numba import njit

from ..defaults import from_yaml, param
from ._common import bias_within_limit, opposing_sign
from .base import MEM_LAMBDA, MEM_SIGN, SIG_TAU_LIM, SIG_TAU_TOTREF, Strategy


@dataclass(frozen=True)
@from_yaml("strategy.load-dependent-bias")
class LoadDependentBiasParams:
    """τ_totref ± P(τ) with the bias P fading linearly to 0 at |τ_totref| = τ_end."""

    bias_permille: float = param("permille", "bias P_0 at zero demand", min=0)
    bias_end_permille: float = param("permille", "|τ_totref| at which the bias has faded to 0", gt=0)


P_BIAS, P_END = range(2)


@njit(cache=True)
def load_dependent_bias_step(sig, prm, mem):
    t = sig[SIG_TAU_TOTREF]
    bias = prm[P_BIAS]
    fade = 1.0 - abs(t) / prm[P_END]
    b = bias_within_limit(bias * fade if fade > 0.0 else 0.0, t, sig[SIG_TAU_LIM])
    t1 = t + b
    t2 = t - b
    mem[MEM_LAMBDA] = b / bias if bias > 0.0 else 0.0
    mem[MEM_SIGN] = opposing_sign(t1, t2)
    return t1, t2


STRATEGY = Strategy(
    "load-dependent-bias",
    load_dependent_bias_step,
    LoadDependentBiasParams,
    "τ_totref ± P(τ): the bias fades linearly with the demand; both motors drive together from τ_end on",
    source="Kollmorgen rack-drive anti-backlash (bias 10-25 % of continuous current)",
)
