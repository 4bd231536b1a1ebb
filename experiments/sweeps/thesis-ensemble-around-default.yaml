# The thesis suite (chapter 6) over 64 racks drawn AROUND the default rack: every parameter of
# experiments/uncertainty.yaml is a normal centred on experiments/rack.yaml's value (the calibrated rack of issue
# 10), sd = 0.1 x its range (0.1 x the value for the log-uniform ones), truncated to the range; the command delay
# (an integer) stays at the default's. That is the small ensemble `dualmotor calibrate` judges its candidates on,
# here on every experiment of the suite. thesis-ensemble.yaml draws over the whole plausible ranges instead.
#   make reproduce-around   (= dualmotor sweep experiments/sweeps/thesis-ensemble-around-default.yaml --report)
# Everything else (settings, experiments, members per block) is thesis-ensemble.yaml's.
name: thesis-ensemble-around-default
description: Thesis chapter 6 over 64 racks drawn around the default (calibrated) rack, ±10 % of each plausible
  range -- limit cycles (fig. 6.1), finite-jerk step (figs. 6.2-6.3), cosine (figs. 6.4-6.5), 140 N weight
  applied and removed with sign(τ_m2(0)) = ±sign(F_D) (figs. 6.6-6.15) on every member; the weight as a true
  step on 8 members; edge times, smooth pulses of several magnitudes and the stiffness ramp (section 8.1) on 4.

ensemble:
  members: 64
  seed: 0
  sampler: sobol
  parameters: from uncertainty.yaml
  spread_around_default: 0.1   # calibrate's perturbation (experiments/calibration/thesis.yaml)
  member_key: scenario.seed

# The four control settings of figures 6.2-6.7 (and 6.8-6.15), as in thesis.yaml.
strategies:
  none: [strategy.name=none]
  lambda_v-av: [strategy.name=thesis, strategy.thesis.switching=v, strategy.thesis.sign=av]
  lambda_s-av: [strategy.name=thesis, strategy.thesis.switching=s, strategy.thesis.sign=av]
  lambda_s-s: [strategy.name=thesis, strategy.thesis.switching=s, strategy.thesis.sign=s]

variants:
  initial_sign: &cases
    same: [scenario.force_sign_relative_to_motor2=same]
    opposite: [scenario.force_sign_relative_to_motor2=opposite]

experiments:
  # Figure 6.1: regular control versus full torque control at p_ref = 0.
  - experiment: limit-cycle
    strategies: [none, lambda_v-av]
    variants: {}
  # Figures 6.2-6.5: no disturbance, all four settings.
  - experiment: step
    variants: {}
  - experiment: cosine
    variants: {}
  # The tuning claims (section 4.3), no compensation on every member: the rigid twin the oscillation is judged
  # against (backlash off), the edge at K_p = 90 (1.5 x table 4.4's 60) and its rigid twin.
  - experiment: step
    strategies: [none]
    variants: &twins
      twin:
        rigid: [rack.backlash_enabled=false]
        K_p 90: [controller.k_p_per_s=90]
        K_p 90 rigid: [controller.k_p_per_s=90, rack.backlash_enabled=false]
  - experiment: cosine
    strategies: [none]
    variants: *twins
  # The velocity loop (section 4.1), on the first 32 members (the suite's time): the step with table 4.4's cascade,
  # and with table 4.3's reference weight ...
  - experiment: step
    strategies: [none]
    members: 32
    variants:
      velocity loop:
        table 4.4: [controller.preset=table_4_4]
        table 4.4, β_v 0.65: [controller.preset=table_4_4, controller.pi_variant=reference_weight, controller.beta_v=0.65]
  # ... and velocity steps with tables 4.1-4.3 at low and high references (claims.velocity of thesis_values.yaml).
  - experiment: velocity-step
    strategies: [none]
    members: 32
    variants:
      table: &velocity_tables
        table 4.1: [controller.preset=table_4_1]
        table 4.2: [controller.preset=table_4_2]
        table 4.3: [controller.preset=table_4_3]
      reference: &velocity_references
        10 mm/s: [trajectory.velocity_mm_s=10.0]
        20 mm/s: [trajectory.velocity_mm_s=20.0]
        100 mm/s: [trajectory.velocity_mm_s=100.0]
        200 mm/s: [trajectory.velocity_mm_s=200.0]
  # Figures 6.6-6.15: 4 settings x 2 cases with the experiment's default 1 s cosine edges, on every member ...
  - experiment: weight
  # ... as a true step (0 s edges) on the first 8 members,
  - experiment: weight
    sets: [scenario.rise_s=0, scenario.fall_s=0]
    members: 8
  # ... and, without compensation, at more edge times on the first 4.
  - experiment: weight
    strategies: [none]
    members: 4
    variants:
      initial_sign: *cases
      edges:
        0.25 s: [scenario.rise_s=0.25, scenario.fall_s=0.25]
        0.5 s: [scenario.rise_s=0.5, scenario.fall_s=0.5]
        2 s: [scenario.rise_s=2.0, scenario.fall_s=2.0]
  # Beyond the thesis (section 8.1), on the first 4 members.
  - experiment: weight-sweep
    strategies: [none, lambda_v-av, lambda_s-av]
    members: 4
    grid:
      scenario.force_n: [20.0, 50.0, 140.0, 300.0]
  - experiment: stiffness
    strategies: [none, lambda_v-av, lambda_s-av]
    members: 4
