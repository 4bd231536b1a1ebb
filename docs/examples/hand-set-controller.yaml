# The controller's identified feed-forward as it was on the hand-set rack (identified there on 2026-12-14;
# docs/identification.md). With it, `--rack hand-set` gives back runs of the default before 2026-12-20:
#   dualmotor run step --rack hand-set --config docs/examples/hand-set-controller.yaml
controller:
  friction_poly1_permille: [-3.912, 66.32]
  friction_poly2_permille: [-0.0001665, 0.3290, 48.42]
  friction_breakpoint_mm_s: 4.221
  dynamic_b: [0.00759, -0.00592, 0.4986]
