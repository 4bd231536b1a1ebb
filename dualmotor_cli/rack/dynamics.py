"""One integration substep of the whole rack: drives, meshes, friction, cart (composes the topic modules).

The state is a :class:`.state.RackState` (cart, motor positions and speeds, applied torques, bristle states);
the step is a pure function: state in, state out.

Integration is semi-implicit (symplectic) Euler, which keeps the stiff flank contacts stable at 20 substeps per
millisecond.  With rigid meshes and no friction the rack is one body under a force held over the substep,
integrated exactly, so the all-effects-off rack matches a zero-order-hold discretisation to rounding.
"""

import math

from numba import njit

from ._jit import FASTMATH
from .friction import karnopp_friction_n, lugre_alpha, lugre_force_n, lugre_peak_update, lugre_z_update
from .gearbox import gearbox_force_n
from .mesh import mesh_force_n
from .motor import available_torque_permille, current_loop_step_permille
from .motor_friction import motor_friction, rail_friction
from .rail import half_gap_at_m, rail_friction_share, rigid_friction_share
from .state import RackState


@njit(cache=True, fastmath=FASTMATH)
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


@njit(cache=True, fastmath=FASTMATH)
def _three_bodies(
    s, x_c, v_c, z_c, zp_c, f_1, f_2, t_1, t_2, f_cart, h_1, h_2, share_c, share_m, sigma1s, fr_c, fr_m, rp, dt_s
):
    """Cart and both motors through their meshes, each with its friction: the one three-body step.

    ``h_1, h_2`` are the half-gaps, ``share_c``, ``share_m`` the cart's and each motor's friction shares,
    ``sigma1s = (cart, motor 1, motor 2)`` the bristle damping, and ``fr_c``, ``fr_m`` the friction parameters of
    the cart and of the motors.  The uniform rail and the rail variation differ only in these arguments.  (The
    motor-friction branch keeps its own copy: routed through here, its records changed in the last bits, since
    fastmath contracts the constant share 1 differently.)
    """
    x_1, x_2, v_1, v_2 = s.x_1_m, s.x_2_m, s.v_1_m_s, s.v_2_m_s
    fm_1 = mesh_force_n(x_1 - x_c, v_1 - v_c, h_1, rp.k_mesh, rp.c_mesh_1)
    fm_2 = mesh_force_n(x_2 - x_c, v_2 - v_c, h_2, rp.k_mesh, rp.c_mesh_2)
    x_c, v_c, z_c, zp_c = _body_step(
        x_c, v_c, z_c, zp_c, f_cart + fm_1 + fm_2, share_c, sigma1s[0], rp.inv_m_c, fr_c, dt_s
    )
    x_1, v_1, z_1, zp_1 = _body_step(
        x_1, v_1, s.z_1_m, s.zp_1_m, f_1 - fm_1, share_m, sigma1s[1], rp.inv_m_1, fr_m, dt_s
    )
    x_2, v_2, z_2, zp_2 = _body_step(
        x_2, v_2, s.z_2_m, s.zp_2_m, f_2 - fm_2, share_m, sigma1s[2], rp.inv_m_2, fr_m, dt_s
    )
    return RackState(
        x_c_m=x_c, v_c_m_s=v_c, x_1_m=x_1, v_1_m_s=v_1, x_2_m=x_2, v_2_m_s=v_2,
        tau_1_permille=t_1, tau_2_permille=t_2,
        z_c_m=z_c, z_1_m=z_1, z_2_m=z_2, zp_c_m=zp_c, zp_1_m=zp_1, zp_2_m=zp_2,
        xp_1_m=s.xp_1_m, vp_1_m_s=s.vp_1_m_s, xp_2_m=s.xp_2_m, vp_2_m_s=s.vp_2_m_s,
    )  # fmt: skip


