# External force on the cart (thesis section 6.2). No disturbance by default.
scenario:
  force_n: 0.0
  t_on_s: 1.0
  t_off_s: null
  rise_s: 0.0
  fall_s: 0.0
  edge: cosine
