name: envelope_grasp
source: envelope_grasp.itasc
flags: []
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
  at: '15:1'
joints:
- {name: arm_j1, robot: lwr_sdh, quantity: angle, lower: -2.9671, upper: 2.9671, velocity: 1.9199, initial: 0.07679448708775051,
  weight: 1.0, at: '15:7'}
- {name: arm_j2, robot: lwr_sdh, quantity: angle, lower: -2.0944, upper: 2.0944, velocity: 1.9199, initial: 0.30543261909900765,
  weight: 1.0, at: '15:7'}
- {name: arm_j3, robot: lwr_sdh, quantity: angle, lower: -2.9671, upper: 2.9671, velocity: 2.234, initial: 0.029670597283903602,
  weight: 1.0, at: '15:7'}
- {name: arm_j4, robot: lwr_sdh, quantity: angle, lower: -2.0944, upper: 2.0944, velocity: 2.234, initial: 1.467821900927231,
  weight: 1.0, at: '15:7'}
- {name: arm_j5, robot: lwr_sdh, quantity: angle, lower: -2.9671, upper: 2.9671, velocity: 3.5605, initial: -0.008726646259971648,
  weight: 1.0, at: '15:7'}
- {name: arm_j6, robot: lwr_sdh, quantity: angle, lower: -2.0944, upper: 2.0944, velocity: 3.2114, initial: 1.3683381335635545,
  weight: 1.0, at: '15:7'}
- {name: arm_j7, robot: lwr_sdh, quantity: angle, lower: -2.9671, upper: 2.9671, velocity: 3.2114, initial: 0.1064650843716541,
  weight: 1.0, at: '15:7'}
- {name: f1_rot, robot: lwr_sdh, quantity: angle, lower: -1.5708, upper: 1.5708, velocity: 1.5, initial: 0.0,
  weight: 1.0, at: '15:7'}
- {name: f1_base, robot: lwr_sdh, quantity: angle, lower: -1.6581, upper: 1.6581, velocity: 1.5, initial: -1.5707963267948966,
  weight: 1.0, at: '15:7'}
- {name: f1_distal, robot: lwr_sdh, quantity: angle, lower: -1.5708, upper: 1.5708, velocity: 1.5, initial: 0.0,
  weight: 1.0, at: '15:7'}
- {name: f2_rot, robot: lwr_sdh, quantity: angle, lower: -1.5708, upper: 1.5708, velocity: 1.5, initial: 0.0,
  weight: 1.0, at: '15:7'}
- {name: f2_base, robot: lwr_sdh, quantity: angle, lower: -1.6581, upper: 1.6581, velocity: 1.5, initial: -1.5707963267948966,
  weight: 1.0, at: '15:7'}
- {name: f2_distal, robot: lwr_sdh, quantity: angle, lower: -1.5708, upper: 1.5708, velocity: 1.5, initial: 0.0,
  weight: 1.0, at: '15:7'}
- {name: f3_base, robot: lwr_sdh, quantity: angle, lower: -1.6581, upper: 1.6581, velocity: 1.5, initial: -1.5707963267948966,
  weight: 1.0, at: '15:7'}
- {name: f3_distal, robot: lwr_sdh, quantity: angle, lower: -1.5708, upper: 1.5708, velocity: 1.5, initial: 0.0,
  weight: 1.0, at: '15:7'}
parameters:
- name: ball.pose
  size: 7
  default: [0.55, 0.0, 0.2418, 1.0, 0.0, 0.0, 0.0]
  meaning: 'ball pose: x y z qw qx qy qz'
  at: '27:1'
objects:
- name: ball
  position: [0.55, 0.0, 0.2418]
  quaternion: [1.0, 0.0, 0.0, 0.0]
  parameter: ball.pose
  at: '27:1'
frames:
- name: centre
  attached: object
  owner: ball
  part: null
  part_name: null
  position: [0.0, 0.0, 0.0]
  quaternion: [0.7071067811865476, 0.0, -0.7071067811865475, 0.0]
  at: '31:1'
- name: palm
  attached: robot
  owner: lwr_sdh
  part: site
  part_name: envelope
  position: [0.0, 0.0, 0.0]
  quaternion: [6.123233995736766e-17, 0.0, 1.0, 0.0]
  at: '34:1'
chains:
- name: wrap
  chain_type: spherical
  source: centre
  target: palm
  coordinates: [azimuth, polar, rho, alpha, beta, gamma]
  motions: []
  quantities: [angle, angle, length, angle, angle, angle]
  at: '36:1'
- name: box
  chain_type: cartesian
  source: world
  target: palm
  coordinates: [x, y, z, roll, pitch, yaw]
  motions: []
  quantities: [length, length, length, angle, angle, angle]
  at: '37:1'
