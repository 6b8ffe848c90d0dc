name: pinch_grasp
source: pinch_grasp.itasc
flags: {manipulability: true}
robots:
- name: lwr_sdh
  path: models/lwr_sdh.xml
  groups:
    arm: [arm_j1, arm_j2, arm_j3, arm_j4, arm_j5, arm_j6, arm_j7]
    hand: [f1_base, f1_distal, f2_base, f2_distal, f3_base, f3_distal, f1_rot, f2_rot]
  joints: [arm_j1, arm_j2, arm_j3, arm_j4, arm_j5, arm_j6, arm_j7, f1_rot, f1_base, f1_distal, f2_rot,
    f2_base, f2_distal, f3_base, f3_distal]
  base_position: [0.0, 0.0, 0.0]
  base_quaternion: [1.0, 0.0, 0.0, 0.0]
  at: '13:1'
joints:
- {name: arm_j1, robot: lwr_sdh, quantity: angle, lower: -2.9671, upper: 2.9671, velocity: 1.9199, initial: -0.9599310885968813,
  weight: 1.0, at: '13:7'}
- {name: arm_j2, robot: lwr_sdh, quantity: angle, lower: -2.0944, upper: 2.0944, velocity: 1.9199, initial: 0.8726646259971648,
  weight: 1.0, at: '13:7'}
- {name: arm_j3, robot: lwr_sdh, quantity: angle, lower: -2.9671, upper: 2.9671, velocity: 2.234, initial: 0.8726646259971648,
  weight: 1.0, at: '13:7'}
- {name: arm_j4, robot: lwr_sdh, quantity: angle, lower: -2.0944, upper: 2.0944, velocity: 2.234, initial: 1.1344640137963142,
  weight: 1.0, at: '13:7'}
- {name: arm_j5, robot: lwr_sdh, quantity: angle, lower: -2.9671, upper: 2.9671, velocity: 3.5605, initial: 0.8726646259971648,
  weight: 1.0, at: '13:7'}
- {name: arm_j6, robot: lwr_sdh, quantity: angle, lower: -2.0944, upper: 2.0944, velocity: 3.2114, initial: 1.7453292519943295,
  weight: 1.0, at: '13:7'}
- {name: arm_j7, robot: lwr_sdh, quantity: angle, lower: -2.9671, upper: 2.9671, velocity: 3.2114, initial: -0.17453292519943295,
  weight: 1.0, at: '13:7'}
- {name: f1_rot, robot: lwr_sdh, quantity: angle, lower: -1.5708, upper: 1.5708, velocity: 1.5, initial: 0.0,
  weight: 1.0, at: '13:7'}
- {name: f1_base, robot: lwr_sdh, quantity: angle, lower: -1.6581, upper: 1.6581, velocity: 1.5, initial: -1.5707963267948966,
  weight: 1.0, at: '13:7'}
- {name: f1_distal, robot: lwr_sdh, quantity: angle, lower: -1.5708, upper: 1.5708, velocity: 1.5, initial: 0.0,
  weight: 1.0, at: '13:7'}
- {name: f2_rot, robot: lwr_sdh, quantity: angle, lower: -1.5708, upper: 1.5708, velocity: 1.5, initial: 0.0,
  weight: 1.0, at: '13:7'}
- {name: f2_base, robot: lwr_sdh, quantity: angle, lower: -1.6581, upper: 1.6581, velocity: 1.5, initial: -1.5707963267948966,
  weight: 1.0, at: '13:7'}
- {name: f2_distal, robot: lwr_sdh, quantity: angle, lower: -1.5708, upper: 1.5708, velocity: 1.5, initial: 0.0,
  weight: 1.0, at: '13:7'}
- {name: f3_base, robot: lwr_sdh, quantity: angle, lower: -1.6581, upper: 1.6581, velocity: 1.5, initial: -1.5707963267948966,
  weight: 1.0, at: '13:7'}
- {name: f3_distal, robot: lwr_sdh, quantity: angle, lower: -1.5708, upper: 1.5708, velocity: 1.5, initial: 0.0,
  weight: 1.0, at: '13:7'}
parameters:
- name: glass.pose
  size: 7
  default: [0.55, 0.2, 0.15, 1.0, 0.0, 0.0, 0.0]
  meaning: 'glass pose: x y z qw qx qy qz'
  at: '25:1'
objects:
- name: glass
  position: [0.55, 0.2, 0.15]
  quaternion: [1.0, 0.0, 0.0, 0.0]
  parameter: glass.pose
  at: '25:1'
frames:
- name: pinched
  attached: object
  owner: glass
  part: null
  part_name: null
  position: [0.0, 0.0, 0.0]
  quaternion: [1.0, 0.0, 0.0, 0.0]
  at: '27:1'
