"""Friction on the rail and in each motor/gearbox: LuGre (default) or Karnopp, on a Stribeck curve.

The total steady sliding friction over rail and both motors is

    F(v) = g(v) + F_v |v| + F_q v^2,   g(v) = F_C + (F_S - F_C) exp(-|v| / v_S),

the shape the thesis measured as stationary motor torque (fig. 4.3, eq. 4.7: polynomial 1 the Stribeck part,
polynomial 2 Coulomb plus viscous) with F_S the breakaway force of section 4.4.  Each body carries a share.

LuGre (Canudas de Wit et al. 1995) in its elasto-plastic form (Dupont et al. 2002) adds a bristle state z with
stiffness σ0: below breakaway the contact deflects elastically (pre-sliding, a few um), beyond it the body
slides; stick-slip and hunting under integral control come out of it.  Karnopp is the simpler alternative: a body
inside a small speed band sticks while the other forces stay below its breakaway share.
"""

import math

from numba import njit

from ._jit import FASTMATH


@njit(cache=True, fastmath=FASTMATH)
def stribeck_n(v_abs_m_s, f_break_n, f_coulomb_n, v_stribeck_m_s):
    """g(|v|) [N]: Coulomb level plus the Stribeck excess decaying from the breakaway force."""
    return stribeck_of_ratio_n(v_abs_m_s / v_stribeck_m_s, f_break_n, f_coulomb_n)


@njit(cache=True, fastmath=FASTMATH)
def stribeck_of_ratio_n(x, f_break_n, f_coulomb_n):
    """g [N] at the speed ratio ``x`` = |v| / v_S (:func:`stribeck_n`; LuGre's hot path has x at hand)."""
    if x > 40.0:  # exp(-40) is far below any force resolution; skipping it saves time at speed
        return f_coulomb_n
    if x < 1e-4:  # creeping: second order is exact to 1e-13 and avoids a libm call in the hot path
        return f_coulomb_n + (f_break_n - f_coulomb_n) * (1.0 - x + 0.5 * x * x)
    return f_coulomb_n + (f_break_n - f_coulomb_n) * math.exp(-x)


@njit(cache=True, fastmath=FASTMATH)
def sliding_friction_n(v_abs_m_s, rp):
    """Total steady sliding friction magnitude [N] at speed ``v_abs_m_s`` [m/s] (all bodies together)."""
    return (
        stribeck_n(v_abs_m_s, rp.f_break, rp.f_coulomb, rp.v_stribeck)
        + rp.f_viscous * v_abs_m_s
        + rp.f_quadratic * v_abs_m_s * v_abs_m_s
    )


@njit(cache=True, fastmath=FASTMATH)
def below_sliding_deflection(z_abs_m, v_abs_m_s, rp):
    """True if |z| is certainly below the sliding deflection z_ss = g(|v|)/σ0, known without the exponential.

    exp(-x) >= 1 - x + x^2/2 - x^3/6 for x >= 0, so g(|v|) >= F_C + (F_S - F_C) max(0, that) when F_S >= F_C
    (and g >= F_S otherwise); the margin of 1e-12 covers the rounding of g under fastmath.  A True answer is the
    one the exponential would give; False means: evaluate it.  At standstill most substeps ask only this.
    """
    return below_sliding_deflection_x(z_abs_m, v_abs_m_s * rp.inv_v_stribeck, rp)


@njit(cache=True, fastmath=FASTMATH)
def below_sliding_deflection_x(z_abs_m, x, rp):
    """:func:`below_sliding_deflection` at the speed ratio ``x`` = |v| / v_S."""
    lower = 1.0 - x * (1.0 - x * (0.5 - x * (1.0 / 6.0)))
    if lower < 0.0:
        lower = 0.0
    df = rp.f_break - rp.f_coulomb
    g_lo = rp.f_coulomb + df * lower if df > 0.0 else rp.f_break
    return z_abs_m < g_lo * rp.inv_sigma0 * (1.0 - 1e-12)


@njit(cache=True, fastmath=FASTMATH)
def lugre_alpha(v_m_s, z_m, z_peak_m, rp):
    """Elasto-plastic α(z, v) and the Stribeck level g(|v|) [N per unit share].

    α = 0 while the bristles unload (sign z ≠ sign v), while |z| is below the elastic limit z_ba, and while they
    reload below the deflection ``z_peak_m`` where they last turned back (Masing's rule: reloading follows the
    elastic line to the turning point).  Beyond that α follows the virgin curve, rising smoothly (smoothstep)
    to 1 at the sliding deflection z_ss = g/σ0.  The turning-point memory keeps the micro-oscillations that
    every INT torque step excites from ratcheting the bristles (plastic drift) while the cart stands still.
    """
    za = abs(z_m)
    if z_m * v_m_s > 0.0 and za > rp.z_ba:
        x = abs(v_m_s) * rp.inv_v_stribeck  # one speed ratio for the bound and for g (no division)
        if za < z_peak_m and below_sliding_deflection_x(za, x, rp):
            return 0.0, 1.0  # reloading below every sliding deflection: the same answer without the exponential
        g = stribeck_of_ratio_n(x, rp.f_break, rp.f_coulomb)
        z_ss = g * rp.inv_sigma0
        if za < z_peak_m and za < z_ss:
            return 0.0, 1.0  # reloading on the elastic line towards the turning point (Masing)
        if za >= z_ss:
            # sliding, also when the turning point was set at a lower speed where g(v) was higher
            return 1.0, g
        u = (za - rp.z_ba) / (z_ss - rp.z_ba)
        return u * u * (3.0 - 2.0 * u), g
    return 0.0, 1.0


