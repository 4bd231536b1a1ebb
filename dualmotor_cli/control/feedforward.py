"""Torque feed-forward: friction model (eqs. 4.6-4.9) and dynamic model (eq. 4.10)."""

import numpy as np
from numba import njit

from ..util.jit import FASTMATH


@njit(cache=True, fastmath=FASTMATH)
def friction_magnitude_permille(v_abs_mm_s, cn):
    """mag_fric(|v_flt|), eq. 4.7: polynomial 1 below the breakpoint, polynomial 2 above."""
    if v_abs_mm_s < cn.v_break:
        return cn.p1_1 * v_abs_mm_s + cn.p1_0
    return (cn.p2_2 * v_abs_mm_s + cn.p2_1) * v_abs_mm_s + cn.p2_0


@njit(cache=True, fastmath=FASTMATH)
def sign_fric_v(v_traj_mm_s, sign_prev, delta_v_mm_s):
    """sign_fric/v, eq. 4.9: the sign of v_traj, held while |v_traj| <= δ_v (initialise sign_prev to 0).

    The printed "0 otherwise" branch is unreachable; the initial 0 comes from ``sign_prev`` at k = 0.
    """
    if v_traj_mm_s > delta_v_mm_s:
        return 1.0
    if v_traj_mm_s < -delta_v_mm_s:
        return -1.0
    return sign_prev


@njit(cache=True, fastmath=FASTMATH)
def sign_fric_s(e_s_mm, delta1_mm, delta2_mm):
    """sign_fric/s, eq. 4.8: a ramp in e_s = s_traj - p between δ_1 and δ_2, zero inside δ_1, ±1 beyond δ_2."""
    if e_s_mm >= delta2_mm:
        return 1.0
    if e_s_mm <= -delta2_mm:
        return -1.0
    if abs(e_s_mm) < delta1_mm:
        return 0.0
    if e_s_mm > 0.0:
        return (e_s_mm - delta1_mm) / (delta2_mm - delta1_mm)
    return (e_s_mm + delta1_mm) / (delta2_mm - delta1_mm)


@njit(cache=True, fastmath=FASTMATH)
def tau_dyn_permille(p_globtraj_mm, v_traj_mm_s, a_traj_mm_s2, b1, b2, b3):
    """Dynamic model, eq. 4.10: τ_dyn = b1 p_globtraj + b2 v_traj + b3 a_traj."""
    return b1 * p_globtraj_mm + b2 * v_traj_mm_s + b3 * a_traj_mm_s2


@njit(cache=True, fastmath=FASTMATH)
def presliding_state(z, dp_traj_mm, x_ps_mm):
    """Dahl's pre-sliding state on the trajectory, dz/dp = (1 - z sign(dp)) / x_ps (Dahl 1968), clipped to [-1, 1].

    z multiplies mag_fric: it reaches ±1 over about x_ps = F_S / σ_0 of trajectory travel, as the rack's bristles
    (LuGre, Canudas de Wit et al. 1995) deflect before gross sliding, and holds its value while p_traj stands.
    """
    if dp_traj_mm == 0.0:
        return z
    sgn = 1.0 if dp_traj_mm > 0.0 else -1.0
    z = z + dp_traj_mm / x_ps_mm * (1.0 - z * sgn)
    if z > 1.0:
        return 1.0
    if z < -1.0:
        return -1.0
    return z


@njit(cache=True, fastmath=FASTMATH)
def lugre_ff_viscous_permille(v_abs_mm_s, cn):
    """The speed-proportional part of eq. 4.7's polynomial 2, p2_2 v^2 + p2_1 v [permille]: LuGre's σ_2 term.

    What is left of mag_fric, mag_fric - this, is the Coulomb level with the Stribeck rise below the breakpoint
    (polynomial 1 minus the same term): the steady deflection the bristles carry, g(v) = σ_0 z_ss.
    """
    return (cn.p2_2 * v_abs_mm_s + cn.p2_1) * v_abs_mm_s