- name: pinch
  attached: robot
  owner: lwr_sdh
  part: site
  part_name: pinch
  position: [0.0, 0.0, 0.0]
  quaternion: [0.5000000000000001, -0.5, 0.5, 0.4999999999999999]
  at: '31:1'
chains:
- name: grasp
  chain_type: cylindrical
  source: pinched
  target: pinch
  coordinates: [h, theta, r, alpha, beta, gamma]
  motions: []
  quantities: [length, angle, length, angle, angle, angle]
  at: '33:1'
- name: place
  chain_type: cartesian
  source: world
  target: pinch
  coordinates: [x, y, z, roll, pitch, yaw]
  motions: []
  quantities: [length, length, length, angle, angle, angle]
  at: '34:1'
indices:
- name: i_z
  kind: manipulability
  of_frame: pinch
  in_frame: pinched
  direction: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
  joints: [arm_j1, arm_j2, arm_j3, arm_j4, arm_j5, arm_j6, arm_j7]
  weights: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
  damping: 0.001
  at: '37:1'
synergies:
- name: pinch_synergy
  group: hand
  joints: [f1_base, f1_distal, f2_base, f2_distal, f3_base, f3_distal, f1_rot, f2_rot]
  matrix:
  - [1.5707963267948966]
  - [0.0]
  - [1.5707963267948966]
  - [0.0]
  - [1.5707963267948966]
  - [0.0]
  - [0.0]
  - [0.0]
  offset: [-1.5707963267948966, 0.0, -1.5707963267948966, 0.0, -1.5707963267948966, 0.0, 0.0, 0.0]
  at: '40:1'
outputs:
- {name: grasp.h, kind: feature, source: grasp, coordinate: 0, quantity: length, at: '33:1'}
- {name: grasp.theta, kind: feature, source: grasp, coordinate: 1, quantity: angle, at: '33:1'}
- {name: grasp.r, kind: feature, source: grasp, coordinate: 2, quantity: length, at: '33:1'}
- {name: grasp.alpha, kind: feature, source: grasp, coordinate: 3, quantity: angle, at: '33:1'}
- {name: grasp.beta, kind: feature, source: grasp, coordinate: 4, quantity: angle, at: '33:1'}
- {name: grasp.gamma, kind: feature, source: grasp, coordinate: 5, quantity: angle, at: '33:1'}
- {name: place.x, kind: feature, source: place, coordinate: 0, quantity: length, at: '34:1'}
- {name: place.y, kind: feature, source: place, coordinate: 1, quantity: length, at: '34:1'}
- {name: place.z, kind: feature, source: place, coordinate: 2, quantity: length, at: '34:1'}
- {name: place.roll, kind: feature, source: place, coordinate: 3, quantity: angle, at: '34:1'}
- {name: place.pitch, kind: feature, source: place, coordinate: 4, quantity: angle, at: '34:1'}
- {name: place.yaw, kind: feature, source: place, coordinate: 5, quantity: angle, at: '34:1'}
- {name: i_z, kind: index, source: i_z, coordinate: 0, quantity: plain, at: '37:1'}
- {name: q.f1_rot, kind: joint, source: f1_rot, coordinate: 0, quantity: angle, at: '50:18'}
- {name: q.f1_base, kind: joint, source: f1_base, coordinate: 0, quantity: angle, at: '50:18'}
- {name: q.f1_distal, kind: joint, source: f1_distal, coordinate: 0, quantity: angle, at: '50:18'}
- {name: q.f2_rot, kind: joint, source: f2_rot, coordinate: 0, quantity: angle, at: '50:18'}
- {name: q.f2_base, kind: joint, source: f2_base, coordinate: 0, quantity: angle, at: '50:18'}
- {name: q.f2_distal, kind: joint, source: f2_distal, coordinate: 0, quantity: angle, at: '50:18'}
- {name: q.f3_base, kind: joint, source: f3_base, coordinate: 0, quantity: angle, at: '50:18'}
- {name: q.f3_distal, kind: joint, source: f3_distal, coordinate: 0, quantity: angle, at: '50:18'}
aliases: []
constraints:
- name: reach
  level: 1
  kind: equality
  outputs: [grasp.r]
  target:
    profile: constant
    start: [0.0]
    end: [0.0]
    duration: 0.0
    at: '45:30'
    relative: false
  lower: null
  upper: null
  gain: 1.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '45:1'
- name: face
  level: 1
  kind: equality
  outputs: [grasp.alpha]
  target:
    profile: constant
    start: [0.0]
    end: [0.0]
    duration: 0.0
    at: '46:33'
    relative: false
  lower: null
  upper: null
  gain: 1.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '46:1'
