name: pinch_grasp
spec: pinch_grasp.itasc
NQ: 15
NV: 15
NP: 7
NY: 21
joints:
- arm_j1
- arm_j2
- arm_j3
- arm_j4
- arm_j5
- arm_j6
- arm_j7
- f1_rot
- f1_base
- f1_distal
- f2_rot
- f2_base
- f2_distal
- f3_base
- f3_distal
velocities:
- arm_j1
- arm_j2
- arm_j3
- arm_j4
- arm_j5
- arm_j6
- arm_j7
- f1_rot
- f1_base
- f1_distal
- f2_rot
- f2_base
- f2_distal
- f3_base
- f3_distal
parameters:
- name: glass.pose
  meaning: 'glass pose: x y z qw qx qy qz'
  start: 0
  length: 7
  defaults:
  - 0.55
  - 0.2
  - 0.15
  - 1.0
  - 0.0
  - 0.0
  - 0.0
parameter_names:
- glass.x
- glass.y
- glass.z
- glass.qw
- glass.qx
- glass.qy
- glass.qz
parameter_defaults:
- 0.55
- 0.2
- 0.15
- 1.0
- 0.0
- 0.0
- 0.0
outputs:
- grasp.h
- grasp.theta
- grasp.r
- grasp.alpha
- grasp.beta
- grasp.gamma
- place.x
- place.y
- place.z
- place.roll
- place.pitch
- place.yaw
- i_z
- q.f1_rot
- q.f1_base
- q.f1_distal
- q.f2_rot
- q.f2_base
- q.f2_distal
- q.f3_base
- q.f3_distal
levels:
- 1
- 2
constraints:
- name: reach
  level: 1
  kind: equality
  rows: 1
  outputs:
  - grasp.r
- name: face
  level: 1
  kind: equality
  rows: 1
  outputs:
  - grasp.alpha
- name: level
  level: 1
  kind: equality
  rows: 1
  outputs:
  - grasp.beta
- name: roll
  level: 1
  kind: equality
  rows: 1
  outputs:
  - grasp.gamma
- name: height
  level: 1
  kind: band
  rows: 1
  outputs:
  - grasp.h
- name: open
  level: 1
  kind: equality
  rows: 8
  outputs:
  - q.f1_base
  - q.f1_distal
  - q.f2_base
  - q.f2_distal
  - q.f3_base
  - q.f3_distal
  - q.f1_rot
  - q.f2_rot
- name: close
  level: 1
  kind: equality
  rows: 8
  outputs:
  - q.f1_base
  - q.f1_distal
  - q.f2_base
  - q.f2_distal
  - q.f3_base
  - q.f3_distal
  - q.f1_rot
  - q.f2_rot
- name: grip
  level: 1
  kind: equality
  rows: 8
  outputs:
  - q.f1_base
  - q.f1_distal
  - q.f2_base
  - q.f2_distal
  - q.f3_base
  - q.f3_distal
  - q.f1_rot
  - q.f2_rot
- name: manip
  level: 2
  kind: equality
  rows: 1
  outputs:
  - i_z
- name: raise
  level: 1
  kind: equality
  rows: 1
  outputs:
  - place.z
- name: stay_x
  level: 1
  kind: equality
  rows: 1
  outputs:
  - place.x
- name: stay_y
  level: 1
  kind: equality
  rows: 1
  outputs:
  - place.y
phases:
- name: approach
  active:
  - reach
  - face
  - level
  - roll
  - height
  - open
  - manip
  transitions:
  - target: close
    target_index: 1
    condition: 0
- name: close
  active:
  - reach
  - face
  - level
  - roll
  - height
  - close
  - manip
  transitions:
  - target: hold
    target_index: 2
    condition: 1
- name: hold
  active:
  - reach
  - face
  - level
  - roll
  - height
  - grip
  transitions:
  - target: lift
    target_index: 3
    condition: 2
- name: lift
  active:
  - face
  - level
  - roll
  - grip
  - raise
  - stay_x
  - stay_y
  transitions: []
