"""Friction in the motors and gearboxes with its own stiction (thesis 6.1: "the second motor added more friction").

By default every body (rail, motor 1, motor 2) carries a share of ONE Stribeck curve, so each has the rack's
breakaway-to-Coulomb ratio F_S / F_C (1.5).  With ``rack.motor_friction_enabled`` each motor+gearbox gets its own
ratio r = F_S,m / F_C,m and its own share of the viscous term, and the rail keeps the remainder, so the totals
stay the identified ones by construction:

    F_C,m = (1 - f) / 2 F_C,          F_S,m = r F_C,m,                 (each motor; f = friction_rail_fraction)
    F_C,c = f F_C,                    F_S,c = F_S - 2 F_S,m,           (rail)
    F_v,m = φ / 2 F_v,                F_v,c = (1 - φ) F_v              (φ = motor_friction_viscous_fraction;
                                                                        the quadratic term splits the same way)

All bodies share the Stribeck velocity v_S, so at any common speed the three curves add up to the identified
g(v) + F_v |v| + F_q v^2: the friction, top-speed and breakaway experiments (section 4.4, motor 2 dragged by the
cart: all three bodies break away) read the same totals.  Each body's bristle stiffness is its share of the
breakaway, σ0_i = σ0 F_S,i / F_S, so every body reaches its breakaway at the same deflection F_S / σ0 and the
rack's pre-sliding force-deflection line is the default's; the elastic limit of body i is a fraction of its own
Coulomb deflection F_C,i / σ0_i.

The per-body numbers are a :class:`BodyFriction`, which carries the attribute names the pure friction functions
of :mod:`.friction` read from the rack tuple, so those functions run on one body's own curve with share 1.
"""

from __future__ import annotations

from collections import namedtuple

from numba import njit

from ._jit import FASTMATH

#: One body's own friction in SI (N, m/s, N/m); the attribute names of :data:`.params.RackNumeric` that the
#: functions of :mod:`.friction` and the body step read.
BodyFriction = namedtuple(
    "BodyFriction",
    ["fric_on", "lugre", "f_break", "f_coulomb", "v_stribeck", "inv_v_stribeck", "f_viscous", "f_quadratic",
     "sigma0", "inv_sigma0", "z_ba", "v_stick"],
)  # fmt: skip


def split_friction(
    f_break_n: float,
    f_coulomb_n: float,
    f_viscous: float,
    f_quadratic: float,
    sigma0_n_per_m: float,
    elastic_fraction: float,
    rail_fraction: float,
    stiction_ratio: float,
    viscous_fraction: float,
) -> dict[str, dict[str, float]]:
    """Split the identified totals into the rail's and each motor's own friction (formulas in the module doc).

    Parameters
    ----------
    f_break_n, f_coulomb_n : float
        Total breakaway F_S and Coulomb F_C [N].
    f_viscous, f_quadratic : float
        Total viscous [N/(m/s)] and quadratic [N/(m/s)^2] coefficients.
    sigma0_n_per_m : float
        Total bristle stiffness σ0 [N/m].
    elastic_fraction : float
        Elastic limit as a fraction of each body's Coulomb deflection F_C,i / σ0_i.
    rail_fraction : float
        Share f of the Coulomb level on the rail.
    stiction_ratio : float
        Each motor's F_S,m / F_C,m.
    viscous_fraction : float
        Share φ of the viscous and quadratic terms on the two motors together.

    Returns
    -------
    dict
        ``{"rail": {...}, "motor": {...}}`` with keys ``f_break``, ``f_coulomb``, ``f_viscous``, ``f_quadratic``,
        ``sigma0``, ``z_ba`` (SI); the motor entry is each motor's.

    Raises
    ------
    ValueError
        If the rail's remaining breakaway is not positive or falls below its Coulomb level.
    """
    fc_m = 0.5 * (1.0 - rail_fraction) * f_coulomb_n
    if not fc_m > 0.0:
        raise ValueError("motor_friction_enabled needs friction_rail_fraction < 1 and friction_coulomb_n > 0")
    fb_m = stiction_ratio * fc_m
    fc_c = rail_fraction * f_coulomb_n
    fb_c = f_break_n - 2.0 * fb_m
    if not (fb_c > 0.0 and fb_c >= fc_c):
        r_max = (f_break_n - fc_c) / (2.0 * fc_m)
        raise ValueError(
            f"motor_friction_stiction_ratio {stiction_ratio:g} leaves the rail a breakaway of {fb_c:.4g} N below "
            f"its Coulomb level {fc_c:.4g} N (friction_rail_fraction {rail_fraction:g}): at most {r_max:.4g}"
        )
    out = {}
    for name, fb, fc, fv_share in (
        ("rail", fb_c, fc_c, 1.0 - viscous_fraction),
        ("motor", fb_m, fc_m, 0.5 * viscous_fraction),
    ):
        s0 = sigma0_n_per_m * fb / f_break_n
        out[name] = {
            "f_break": fb,
            "f_coulomb": fc,
            "f_viscous": fv_share * f_viscous,
            "f_quadratic": fv_share * f_quadratic,
            "sigma0": s0,
            "z_ba": elastic_fraction * fc / s0,
        }
    return out


@njit(cache=True, fastmath=FASTMATH)
def rail_friction(rp):
    """The rail's own friction (:class:`BodyFriction`) from the rack tuple's ``mf_*_c`` fields."""
    return BodyFriction(
        rp.fric_on, rp.lugre, rp.mf_fb_c, rp.mf_fc_c, rp.v_stribeck, rp.inv_v_stribeck, rp.mf_fv_c, rp.mf_fq_c,
        rp.mf_s0_c, rp.mf_is0_c, rp.mf_zba_c, rp.v_stick,
    )  # fmt: skip


@njit(cache=True, fastmath=FASTMATH)
def motor_friction(rp):
    """Each motor+gearbox's own friction (:class:`BodyFriction`) from the rack tuple's ``mf_*_m`` fields."""
    return BodyFriction(
        rp.fric_on, rp.lugre, rp.mf_fb_m, rp.mf_fc_m, rp.v_stribeck, rp.inv_v_stribeck, rp.mf_fv_m, rp.mf_fq_m,
        rp.mf_s0_m, rp.mf_is0_m, rp.mf_zba_m, rp.v_stick,
    )  # fmt: skip
