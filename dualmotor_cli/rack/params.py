"""Parameters of the simulated test rack (thesis chapter 2) as a frozen dataclass.

User-facing values are in the units their names carry; :func:`rack_numeric` converts them once into the SI
quantities the numba core integrates (metres, newtons, kilograms).  Every physical effect has a switch so
the simulator can be reduced to closed-form cases (a rigid mass under linear feedback, for instance).
The defaults are ``experiments/rack.yaml`` (read at import, :mod:`dualmotor_cli.defaults`), which also says
where each value comes from.
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass

from ..constants import LIN_ENCODER_MM_PER_TICK, MOTOR_ENCODER_MM_PER_TICK, MOTOR_MASS_RANGE_KG, N_PER_PERMILLE
from ..defaults import from_yaml, param


@dataclass(frozen=True)
@from_yaml("rack")
class RackParams:
    """Physical parameters of the two-motor rack-and-pinion test rack."""

    # --- bodies ------------------------------------------------------------------------------------------
    cart_mass_kg: float = param("kg", "cart mass on the rail", gt=0)
    motor1_mass_kg: float = param(
        "kg", "motor 1 rotor+gear inertia as rack-equivalent mass m = J / (0.81655 mm)^2", gt=0
    )
    motor2_mass_kg: float = param("kg", "motor 2 rotor+gear inertia as rack-equivalent mass", gt=0)
    motor_mass_physical_enabled: bool = param(
        "",
        "true: each motor's mass must lie in the servo's physical range (constants.MOTOR_MASS_RANGE_KG, 9-20 kg); "
        "false admits a fitted mass outside it",
    )

    # --- backlash contact (section 2.3) -----------------------------------------------------------------
    backlash_enabled: bool = param("", "false: rigid meshes, the rack is one body")
    gap_motor1_um: float = param("um", "full gap width of mesh 1 (Δp_1, fig. 2.4)", min=0)
    gap_motor2_um: float = param("um", "full gap width of mesh 2 (Δp_2, fig. 2.4)", min=0)
    mesh_stiffness_n_per_um: float = param("N/um", "contact stiffness of each tooth flank", gt=0)
    mesh_damping_ratio: float = param("", "contact damping as a ratio of critical (motor vs cart)", min=0)
    mesh_contact_law: str = param(
        "",
        "flank damping from mesh_damping_ratio (linear-damped) or from mesh_restitution (restitution; "
        "rack/restitution.py)",
        choices=("linear-damped", "restitution"),
    )
    mesh_restitution: float = param(
        "", "coefficient of restitution of a motor-on-cart flank impact (mesh_contact_law: restitution)", gt=0, max=1
    )
    initial_flank_m1: int = param("", "flank motor 1 touches at t=0 (+1 pushes the cart forward)", choices=(-1, 1))
    initial_flank_m2: int = param("", "flank motor 2 touches at t=0", choices=(-1, 1))

    # --- friction (total over rail and both motors; fig. 4.3, section 4.4) ----------------------------
    friction_enabled: bool = param("", "false: no friction anywhere")
    friction_model: str = param(
        "", "lugre (pre-sliding, stick-slip) or karnopp (stick band)", choices=("lugre", "karnopp")
    )
    friction_breakaway_n: float = param("N", "total static (breakaway) friction F_S", min=0)
    friction_coulomb_n: float = param("N", "total Coulomb friction level F_C", min=0)
    friction_stribeck_velocity_mm_s: float = param("mm/s", "Stribeck decay velocity v_S", gt=0)
    friction_viscous_n_per_mm_s: float = param("N/(mm/s)", "total viscous coefficient")
    friction_quadratic_n_per_mm2_s2: float = param("N/(mm/s)^2", "total quadratic coefficient")
    friction_rail_fraction: float = param(
        "", "share of friction on the cart's rail (rest split on motors)", min=0, max=1
    )
    friction_presliding_stiffness_n_per_um: float = param("N/um", "LuGre bristle stiffness σ0 (total)", gt=0)
    friction_presliding_damping_ratio: float = param("", "LuGre bristle damping σ1 as a ratio of critical", min=0)
    friction_presliding_elastic_fraction: float = param(
        "",
        "elastic limit z_ba of the bristles as a fraction of the Coulomb deflection F_C/σ0",
        min=0,
        lt=1,
    )
    friction_stick_velocity_mm_s: float = param("mm/s", "Karnopp stick band half-width", gt=0)
    # --- motor/gearbox friction with its own stiction (rack/motor_friction.py; thesis section 6.1) -----------
    motor_friction_enabled: bool = param("", "false: every body carries a share of one friction curve")
    motor_friction_stiction_ratio: float = param(
        "", "each motor+gearbox's breakaway over its Coulomb level F_S,m / F_C,m (the rail keeps the rest)", min=1
    )
    motor_friction_viscous_fraction: float = param(
        "", "share of the viscous (and quadratic) friction in the two motors+gearboxes together", min=0, max=1
    )

    # --- drives -------------------------------------------------------------------------------------------
    current_loop_enabled: bool = param("", "false: ideal current loop (torque = command at once)")
    current_loop_time_constant_ms: float = param("ms", "first-order current/torque loop", gt=0)
    torque_limit_permille: float = param("permille", "drive torque saturation", gt=0)
    speed_limit_enabled: bool = param("", "false: no back-EMF torque-speed limit")
    no_load_speed_mm_s: float = param("mm/s", "speed where driving torque falls to zero", gt=0)
    command_delay_samples: int = param("samples", "samples from torque command to drive (EtherCAT)", min=0, max=5)

    # --- sensors (table 2.1) --------------------------------------------------------------------------
    quantization_enabled: bool = param("", "false: exact encoder positions (no ticks)")
    torque_quantization_enabled: bool = param("", "false: torque commands and measurements not rounded to INT")
    start_position_mm: float = param("mm", "global cart position on the rail at t=0")

    # --- optional effects -------------------------------------------------------------------------------
    position_force_n_per_mm: float = param("N/mm", "weak position-dependent force on the cart")

    # --- gearbox torsional compliance (issue 10 item 6; rack/gearbox.py) ----------------------------------
    gearbox_compliance_enabled: bool = param(
        "", "false: rigid gearboxes (encoder and pinion one body); only with backlash_enabled"
    )
    gearbox_stiffness_n_per_um: float = param(
        "N/um", "rack-equivalent torsional stiffness c_t2 / r_p^2 between rotor and pinion", gt=0, max=1000
    )
    gearbox_damping_ratio: float = param(
        "",
        "gearbox damping as a ratio of critical of the motor-on-cart mode (reduced mass as the mesh's)",
        min=0,
        max=2,
    )
    gearbox_pinion_mass_kg: float = param(
        "kg", "pinion + output stage as rack-equivalent mass (taken out of each motor's mass)", gt=0
    )

    def __post_init__(self):
        if self.motor_mass_physical_enabled:
            lo, hi = MOTOR_MASS_RANGE_KG
            for name in ("motor1_mass_kg", "motor2_mass_kg"):
                m = getattr(self, name)
                if not lo <= m <= hi:
                    raise ValueError(
                        f"{name} = {m:g} kg is outside the servo's physical range {lo:g}-{hi:g} kg (rotor + "
                        "gearhead inertia through the pinion); set motor_mass_physical_enabled: false for a fitted one"
                    )
        # each of these mechanisms has its own substep branch (rack/dynamics.py); combining two is not built yet
        on = [k for k in _EXCLUSIVE if getattr(self, k)]
        if len(on) > 1:
            raise ValueError(f"{on[0]} cannot be combined with {on[1]} (yet): switch one off")
        if self.motor_friction_enabled:
            _motor_friction_split(self)  # the rail must keep a breakaway at least its Coulomb level
        if self.gearbox_compliance_enabled and self.gearbox_pinion_mass_kg >= min(
            self.motor1_mass_kg, self.motor2_mass_kg
        ):
            raise ValueError(
                f"gearbox_pinion_mass_kg ({self.gearbox_pinion_mass_kg:g}) must be below each motor's mass "
                "(it is part of it)"
            )

    # --- linear encoder noise (rack/encoder_noise.py) -------------------------------------------------
    encoder_noise_enabled: bool = param("", "false: the linear encoder reads the floored true position")
    encoder_noise_ticks_rms: float = param(
        "ticks", "rms of the Gaussian position error added before flooring to linear-encoder ticks", min=0
    )
    encoder_noise_seed: int = param(
        "", "seed of the encoder noise (counter-based: no generator state)", min=0, max=2**53
    )

    # --- variation along the rail (rack/rail.py; thesis sections 2.3 and 7) ------------------------------
    rail_variation_enabled: bool = param("", "false: friction and gaps the same everywhere on the rail")
    rail_friction_variation_fraction: float = param(
        "", "amplitude a of the rail friction's factor 1 + a sin(2 pi x / lambda + phi)", min=0, lt=1
    )
    rail_friction_wavelength_mm: float = param("mm", "wavelength lambda of the rail friction's variation", gt=0)
    rail_friction_phase_deg: float = param("deg", "phase phi of the rail friction's variation at x = 0")
    gap_variation_fraction: float = param(
        "",
        "amplitude b of each gap's factor 1 + b sin(2 pi x_m / lambda_g + phi_m) (pinion eccentricity)",
        min=0,
        lt=1,
    )
    gap_variation_wavelength_mm: float = param("mm", "wavelength lambda_g of the gap's variation", gt=0)
    gap_variation_phase_motor1_deg: float = param("deg", "phase of mesh 1's gap variation at x_m = 0")
    gap_variation_phase_motor2_deg: float = param("deg", "phase of mesh 2's gap variation at x_m = 0")


#: Mechanisms with their own substep branch: at most one of them on at a time.
_EXCLUSIVE = ("motor_friction_enabled", "gearbox_compliance_enabled", "rail_variation_enabled")


#: SI quantities the numba core uses; built by :func:`rack_numeric`.
def _floats(t):
    """Every field as a float, so the numba core has one fixed signature."""
    return type(t)(*map(float, t))


RackNumeric = namedtuple(
    "RackNumeric",
    [
        "m_c", "m_1", "m_2", "m_tot", "inv_m_c", "inv_m_1", "inv_m_2", "inv_m_tot", "rigid",
        "half_gap_1", "half_gap_2", "k_mesh", "c_mesh_1", "c_mesh_2", "flank_1", "flank_2",
        "fric_on", "lugre", "f_break", "f_coulomb", "v_stribeck", "inv_v_stribeck", "f_viscous", "f_quadratic",
        "share_c", "share_m", "v_stick", "sigma0", "inv_sigma0", "z_ba", "sigma1_c", "sigma1_1", "sigma1_2",
        "cl_on", "tau_cl", "tau_lim", "sl_on", "v_noload", "delay",
        "quant", "tquant", "s_lin_m", "s_mot_m", "start_m", "k_pos", "kf",
        # each body's own friction (motor_friction_enabled; rack/motor_friction.py): rail _c, each motor _m
        "mf_on", "mf_fb_c", "mf_fc_c", "mf_fv_c", "mf_fq_c", "mf_s0_c", "mf_is0_c", "mf_zba_c", "mf_s1_c",
        "mf_fb_m", "mf_fc_m", "mf_fv_m", "mf_fq_m", "mf_s0_m", "mf_is0_m", "mf_zba_m", "mf_s1_1", "mf_s1_2",
        "gear_on", "k_gear", "c_gear_1", "c_gear_2", "m_p", "inv_m_p", "inv_m_r1", "inv_m_r2",
        "enc_noise", "enc_seed",
        "rail_on", "rail_fric_a", "rail_fric_k", "rail_fric_phi", "gap_b", "gap_k", "gap_phi_1", "gap_phi_2",
    ],
)  # fmt: skip


def _motor_friction_split(p: RackParams) -> dict[str, dict[str, float]]:
    """The rail's and each motor's own friction in SI (:func:`.motor_friction.split_friction`)."""
    from .motor_friction import split_friction  # numba: not imported by resolving a configuration

    sigma0 = p.friction_presliding_stiffness_n_per_um * 1e6
    return split_friction(
        p.friction_breakaway_n,
        p.friction_coulomb_n,
        p.friction_viscous_n_per_mm_s * 1e3,
        p.friction_quadratic_n_per_mm2_s2 * 1e6,
        sigma0,
        p.friction_presliding_elastic_fraction,
        p.friction_rail_fraction,
        p.motor_friction_stiction_ratio,
        p.motor_friction_viscous_fraction,
    )


def _motor_friction_fields(p: RackParams) -> dict[str, float]:
    """The ``mf_*`` fields of :data:`RackNumeric`: all zero (unused) unless motor friction is on."""
    names = [n for n in RackNumeric._fields if n.startswith("mf_")]
    if not (p.motor_friction_enabled and p.friction_enabled and p.backlash_enabled):
        return dict.fromkeys(names, 0.0)  # rigid meshes: one body carrying the identified total curve
    sp = _motor_friction_split(p)
    zeta_f = p.friction_presliding_damping_ratio
    out = {"mf_on": 1.0}
    for body, tag in (("rail", "c"), ("motor", "m")):
        b = sp[body]
        out |= {
            f"mf_fb_{tag}": b["f_break"], f"mf_fc_{tag}": b["f_coulomb"], f"mf_fv_{tag}": b["f_viscous"],
            f"mf_fq_{tag}": b["f_quadratic"], f"mf_s0_{tag}": b["sigma0"], f"mf_is0_{tag}": 1.0 / b["sigma0"],
            f"mf_zba_{tag}": b["z_ba"],
        }  # fmt: skip
    out["mf_s1_c"] = 2.0 * zeta_f * math.sqrt(sp["rail"]["sigma0"] * p.cart_mass_kg)
    out["mf_s1_1"] = 2.0 * zeta_f * math.sqrt(sp["motor"]["sigma0"] * p.motor1_mass_kg)
    out["mf_s1_2"] = 2.0 * zeta_f * math.sqrt(sp["motor"]["sigma0"] * p.motor2_mass_kg)
    return out


def mesh_damping_ratio(p: RackParams) -> float:
    """The flanks' damping ratio (motor against cart): set (``linear-damped``) or from the restitution.

    ``restitution``: ζ(e) of the Kelvin-Voigt flank that only pushes (:mod:`.restitution`), so a motor meeting
    the cart leaves it at e times the approach speed, whatever that speed.
    """
    if p.mesh_contact_law == "restitution":
        from .restitution import damping_ratio_of_restitution

        return damping_ratio_of_restitution(p.mesh_restitution)
    return p.mesh_damping_ratio


def rack_numeric(p: RackParams) -> RackNumeric:
    """Convert :class:`RackParams` to the SI tuple of the numba core.

    The mesh damping coefficient follows from the damping ratio and the reduced mass of motor and cart,
    c = 2 ζ sqrt(k μ), μ = m_m m_c / (m_m + m_c).  Each body carries its share of the friction and of the
    bristle stiffness σ0 (so all bodies have the same pre-sliding displacement), with σ1 = 2 ζ_f sqrt(σ0 m).
    """
    k = p.mesh_stiffness_n_per_um * 1e6
    zeta_mesh = mesh_damping_ratio(p)
    mu1 = p.motor1_mass_kg * p.cart_mass_kg / (p.motor1_mass_kg + p.cart_mass_kg)
    mu2 = p.motor2_mass_kg * p.cart_mass_kg / (p.motor2_mass_kg + p.cart_mass_kg)
    share_m = 0.5 * (1.0 - p.friction_rail_fraction)
    share_c = p.friction_rail_fraction
    sigma0 = p.friction_presliding_stiffness_n_per_um * 1e6
    zeta_f = p.friction_presliding_damping_ratio
    # with rigid meshes the cart's bristles carry the whole rack
    m_c_eff = p.cart_mass_kg if p.backlash_enabled else p.cart_mass_kg + p.motor1_mass_kg + p.motor2_mass_kg
    # gearbox compliance: the pinion side m_p leaves each motor's mass; the gearbox damping ratio refers to the
    # drive train's first mode, the motor against the cart (reduced mass mu, as the mesh's): referred to the
    # light pinion a few percent would leave that mode almost undamped; the mesh keeps its damping coefficient
    k_g = p.gearbox_stiffness_n_per_um * 1e6
    m_p = p.gearbox_pinion_mass_kg
    m_r1 = max(p.motor1_mass_kg - m_p, 1e-9 * p.motor1_mass_kg)  # only used with the gearbox on (m_p < m_i)
    m_r2 = max(p.motor2_mass_kg - m_p, 1e-9 * p.motor2_mass_kg)
    return _floats(
        RackNumeric(
            m_c=p.cart_mass_kg,
            m_1=p.motor1_mass_kg,
            m_2=p.motor2_mass_kg,
            m_tot=p.cart_mass_kg + p.motor1_mass_kg + p.motor2_mass_kg,
            inv_m_c=1.0 / p.cart_mass_kg,
            inv_m_1=1.0 / p.motor1_mass_kg,
            inv_m_2=1.0 / p.motor2_mass_kg,
            inv_m_tot=1.0 / (p.cart_mass_kg + p.motor1_mass_kg + p.motor2_mass_kg),
            rigid=0.0 if p.backlash_enabled else 1.0,
            half_gap_1=0.5 * p.gap_motor1_um * 1e-6,
            half_gap_2=0.5 * p.gap_motor2_um * 1e-6,
            k_mesh=k,
            c_mesh_1=2.0 * zeta_mesh * math.sqrt(k * mu1),
            c_mesh_2=2.0 * zeta_mesh * math.sqrt(k * mu2),
            flank_1=float(p.initial_flank_m1),
            flank_2=float(p.initial_flank_m2),
            fric_on=1.0 if p.friction_enabled else 0.0,
            lugre=1.0 if p.friction_model == "lugre" else 0.0,
            f_break=p.friction_breakaway_n,
            f_coulomb=p.friction_coulomb_n,
            v_stribeck=p.friction_stribeck_velocity_mm_s * 1e-3,
            inv_v_stribeck=1.0 / (p.friction_stribeck_velocity_mm_s * 1e-3),
            f_viscous=p.friction_viscous_n_per_mm_s * 1e3,
            f_quadratic=p.friction_quadratic_n_per_mm2_s2 * 1e6,
            share_c=share_c,
            share_m=share_m,
            v_stick=p.friction_stick_velocity_mm_s * 1e-3,
            sigma0=sigma0,
            inv_sigma0=1.0 / sigma0,
            z_ba=p.friction_presliding_elastic_fraction * p.friction_coulomb_n / sigma0,
            sigma1_c=2.0 * zeta_f * math.sqrt(sigma0 * share_c * m_c_eff),
            sigma1_1=2.0 * zeta_f * math.sqrt(sigma0 * share_m * p.motor1_mass_kg),
            sigma1_2=2.0 * zeta_f * math.sqrt(sigma0 * share_m * p.motor2_mass_kg),
            cl_on=1.0 if p.current_loop_enabled else 0.0,
            tau_cl=p.current_loop_time_constant_ms * 1e-3,
            tau_lim=p.torque_limit_permille,
            sl_on=1.0 if p.speed_limit_enabled else 0.0,
            v_noload=p.no_load_speed_mm_s * 1e-3,
            delay=float(p.command_delay_samples),
            quant=1.0 if p.quantization_enabled else 0.0,
            tquant=1.0 if p.torque_quantization_enabled else 0.0,
            s_lin_m=LIN_ENCODER_MM_PER_TICK * 1e-3,
            s_mot_m=MOTOR_ENCODER_MM_PER_TICK * 1e-3,
            start_m=p.start_position_mm * 1e-3,
            k_pos=p.position_force_n_per_mm * 1e3,
            kf=N_PER_PERMILLE,
            **_motor_friction_fields(p),
            gear_on=1.0 if (p.gearbox_compliance_enabled and p.backlash_enabled) else 0.0,
            k_gear=k_g,
            c_gear_1=2.0 * p.gearbox_damping_ratio * math.sqrt(k_g * mu1),
            c_gear_2=2.0 * p.gearbox_damping_ratio * math.sqrt(k_g * mu2),
            m_p=m_p,
            inv_m_p=1.0 / m_p,
            inv_m_r1=1.0 / m_r1,
            inv_m_r2=1.0 / m_r2,
            enc_noise=p.encoder_noise_ticks_rms if p.encoder_noise_enabled else 0.0,
            enc_seed=p.encoder_noise_seed,
            rail_on=1.0 if p.rail_variation_enabled else 0.0,
            rail_fric_a=p.rail_friction_variation_fraction,
            rail_fric_k=2.0 * math.pi / (p.rail_friction_wavelength_mm * 1e-3),
            rail_fric_phi=math.radians(p.rail_friction_phase_deg),
            gap_b=p.gap_variation_fraction,
            gap_k=2.0 * math.pi / (p.gap_variation_wavelength_mm * 1e-3),
            gap_phi_1=math.radians(p.gap_variation_phase_motor1_deg),
            gap_phi_2=math.radians(p.gap_variation_phase_motor2_deg),
        )
    )