@njit(cache=True, fastmath=FASTMATH)
def _substep_own_friction(s, x_c, v_c, z_c, zp_c, v_1, v_2, f_1, f_2, t_1, t_2, f_cart, rp, dt_s):
    """The three bodies' step when each carries its own friction curve (``rack.motor_friction_enabled``).

    The same step as the shared-curve path, with the rail's and the motors' own :class:`.motor_friction.BodyFriction`
    (share 1) in place of the rack tuple and its shares.
    """
    x_1, x_2 = s.x_1_m, s.x_2_m
    fm_1 = mesh_force_n(x_1 - x_c, v_1 - v_c, rp.half_gap_1, rp.k_mesh, rp.c_mesh_1)
    fm_2 = mesh_force_n(x_2 - x_c, v_2 - v_c, rp.half_gap_2, rp.k_mesh, rp.c_mesh_2)
    bc = rail_friction(rp)
    bm = motor_friction(rp)
    x_c, v_c, z_c, zp_c = _body_step(x_c, v_c, z_c, zp_c, f_cart + fm_1 + fm_2, 1.0, rp.mf_s1_c, rp.inv_m_c, bc, dt_s)
    x_1, v_1, z_1, zp_1 = _body_step(x_1, v_1, s.z_1_m, s.zp_1_m, f_1 - fm_1, 1.0, rp.mf_s1_1, rp.inv_m_1, bm, dt_s)
    x_2, v_2, z_2, zp_2 = _body_step(x_2, v_2, s.z_2_m, s.zp_2_m, f_2 - fm_2, 1.0, rp.mf_s1_2, rp.inv_m_2, bm, dt_s)
    return RackState(
        x_c_m=x_c, v_c_m_s=v_c, x_1_m=x_1, v_1_m_s=v_1, x_2_m=x_2, v_2_m_s=v_2,
        tau_1_permille=t_1, tau_2_permille=t_2,
        z_c_m=z_c, z_1_m=z_1, z_2_m=z_2, zp_c_m=zp_c, zp_1_m=zp_1, zp_2_m=zp_2,
        xp_1_m=s.xp_1_m, vp_1_m_s=s.vp_1_m_s, xp_2_m=s.xp_2_m, vp_2_m_s=s.vp_2_m_s,
    )  # fmt: skip


@njit(cache=True, fastmath=FASTMATH)
def position_lead_s(rp, dt_s):
    """How far semi-implicit Euler's positions lead the true ones [s]: half a substep (times the speed).

    The sensors read the position at the sample instant itself, so sampled positions are second-order
    accurate in the substep; the rigid, frictionless rack is integrated exactly and needs no shift.
    """
    return 0.0 if (rp.rigid > 0.0 and rp.fric_on == 0.0) else 0.5 * dt_s


@njit(cache=True, fastmath=FASTMATH)
def _rail_varying_bodies(s, f_1, f_2, t_1, t_2, f_cart, rp, dt_s):
    """The bodies' part of :func:`rack_substep` with friction and gaps varying along the rail (:mod:`.rail`).

    The rail's friction share follows the cart's global position, each gap its motor's (one substep's
    positions, as for every other force).  The rail's bristle damping σ1 = 2 ζ sqrt(σ0 share m) scales with the
    square root of the share, so its damping ratio stays the one set.
    """
    x_c, v_c, z_c, zp_c = s.x_c_m, s.v_c_m_s, s.z_c_m, s.zp_c_m
    xg_c = x_c + rp.start_m
    if rp.rigid > 0.0:
        share = rigid_friction_share(rp.share_c, xg_c, rp)
        f_other = f_1 + f_2 + f_cart
        if rp.fric_on == 0.0:
            v_new = v_c + dt_s * f_other * rp.inv_m_tot
            x_c = x_c + 0.5 * dt_s * (v_c + v_new)
        else:
            sigma1 = rp.sigma1_c * math.sqrt(share)
            x_c, v_new, z_c, zp_c = _body_step(x_c, v_c, z_c, zp_c, f_other, share, sigma1, rp.inv_m_tot, rp, dt_s)
        return RackState(
            x_c_m=x_c, v_c_m_s=v_new, x_1_m=x_c, v_1_m_s=v_new, x_2_m=x_c, v_2_m_s=v_new,
            tau_1_permille=t_1, tau_2_permille=t_2,
            z_c_m=z_c, z_1_m=s.z_1_m, z_2_m=s.z_2_m, zp_c_m=zp_c, zp_1_m=s.zp_1_m, zp_2_m=s.zp_2_m,
            xp_1_m=s.xp_1_m, vp_1_m_s=s.vp_1_m_s, xp_2_m=s.xp_2_m, vp_2_m_s=s.vp_2_m_s,
        )  # fmt: skip
    h_1 = half_gap_at_m(rp.half_gap_1, s.x_1_m + rp.start_m, rp.gap_phi_1, rp)
    h_2 = half_gap_at_m(rp.half_gap_2, s.x_2_m + rp.start_m, rp.gap_phi_2, rp)
    share_c = rail_friction_share(rp.share_c, xg_c, rp)
    sigma1_c = rp.sigma1_c * math.sqrt(share_c / rp.share_c) if rp.share_c > 0.0 else 0.0
    return _three_bodies(
        s, x_c, v_c, z_c, zp_c, f_1, f_2, t_1, t_2, f_cart, h_1, h_2,
        share_c, rp.share_m, (sigma1_c, rp.sigma1_1, rp.sigma1_2), rp, rp, rp, dt_s,
    )  # fmt: skip


