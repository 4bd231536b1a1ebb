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

# Torque references that replace the controller's (dualmotor_cli/scenarios.py, OpenLoopParams): none by default.
# torque_ramp is the presliding experiment (experiments/presliding.yaml, docs/identification.md): both motors alike,
# a slow ramp between a preload and a peak held below breakaway.
open_loop:
  kind: none
  # 4 permille a motor (3.1 N in all) exceeds a motor's own friction share (~0.4 N on the default rack) tenfold, so
  # both pinions close onto their flanks, and stays far below the breakaway (55.5 N, section 4.4).
  preload_permille: 4.0
  # 20 permille a motor: 2 x 20 x 0.388 = 15.5 N, 0.42 of the Coulomb level 37 N (eq. 4.7), below the smallest
  # elastic limit of experiments/uncertainty.yaml (0.5 F_C), so the bristles stay elastic (derived).
  peak_permille: 20.0
  # 8 permille/s a motor: slow against the bristle mode (>= 8 Hz at 1 N/um on 383 kg), so the cart follows the force
  # quasi-statically; the analysis needs >= 2 permille/s (its rate window) and >= 0.5 s a ramp.
  ramp_s: 2.0
  hold_s: 0.3
  cycles: 3
  # Then once up to 58 permille a motor and back, at the cycles' rate (6.75 s up): 2 x 58 x 0.388 = 45 N, past the
  # largest elastic limit of experiments/uncertainty.yaml (0.9 F_C = 33 N) and 0.81 of the breakaway (55.5 N): the
  # deflection leaves the elastic line there, which gives the elastic fraction (identify presliding; derived).
  limit_peak_permille: 58.0
  sign: 1                           # the default rack's pinions start on the +1 flanks (rack.initial_flank_m*)
