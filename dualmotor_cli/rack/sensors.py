"""The rack's sensors in their raw I/O types (table 2.1).

Linear encoder: UDINT ticks of 1.953727e-5 mm (wraps at 2^32); motor encoders: DINT ticks of
3.131442945e-4 mm of rack travel; torque measurements: INT permille.  The controller sees only these.
"""

import math

from numba import njit

UDINT_MOD = 4294967296
UDINT_HALF = 2147483648
DINT_MOD = 4294967296
DINT_HALF = 2147483648


@njit(cache=True, inline="always")
def linear_encoder_ticks(x_global_m, s_lin_m):
    """UDINT reading of the linear encoder for a global cart position [m]."""
    t = int(math.floor(x_global_m / s_lin_m))
    return t % UDINT_MOD


@njit(cache=True, inline="always")
def udint_delta_ticks(ticks, ticks0):
    """Signed tick difference of two UDINT readings, robust to wrap-around (as a PLC computes it)."""
    d = (ticks - ticks0) % UDINT_MOD
    if d >= UDINT_HALF:
        d -= UDINT_MOD
    return d


@njit(cache=True, inline="always")
def motor_encoder_ticks(x_m, s_mot_m):
    """DINT reading of a motor encoder for a rack-equivalent motor position [m] (wraps like int32)."""
    t = int(math.floor(x_m / s_mot_m))
    t = (t + DINT_HALF) % DINT_MOD - DINT_HALF
    return t


@njit(cache=True, inline="always")
def int_permille(tau_permille, limit):
    """Round a torque to the INT permille the I/O carries, saturated at ±limit."""
    t = math.floor(tau_permille + 0.5)
    if t > limit:
        t = limit
    elif t < -limit:
        t = -limit
    return t
