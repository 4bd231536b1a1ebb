# Thesis section 6.2 (figures 6.6-6.15): after a step the cart rests; a 140 N weight is hung on it, held until the
# cart is stationary again, then removed.  Maximum position error and settling time (into 1e-4 mm) after the
# application and after the removal, and the backlash traversal (encoder differences reset at t_on, λ,
# sign_trqctrl): analysis metrics applied_*, removed_* (docs/chapter6.md).
#
# The step: figure 6.2's limits, 20 mm (the thesis does not say which step; a short one reaches rest in 1.3 s).
# The case sign(τ_m2(0)) = ±sign(F_D): force_sign_relative_to_motor2 gives the force the sign (same) or the
# opposite sign (opposite) of motor 2's torque at t_on; `auto` takes it from the strategy's initial_sign (the
# thesis strategy's is `same` here, so `--initial-sign opposite` works), otherwise from force_n's sign (+140 N:
# after a positive step without compensation both motors hold ~+70 permille, so that is the `same` case).
# For every strategy: --set scenario.force_sign_relative_to_motor2=same|opposite.
#
# Rise and fall: 1 s raised-cosine edges by default; a true step is --set scenario.rise_s=0 --set
# scenario.fall_s=0.  The argument for the default (no-compensation errors of ~1e-1 of the gap, as the thesis
# reports, need ~1 s; a true step gives 3-5 times that) is in docs/chapter6.md and in every report.
# Repetitions (the thesis repeated each case three times): --set scenario.seed=k jitters t_on/t_off by ±0.1 s
# and the edge times by ±30 %.
trajectory:
  kind: finite_jerk
  distance_mm: 20.0
  v_max_mm_s: 200.0
  a_max_mm_s2: 200.0
  j_max_mm_s3: 300.0
strategy:
  thesis:
    initial_sign: same
scenario:
  force_n: 140.0                # thesis: F_D = 140 N
  t_on_s: 3.0                   # the step ends at 1.29 s; every strategy rests by 2.7 s
  t_off_s: 10.0                 # 7 s applied: in torque control the cart creeps into the 1e-4 mm band for ~6.5 s
  rise_s: 1.0
  fall_s: 1.0
  edge: cosine
  profile: trapezoid
  force_sign_relative_to_motor2: auto
  seed: null
  timing_jitter_s: 0.1
  rise_jitter_fraction: 0.3
simulation:
  duration_s: 16.0              # 6 s after the removal
