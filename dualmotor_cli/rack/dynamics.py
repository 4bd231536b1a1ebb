"""One integration substep of the whole rack: drives, meshes, friction, cart (composes the topic modules).

State tuple ``s = (x_c, v_c, x_1, v_1, x_2, v_2, tau_1, tau_2, z_c, z_1, z_2, zp_c, zp_1, zp_2)``: cart position
and speed [m, m/s],
each motor's rack-equivalent position and speed, measured so that ``x_i - x_c`` is the pinion's place in its
gap relative to the gap's centre, each drive's applied torque [permille], the LuGre bristle deflection of
rail, motor 1 and motor 2 [m], and each one's last turning-point deflection [m].  The step is a pure function:
state in, state out.

Integration is semi-implicit (symplectic) Euler, which keeps the stiff flank contacts stable at 20 substeps per
millisecond.  With rigid meshes and no friction the rack is one body under a force held over the substep,
integrated exactly, so the all-effects-off rack matches a zero-order-hold discretisation to rounding.
"""

from numba import njit

from .friction import karnopp_friction_n, lugre_alpha, lugre_force_n, lugre_peak_update, lugre_z_update
from .mesh import mesh_force_n
from .motor import available_torque_permille, current_loop_step_permille

N_STATE = 14


@njit(cache=True, inline="always")
def _body_step(x, v, z, zp, f_other, share, sigma1, inv_mass, rp, dt):
    """Semi-implicit Euler for one body with its friction; returns (x, v, z, z_peak)."""
    if rp.fric_on == 0.0:
        v_new = v + dt * f_other * inv_mass
        return x + dt * v_new, v_new, z, zp
    if rp.lugre > 0.0:
        alpha, g = lugre_alpha(v, z, zp, rp)
        fr = lugre_force_n(v, z, share, sigma1, alpha, g, rp)
        v_new = v + dt * (f_other + fr) * inv_mass
        z_new = lugre_z_update(z, v_new, alpha, g, rp, dt)
        return x + dt * v_new, v_new, z_new, lugre_peak_update(zp, z, z_new, alpha)
    fr, stuck = karnopp_friction_n(v, f_other, share, rp)
    if stuck:
        return x, 0.0, z, zp
    v_new = v + dt * (f_other + fr) * inv_mass
    if v * v_new < 0.0 and abs(f_other) <= share * rp.f_break:
        v_new = 0.0  # friction alone cannot reverse a body: it stops, then sticks or breaks away
    return x + dt * v_new, v_new, z, zp


@njit(cache=True, inline="always")
def rack_substep(s, cmd1_permille, cmd2_permille, f_ext_n, rp, dt_s, alpha_cl, avg_cl):
    """Advance the rack by one substep.

    Parameters
    ----------
    s : tuple of 14 float
        State (see module docstring).
    cmd1_permille, cmd2_permille : float
        Torque commands as they reach the drives [permille].
    f_ext_n : float
        External force on the cart [N] (the weight of chapter 6, a push by hand in fig. 2.4).
    rp : RackNumeric
        Rack parameters in SI.
    dt_s : float
        Substep [s].
    alpha_cl : float
        Per-substep gain of the current loop, 1 - exp(-dt/T) (1 for an ideal loop).
    avg_cl : float
        Weight of the initial torque in the substep average, (T/dt)(1 - exp(-dt/T)); see
        :func:`dualmotor_cli.rack.motor.current_loop_coefficients` (0 for an ideal loop).

    Returns
    -------
    tuple of 14 float
        The new state.
    """
    x_c, v_c, x_1, v_1, x_2, v_2, t_1, t_2, z_c, z_1, z_2, zp_c, zp_1, zp_2 = s
    # The force over the substep is the current loop's average torque, which keeps the step second order.
    tgt_1 = available_torque_permille(cmd1_permille, v_1, rp.tau_lim, rp.v_noload, rp.sl_on)
    tgt_2 = available_torque_permille(cmd2_permille, v_2, rp.tau_lim, rp.v_noload, rp.sl_on)
    f_1 = rp.kf * (tgt_1 + (t_1 - tgt_1) * avg_cl)
    f_2 = rp.kf * (tgt_2 + (t_2 - tgt_2) * avg_cl)
    t_1 = current_loop_step_permille(t_1, tgt_1, alpha_cl)
    t_2 = current_loop_step_permille(t_2, tgt_2, alpha_cl)
    f_cart = f_ext_n + rp.k_pos * (x_c + rp.start_m)

    if rp.rigid > 0.0:
        f_other = f_1 + f_2 + f_cart
        if rp.fric_on == 0.0:
            v_new = v_c + dt_s * f_other * rp.inv_m_tot
            x_c = x_c + 0.5 * dt_s * (v_c + v_new)  # exact for a force held over the substep
        else:
            x_c, v_new, z_c, zp_c = _body_step(x_c, v_c, z_c, zp_c, f_other, 1.0, rp.sigma1_c, rp.inv_m_tot, rp, dt_s)
        return (x_c, v_new, x_c, v_new, x_c, v_new, t_1, t_2, z_c, z_1, z_2, zp_c, zp_1, zp_2)

    fm_1 = mesh_force_n(x_1 - x_c, v_1 - v_c, rp.half_gap_1, rp.k_mesh, rp.c_mesh_1)
    fm_2 = mesh_force_n(x_2 - x_c, v_2 - v_c, rp.half_gap_2, rp.k_mesh, rp.c_mesh_2)
    x_c, v_c, z_c, zp_c = _body_step(
        x_c, v_c, z_c, zp_c, f_cart + fm_1 + fm_2, rp.share_c, rp.sigma1_c, rp.inv_m_c, rp, dt_s
    )
    x_1, v_1, z_1, zp_1 = _body_step(x_1, v_1, z_1, zp_1, f_1 - fm_1, rp.share_m, rp.sigma1_1, rp.inv_m_1, rp, dt_s)
    x_2, v_2, z_2, zp_2 = _body_step(x_2, v_2, z_2, zp_2, f_2 - fm_2, rp.share_m, rp.sigma1_2, rp.inv_m_2, rp, dt_s)
    return (x_c, v_c, x_1, v_1, x_2, v_2, t_1, t_2, z_c, z_1, z_2, zp_c, zp_1, zp_2)
