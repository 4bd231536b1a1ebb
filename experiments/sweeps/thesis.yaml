# The thesis suite (chapter 6): every experiment with the strategy combinations the thesis evaluated.
#   make reproduce-quick   (= dualmotor sweep experiments/sweeps/thesis.yaml --out results/reproduce-quick, then the
#   report); make reproduce runs the same suite over an ensemble of racks (thesis-ensemble.yaml)
# Format: docs/sweeps.md. One row per run in summary.csv; report.md/report.html from dualmotor_cli.report.
name: thesis
description: Thesis chapter 6 -- limit cycles (fig. 6.1), finite-jerk step (figs. 6.2-6.3), cosine (figs. 6.4-6.5),
  140 N weight applied and removed with sign(τ_m2(0)) = ±sign(F_D), three repetitions (figs. 6.6-6.15), also as a
  true step and at several edge times; beyond the thesis (section 8.1) smooth force pulses of several magnitudes
  and a stiffness ramp.

# The four control settings of figures 6.2-6.7 (and 6.8-6.15): no compensation, λ_v with sign_trqctrl/av, λ_s with
# sign_trqctrl/av (the thesis's pick, chapter 8) and λ_s with sign_trqctrl/s. The thesis shows no λ_v with /s.
strategies:
  none: [strategy.name=none]
  lambda_v-av: [strategy.name=thesis, strategy.thesis.switching=v, strategy.thesis.sign=av]
  lambda_s-av: [strategy.name=thesis, strategy.thesis.switching=s, strategy.thesis.sign=av]
  lambda_s-s: [strategy.name=thesis, strategy.thesis.switching=s, strategy.thesis.sign=s]

# sign(τ_m2(0)) relative to the disturbance (section 6.2), for every strategy: the force gets the sign (same) or
# the opposite sign (opposite) of motor 2's torque at the instant it starts (experiments/weight.yaml).
variants:
  initial_sign: &cases
    same: [scenario.force_sign_relative_to_motor2=same]
    opposite: [scenario.force_sign_relative_to_motor2=opposite]

experiments:
  # Figure 6.1: regular control versus full torque control at p_ref = 0 (λ = 1 at rest; the experiment's
  # header: --lambda v --sign av).
  - experiment: limit-cycle
    strategies: [none, lambda_v-av]
    variants: {}
  # Figures 6.2-6.5: no disturbance, all four settings.
  - experiment: step
    variants: {}
  - experiment: cosine
    variants: {}
  # Figures 6.6-6.15: 4 settings x 2 cases x 3 repetitions (scenario.seed = 0, 1, 2 jitters the hanging of the
  # weight as the thesis's manual repetitions did), with the experiment's default 1 s cosine edges ...
  - experiment: weight
    repetitions: 3
  # ... and as a true step (0 s edges), all four settings, one repetition each,
  - experiment: weight
    sets: [scenario.rise_s=0, scenario.fall_s=0]
  # ... and, without compensation, at more edge times (0 s and 1 s are above): the report's argument for the
  # default edge time.
  - experiment: weight
    strategies: [none]
    variants:
      initial_sign: *cases
      edges:
        0.25 s: [scenario.rise_s=0.25, scenario.fall_s=0.25]
        0.5 s: [scenario.rise_s=0.5, scenario.fall_s=0.5]
        2 s: [scenario.rise_s=2.0, scenario.fall_s=2.0]
  # Beyond the thesis (section 8.1): smooth pulses of several magnitudes, and the stiffness ramp, for no
  # compensation and the two λ with sign_trqctrl/av.
  - experiment: weight-sweep
    strategies: [none, lambda_v-av, lambda_s-av]
    grid:
      scenario.force_n: [20.0, 50.0, 140.0, 300.0]
  - experiment: stiffness
    strategies: [none, lambda_v-av, lambda_s-av]