@njit(cache=True, fastmath=FASTMATH)
def rack_substep(s, cmd1_permille, cmd2_permille, f_ext_n, rp, dt_s, alpha_cl, avg_cl):
    """Advance the rack by one substep.

    Parameters
    ----------
    s : RackState
        State at the start of the substep.
    cmd1_permille, cmd2_permille : float
        Torque commands as they reach the drives [permille].
    f_ext_n : float
        External force on the cart [N] (the weight of chapter 6, a push by hand in fig. 2.4).
    rp : RackNumeric
        Rack parameters in SI.
    dt_s : float
        Substep [s].
    alpha_cl, avg_cl : float
        The current loop's substep coefficients from
        :func:`dualmotor_cli.rack.motor.current_loop_coefficients` ((1, 0) for an ideal loop).

    Returns
    -------
    RackState
        The state at the end of the substep.

    Notes
    -----
    Each mechanism has its own substep, so that the uniform rail stays bit for bit, and the simulation core
    compiles only the one a rack uses (:func:`advance_for`).
    """
    if rp.gear_on > 0.0:
        return _geared_substep(s, cmd1_permille, cmd2_permille, f_ext_n, rp, dt_s, alpha_cl, avg_cl)
    if rp.rail_on > 0.0:
        return _rail_substep(s, cmd1_permille, cmd2_permille, f_ext_n, rp, dt_s, alpha_cl, avg_cl)
    if rp.mf_on > 0.0:
        return _own_friction_substep(s, cmd1_permille, cmd2_permille, f_ext_n, rp, dt_s, alpha_cl, avg_cl)
    return _uniform_substep(s, cmd1_permille, cmd2_permille, f_ext_n, rp, dt_s, alpha_cl, avg_cl)


@njit(cache=True, fastmath=FASTMATH)
def _drives(s, cmd1_permille, cmd2_permille, f_ext_n, rp, alpha_cl, avg_cl):
    """The drives' forces over the substep, their torques at its end, and the other forces on the cart [N]."""
    v_1, v_2 = s.v_1_m_s, s.v_2_m_s
    t_1, t_2 = s.tau_1_permille, s.tau_2_permille
    # The force over the substep is the current loop's average torque, which keeps the step second order.
    tgt_1 = available_torque_permille(cmd1_permille, v_1, rp.tau_lim, rp.v_noload, rp.sl_on)
    tgt_2 = available_torque_permille(cmd2_permille, v_2, rp.tau_lim, rp.v_noload, rp.sl_on)
    f_1 = rp.kf * (tgt_1 + (t_1 - tgt_1) * avg_cl)
    f_2 = rp.kf * (tgt_2 + (t_2 - tgt_2) * avg_cl)
    t_1 = current_loop_step_permille(t_1, tgt_1, alpha_cl)
    t_2 = current_loop_step_permille(t_2, tgt_2, alpha_cl)
    f_cart = f_ext_n + rp.k_pos * (s.x_c_m + rp.start_m)
    return f_1, f_2, t_1, t_2, f_cart


