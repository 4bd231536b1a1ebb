# How long a run lasts and how finely the rack is integrated (dualmotor_cli/sim.py).
simulation:
  duration_s: 10.0
  substeps: 20      # per 1 ms sample; halving the substep changes the step metrics by < 1% (tests)
