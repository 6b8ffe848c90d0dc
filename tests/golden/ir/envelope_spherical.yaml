name: envelope_spherical
source: envelope_spherical.itasc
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
  at: '10:1'
joints:
- {name: arm_j1, robot: lwr, quantity: angle, lower: -2.9671, upper: 2.9671, velocity: 1.9199, initial: 0.0,
  weight: 1.0, at: '10:7'}
- {name: arm_j2, robot: lwr, quantity: angle, lower: -2.0944, upper: 2.0944, velocity: 1.9199, initial: 0.6981317007977318,
  weight: 1.0, at: '10:7'}
- {name: arm_j3, robot: lwr, quantity: angle, lower: -2.9671, upper: 2.9671, velocity: 2.234, initial: 0.0,
  weight: 1.0, at: '10:7'}
- {name: arm_j4, robot: lwr, quantity: angle, lower: -2.0944, upper: 2.0944, velocity: 2.234, initial: -1.3962634015954636,
  weight: 1.0, at: '10:7'}
- {name: arm_j5, robot: lwr, quantity: angle, lower: -2.9671, upper: 2.9671, velocity: 3.5605, initial: 0.0,
  weight: 1.0, at: '10:7'}
- {name: arm_j6, robot: lwr, quantity: angle, lower: -2.0944, upper: 2.0944, velocity: 3.2114, initial: 0.8726646259971648,
  weight: 1.0, at: '10:7'}
- {name: arm_j7, robot: lwr, quantity: angle, lower: -2.9671, upper: 2.9671, velocity: 3.2114, initial: 0.0,
  weight: 1.0, at: '10:7'}
- {name: f1_rot, robot: lwr, quantity: angle, lower: -1.5708, upper: 1.5708, velocity: 1.5, initial: 0.0,
  weight: 1.0, at: '10:7'}
- {name: f1_base, robot: lwr, quantity: angle, lower: -1.6581, upper: 1.6581, velocity: 1.5, initial: -1.5707963267948966,
  weight: 1.0, at: '10:7'}
- {name: f1_distal, robot: lwr, quantity: angle, lower: -1.5708, upper: 1.5708, velocity: 1.5, initial: 0.0,
  weight: 1.0, at: '10:7'}
- {name: f2_rot, robot: lwr, quantity: angle, lower: -1.5708, upper: 1.5708, velocity: 1.5, initial: 0.0,
  weight: 1.0, at: '10:7'}
- {name: f2_base, robot: lwr, quantity: angle, lower: -1.6581, upper: 1.6581, velocity: 1.5, initial: -1.5707963267948966,
  weight: 1.0, at: '10:7'}
- {name: f2_distal, robot: lwr, quantity: angle, lower: -1.5708, upper: 1.5708, velocity: 1.5, initial: 0.0,
  weight: 1.0, at: '10:7'}
- {name: f3_base, robot: lwr, quantity: angle, lower: -1.6581, upper: 1.6581, velocity: 1.5, initial: -1.5707963267948966,
  weight: 1.0, at: '10:7'}
- {name: f3_distal, robot: lwr, quantity: angle, lower: -1.5708, upper: 1.5708, velocity: 1.5, initial: 0.0,
  weight: 1.0, at: '10:7'}
parameters:
- name: ball.pose
  size: 7
  default: [0.5, -0.15, 0.1, 1.0, 0.0, 0.0, 0.0]
  meaning: 'ball pose: x y z qw qx qy qz'
  at: '18:1'
objects:
- name: ball
  position: [0.5, -0.15, 0.1]
  quaternion: [1.0, 0.0, 0.0, 0.0]
  parameter: ball.pose
  at: '18:1'
frames:
- name: centre
  attached: object
  owner: ball
  part: null
  part_name: null
  position: [0.0, 0.0, 0.0]
  quaternion: [1.0, 0.0, 0.0, 0.0]
  at: '19:1'
- name: env
  attached: robot
  owner: lwr
  part: site
  part_name: envelope
  position: [0.0, 0.0, 0.0]
  quaternion: [1.0, 0.0, 0.0, 0.0]
  at: '20:1'
chains:
- name: wrap
  chain_type: spherical
  source: centre
  target: env
  coordinates: [azimuth, polar, rho, alpha, beta, gamma]
  motions: []
  quantities: [angle, angle, length, angle, angle, angle]
  at: '24:1'
indices: []
synergies:
- name: power
  group: hand
  joints: [f1_base, f1_distal, f2_base, f2_distal, f3_base, f3_distal, f1_rot, f2_rot]
  matrix:
  - [1.5707963267948966, 0.0]
  - [0.0, 1.0]
  - [1.5707963267948966, 0.0]
  - [0.0, 1.0]
  - [1.5707963267948966, 0.0]
  - [0.0, 1.0]
  - [0.0, 0.0]
  - [0.0, 0.0]
  offset: [-1.5707963267948966, 0.0, -1.5707963267948966, 0.0, -1.5707963267948966, 0.0, 0.0, 0.0]
  at: '27:1'