indices: []
synergies:
- name: power
  group: hand
  joints: [f1_base, f1_distal, f2_base, f2_distal, f3_base, f3_distal, f1_rot, f2_rot]
  matrix:
  - [1.6231562043547265, 0.0]
  - [0.0, 0.6981317007977318]
  - [1.6231562043547265, 0.0]
  - [0.0, 0.6981317007977318]
  - [1.4835298641951802, 0.0]
  - [0.0, 0.5235987755982988]
  - [0.0, 0.0]
  - [0.0, 0.0]
  offset: [-1.5707963267948966, 0.0, -1.5707963267948966, 0.0, -1.5707963267948966, 0.0, 0.0, 0.0]
  at: '42:1'
outputs:
- {name: wrap.azimuth, kind: feature, source: wrap, coordinate: 0, quantity: angle, at: '36:1'}
- {name: wrap.polar, kind: feature, source: wrap, coordinate: 1, quantity: angle, at: '36:1'}
- {name: wrap.rho, kind: feature, source: wrap, coordinate: 2, quantity: length, at: '36:1'}
- {name: wrap.alpha, kind: feature, source: wrap, coordinate: 3, quantity: angle, at: '36:1'}
- {name: wrap.beta, kind: feature, source: wrap, coordinate: 4, quantity: angle, at: '36:1'}
- {name: wrap.gamma, kind: feature, source: wrap, coordinate: 5, quantity: angle, at: '36:1'}
- {name: box.x, kind: feature, source: box, coordinate: 0, quantity: length, at: '37:1'}
- {name: box.y, kind: feature, source: box, coordinate: 1, quantity: length, at: '37:1'}
- {name: box.z, kind: feature, source: box, coordinate: 2, quantity: length, at: '37:1'}
- {name: box.roll, kind: feature, source: box, coordinate: 3, quantity: angle, at: '37:1'}
- {name: box.pitch, kind: feature, source: box, coordinate: 4, quantity: angle, at: '37:1'}
- {name: box.yaw, kind: feature, source: box, coordinate: 5, quantity: angle, at: '37:1'}
- {name: q.f1_rot, kind: joint, source: f1_rot, coordinate: 0, quantity: angle, at: '62:18'}
- {name: q.f1_base, kind: joint, source: f1_base, coordinate: 0, quantity: angle, at: '62:18'}
- {name: q.f1_distal, kind: joint, source: f1_distal, coordinate: 0, quantity: angle, at: '62:18'}
- {name: q.f2_rot, kind: joint, source: f2_rot, coordinate: 0, quantity: angle, at: '62:18'}
- {name: q.f2_base, kind: joint, source: f2_base, coordinate: 0, quantity: angle, at: '62:18'}
- {name: q.f2_distal, kind: joint, source: f2_distal, coordinate: 0, quantity: angle, at: '62:18'}
- {name: q.f3_base, kind: joint, source: f3_base, coordinate: 0, quantity: angle, at: '62:18'}
- {name: q.f3_distal, kind: joint, source: f3_distal, coordinate: 0, quantity: angle, at: '62:18'}
aliases: []
constraints:
- name: reach
  level: 1
  kind: equality
  outputs: [wrap.rho]
  target:
    profile: constant
    start: [0.0]
    end: [0.0]
    duration: 0.0
    at: '49:31'
    relative: false
  lower: null
  upper: null
  gain: 1.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '49:1'
- name: above
  level: 1
  kind: equality
  outputs: [wrap.polar]
  target:
    profile: constant
    start: [1.5707963267948966]
    end: [1.5707963267948966]
    duration: 0.0
    at: '50:33'
    relative: false
  lower: null
  upper: null
  gain: 1.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '50:1'
- name: in_plane
  level: 1
  kind: equality
  outputs: [wrap.azimuth]
  target:
    profile: constant
    start: [0.0]
    end: [0.0]
    duration: 0.0
    at: '51:38'
    relative: false
  lower: null
  upper: null
  gain: 1.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '51:1'
- name: level_roll
  level: 1
  kind: equality
  outputs: [box.roll]
  target:
    profile: constant
    start: [0.0]
    end: [0.0]
    duration: 0.0
    at: '53:36'
    relative: false
  lower: null
  upper: null
  gain: 1.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '53:1'
- name: level_pitch
  level: 1
  kind: equality
  outputs: [box.pitch]
  target:
    profile: constant
    start: [0.0]
    end: [0.0]
    duration: 0.0
    at: '54:38'
    relative: false
  lower: null
  upper: null
  gain: 1.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '54:1'
- name: box_x
  level: 1
  kind: band
  outputs: [box.x]
  target: null
  lower: [0.45]
  upper: [0.65]
  gain: 1.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '56:1'
- name: box_y
  level: 1
  kind: band
  outputs: [box.y]
  target: null
  lower: [-0.1]
  upper: [0.1]
  gain: 1.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '57:1'
