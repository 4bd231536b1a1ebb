# A rack other than the thesis's, to try `identify all --from-logs` and `replay` without a rack at hand
# (README, "Bring your own rack"): wider and swapped gaps, more friction, a heavier cart.
rack:
  gap_motor1_um: 190.0
  gap_motor2_um: 240.0
  friction_coulomb_n: 44.0
  friction_breakaway_n: 63.0
  friction_viscous_n_per_mm_s: 0.22
  cart_mass_kg: 300.0
