# Thesis figure 6.1: the position reference held at p_ref = 0, regular control versus full torque control.
#   regular control:      dualmotor run limit-cycle                       (strategy none, both motors τ_totref)
#   full torque control:  dualmotor run limit-cycle --lambda v --sign av  (λ_v = 1 at rest: λ = 1 throughout;
#                         sign_trqctrl/av holds the initial sign below, so motor 2 holds +τ_trqctrl)
# The simulated rack starts in perfect equilibrium (pinions on their flanks, zero force), where nothing would
# ever move; a short smooth push (half-sine, 100 N, 0.2 s) at t = 0.2 s disturbs both cases alike, and the
# limit-cycle metrics (lc_*: peak-to-peak of p_mm, its spectrum's dominant frequency) are taken from t = 5 s,
# once the push and the slow creep back to p_ref that follows it have died out (window 5 s: resolution 0.2 Hz).
trajectory:
  kind: hold
strategy:
  thesis:
    initial_sign: same          # sign_trqctrl(0) = sign of the push: motor 2 pushes forward, motor 1 holds back
scenario:
  force_n: 100.0
  profile: half_sine
  t_on_s: 0.2
  t_off_s: 0.4
  force_sign_relative_to_motor2: none
analysis:
  limit_cycle_from_s: 5.0
simulation:
  duration_s: 10.0