- name: level
  level: 1
  kind: equality
  outputs: [grasp.beta]
  target:
    profile: constant
    start: [0.0]
    end: [0.0]
    duration: 0.0
    at: '47:33'
    relative: false
  lower: null
  upper: null
  gain: 1.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '47:1'
- name: roll
  level: 1
  kind: equality
  outputs: [grasp.gamma]
  target:
    profile: constant
    start: [0.0]
    end: [0.0]
    duration: 0.0
    at: '48:33'
    relative: false
  lower: null
  upper: null
  gain: 1.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '48:1'
- name: height
  level: 1
  kind: band
  outputs: [grasp.h]
  target: null
  lower: [-0.1]
  upper: [0.1]
  gain: 1.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '49:1'
- name: open
  level: 1
  kind: equality
  outputs: [q.f1_base, q.f1_distal, q.f2_base, q.f2_distal, q.f3_base, q.f3_distal, q.f1_rot, q.f2_rot]
  target:
    profile: constant
    start: [-1.5707963267948966, 0.0, -1.5707963267948966, 0.0, -1.5707963267948966, 0.0, 0.0, 0.0]
    end: [-1.5707963267948966, 0.0, -1.5707963267948966, 0.0, -1.5707963267948966, 0.0, 0.0, 0.0]
    duration: 0.0
    at: '50:35'
    relative: false
  lower: null
  upper: null
  gain: 5.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: pinch_synergy
  at: '50:1'
- name: close
  level: 1
  kind: equality
  outputs: [q.f1_base, q.f1_distal, q.f2_base, q.f2_distal, q.f3_base, q.f3_distal, q.f1_rot, q.f2_rot]
  target:
    profile: ramp
    start: [-1.5707963267948966, 0.0, -1.5707963267948966, 0.0, -1.5707963267948966, 0.0, 0.0, 0.0]
    end: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    duration: 10.0
    at: '51:36'
    relative: false
  lower: null
  upper: null
  gain: 5.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: pinch_synergy
  at: '51:1'
- name: grip
  level: 1
  kind: equality
  outputs: [q.f1_base, q.f1_distal, q.f2_base, q.f2_distal, q.f3_base, q.f3_distal, q.f1_rot, q.f2_rot]
  target:
    profile: constant
    start: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    end: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    duration: 0.0
    at: '52:35'
    relative: false
  lower: null
  upper: null
  gain: 5.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: pinch_synergy
  at: '52:1'
- name: manip
  level: 2
  kind: equality
  outputs: [i_z]
  target:
    profile: constant
    start: [0.0]
    end: [0.0]
    duration: 0.0
    at: '55:26'
    relative: false
  lower: null
  upper: null
  gain: 0.2
  weight: 1.0
  damping: 1.0
  enabled: true
  guard: manipulability
  synergy: null
  at: '55:1'
- name: raise
  level: 1
  kind: equality
  outputs: [place.z]
  target:
    profile: smooth
    start: [0.0]
    end: [0.1]
    duration: 4.0
    at: '56:30'
    relative: true
  lower: null
  upper: null
  gain: 1.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '56:1'
- name: stay_x
  level: 1
  kind: equality
  outputs: [place.x]
  target:
    profile: constant
    start: [0.0]
    end: [0.0]
    duration: 0.0
    at: '57:31'
    relative: true
  lower: null
  upper: null
  gain: 1.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '57:1'
- name: stay_y
  level: 1
  kind: equality
  outputs: [place.y]
  target:
    profile: constant
    start: [0.0]
    end: [0.0]
    duration: 0.0
    at: '58:31'
    relative: true
  lower: null
  upper: null
  gain: 1.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '58:1'
levels: 2
limit_gain: 10.0
phases:
- name: approach
  active: [reach, face, level, roll, height, open, manip]
  transitions:
  - target: close
    condition: {when: (grasp.r < 0.001 and elapsed > 8), at: '62:21'}
    at: '62:5'
  at: '60:1'
- name: close
  active: [reach, face, level, roll, height, close, manip]
  transitions:
  - target: hold
    condition: {when: elapsed > 10, at: '67:20'}
    at: '67:5'
  at: '65:1'
- name: hold
  active: [reach, face, level, roll, height, grip]
  transitions:
  - target: lift
    condition: {when: elapsed > 1, at: '72:20'}
    at: '72:5'
  at: '70:1'
- name: lift
  active: [face, level, roll, grip, raise, stay_x, stay_y]
  transitions: []
  at: '78:1'
scene: models/pinch_scene.xml
at: '5:1'
