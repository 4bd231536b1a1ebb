# The reduced suite that CI runs after the tests (.ci/run -> make ci-report -> results/ci-report/):
# a handful of runs that touch every chapter-6 experiment, both disturbance cases and a repetition seed.
# Format: docs/sweeps.md.
name: ci
description: Reduced thesis suite for CI -- one run or two of every chapter-6 experiment.

strategies:
  none: [strategy.name=none]
  lambda_s-av: [strategy.name=thesis, strategy.thesis.switching=s, strategy.thesis.sign=av]

experiments:
  limit-cycle:
    strategies: [lambda_s-av]
  step: {}
  cosine:
    strategies: [lambda_s-av]
  weight:
    variants:
      initial_sign:
        same: [scenario.force_sign_relative_to_motor2=same]
        opposite: [scenario.force_sign_relative_to_motor2=opposite]
    sets: [scenario.seed=1]
  weight-sweep:
    strategies: [lambda_s-av]
  stiffness:
    strategies: [none]
