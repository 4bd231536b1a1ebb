"""Single-motor control: motor 1 gets τ_totref, motor 2 gets zero torque (thesis section 4.4)."""

from dataclasses import dataclass

from numba import njit

from .base import SIG_TAU_TOTREF, Strategy


@dataclass(frozen=True)
class SingleMotorParams:
    """No parameters."""


@njit(cache=True)
def single_motor_step(sig, prm, mem):
    return sig[SIG_TAU_TOTREF], 0.0


STRATEGY = Strategy(
    "single-motor",
    single_motor_step,
    SingleMotorParams,
    "motor 1 alone; motor 2 is dragged along at zero torque",
    source="thesis section 4.4",
)
