"""One integral action distributed over both motors, motor 2 always opposing ([Cairén, 2013]).

Schiffer's second solution (thesis section 1.2): instead of two parallel integrators (unstable) or an
integrator on motor 1 only, the single controller output -- which contains the one integral action -- is
distributed over the two motors, and the switching is "based on the velocity control signal, and made it so
that one motor went in the opposite direction at all times" (Cairén's strategy as the thesis describes it):

    u    = 2 τ_totref                                  (total demand on the cart, the velocity control signal)
    s    = -1 if u > band, +1 if u < -band, held otherwise  (motor 2 opposes the direction of the demand)
    τ_m2 = s τ_trqctrl
    τ_m1 = u - τ_m2                                   (so τ_m1 + τ_m2 = u: the cart gets the full demand)

The cart thus always sees the controller's whole output, P, feed-forward and the one integral alike (the
loop gain is that of regular control), while motor 2 holds a constant counter-torque whose sign follows the
demand: λ = 1 at all times.  Both pinions cross their gaps when the demand reverses (motor 2 flips, motor 1
follows u); the hysteresis ``switch_band_permille`` keeps that from chattering while u hovers around 0.

Saturation: if |τ_m1| would exceed the drives' limit (``rack.torque_limit_permille``, ``sig[SIG_TAU_LIM]``)
motor 1 is held at the limit and motor 2 takes the rest (it stops opposing), so the sum stays u up to both
motors' limit.  λ is then the fraction of
τ_trqctrl still opposing.  sign_trqctrl records s.
"""

from __future__ import annotations

from dataclasses import dataclass

from numba import njit

from ..defaults import from_yaml, param
from ._common import INITIAL_SIGNS, apply_initial_sign
from .base import MEM_LAMBDA, MEM_SIGN, SIG_TAU_LIM, SIG_TAU_TOTREF, Strategy


@dataclass(frozen=True)
@from_yaml("strategy.distributed-integral")
class DistributedIntegralParams:
    """Motor 2 holds ±τ_trqctrl against the demand's direction; motor 1 takes the rest of the demand."""

    tau_trqctrl_permille: float = param("permille", "motor 2's constant opposing torque", min=0, max=1000)
    switch_band_permille: float = param(
        "permille",
        "hysteresis on the demand 2 τ_totref before motor 2 flips (= τ_trqctrl: when motor 1 would reverse)",
        min=0,
    )
    initial_sign: str = param(
        "", "motor 2's sign at t=0 relative to the disturbance: none, same, opposite", choices=INITIAL_SIGNS
    )


P_TAU, P_BAND, P_INIT = range(3)


@njit(cache=True)
def distributed_integral_step(sig, prm, mem):
    apply_initial_sign(sig, mem, prm[P_INIT])
    u = 2.0 * sig[SIG_TAU_TOTREF]
    band = prm[P_BAND]
    sgn = mem[MEM_SIGN]
    if u > band:
        sgn = -1.0
    elif u < -band:
        sgn = 1.0
    mem[MEM_SIGN] = sgn
    tau = prm[P_TAU]
    lim = sig[SIG_TAU_LIM]
    t2 = sgn * tau
    t1 = u - t2
    lam = 1.0 if (sgn != 0.0 and tau > 0.0) else 0.0
    if abs(t1) > lim:
        t1 = lim if t1 > 0.0 else -lim
        t2 = u - t1
        if lam > 0.0:
            lam = sgn * t2 / tau
            lam = 0.0 if lam < 0.0 else lam
    mem[MEM_LAMBDA] = lam
    return t1, t2


STRATEGY = Strategy(
    "distributed-integral",
    distributed_integral_step,
    DistributedIntegralParams,
    "the whole controller output on the cart; motor 2 always opposes, its sign switched on the demand",
    source="Cairén 2013, Schiffer 2009 second solution (thesis section 1.2)",
)
