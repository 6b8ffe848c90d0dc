name: reach_cartesian
source: reach_cartesian.itasc
flags: []
robots:
- name: lwr
  path: models/lwr_sdh.xml
  groups:
    arm: [arm_j1, arm_j2, arm_j3, arm_j4, arm_j5, arm_j6, arm_j7]
    hand: [f1_base, f1_distal, f2_base, f2_distal, f3_base, f3_distal, f1_rot, f2_rot]
  joints: [arm_j1, arm_j2, arm_j3, arm_j4, arm_j5, arm_j6, arm_j7, f1_rot, f1_base, f1_distal, f2_rot,
    f2_base, f2_distal, f3_base, f3_distal]
  base_position: [0.0, 0.0, 0.0]
  base_quaternion: [1.0, 0.0, 0.0, 0.0]
  at: '11:1'
joints:
- {name: arm_j1, robot: lwr, quantity: angle, lower: -2.9671, upper: 2.9671, velocity: 1.0471975511965976,
  initial: 0.0, weight: 2.0, at: '11:7'}
- {name: arm_j2, robot: lwr, quantity: angle, lower: -2.0944, upper: 2.0944, velocity: 1.0471975511965976,
  initial: 0.5235987755982988, weight: 1.0, at: '11:7'}
- {name: arm_j3, robot: lwr, quantity: angle, lower: -2.9671, upper: 2.9671, velocity: 1.0471975511965976,
  initial: 0.0, weight: 1.0, at: '11:7'}
- {name: arm_j4, robot: lwr, quantity: angle, lower: -2.007128639793479, upper: -0.17453292519943295,
  velocity: 1.0471975511965976, initial: -1.5707963267948966, weight: 1.0, at: '41:5'}
- {name: arm_j5, robot: lwr, quantity: angle, lower: -2.9671, upper: 2.9671, velocity: 1.0471975511965976,
  initial: 0.0, weight: 1.0, at: '11:7'}
- {name: arm_j6, robot: lwr, quantity: angle, lower: -2.0944, upper: 2.0944, velocity: 1.0471975511965976,
  initial: 1.0471975511965976, weight: 1.0, at: '11:7'}
- {name: arm_j7, robot: lwr, quantity: angle, lower: -2.9671, upper: 2.9671, velocity: 1.0471975511965976,
  initial: 0.0, weight: 1.0, at: '11:7'}
- {name: f1_rot, robot: lwr, quantity: angle, lower: -1.5708, upper: 1.5708, velocity: 1.5, initial: 0.0,
  weight: 1.0, at: '11:7'}
- {name: f1_base, robot: lwr, quantity: angle, lower: -1.6581, upper: 1.6581, velocity: 1.5, initial: -1.5707963267948966,
  weight: 1.0, at: '11:7'}
- {name: f1_distal, robot: lwr, quantity: angle, lower: -1.5708, upper: 1.5708, velocity: 1.5, initial: 0.0,
  weight: 1.0, at: '11:7'}
- {name: f2_rot, robot: lwr, quantity: angle, lower: -1.5708, upper: 1.5708, velocity: 1.5, initial: 0.0,
  weight: 1.0, at: '11:7'}
- {name: f2_base, robot: lwr, quantity: angle, lower: -1.6581, upper: 1.6581, velocity: 1.5, initial: -1.5707963267948966,
  weight: 1.0, at: '11:7'}
- {name: f2_distal, robot: lwr, quantity: angle, lower: -1.5708, upper: 1.5708, velocity: 1.5, initial: 0.0,
  weight: 1.0, at: '11:7'}
- {name: f3_base, robot: lwr, quantity: angle, lower: -1.6581, upper: 1.6581, velocity: 1.5, initial: -1.5707963267948966,
  weight: 1.0, at: '11:7'}
- {name: f3_distal, robot: lwr, quantity: angle, lower: -1.5708, upper: 1.5708, velocity: 1.5, initial: 0.0,
  weight: 1.0, at: '11:7'}
parameters:
- name: k_pos
  size: 1
  default: [2.0]
  meaning: k_pos (a rate (1/s), SI)
  at: '8:1'
objects: []
frames:
- name: goal
  attached: world
  owner: world
  part: null
  part_name: null
  position: [0.55, 0.0, 0.4]
  quaternion: [6.123233995736766e-17, 0.0, 0.0, 1.0]
  at: '20:1'
- name: tool
  attached: robot
  owner: lwr
  part: site
  part_name: flange
  position: [0.0, 0.0, 0.0]
  quaternion: [1.0, 0.0, 0.0, 0.0]
  at: '21:1'
