# Beyond the thesis (section 8.1: stiffness experiments with a force sensor as in Halt 2009): at standstill after
# the weight experiment's 20 mm step, a force ramps linearly from 0 to 200 N over 1 s and is held; deflection
# (p - p_traj, relative to the rest position) versus force, and the stiffness in N/um (analysis metrics
# stiffness_*).  The ramp (200 N/s) is slow against the mesh (120 Hz) and the position loop (~10 Hz) but not
# against the integral action, which takes a held force up completely; the deflection under a ramp tends to a
# value proportional to its rate, so the stiffness is quoted at this rate.  Direction: as in weight.yaml
# (same: the force has the sign of motor 2's torque at rest; --set scenario.force_sign_relative_to_motor2=opposite).
trajectory:
  kind: finite_jerk
  distance_mm: 20.0
  v_max_mm_s: 200.0
  a_max_mm_s2: 200.0
  j_max_mm_s3: 300.0
strategy:
  thesis:
    initial_sign: same
scenario:
  force_n: 200.0
  t_on_s: 3.0
  t_off_s: null
  rise_s: 1.0
  edge: linear
  profile: trapezoid
  force_sign_relative_to_motor2: auto
analysis:
  stiffness: true
simulation:
  duration_s: 5.0
