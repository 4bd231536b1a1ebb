"""Small numba helpers shared by the strategies (not a strategy itself: the registry does not list it)."""

from __future__ import annotations

import math

from numba import njit

from .base import MEM_SIGN, SIG_F_SIGN, SIG_K

#: ``initial_sign`` choices: no initial sign, the disturbance's sign, the opposite of it.
INITIAL_SIGNS = ("none", "same", "opposite")


@njit(cache=True, inline="always")
def ramp01(x, lo, hi):
    """0 below ``lo``, 1 from ``hi`` on, linear between: the shape of eqs. 5.3-5.4 (``lo <= x < hi``).

    A degenerate band (``hi <= lo``) is a switch at ``lo``.
    """
    if x < lo:
        return 0.0
    if x >= hi:
        return 1.0
    return (x - lo) / (hi - lo)


@njit(cache=True, inline="always")
def or_default(x, default):
    """``x`` unless it is NaN (a ``null`` parameter), else ``default``."""
    return default if math.isnan(x) else x


@njit(cache=True, inline="always")
def apply_initial_sign(sig, mem, mode):
    """At the first sample set sign_trqctrl from the disturbance's sign: mode 1 same, 2 opposite, 0 none.

    Without a disturbance (``sig[SIG_F_SIGN] == 0``) the sign stays 0.
    """
    if sig[SIG_K] == 0.0 and mode != 0.0:
        mem[MEM_SIGN] = sig[SIG_F_SIGN] if mode == 1.0 else -sig[SIG_F_SIGN]


@njit(cache=True, inline="always")
def opposing_sign(tau_m1, tau_m2):
    """Sign of motor 2's torque while the motors pull against each other (opposite signs), else 0."""
    if tau_m1 * tau_m2 < 0.0:
        return 1.0 if tau_m2 > 0.0 else -1.0
    return 0.0


@njit(cache=True, inline="always")
def bias_within_limit(bias, tau_loaded, tau_lim):
    """The bias the motor carrying ``|tau_loaded|`` can still add before it saturates (0..``bias``).

    Shedding the bias instead of letting the loaded motor saturate keeps the sum of the two torques (the
    force on the cart) equal to the controller's demand.
    """
    room = tau_lim - abs(tau_loaded)
    if room < 0.0:
        room = 0.0
    return bias if bias < room else room
