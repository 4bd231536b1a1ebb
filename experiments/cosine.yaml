# Cosine trajectory of thesis figure 6.4: A = 90 mm, T = 3 s (eqs. 3.36-3.38), three periods.
trajectory:
  kind: cosine
  amplitude_mm: 90.0
  period_s: 3.0
simulation:
  duration_s: 9.0
