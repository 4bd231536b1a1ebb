# Which compensation strategy decides the motor torques (thesis chapter 5, its predecessors of section 1.2 and
# what drive vendors ship). `none`: both motors get the same torque reference τ_totref. Each strategy has its
# own section below, named like the strategy; only the section of the active one is used (all are validated).
# Torques are per motor in permille of u_max; τ_totref is what each motor gets without compensation, so the
# total demand on the cart is 2 τ_totref. Details, equations and sources: docs/strategies.md.
# CLI: --strategy NAME; the thesis's also through --lambda none|v|s --sign av|s --initial-sign same|opposite.
strategy:
  name: none

  # Thesis chapter 5: motor 1 τ_totref, motor 2 eq. 5.1 τ_totref (1 - λ|sign|) + λ sign τ_trqctrl.
  thesis:
    switching: s                 # λ: none | v (λ_v, eq. 5.3) | s (λ_s, eq. 5.4); the thesis's most promising (ch. 8)
    sign: av                     # sign_trqctrl: av (eq. 5.5) | s (eq. 5.6); av with λ_s is the thesis's pick (ch. 8)
    # the single-motor static friction (section 4.4, chosen in section 5.1): 144 as `dualmotor identify all` finds
    # it on the simulated rack (the thesis measured 143 on the real one: --set strategy.thesis.tau_trqctrl_permille=143)
    tau_trqctrl_permille: 144.0
    delta_vmin_mm_s: 0.0         # section 5.1
    delta_vmax_mm_s: 1.0         # section 5.1
    delta_pmin_mm: null          # null: the controller's friction δ_1 (section 5.1: δ_pmin = δ_1)
    delta_pmax_mm: null          # null: δ_2 (δ_pmax = δ_2)
    delta_v_mm_s: 1.0e-10        # section 5.2
    delta_a_mm_s2: 1.0e-10       # section 5.2
    initial_sign: none           # sign(τ_m2(0)) relative to the disturbance (section 6.2): none | same | opposite
    # Eqs. 5.3/5.4 as printed give λ = 0 at the stationary point; the text wants λ = 1 there (docs).
    lambda_as_printed: false
    # What motor 1 takes over as motor 2 enters torque control (chapter 7): none (eq. 5.1 as printed), total
    # (τ_m1 = 2 τ_totref - τ_m2: the sum stays the regular demand) or feedforward (motor 2's share of τ_ff)
    handover: none
    # `dualmotor tune thesis`: τ_trqctrl and the δ thresholds of λ_s (eq. 5.4, δ_pmin also of eq. 5.6); the
    # controller's δ_1 = 0.01, δ_2 = 0.1 mm lie inside
    tunable:
      tau_trqctrl_permille: [0.0, 400.0]
      delta_pmin_mm: [0.0, 0.05]
      delta_pmax_mm: [0.06, 1.0]

  # Schiffer 2009, Halt 2009: integral action on motor 1 only, motor 2 opposes when the position error is small.
  position-error:
    error: s                     # s: e_s = s_traj - p (a position step's error) | p: p_traj - p (tracking error)
    tau_trqctrl_permille: 144.0  # as the thesis's τ_trqctrl (identified single-motor static friction)
    e_min_mm: null               # null: δ_1; |e| below it motor 2 fully opposes
    e_max_mm: null               # null: δ_2; |e| from it motor 2 is in regular control (P + feed-forward)
    integral_factor_m1: 2.0      # motor 1 gets 2 τ_I: all the integral action both motors had
    initial_sign: none

  # Cairén 2013 (Schiffer's second solution): the whole controller output (one integral) on the cart, motor 2
  # always opposing with ±τ_trqctrl, its sign switched on the demand 2 τ_totref.
  distributed-integral:
    tau_trqctrl_permille: 144.0  # as the thesis's τ_trqctrl
    switch_band_permille: 143.0  # hysteresis; = τ_trqctrl: motor 2 flips only when motor 1 alone would reverse
    initial_sign: none

  # Fanuc tandem preload, Heidenhain tensioning torque, Fagor PRELOAD, SEW axis-group tension:
  # τ_m1 = τ_totref + P, τ_m2 = τ_totref - P (2P pulling match at rest, load shared when |τ_totref| > P).
  constant-preload:
    preload_permille: 143.0      # P; = τ_trqctrl so the bias strategies hold the gap like the thesis's

  # Kollmorgen rack drives: the bias (10-25 % of continuous current) fades as the demand grows.
  load-dependent-bias:
    bias_permille: 143.0         # P_0 at zero demand
    bias_end_permille: 286.0     # |τ_totref| at which the bias has faded to 0 (our choice: 2 P_0)

  # Each motor drives one direction only: τ_m1 = P + 2 max(τ_totref, 0), τ_m2 = -P + 2 min(τ_totref, 0).
  full-preload:
    preload_permille: 143.0

  # Ours (issue 12, docs/strategies.md): the motor on the demand's flank controls, the other opposes with
  # τ_o = -s P; the roles change hands (with hysteresis) instead of the controlling motor crossing its gap.
  # P = max(P_0 - κ s z, -s D/2, P_min - s D) with z = (1-w) D - 2 w d̂, d̂ a disturbance observer on the cart.
  contact-keeping:
    # P_0, P_min, κ, h and w: `dualmotor tune contact-keeping --trials 40 --members 12` (docs/tuning.md), its
    # best.yaml rounded. The compensation (c, T_c, b, T_g, σ̂_0, and T = 50 ms): chosen on the seed-1 ensemble of
    # 32 members and validated on seeds 0 and 2, where it meets every issue-12 target (docs/tuning.md, "The
    # pre-sliding term"). With c = 0 the strategy is contact keeping alone (the default until 2026-12-20).
    preload_permille: 73.0       # P_0 at zero anticipated load (tuned; 143 = τ_trqctrl before tuning)
    preload_min_permille: 30.0   # the controlling motor stays pressed this hard until it hands over (tuned)
    fade_gain: 0.3               # κ: the opposition is gone at a load of P_0/κ ≈ 240 in the direction s (tuned)
    hysteresis_permille: 187.0   # h on z (total permille, ~73 N): roles change only on a clear reversal (tuned)
    # T: 3.2 Hz, below the mesh and PI dynamics, above the weight's 1 s edges (134 ms tuned without compensation)
    observer_time_constant_ms: 50.0
    observer_weight: 0.8         # w: the anticipated demand leans on the observer (tuned)
    observer_inertia_permille_per_mm_s2: 0.493   # b_3 of eq. 4.12 (thesis)
    observer_friction_velocity_mm_s: 1.0         # v_f: = δ_vmax of λ_v (section 5.1)
    gap_motor1_um: 256.9         # thesis section 2.3: Δp_1
    gap_motor2_um: 163.4         # thesis section 2.3: Δp_2
    disturbance_compensation: 0.9  # c: 0 leaves the force on the cart to the controller (2 τ_totref); 1: full DOB
    # T_c: only d̂'s changes faster than T_c are countered, the PI's integral takes the rest. 1000 s, longer than
    # any experiment: what is countered stays countered while the cart rests. A short T_c hands the load back to
    # the PI while static friction holds the cart, which pins the error outside the settling band (docs/tuning.md)
    compensation_time_constant_s: 1000.0
    # b: only d̂'s changes beyond b per motor are countered. Static friction (143/2 ≈ 72 permille per motor at
    # breakaway, section 4.4) enters d̂ whenever the cart stops; a 140 N weight is 180 permille per motor
    # (140 N / (2 x 0.388 N/permille)). 0: every change (the behaviour before b existed)
    compensation_deadband_permille: 20.0
    # T_g: the reference must have rested this long before the compensation acts (a weight is hung on a resting
    # cart, section 6.2; the step ends in the friction change of the cart stopping). 0: always
    compensation_gate_s: 1.5
    # σ̂_0: the compensation's force estimate adds the pre-sliding friction σ̂_0 (p - p_ref) at rest, so that the
    # friction holding a resting cart is not countered as a disturbance (LuGre's σ_0, Canudas de Wit et al. 1995;
    # experiments/uncertainty.yaml spans 1-100 N/um, the default rack has 1.42). 0: off, the estimate is d̂ alone.
    # 5: chosen as above; 2.5 meets every target too, 10 loses the weight's settling to λ_s, 0 the opposite case
    observer_presliding_stiffness_n_per_um: 5.0
    # `dualmotor tune contact-keeping` varies these within [low, high] (config.validate_tunable: inside the
    # parameters' valid values)
    tunable:
      preload_permille: [0.0, 400.0]
      preload_min_permille: [0.0, 200.0]
      fade_gain: [0.0, 3.0]
      hysteresis_permille: [0.0, 200.0]
      observer_time_constant_ms: [2.0, 200.0]
      observer_weight: [0.0, 1.0]
      disturbance_compensation: [0.0, 1.0]
      compensation_time_constant_s: [0.05, 1000.0]
      compensation_deadband_permille: [0.0, 150.0]
      compensation_gate_s: [0.0, 1.5]
      observer_presliding_stiffness_n_per_um: [0.0, 100.0]
