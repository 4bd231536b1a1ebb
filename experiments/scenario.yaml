# External force on the cart (thesis section 6.2; profiles and repetitions: dualmotor_cli/scenarios.py).
# No disturbance by default.
scenario:
  force_n: 0.0
  t_on_s: 1.0
  t_off_s: null                     # null: held to the end of the run
  rise_s: 0.0                       # 0: a true step
  fall_s: 0.0
  edge: cosine                      # raised-cosine edges (linear: ramps)
  profile: trapezoid                # edges rise_s/fall_s, held between (half_sine: a pulse t_on_s..t_off_s)
  force_sign_relative_to_motor2: auto   # the active strategy's initial_sign if same/opposite, else force_n's sign
  seed: null                        # repetition k: --set scenario.seed=k (null: no jitter)
  timing_jitter_s: 0.0
  rise_jitter_fraction: 0.0