@njit(cache=True, fastmath=FASTMATH)
def lugre_ff_state_mm(z_mm, v_traj_mm_s, g_permille, cn, h_s):
    """The lugre feed-forward's bristle deflection after one sample [mm], driven by the trajectory's speed.

    dz/dt = v (1 - α(z, v) σ_0 z / (g(|v|) sign v)) (Canudas de Wit et al. 1995) with the elasto-plastic α of
    Dupont et al. 2002: 0 while the bristles unload (sign z ≠ sign v) or stay below the elastic limit z_ba,
    rising smoothly (smoothstep) to 1 at the sliding deflection z_ss = g / σ_0.  α is frozen over the sample and
    the linear ODE integrated backward-Euler (stable however fast the bristles relax against 1 ms).

    Parameters
    ----------
    z_mm : float
        Deflection at the start of the sample [mm].
    v_traj_mm_s : float
        The trajectory's speed over the sample [mm/s].
    g_permille : float
        The Coulomb and Stribeck part of mag_fric at |v_traj| (:func:`lugre_ff_viscous_permille`) [permille of
        τ_totref]: the steady bristle force the deflection relaxes towards.
    cn : ControllerNumeric
        ``lg_s0`` [permille/mm] and ``lg_zba`` [mm] (:func:`dualmotor_cli.control.params.lugre_ff_numeric`).
    h_s : float
        The sample time [s].
    """
    alpha = 0.0
    za = abs(z_mm)
    if z_mm * v_traj_mm_s > 0.0 and za > cn.lg_zba and g_permille > 0.0:
        z_ss = g_permille / cn.lg_s0
        if za >= z_ss:
            alpha = 1.0
        else:
            u = (za - cn.lg_zba) / (z_ss - cn.lg_zba)
            alpha = u * u * (3.0 - 2.0 * u)
    if alpha == 0.0:
        return z_mm + v_traj_mm_s * h_s
    return (z_mm + v_traj_mm_s * h_s) / (1.0 + alpha * cn.lg_s0 * abs(v_traj_mm_s) * h_s / g_permille)


@njit(cache=True, fastmath=FASTMATH)
def lugre_ff_step(z_mm, v_traj_mm_s, cn, h_s):
    """One sample of the lugre friction feed-forward: (deflection after it [mm], τ_fric [permille of τ_totref]).

    τ_fric = σ_0 z + σ_1 dz/dt + sign(v) (p2_2 v^2 + p2_1 v): LuGre's three terms with eq. 4.7 as its steady
    curve, so in steady sliding it is mag_fric(|v|) sign v, what eqs. 4.6-4.9 give, and from rest it rises over
    the bristles' deflection with their damping, as the rack's friction does.
    """
    v_abs = abs(v_traj_mm_s)
    visc = lugre_ff_viscous_permille(v_abs, cn)
    z_new = lugre_ff_state_mm(z_mm, v_traj_mm_s, friction_magnitude_permille(v_abs, cn) - visc, cn, h_s)
    tau = cn.lg_s0 * z_new + cn.lg_s1 * (z_new - z_mm) / h_s
    if v_traj_mm_s > 0.0:
        return z_new, tau + visc
    if v_traj_mm_s < 0.0:
        return z_new, tau - visc
    return z_new, tau


@njit(cache=True, fastmath=FASTMATH)
def lugre_ff_along_permille(v_traj_mm_s, cn, h_s, lead):
    """The lugre feed-forward's friction torque at every sample of a trajectory [permille of τ_totref].

    It depends on the trajectory alone, so it is computed before the closed loop runs (and compiled only for a
    run that uses it): sample k reads the speed ``lead`` samples ahead (``feedforward_preview_samples``), as the
    rest of the feed-forward does, and the bristles start undeflected.
    """
    n = v_traj_mm_s.shape[0]
    out = np.empty(n)
    z = 0.0
    for k in range(n):
        z, out[k] = lugre_ff_step(z, v_traj_mm_s[min(k + lead, n - 1)], cn, h_s)
    return out
