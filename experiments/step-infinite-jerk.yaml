# Step with infinite jerk (thesis section 3.1, eqs. 3.1-3.9) with the figure 6.2 distance and limits.
trajectory:
  kind: infinite_jerk
  distance_mm: 300.0
  v_max_mm_s: 200.0
  a_max_mm_s2: 200.0
simulation:
  duration_s: 10.0