chains:
- name: reach
  chain_type: cartesian
  source: goal
  target: tool
  coordinates: [x, y, z, roll, pitch, yaw]
  motions: []
  quantities: [length, length, length, angle, angle, angle]
  at: '23:1'
indices: []
synergies: []
outputs:
- {name: reach.x, kind: feature, source: reach, coordinate: 0, quantity: length, at: '23:1'}
- {name: reach.y, kind: feature, source: reach, coordinate: 1, quantity: length, at: '23:1'}
- {name: reach.z, kind: feature, source: reach, coordinate: 2, quantity: length, at: '23:1'}
- {name: reach.roll, kind: feature, source: reach, coordinate: 3, quantity: angle, at: '23:1'}
- {name: reach.pitch, kind: feature, source: reach, coordinate: 4, quantity: angle, at: '23:1'}
- {name: reach.yaw, kind: feature, source: reach, coordinate: 5, quantity: angle, at: '23:1'}
- {name: q.f1_rot, kind: joint, source: f1_rot, coordinate: 0, quantity: angle, at: '38:21'}
- {name: q.f1_base, kind: joint, source: f1_base, coordinate: 0, quantity: angle, at: '38:21'}
- {name: q.f1_distal, kind: joint, source: f1_distal, coordinate: 0, quantity: angle, at: '38:21'}
- {name: q.f2_rot, kind: joint, source: f2_rot, coordinate: 0, quantity: angle, at: '38:21'}
- {name: q.f2_base, kind: joint, source: f2_base, coordinate: 0, quantity: angle, at: '38:21'}
- {name: q.f2_distal, kind: joint, source: f2_distal, coordinate: 0, quantity: angle, at: '38:21'}
- {name: q.f3_base, kind: joint, source: f3_base, coordinate: 0, quantity: angle, at: '38:21'}
- {name: q.f3_distal, kind: joint, source: f3_distal, coordinate: 0, quantity: angle, at: '38:21'}
aliases: []
constraints:
- name: approach
  level: 1
  kind: equality
  outputs: [reach.x]
  target:
    profile: smooth
    start: [0.2]
    end: [0.0]
    duration: 4.0
    at: '27:33'
    relative: false
  lower: null
  upper: null
  gain: k_pos
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '27:1'
- name: side
  level: 1
  kind: equality
  outputs: [reach.y]
  target:
    profile: constant
    start: [0.0]
    end: [0.0]
    duration: 0.0
    at: '28:29'
    relative: false
  lower: null
  upper: null
  gain: k_pos
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '28:1'
- name: height
  level: 1
  kind: band
  outputs: [reach.z]
  target: null
  lower: [-0.03]
  upper: [0.03]
  gain: k_pos
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '29:1'
- name: tilt_x
  level: 2
  kind: equality
  outputs: [reach.roll]
  target:
    profile: constant
    start: [0.0]
    end: [0.0]
    duration: 0.0
    at: '33:34'
    relative: false
  lower: null
  upper: null
  gain: 1.0
  weight: 4.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '33:1'
- name: tilt_y
  level: 2
  kind: equality
  outputs: [reach.pitch]
  target:
    profile: constant
    start: [0.0]
    end: [0.0]
    duration: 0.0
    at: '34:35'
    relative: false
  lower: null
  upper: null
  gain: 1.0
  weight: 4.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '34:1'
- name: spin
  level: 2
  kind: equality
  outputs: [reach.yaw]
  target:
    profile: constant
    start: [0.0]
    end: [0.0]
    duration: 0.0
    at: '35:31'
    relative: false
  lower: null
  upper: null
  gain: 1.0
  weight: 0.5
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '35:1'
- name: fingers
  level: 1
  kind: equality
  outputs: [q.f1_base, q.f1_distal, q.f2_base, q.f2_distal, q.f3_base, q.f3_distal, q.f1_rot, q.f2_rot]
  target:
    profile: constant
    start: [-1.5707963267948966, 0.0, -1.5707963267948966, 0.0, -1.5707963267948966, 0.0, 0.0, 0.0]
    end: [-1.5707963267948966, 0.0, -1.5707963267948966, 0.0, -1.5707963267948966, 0.0, 0.0, 0.0]
    duration: 0.0
    at: '38:31'
    relative: false
  lower: null
  upper: null
  gain: 5.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '38:1'
levels: 2
limit_gain: 5.0
phases:
- name: main
  active: [approach, side, height, tilt_x, tilt_y, spin, fingers]
  transitions: []
  at: '6:1'
scene: null
at: '6:1'