abi_version: 7
build_id: pinch_grasp-abi7-nq15-np7-ny21-ede45226a7b046ce
status_codes:
  ok:
    value: 0
    meaning: solved; every level satisfied to tolerance
  relaxed:
    value: 1
    meaning: solved; a level could not be satisfied and was relaxed (least squares); last_level() says
      which (the highest-priority one)
  rejected_input:
    value: 2
    meaning: 'NaN/Inf in t, q or p, NULL q, q outside solver.accepted_q, or p giving an active row crossed
      bounds (lower > upper), a joint weight outside [1e-6, 1e6] or a gain, weight or speed cap <= 0 (extra.parameter_checks):
      safe qdot, state unchanged'
  time_backwards:
    value: 3
    meaning: 't earlier than the previous step: safe qdot, state unchanged'
  solver_iterlimit:
    value: 4
    meaning: 'DAQP hit its iteration cap in QP last_level(): solution of the last QP that succeeded (clipped),
      or the safe qdot'
  solver_failed:
    value: 5
    meaning: 'DAQP failed otherwise in QP last_level(): as SOLVER_ITERLIMIT'
  nonfinite_data:
    value: 6
    meaning: 'the model gave NaN/Inf (or a weight <= 0) for finite input: safe qdot'
  not_initialized:
    value: 7
    meaning: 'work is NULL or init was not called: qdot = 0'
  measurement_gated:
    value: 8
    meaning: 'measure: the reading''s innovation is beyond the sensor''s gate (an outlier): not used'
  measurement_late:
    value: 9
    meaning: 'measure: the reading was taken before the estimator''s horizon (estimator.horizon_s before
      the last step): not used'
  measurement_unusable:
    value: 10
    meaning: 'measure: the model does not apply to the reading here (a range whose modelled ray misses
      the object, a singular innovation covariance): not used'
  done:
    value: 11
    meaning: 'solved, and the task is finished: a phase''s `finish when` condition has held (at this step
      or before, since init or set_phase); qdot as for OK'
solver:
  eps: 1.0e-06
  fix_tol: 1.0e-09
  primal_tol: 1.0e-09
  relax_tol: 1.0e-05
  step_damping: 1.0
  step_h_max: 1.0
  iteration_cap: 358
  joint_weights:
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  accepted_q:
  - - -9.250285307179587
    - 9.250285307179587
  - - -8.377585307179586
    - 8.377585307179586
  - - -9.250285307179587
    - 9.250285307179587
  - - -8.377585307179586
    - 8.377585307179586
  - - -9.250285307179587
    - 9.250285307179587
  - - -8.377585307179586
    - 8.377585307179586
  - - -9.250285307179587
    - 9.250285307179587
  - - -7.853985307179586
    - 7.853985307179586
  - - -7.941285307179586
    - 7.941285307179586
  - - -7.853985307179586
    - 7.853985307179586
  - - -7.853985307179586
    - 7.853985307179586
  - - -7.941285307179586
    - 7.941285307179586
  - - -7.853985307179586
    - 7.853985307179586
  - - -7.941285307179586
    - 7.941285307179586
  - - -7.853985307179586
    - 7.853985307179586
versions:
  compiler: itascc 0.1.0
  casadi: X.Y.Z
  daqp: bundled with casadi X.Y.Z
extra:
  spec: pinch_grasp.itasc
  initial_configuration:
  - -0.9599310885968813
  - 0.8726646259971648
  - 0.8726646259971648
  - 1.1344640137963142
  - 0.8726646259971648
  - 1.7453292519943295
  - -0.17453292519943295
  - 0.0
  - -1.5707963267948966
  - 0.0
  - 0.0
  - -1.5707963267948966
  - 0.0
  - -1.5707963267948966
  - 0.0
  joint_limits:
  - joint: arm_j1
    lower: -2.9671
    upper: 2.9671
    velocity: 1.9199
  - joint: arm_j2
    lower: -2.0944
    upper: 2.0944
    velocity: 1.9199
  - joint: arm_j3
    lower: -2.9671
    upper: 2.9671
    velocity: 2.234
  - joint: arm_j4
    lower: -2.0944
    upper: 2.0944
    velocity: 2.234
  - joint: arm_j5
    lower: -2.9671
    upper: 2.9671
    velocity: 3.5605
  - joint: arm_j6
    lower: -2.0944
    upper: 2.0944
    velocity: 3.2114
  - joint: arm_j7
    lower: -2.9671
    upper: 2.9671
    velocity: 3.2114
  - joint: f1_rot
    lower: -1.5708
    upper: 1.5708
    velocity: 1.5
  - joint: f1_base
    lower: -1.6581
    upper: 1.6581
    velocity: 1.5
  - joint: f1_distal
    lower: -1.5708
    upper: 1.5708
    velocity: 1.5
  - joint: f2_rot
    lower: -1.5708
    upper: 1.5708
    velocity: 1.5
  - joint: f2_base
    lower: -1.6581
    upper: 1.6581
    velocity: 1.5
  - joint: f2_distal
    lower: -1.5708
    upper: 1.5708
    velocity: 1.5
  - joint: f3_base
    lower: -1.6581
    upper: 1.6581
    velocity: 1.5
  - joint: f3_distal
    lower: -1.5708
    upper: 1.5708
    velocity: 1.5
  limit_gain: 10.0
  transition_conditions:
  - (grasp.r < 0.001 and elapsed > 8)
  - elapsed > 10
  - elapsed > 1
  disabled_constraints: []
  flags:
    manipulability: true