@njit(cache=True, fastmath=FASTMATH)
def _rigid_substep(s, f_1, f_2, t_1, t_2, f_cart, rp, dt_s):
    """Rigid meshes: the rack is one body under the drives' and the other forces."""
    x_c, v_c, z_c, zp_c = s.x_c_m, s.v_c_m_s, s.z_c_m, s.zp_c_m
    f_other = f_1 + f_2 + f_cart
    if rp.fric_on == 0.0:
        v_new = v_c + dt_s * f_other * rp.inv_m_tot
        x_c = x_c + 0.5 * dt_s * (v_c + v_new)  # exact for a force held over the substep
    else:
        x_c, v_new, z_c, zp_c = _body_step(x_c, v_c, z_c, zp_c, f_other, 1.0, rp.sigma1_c, rp.inv_m_tot, rp, dt_s)
    return RackState(
        x_c_m=x_c, v_c_m_s=v_new, x_1_m=x_c, v_1_m_s=v_new, x_2_m=x_c, v_2_m_s=v_new,
        tau_1_permille=t_1, tau_2_permille=t_2,
        z_c_m=z_c, z_1_m=s.z_1_m, z_2_m=s.z_2_m, zp_c_m=zp_c, zp_1_m=s.zp_1_m, zp_2_m=s.zp_2_m,
        xp_1_m=s.xp_1_m, vp_1_m_s=s.vp_1_m_s, xp_2_m=s.xp_2_m, vp_2_m_s=s.vp_2_m_s,
    )  # fmt: skip


@njit(cache=True, fastmath=FASTMATH)
def _uniform_substep(s, cmd1_permille, cmd2_permille, f_ext_n, rp, dt_s, alpha_cl, avg_cl):
    """:func:`rack_substep` on a uniform rail whose friction the bodies share (the default rack), or rigid."""
    f_1, f_2, t_1, t_2, f_cart = _drives(s, cmd1_permille, cmd2_permille, f_ext_n, rp, alpha_cl, avg_cl)
    if rp.rigid > 0.0:
        return _rigid_substep(s, f_1, f_2, t_1, t_2, f_cart, rp, dt_s)
    return _three_bodies(
        s, s.x_c_m, s.v_c_m_s, s.z_c_m, s.zp_c_m, f_1, f_2, t_1, t_2, f_cart, rp.half_gap_1, rp.half_gap_2,
        rp.share_c, rp.share_m, (rp.sigma1_c, rp.sigma1_1, rp.sigma1_2), rp, rp, rp, dt_s,
    )  # fmt: skip


@njit(cache=True, fastmath=FASTMATH)
def _own_friction_substep(s, cmd1_permille, cmd2_permille, f_ext_n, rp, dt_s, alpha_cl, avg_cl):
    """:func:`rack_substep` with each body's own friction curve (``rack.motor_friction_enabled``), or rigid."""
    f_1, f_2, t_1, t_2, f_cart = _drives(s, cmd1_permille, cmd2_permille, f_ext_n, rp, alpha_cl, avg_cl)
    if rp.rigid > 0.0:
        return _rigid_substep(s, f_1, f_2, t_1, t_2, f_cart, rp, dt_s)
    return _substep_own_friction(
        s, s.x_c_m, s.v_c_m_s, s.z_c_m, s.zp_c_m, s.v_1_m_s, s.v_2_m_s, f_1, f_2, t_1, t_2, f_cart, rp, dt_s
    )


@njit(cache=True, fastmath=FASTMATH)
def _rail_substep(s, cmd1_permille, cmd2_permille, f_ext_n, rp, dt_s, alpha_cl, avg_cl):
    """:func:`rack_substep` with friction and gaps varying along the rail (``rack.rail_variation_enabled``)."""
    f_1, f_2, t_1, t_2, f_cart = _drives(s, cmd1_permille, cmd2_permille, f_ext_n, rp, alpha_cl, avg_cl)
    return _rail_varying_bodies(s, f_1, f_2, t_1, t_2, f_cart, rp, dt_s)


