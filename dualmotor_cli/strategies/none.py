"""No compensation: both motors get τ_totref (thesis chapter 4, the reference case of chapter 6)."""

from dataclasses import dataclass

from numba import njit

from .base import SIG_TAU_TOTREF, Strategy


@dataclass(frozen=True)
class NoneParams:
    """No parameters."""


@njit(cache=True)
def none_step(sig, prm, mem):
    t = sig[SIG_TAU_TOTREF]
    return t, t


STRATEGY = Strategy(
    "none",
    none_step,
    NoneParams,
    "both motors fed the same torque reference τ_totref",
    source="thesis chapter 4",
)
