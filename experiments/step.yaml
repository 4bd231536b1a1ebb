# Finite-jerk step of thesis figure 6.2: j_max = 300 mm/s^3, a_max = 200 mm/s^2, v_max = 200 mm/s, p_f = 300 mm.
trajectory:
  kind: finite_jerk
  distance_mm: 300.0
  v_max_mm_s: 200.0
  a_max_mm_s2: 200.0
  j_max_mm_s3: 300.0
simulation:
  duration_s: 10.0