@njit(cache=True, fastmath=FASTMATH)
def lugre_force_n(v_m_s, z_m, share, sigma1, alpha, g, rp):
    """Friction force [N] on a body with bristle state z (elasto-plastic LuGre, Dupont et al. 2002).

    F = -(share (σ0 z + F_v v + F_q v |v|) + σ1 dz/dt), dz/dt = v (1 - α σ0 z / (g sign v)).
    """
    zdot = v_m_s
    if alpha > 0.0:
        zdot = v_m_s - alpha * rp.sigma0 * abs(v_m_s) * z_m / g
    return -(share * (rp.sigma0 * z_m + rp.f_viscous * v_m_s + rp.f_quadratic * v_m_s * abs(v_m_s)) + sigma1 * zdot)


@njit(cache=True, fastmath=FASTMATH)
def lugre_z_update(z_m, v_m_s, alpha, g, rp, dt_s):
    """Advance the bristle state over a substep at speed ``v_m_s`` with α frozen.

    The ODE is then linear in z and is integrated implicitly, which stays stable however fast the bristles
    are compared with the substep; in the elastic region the bristles follow the body (z and x move in lockstep).
    """
    if alpha == 0.0:
        z_new = z_m + v_m_s * dt_s
        if z_new * v_m_s > 0.0 and abs(z_new) > rp.z_ba:
            x = abs(v_m_s) * rp.inv_v_stribeck
            if not below_sliding_deflection_x(abs(z_new), x, rp):
                # a fast substep must not carry the bristles past their sliding deflection (friction would then
                # push the body on the next substep)
                z_lim = stribeck_of_ratio_n(x, rp.f_break, rp.f_coulomb) * rp.inv_sigma0
                if abs(z_new) > z_lim:
                    z_new = z_lim if v_m_s > 0.0 else -z_lim
        return z_new
    z_ss = g * rp.inv_sigma0
    rg = alpha * rp.sigma0 * abs(v_m_s) * dt_s  # r g: the relaxation rate r per substep times g
    if rg < 1e-4 * g:
        z_new = z_m + v_m_s * dt_s - rg * z_m / g  # forward Euler: z + (v - α σ0 |v| z / g) dt
    else:
        # relaxation towards z_eq = ±z_ss/α at rate r per substep (r z_eq = v dt); backward Euler is L-stable
        # and its error stays in the bristles' microsecond transient (the exact exponential costs a libm call).
        # (z + v dt) / (1 + r) with r = rg / g, as one division
        z_new = (z_m + v_m_s * dt_s) * g / (g + rg)
    if alpha == 1.0 and abs(z_new) > z_ss:
        z_new = z_ss if v_m_s > 0.0 else -z_ss
    return z_new


@njit(cache=True, fastmath=FASTMATH)
def lugre_peak_update(z_peak_m, z_old_m, z_new_m, alpha):
    """Turning-point memory: follows |z| while the bristles flow plastically, forgets it when z changes sign."""
    if z_old_m * z_new_m <= 0.0:
        return 0.0
    if alpha > 0.0:
        return abs(z_new_m)
    return z_peak_m


@njit(cache=True, fastmath=FASTMATH)
def karnopp_friction_n(v_m_s, f_other_n, share, rp):
    """Friction force [N] on one body (Karnopp model) and whether the body sticks.

    Parameters
    ----------
    v_m_s : float
        The body's speed [m/s].
    f_other_n : float
        Sum of all other forces on the body [N].
    share : float
        The body's share of the total friction (0..1).
    rp : RackNumeric
        Rack parameters (friction curve, breakaway force, stick band).

    Returns
    -------
    (float, bool)
        Friction force [N] (opposing motion or the applied force) and True while sticking.
    """
    if abs(v_m_s) < rp.v_stick:
        if abs(f_other_n) <= share * rp.f_break:
            return -f_other_n, True
        f0 = share * sliding_friction_n(0.0, rp)
        return (-f0 if f_other_n > 0.0 else f0), False
    f = share * sliding_friction_n(abs(v_m_s), rp)
    return (-f if v_m_s > 0.0 else f), False