# One sample's substeps per mechanism.  The simulation core calls the default rack's directly (inlined, as
# before) and takes a mechanism's as a first-class function (:func:`advance_for`), so a run compiles only the
# substeps its rack uses, and each is cached on its own.
@njit(cache=True, fastmath=FASTMATH)
def advance_uniform(s, cmd1_permille, cmd2_permille, f_ext_n, rp, dt_s, alpha_cl, avg_cl, n_sub):
    """``n_sub`` substeps of :func:`_uniform_substep` (the default rack)."""
    for _ in range(n_sub):
        s = _uniform_substep(s, cmd1_permille, cmd2_permille, f_ext_n, rp, dt_s, alpha_cl, avg_cl)
    return s


@njit(cache=True, fastmath=FASTMATH)
def advance_own_friction(s, cmd1_permille, cmd2_permille, f_ext_n, rp, dt_s, alpha_cl, avg_cl, n_sub):
    """``n_sub`` substeps of :func:`_own_friction_substep`."""
    for _ in range(n_sub):
        s = _own_friction_substep(s, cmd1_permille, cmd2_permille, f_ext_n, rp, dt_s, alpha_cl, avg_cl)
    return s


@njit(cache=True, fastmath=FASTMATH)
def advance_rail(s, cmd1_permille, cmd2_permille, f_ext_n, rp, dt_s, alpha_cl, avg_cl, n_sub):
    """``n_sub`` substeps of :func:`_rail_substep`."""
    for _ in range(n_sub):
        s = _rail_substep(s, cmd1_permille, cmd2_permille, f_ext_n, rp, dt_s, alpha_cl, avg_cl)
    return s


@njit(cache=True, fastmath=FASTMATH)
def advance_geared(s, cmd1_permille, cmd2_permille, f_ext_n, rp, dt_s, alpha_cl, avg_cl, n_sub):
    """``n_sub`` substeps of :func:`_geared_substep`."""
    for _ in range(n_sub):
        s = _geared_substep(s, cmd1_permille, cmd2_permille, f_ext_n, rp, dt_s, alpha_cl, avg_cl)
    return s


@njit(cache=True, fastmath=FASTMATH)
def substep_variant(rp):
    """Which of :func:`rack_substep`'s branches the rack ``rp`` takes: 0 the uniform rail (the default rack), 1 the
    gearbox, 2 the rail variation, 3 motor friction (the index into :data:`ADVANCE`)."""
    if rp.gear_on > 0.0:
        return 1
    if rp.rail_on > 0.0:
        return 2
    if rp.mf_on > 0.0:
        return 3
    return 0


#: The advance function of each substep variant (:func:`substep_variant`), and what each is called.
ADVANCE = (advance_uniform, advance_geared, advance_rail, advance_own_friction)
VARIANT_NAMES = ("uniform rail", "gearbox", "rail variation", "motor friction")


def advance_for(rp):
    """The advance function of the rack ``rp`` (a :class:`.params.RackNumeric`): the branch :func:`rack_substep`
    takes, chosen once per run instead of at every substep."""
    return ADVANCE[substep_variant(rp)]


@njit(cache=True, fastmath=FASTMATH)
def _pinion_step(wind_m, v_rotor, delta_m, vp, v_cart, xp, half_gap, c_gear, c_mesh, rp, dt_s):
    """One pinion between its gearbox and its mesh; returns (x_p, v_p, gearbox force, mesh force).

    Springs explicit, dampers implicit in the pinion's own speed (the rotor's and cart's at the start of the
    substep): a light pinion on the mesh's calibrated damping is then stable for any damping, and only
    k dt^2 / m_p < 4 + 2 c dt / m_p bounds the substep (:func:`.gearbox.pinion_substep_stable`).
    """
    f_spring = rp.k_gear * wind_m + c_gear * v_rotor
    damp = c_gear
    if delta_m > half_gap or delta_m < -half_gap:
        pen = delta_m - half_gap if delta_m > half_gap else delta_m + half_gap
        vp_new = (vp + dt_s * (f_spring - rp.k_mesh * pen + c_mesh * v_cart) * rp.inv_m_p) / (
            1.0 + dt_s * (damp + c_mesh) * rp.inv_m_p
        )
        fm = mesh_force_n(delta_m, vp_new - v_cart, half_gap, rp.k_mesh, c_mesh)
        if fm != 0.0:
            fg = gearbox_force_n(wind_m, v_rotor - vp_new, rp.k_gear, c_gear)
            return xp + dt_s * vp_new, vp_new, fg, fm
    # free in the gap, or the flank would pull: no mesh force
    vp_new = (vp + dt_s * f_spring * rp.inv_m_p) / (1.0 + dt_s * damp * rp.inv_m_p)
    fg = gearbox_force_n(wind_m, v_rotor - vp_new, rp.k_gear, c_gear)
    return xp + dt_s * vp_new, vp_new, fg, 0.0