outputs:
- {name: wrap.azimuth, kind: feature, source: wrap, coordinate: 0, quantity: angle, at: '24:1'}
- {name: wrap.polar, kind: feature, source: wrap, coordinate: 1, quantity: angle, at: '24:1'}
- {name: wrap.rho, kind: feature, source: wrap, coordinate: 2, quantity: length, at: '24:1'}
- {name: wrap.alpha, kind: feature, source: wrap, coordinate: 3, quantity: angle, at: '24:1'}
- {name: wrap.beta, kind: feature, source: wrap, coordinate: 4, quantity: angle, at: '24:1'}
- {name: wrap.gamma, kind: feature, source: wrap, coordinate: 5, quantity: angle, at: '24:1'}
- {name: q.f1_rot, kind: joint, source: f1_rot, coordinate: 0, quantity: angle, at: '39:18'}
- {name: q.f1_base, kind: joint, source: f1_base, coordinate: 0, quantity: angle, at: '39:18'}
- {name: q.f1_distal, kind: joint, source: f1_distal, coordinate: 0, quantity: angle, at: '39:18'}
- {name: q.f2_rot, kind: joint, source: f2_rot, coordinate: 0, quantity: angle, at: '39:18'}
- {name: q.f2_base, kind: joint, source: f2_base, coordinate: 0, quantity: angle, at: '39:18'}
- {name: q.f2_distal, kind: joint, source: f2_distal, coordinate: 0, quantity: angle, at: '39:18'}
- {name: q.f3_base, kind: joint, source: f3_base, coordinate: 0, quantity: angle, at: '39:18'}
- {name: q.f3_distal, kind: joint, source: f3_distal, coordinate: 0, quantity: angle, at: '39:18'}
aliases: {distance: wrap.rho}
constraints:
- name: above
  level: 1
  kind: band
  outputs: [wrap.polar]
  target: null
  lower: [0.0]
  upper: [0.3490658503988659]
  gain: 1.5
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '34:1'
- name: hover
  level: 1
  kind: equality
  outputs: [wrap.rho]
  target:
    profile: constant
    start: [0.15]
    end: [0.15]
    duration: 0.0
    at: '35:31'
    relative: false
  lower: null
  upper: null
  gain: 1.5
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '35:1'
- name: descend
  level: 1
  kind: equality
  outputs: [wrap.rho]
  target:
    profile: smooth
    start: [0.15]
    end: [0.03]
    duration: 4.0
    at: '36:33'
    relative: false
  lower: null
  upper: null
  gain: 1.5
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '36:1'
- name: face
  level: 1
  kind: equality
  outputs: [wrap.alpha]
  target:
    profile: constant
    start: [0.0]
    end: [0.0]
    duration: 0.0
    at: '37:32'
    relative: false
  lower: null
  upper: null
  gain: 1.5
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '37:1'
- name: level
  level: 1
  kind: equality
  outputs: [wrap.beta]
  target:
    profile: constant
    start: [0.0]
    end: [0.0]
    duration: 0.0
    at: '38:32'
    relative: false
  lower: null
  upper: null
  gain: 1.5
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: null
  at: '38:1'
- name: open
  level: 1
  kind: equality
  outputs: [q.f1_base, q.f1_distal, q.f2_base, q.f2_distal, q.f3_base, q.f3_distal, q.f1_rot, q.f2_rot]
  target:
    profile: constant
    start: [-1.5707963267948966, 0.0, -1.5707963267948966, 0.0, -1.5707963267948966, 0.0, 0.0, 0.0]
    end: [-1.5707963267948966, 0.0, -1.5707963267948966, 0.0, -1.5707963267948966, 0.0, 0.0, 0.0]
    duration: 0.0
    at: '39:27'
    relative: false
  lower: null
  upper: null
  gain: 5.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: power
  at: '39:1'
- name: close
  level: 1
  kind: equality
  outputs: [q.f1_base, q.f1_distal, q.f2_base, q.f2_distal, q.f3_base, q.f3_distal, q.f1_rot, q.f2_rot]
  target:
    profile: ramp
    start: [-1.5707963267948966, 0.0, -1.5707963267948966, 0.0, -1.5707963267948966, 0.0, 0.0, 0.0]
    end: [0.0, 0.6, 0.0, 0.6, 0.0, 0.6, 0.0, 0.0]
    duration: 5.0
    at: '40:28'
    relative: false
  lower: null
  upper: null
  gain: 5.0
  weight: 1.0
  damping: 0.0
  enabled: true
  guard: null
  synergy: power
  at: '40:1'
levels: 1
limit_gain: 10.0
phases:
- name: approach
  active: [above, hover, face, level, open]
  transitions:
  - target: down
    condition: {when: ((wrap.rho within 0.005 of 0.15 and not elapsed < 2) or elapsed > 12), at: '45:20'}
    at: '45:5'
  at: '42:1'
- name: down
  active: [above, descend, face, level, open]
  transitions:
  - target: grasp
    condition: {when: (wrap.rho < 0.035 or elapsed > 6), at: '50:21'}
    at: '50:5'
  at: '48:1'
- name: grasp
  active: [descend, face, level, close]
  transitions: []
  at: '53:1'
scene: null
at: '6:1'
