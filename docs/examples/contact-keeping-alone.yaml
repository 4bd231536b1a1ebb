# Contact keeping without its disturbance-observer compensation: the strategy's defaults until 2026-12-20
# (c = 0, T = 134 ms). With c = 0 the demand is the controller's own 2 τ_totref, so T_c, the dead zone, the gate
# and σ̂_0 do nothing. docs/tuning.md's sections before "The pre-sliding term" measure this configuration:
#   dualmotor run weight --config docs/examples/contact-keeping-alone.yaml
strategy:
  name: contact-keeping
  contact-keeping:
    disturbance_compensation: 0.0
    observer_time_constant_ms: 134.0
