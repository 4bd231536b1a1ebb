"""Constant preload ("tension torque"): the motors pull against each other by a fixed bias.

What drive vendors ship for dual-pinion racks and master-slave gantries: Fanuc's tandem control preload,
Heidenhain's tensioning torque (master-slave torque control), Fagor's PRELOAD parameter for master-slave
axes, SEW's tension torque for axis groups.  With τ_totref the torque each motor gets without compensation
(total demand 2 τ_totref):

    τ_m1 = τ_totref + P,    τ_m2 = τ_totref - P              (sum unchanged: 2 τ_totref)

so at standstill the motors pull against each other by 2P and both gaps stay closed; once |τ_totref| > P
both motors push the same way and share the load (motor 2 -- or motor 1 for negative demand -- crosses its
gap at |τ_totref| = P).

Saturation: near the torque limit the preload fades, P' = min(P, τ_lim - |τ_totref|), so the loaded motor
never saturates before the other and the sum stays 2 τ_totref up to 2 τ_lim (both motors at the limit).
λ = P'/P (1 except near the limit); sign_trqctrl = -1 while motor 2 pulls against motor 1, 0 once both push
the same way.

Default P = 143 permille, the thesis's τ_trqctrl (the single-motor static friction), so that the bias
strategies and the thesis's hold the gap with the same torque and their energy costs compare.
"""

from __future__ import annotations

from dataclasses import dataclass

from numba import njit

from ..defaults import from_yaml, param
from ._common import bias_within_limit, opposing_sign
from .base import MEM_LAMBDA, MEM_SIGN, SIG_TAU_LIM, SIG_TAU_TOTREF, Strategy


@dataclass(frozen=True)
@from_yaml("strategy.constant-preload")
class ConstantPreloadParams:
    """τ_m1 = τ_totref + P, τ_m2 = τ_totref - P."""

    preload_permille: float = param("permille", "bias P added to motor 1, taken from motor 2 (2P at standstill)", min=0)


P_BIAS = 0


@njit(cache=True)
def constant_preload_step(sig, prm, mem):
    t = sig[SIG_TAU_TOTREF]
    bias = prm[P_BIAS]
    b = bias_within_limit(bias, t, sig[SIG_TAU_LIM])
    t1 = t + b
    t2 = t - b
    mem[MEM_LAMBDA] = b / bias if bias > 0.0 else 0.0
    mem[MEM_SIGN] = opposing_sign(t1, t2)
    return t1, t2


STRATEGY = Strategy(
    "constant-preload",
    constant_preload_step,
    ConstantPreloadParams,
    "τ_totref ± P: the motors pull against each other by 2P at rest and share the load when |τ_totref| > P",
    source="Fanuc tandem preload, Heidenhain tensioning torque, Fagor PRELOAD, SEW axis-group tension",
)
