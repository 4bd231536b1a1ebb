"""Torque feed-forward: friction model (eqs. 4.6-4.9) and dynamic model (eq. 4.10)."""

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