@njit(cache=True, fastmath=FASTMATH)
def _geared_substep(s, cmd1_permille, cmd2_permille, f_ext_n, rp, dt_s, alpha_cl, avg_cl):
    """:func:`rack_substep` with gearbox compliance (:mod:`.gearbox`): rotor - gearbox - pinion - mesh - cart.

    The drive torque and the motor's friction share act on the rotor (the motor's bearings and seals and the
    gearhead's input stage carry most of a geared motor's no-load friction); the pinion side is frictionless.
    Its own branch, so the switched-off rack keeps its rounding bit for bit (docs/rack-model.md, recipe).
    """
    f_1, f_2, t_1, t_2, f_cart = _drives(s, cmd1_permille, cmd2_permille, f_ext_n, rp, alpha_cl, avg_cl)
    x_c, v_c = s.x_c_m, s.v_c_m_s
    v_1, v_2 = s.v_1_m_s, s.v_2_m_s
    x_1, x_2 = s.x_1_m, s.x_2_m
    xp_1, vp_1, xp_2, vp_2 = s.xp_1_m, s.vp_1_m_s, s.xp_2_m, s.vp_2_m_s
    # the pinions first, implicit in their own speed (module docstring of .gearbox); the same forces then act
    # on the rotors and the cart, so momentum is exchanged exactly
    xp_1, vp_1, fg_1, fm_1 = _pinion_step(x_1 - xp_1, v_1, xp_1 - x_c, vp_1, v_c, xp_1, rp.half_gap_1, rp.c_gear_1,
                                          rp.c_mesh_1, rp, dt_s)  # fmt: skip
    xp_2, vp_2, fg_2, fm_2 = _pinion_step(x_2 - xp_2, v_2, xp_2 - x_c, vp_2, v_c, xp_2, rp.half_gap_2, rp.c_gear_2,
                                          rp.c_mesh_2, rp, dt_s)  # fmt: skip
    x_c, v_c, z_c, zp_c = _body_step(
        x_c, v_c, s.z_c_m, s.zp_c_m, f_cart + fm_1 + fm_2, rp.share_c, rp.sigma1_c, rp.inv_m_c, rp, dt_s
    )
    x_1, v_1, z_1, zp_1 = _body_step(
        x_1, v_1, s.z_1_m, s.zp_1_m, f_1 - fg_1, rp.share_m, rp.sigma1_1, rp.inv_m_r1, rp, dt_s
    )
    x_2, v_2, z_2, zp_2 = _body_step(
        x_2, v_2, s.z_2_m, s.zp_2_m, f_2 - fg_2, rp.share_m, rp.sigma1_2, rp.inv_m_r2, rp, dt_s
    )
    return RackState(
        x_c_m=x_c, v_c_m_s=v_c, x_1_m=x_1, v_1_m_s=v_1, x_2_m=x_2, v_2_m_s=v_2,
        tau_1_permille=t_1, tau_2_permille=t_2,
        z_c_m=z_c, z_1_m=z_1, z_2_m=z_2, zp_c_m=zp_c, zp_1_m=zp_1, zp_2_m=zp_2,
        xp_1_m=xp_1, vp_1_m_s=vp_1, xp_2_m=xp_2, vp_2_m_s=vp_2,
    )  # fmt: skip