- name: box_z
  level: 1
  kind: band
  outputs: [box.z]
  target: null
  lower: [0.22]
  upper: [0.45]
  gain: 1.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '58:1'
- name: heading
  level: 2
  kind: equality
  outputs: [box.yaw]
  target:
    profile: constant
    start: [0.0]
    end: [0.0]
    duration: 0.0
    at: '60:32'
    relative: false
  lower: null
  upper: null
  gain: 0.5
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '60:1'
- name: open
  level: 1
  kind: equality
  outputs: [q.f1_base, q.f1_distal, q.f2_base, q.f2_distal, q.f3_base, q.f3_distal, q.f1_rot, q.f2_rot]
  target:
    profile: constant
    start: [-1.5707963267948966, 0.0, -1.5707963267948966, 0.0, -1.5707963267948966, 0.0, 0.0, 0.0]
    end: [-1.5707963267948966, 0.0, -1.5707963267948966, 0.0, -1.5707963267948966, 0.0, 0.0, 0.0]
    duration: 0.0
    at: '62:27'
    relative: false
  lower: null
  upper: null
  gain: 5.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: power
  at: '62:1'
- name: close
  level: 1
  kind: equality
  outputs: [q.f1_base, q.f1_distal, q.f2_base, q.f2_distal, q.f3_base, q.f3_distal, q.f1_rot, q.f2_rot]
  target:
    profile: ramp
    start: [-1.5707963267948966, 0.0, -1.5707963267948966, 0.0, -1.5707963267948966, 0.0, 0.0, 0.0]
    end: [0.05235987755982996, 0.6981317007977318, 0.05235987755982996, 0.6981317007977318, -0.08726646259971638,
      0.5235987755982988, 0.0, 0.0]
    duration: 4.0
    at: '63:28'
    relative: false
  lower: null
  upper: null
  gain: 5.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: power
  at: '63:1'
- name: grip
  level: 1
  kind: equality
  outputs: [q.f1_base, q.f1_distal, q.f2_base, q.f2_distal, q.f3_base, q.f3_distal, q.f1_rot, q.f2_rot]
  target:
    profile: constant
    start: [0.05235987755982996, 0.6981317007977318, 0.05235987755982996, 0.6981317007977318, -0.08726646259971638,
      0.5235987755982988, 0.0, 0.0]
    end: [0.05235987755982996, 0.6981317007977318, 0.05235987755982996, 0.6981317007977318, -0.08726646259971638,
      0.5235987755982988, 0.0, 0.0]
    duration: 0.0
    at: '64:27'
    relative: false
  lower: null
  upper: null
  gain: 5.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: power
  at: '64:1'
- name: raise
  level: 1
  kind: equality
  outputs: [box.z]
  target:
    profile: smooth
    start: [0.0]
    end: [0.1]
    duration: 4.0
    at: '66:28'
    relative: true
  lower: null
  upper: null
  gain: 1.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '66:1'
- name: stay_x
  level: 1
  kind: equality
  outputs: [box.x]
  target:
    profile: constant
    start: [0.0]
    end: [0.0]
    duration: 0.0
    at: '67:29'
    relative: true
  lower: null
  upper: null
  gain: 1.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '67:1'
- name: stay_y
  level: 1
  kind: equality
  outputs: [box.y]
  target:
    profile: constant
    start: [0.0]
    end: [0.0]
    duration: 0.0
    at: '68:29'
    relative: true
  lower: null
  upper: null
  gain: 1.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '68:1'
levels: 2
limit_gain: 10.0
phases:
- name: approach
  active: [reach, above, in_plane, level_roll, level_pitch, box_x, box_y, box_z, heading, open]
  transitions:
  - target: seat
    condition: {when: wrap.rho < 0.02, at: '73:20'}
    at: '73:5'
  at: '70:1'
- name: seat
  active: [reach, level_roll, level_pitch, box_x, box_y, box_z, heading, open]
  transitions:
  - target: close
    condition: {when: (wrap.rho within 0.001 of 0 and elapsed > 1), at: '78:21'}
    at: '78:5'
  at: '76:1'
- name: close
  active: [reach, level_roll, level_pitch, box_x, box_y, box_z, heading, close]
  transitions:
  - target: secure
    condition: {when: elapsed > 4, at: '83:22'}
    at: '83:5'
  at: '81:1'
- name: secure
  active: [reach, level_roll, level_pitch, box_x, box_y, box_z, heading, grip]
  transitions:
  - target: lift
    condition: {when: elapsed > 1, at: '88:20'}
    at: '88:5'
  at: '86:1'
- name: lift
  active: [level_roll, level_pitch, box_x, box_y, box_z, heading, grip, raise, stay_x, stay_y]
  transitions: []
  at: '93:1'
scene: models/envelope_scene.xml
at: '9:1'
