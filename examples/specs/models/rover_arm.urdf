<?xml version="1.0"?>
<!-- rover_arm: a 4-dof arm with a two-finger gripper on a box-shaped base, written for
     itasc-dsl's examples (docs/robots.md). The base has no joint here: a spec gives it one
     with `base planar` or `base diff_drive` (or `base free`). The arm alone reaches about
     0.85 m from its shoulder; the right finger follows the left one (mimic).
     Masses and inertias are those of the solid primitives of the collision shapes. -->
<robot name="rover_arm">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.15"/>
      <mass value="20"/>
      <inertia ixx="0.3333" iyy="0.6667" izz="0.8667" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual><origin xyz="0 0 0.15"/><geometry><box size="0.6 0.4 0.2"/></geometry></visual>
    <collision><origin xyz="0 0 0.15"/><geometry><box size="0.6 0.4 0.2"/></geometry></collision>
  </link>

  <link name="arm_base">
    <inertial><origin xyz="0 0 0.05"/><mass value="2"/>
      <inertia ixx="0.0029" iyy="0.0029" izz="0.0025" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.05" length="0.1"/></geometry></visual>
    <collision><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.05" length="0.1"/></geometry></collision>
  </link>
  <joint name="arm_mount" type="fixed">
    <parent link="base_link"/><child link="arm_base"/>
    <origin xyz="0.15 0 0.25"/>
  </joint>

  <link name="link1">
    <inertial><origin xyz="0 0 0.05"/><mass value="1.5"/>
      <inertia ixx="0.0022" iyy="0.0022" izz="0.0012" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.04" length="0.1"/></geometry></visual>
    <collision><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.04" length="0.1"/></geometry></collision>
  </link>
  <joint name="arm_yaw" type="revolute">
    <parent link="arm_base"/><child link="link1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-2.9671" upper="2.9671" velocity="1.5" effort="60"/>
  </joint>

  <link name="upper_arm">
    <inertial><origin xyz="0 0 0.175"/><mass value="1.5"/>
      <inertia ixx="0.0161" iyy="0.0161" izz="0.0010" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.175"/><geometry><box size="0.06 0.06 0.35"/></geometry></visual>
    <collision><origin xyz="0 0 0.175"/><geometry><box size="0.06 0.06 0.35"/></geometry></collision>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="link1"/><child link="upper_arm"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>
    <limit lower="-1.9199" upper="1.9199" velocity="1.5" effort="60"/>
  </joint>

  <link name="forearm">
    <inertial><origin xyz="0 0 0.15"/><mass value="1.0"/>
      <inertia ixx="0.0078" iyy="0.0078" izz="0.0005" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.15"/><geometry><box size="0.05 0.05 0.3"/></geometry></visual>
    <collision><origin xyz="0 0 0.15"/><geometry><box size="0.05 0.05 0.3"/></geometry></collision>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0 0 0.35"/><axis xyz="0 1 0"/>
    <limit lower="-2.4435" upper="2.4435" velocity="1.5" effort="30"/>
  </joint>

  <link name="hand">
    <inertial><origin xyz="0 0 0.04"/><mass value="0.4"/>
      <inertia ixx="0.0004" iyy="0.0003" izz="0.0003" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.04"/><geometry><box size="0.04 0.1 0.08"/></geometry></visual>
    <collision><origin xyz="0 0 0.04"/><geometry><box size="0.04 0.1 0.08"/></geometry></collision>
  </link>
  <joint name="wrist" type="revolute">
    <parent link="forearm"/><child link="hand"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-1.9199" upper="1.9199" velocity="2.0" effort="10"/>
  </joint>

  <!-- the tool point, between the fingertips -->
  <link name="tool"/>
  <joint name="tool_joint" type="fixed">
    <parent link="hand"/><child link="tool"/>
    <origin xyz="0 0 0.14"/>
  </joint>

  <link name="finger_left">
    <inertial><origin xyz="0 0 0.03"/><mass value="0.05"/>
      <inertia ixx="0.00002" iyy="0.00002" izz="0.000005" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0.005 0.03"/><geometry><box size="0.02 0.01 0.06"/></geometry></visual>
    <collision><origin xyz="0 0.005 0.03"/><geometry><box size="0.02 0.01 0.06"/></geometry></collision>
  </link>
  <joint name="finger" type="prismatic">
    <parent link="hand"/><child link="finger_left"/>
    <origin xyz="0 0.01 0.08"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" velocity="0.1" effort="20"/>
  </joint>

  <link name="finger_right">
    <inertial><origin xyz="0 0 0.03"/><mass value="0.05"/>
      <inertia ixx="0.00002" iyy="0.00002" izz="0.000005" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 -0.005 0.03"/><geometry><box size="0.02 0.01 0.06"/></geometry></visual>
    <collision><origin xyz="0 -0.005 0.03"/><geometry><box size="0.02 0.01 0.06"/></geometry></collision>
  </link>
  <joint name="finger_mirror" type="prismatic">
    <parent link="hand"/><child link="finger_right"/>
    <origin xyz="0 -0.01 0.08"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" velocity="0.1" effort="20"/>
    <mimic joint="finger" multiplier="1" offset="0"/>
  </joint>
</robot>
