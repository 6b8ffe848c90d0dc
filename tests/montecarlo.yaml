# The project's Monte Carlo of the reference scenario over glass poses
# (`make montecarlo`, docs/robustness.md section 4):
#
#     itascc sweep specs/pinch_grasp.itasc -d tests/montecarlo.yaml --out out/montecarlo
#
# The glass stands on the table at a random pose: x, y uniform within +-0.10 m of the
# nominal (0.55, 0.20) m, yaw uniform in [-180, 180) deg; a pose whose glass would not
# stand wholly on the table top is drawn again. The wider studies change the ranges and
# the seed on the command line (robustness.mk).
simulation: physics
seed: 1
runs: 200
timeout: 300 s
vary:
  pose.glass.x: {around: 0.55, uniform: [-0.10, 0.10]}
  pose.glass.y: {around: 0.20, uniform: [-0.10, 0.10]}
  pose.glass.z: 0.15
  pose.glass.yaw: {uniform: [-180 deg, 180 deg]}
on:
  glass: table_top
metrics:
  # how far the glass rose above its height at the start of the lift: highest, at the end
  lift_max_m: max(glass.z[lift] - first(glass.z[lift]))
  lift_end_m: last(glass.z[lift] - first(glass.z[lift]))
  # the pinch point from the glass axis: at the end, and at the end of the approach
  r_end_m: abs(last(grasp.r))
  r_end_approach_m: abs(last(grasp.r[approach]))
  # the glass before the lift: pushed across the table, or tipped (its centre drops)
  glass_moved_m: max(hypot(glass.x[~lift] - first(glass.x[~lift]), glass.y[~lift] - first(glass.y[~lift])))
  glass_min_z_m: min(glass.z[~lift])
success:
  - reached(lift)
  - lift_max_m >= 0.08
  - lift_end_m >= 0.08
  - r_end_m < 0.02
