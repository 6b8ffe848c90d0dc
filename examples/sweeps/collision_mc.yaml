# The Monte Carlo study of docs/collision.md on `itascc sweep` (docs/sweep.md):
#
#     itascc sweep examples/specs/avoid_glass.itasc -d examples/sweeps/collision_mc.yaml \
#         --out out/collision_sweep
#
# 200 placements of the glass (its axis uniform in x in [0.35, 0.55] m, y in
# [-0.12, 0.12] m, the same draws as scenarios/collision.py's study: seed 2024, x then y),
# each with avoidance on and off (common random numbers: both modes see the same 200
# placements), 25 s in MuJoCo with physics on.
#
# What the sweep measures is the controller's trace: `gap` is the controller's clearance
# at the measured joint positions, a lower bound of MuJoCo's distance between the same
# shapes (docs/collision.md, "Against the oracles"), so `min_gap_m > 0` rules out a
# robot-glass contact at every control step. The study's own replay (MuJoCo's contacts
# and mj_geomDistance at every step) is not a trace column; scenarios/collision.py keeps
# measuring those.
simulation: physics
seed: 2024
runs: 200
duration: 25 s
timeout: 600 s
vary:
  pose.obstacle.x: {uniform: [0.35, 0.55]}
  pose.obstacle.y: {uniform: [-0.12, 0.12]}
  set.avoidance: [on, off]
metrics:
  min_gap_m: min(gap)
  final_error_m: hypot(hypot(last(to_goal.gx), last(to_goal.gy)), last(to_goal.gz))
success:
  # the study's requirements, on the controller's clearance (margin 1 cm, less 2 mm)
  - min_gap_m >= 0.008
  - final_error_m < 0.005
