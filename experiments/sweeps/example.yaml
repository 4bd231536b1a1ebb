# A parameter-grid sweep (format: docs/sweeps.md). Run it with
#   dualmotor sweep experiments/sweeps/example.yaml        (or: make sweep SWEEP=experiments/sweeps/example.yaml)
# Results: results/sweeps/example/<experiment>-<hash>/ per run and results/sweeps/example/summary.csv.
name: example
description: How the finite-jerk step of figure 6.2 depends on the gap of motor 1 and the mesh stiffness,
  without compensation and with the thesis's pick (λ_s, sign_trqctrl/av).

experiments: [step]

strategies:                    # named combinations of --set overrides
  none: [strategy.name=none]
  lambda_s-av: [strategy.name=thesis, strategy.thesis.switching=s, strategy.thesis.sign=av]

grid:                          # cartesian product: 2 strategies x 3 gaps x 2 stiffnesses = 12 runs
  rack.gap_motor1_um: [100.0, 256.9, 400.0]
  rack.mesh_stiffness_n_per_um: [10.0, 30.0]

sets: [simulation.duration_s=6]   # for every run
