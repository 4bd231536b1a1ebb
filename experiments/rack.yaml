# The simulated test rack (thesis chapter 2). Units are in the key names.
# Sources: "thesis" = the master thesis this project implements (section/figure cited); "derived" = computed
# from thesis numbers (the derivation is in dualmotor_cli/constants.py); "calibrated" = chosen so that the
# identification experiments (`dualmotor identify all`) give back the thesis's measurements.
# Calibration check of 2026-12-14 (`dualmotor identify all`, values and procedures in docs/identification.md):
# every value below was derived from the thesis and the identification confirms it within the tolerances of
# calibration_targets (with the LuGre fix of docs/identification.md in the core) -- gaps +0.2/+0.3 %, friction
# curve within 1.9 % of eq. 4.7 over 0-200 mm/s, static friction 144 vs 143 permille, b3 0.4986 vs 0.493, top
# speed 287.7 vs 288 mm/s -- so none was changed.
rack:
  # --- bodies -------------------------------------------------------------------------------------------
  # Total effective mass from b3 = 0.493 permille per mm/s^2 (eq. 4.12) with both motors fed the same torque:
  # 2 * 0.388 N/permille * 0.493 * 1000 = 383 kg (derived). Split between cart and the two motors' reflected
  # rotor+gear inertia (m = J / (0.81655 mm)^2): a middle split; light motors make the rig rattle while
  # decelerating, heavy ones give large standstill limit cycles (exploratory study, docs/rack-model.md).
  # Calibrated: the dynamic experiment (eqs. 4.10-4.12) gives back b3 = 0.4986 (+1.1 %).
  cart_mass_kg: 243.0
  motor1_mass_kg: 70.0
  motor2_mass_kg: 70.0

  # --- backlash (thesis section 2.3, figure 2.4, eq. 2.1) ----------------------------------------------
  backlash_enabled: true
  # Calibrated: the backlash experiment (fig. 2.4) reads 257.4 and 163.9 um -- the gap plus ~0.5 um of mesh
  # compression under the drag force, as any measurement through the encoders; left at the thesis's values.
  gap_motor1_um: 256.9          # thesis: Δp_1
  gap_motor2_um: 163.4          # thesis: Δp_2
  mesh_stiffness_n_per_um: 30.0 # steel flank contact; gives a 120 Hz motor-on-cart mode
  mesh_damping_ratio: 0.7       # well damped: below ~0.5 the meshes rattle on deceleration
  initial_flank_m1: 1           # thesis section 1.2: both motors start in contact
  initial_flank_m2: 1

  # --- friction (thesis figure 4.3, eq. 4.7, section 4.4) ----------------------------------------------
  # eq. 4.7 is the stationary torque per motor with both motors driving, so the total friction force is
  # 2 * 0.388 N/permille * mag_fric(v): Coulomb ~ 47.7 permille -> 37.0 N, viscous 0.345 -> 0.268 N/(mm/s),
  # quadratic -0.000233 -> -1.81e-4 N/(mm/s)^2 (derived from polynomial 2). The breakaway force is the
  # single-motor static friction, 143 permille on one motor = 55.5 N (section 4.4); the Stribeck decay from
  # it to Coulomb by ~5 mm/s reproduces polynomial 1.
  # Calibrated: the friction experiment (velocity steps 0.5-200 mm/s) fits -3.912 v + 66.32 / -1.665e-4 v^2 +
  # 0.3290 v + 48.42 switching at 4.22 mm/s, within 1.9 % of eq. 4.7 (a search over F_C, v_S, F_v, F_q reached
  # only 1.6 %: an exponential Stribeck part cannot follow polynomial 1's straight line); the breakaway
  # experiment (section 4.4, motor 2 dragged by the cart as it is after each coast-down) reads 144 permille.
  friction_enabled: true
  friction_model: lugre
  friction_breakaway_n: 55.5
  friction_coulomb_n: 37.0
  friction_stribeck_velocity_mm_s: 2.0
  friction_viscous_n_per_mm_s: 0.2678
  friction_quadratic_n_per_mm2_s2: -1.808e-4
  friction_rail_fraction: 0.9   # most friction on the rail: more in the motors brings the rattle back
  # Pre-sliding: ~5 um of elastic deflection before breakaway (typical of profile rail guides); without it
  # the cart sticks microns from target while the integrator winds slowly, unlike the thesis's ~1 s settling.
  friction_presliding_stiffness_n_per_um: 10.0
  friction_presliding_damping_ratio: 1.0
  friction_presliding_elastic_fraction: 0.9
  friction_stick_velocity_mm_s: 1.0e-3   # Karnopp model only

  # --- drives (thesis section 2.1-2.2) ---------------------------------------------------------------------
  current_loop_enabled: true
  current_loop_time_constant_ms: 0.3
  torque_limit_permille: 1000   # thesis table 2.1: INT permille, |tau| <= u_max
  # The torque available in the direction of motion falls linearly to zero at 330 mm/s, so both motors at full
  # torque balance the friction near 288 mm/s (thesis section 2.2: v_max ~ 288 mm/s). Calibrated: the full-torque
  # experiment reads 287.7 mm/s.
  speed_limit_enabled: true
  no_load_speed_mm_s: 330.0
  command_delay_samples: 1      # EtherCAT: a command reaches the drive one cycle later

  # --- sensors (thesis table 2.1) ------------------------------------------------------------------
  quantization_enabled: true          # encoders read in whole ticks (table 2.1)
  torque_quantization_enabled: true   # torque commands and measurements are INT permille (table 2.1)
  start_position_mm: 0.0

  # --- optional effects ------------------------------------------------------------------------------------
  position_force_n_per_mm: 0.0  # b1 of eq. 4.12 is tiny: no position-dependent force by default

  # --- linear encoder noise (candidate mechanism, issue 10 item 6; off) ----------------------------------
  # A tick is 1.953727e-5 mm (thesis table 2.1), the step of an interpolated scale (~20 um signal period x
  # 1024). Such heads' electronic noise is of the order of a nanometre rms, well below the 19.5 nm tick, but the
  # head's vibration on the cart and the interpolation's residual make a standing reading toggle between
  # neighbouring ticks; the thesis's limit cycles are "surprisingly small, and seem irregular" (section 6.1).
  # 0.5 tick rms (~10 nm) is the middle of the plausible 0.1-1.5 tick range: a standing reading then toggles
  # over about 2-3 ticks.  The draws are a counter-based hash of (seed, sample, channel) (rack/encoder_noise.py).
  encoder_noise_enabled: false
  encoder_noise_ticks_rms: 0.5
  # The same seed in every ensemble member: the four strategies of a member see the same noise sample for
  # sample (common random numbers), so the paired comparisons judge the strategies, not the noise draws.
  encoder_noise_seed: 0

  # --- variation along the rail (candidate mechanism, issue 10 item 6; off) ------------------------------
  # Thesis section 2.3: the gaps are "only locally valid in one region of the rack, as the size of the backlash
  # gap may vary"; section 7: the "interesting dynamics" of the stationary torque at constant speed (fig. 4.3)
  # may come from "the varying sizes of the backlash gap across the rail".
  rail_variation_enabled: false
  # Rail friction (the cart's share, friction_rail_fraction) times 1 + a sin(2 pi x / lambda + phi) at the
  # global cart position x (start_position_mm included); the mean over a wavelength is unchanged, so the
  # identified friction curve (averaged over a long run) stays. 10 % is a typical spread of a profile-rail
  # guide's preload friction along a mounted rail; one pinion revolution (102.61 mm = 16384 ticks x
  # 3.131442945e-4 mm x N_gear 20, the denominator of eq. 2.1) is the period a mesh-driven variation has.
  rail_friction_variation_fraction: 0.1
  rail_friction_wavelength_mm: 102.61
  rail_friction_phase_deg: 0.0
  # Pinion eccentricity: each gap times 1 + b sin(2 pi x_m / lambda_g + phi_m) at its motor's global position
  # x_m, one period a pinion revolution (102.61 mm, derived above; pinion radius 16.3 mm). A radial runout e
  # changes the centre distance and the gap by 2 e tan(20 deg): b = 0.1 (+-26 um on mesh 1's 257 um) needs
  # e ~ 35 um, within a commercial-grade (DIN 8-10) pinion's runout tolerance. The two pinions are separate
  # parts, so their phases differ (90 deg apart as a default; the thesis gives none).
  gap_variation_fraction: 0.1
  gap_variation_wavelength_mm: 102.61
  gap_variation_phase_motor1_deg: 0.0
  gap_variation_phase_motor2_deg: 90.0
