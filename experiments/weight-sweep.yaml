# Beyond the thesis (its section 8.1: "smooth, repeatable forces with a large variety in magnitudes"): the weight
# experiment's start (20 mm step, rest) with a smooth force pulse instead of a hung weight.
#   half-sine (default): F sin(π (t - t_on)/(t_off - t_on)) for 1 s;
#   ramp:                --set scenario.profile=trapezoid  (linear 0.5 s up, 0.5 s held, 0.5 s down).
# Magnitudes: --set scenario.force_n=F (e.g. 20, 50, 100, 140, 200, 300); the case sign(τ_m2(0)) = ±sign(F) as in
# weight.yaml (--set scenario.force_sign_relative_to_motor2=same|opposite).  No jitter: the profile is exact.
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
  force_n: 140.0
  profile: half_sine
  t_on_s: 3.0
  t_off_s: 4.0
  rise_s: 0.5                   # used by the trapezoid (ramp) variant only
  fall_s: 0.5
  edge: linear
  force_sign_relative_to_motor2: auto
simulation:
  duration_s: 7.0
