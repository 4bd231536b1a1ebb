# Pre-sliding stiffness σ_0 (LuGre's bristles, beyond the thesis): both torques ramped slowly up and down below breakaway, open loop.
# The position loop is idle (p_ref = 0 held) and the torque references are the open_loop section's (defaults in
# experiments/scenario.yaml): both motors alike, from rest to a 4 permille preload, three ramps to 20 permille and
# back, one to 58 permille and back (past the bristles' elastic limit, below breakaway), then to zero. The linear
# encoder reads the cart's deflection against the force; the analysis is
#   dualmotor identify presliding --from-run RUN_DIR   (or --from-log for a rack's log of the same ramp)
# which gives σ_0 and the bristles' damping ratio from the three, and their elastic fraction from the last
# (docs/identification.md). A peak above breakaway (~71 permille a motor on the default rack) slides
# the cart, and the analysis refuses the log.
trajectory:
  kind: hold
open_loop:
  kind: torque_ramp
simulation:
  duration_s: 31.9             # the profile: 4 s + cycles x 2 (ramp_s + hold_s) + 2 (6.75 s + hold_s) = 31.9 s
