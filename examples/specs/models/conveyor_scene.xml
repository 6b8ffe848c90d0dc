<!--
  Scene of the conveyor scenario (docs/uncertainty.md): the reference robot
  (specs/models/lwr_sdh.xml, unchanged) on the reference table, and the glass of the
  reference scene (r = 0.034 m, h = 0.30 m, 0.2 kg) standing on a pallet that a conveyor
  carries along -y at 2 cm/s, from y = 0.30 m.

  The pallet (a 0.16 x 0.16 x 0.01 m box) slides on a joint of its own, driven by a
  velocity servo written into the scene: a general actuator with an affine bias and no
  gain, force = kv (v_belt - v) with kv = 400 N s/m and v_belt = 0.02 m/s, so it needs
  no input (ctrl stays 0) and the controller knows nothing of it. The glass rides on it
  by friction, its centre at z = 0.16 m (0.01 m higher than in the reference scene).
-->
<mujoco model="conveyor_scene">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <include file="../../../specs/models/lwr_sdh.xml"/>

  <visual>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="4096"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.75 0.82 0.9" rgb2="0.35 0.4 0.5"
             width="256" height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.82" rgb2="0.72 0.72 0.72"
             width="512" height="512"/>
    <material name="floor_mat" texture="grid" texrepeat="8 8" reflectance="0.05"/>
    <material name="table_mat" rgba="0.55 0.4 0.28 1"/>
    <material name="belt_mat" rgba="0.2 0.2 0.22 1"/>
    <material name="pallet_mat" rgba="0.75 0.7 0.45 1"/>
    <material name="glass_mat" rgba="0.55 0.75 0.95 0.55"/>
  </asset>

  <worldbody>
    <light name="key" pos="1.0 -1.0 2.5" dir="-0.3 0.3 -1" directional="false" castshadow="true"/>
    <light name="fill" pos="-1.0 1.0 2.0" dir="0.4 -0.4 -1" diffuse="0.4 0.4 0.4" castshadow="false"/>

    <geom name="floor" type="plane" size="3 3 0.1" pos="0 0 -0.75" material="floor_mat"/>

    <!-- Table: top surface at z = 0 (the robot base stands on it at the origin). -->
    <body name="table" pos="0.35 0 0">
      <geom name="table_top" type="box" size="0.65 0.6 0.02" pos="0 0 -0.02" material="table_mat"
            friction="1.0 0.01 0.0001"/>
      <geom name="table_leg1" type="box" size="0.03 0.03 0.355" pos="0.6 0.55 -0.395" material="table_mat"/>
      <geom name="table_leg2" type="box" size="0.03 0.03 0.355" pos="0.6 -0.55 -0.395" material="table_mat"/>
      <geom name="table_leg3" type="box" size="0.03 0.03 0.355" pos="-0.6 0.55 -0.395" material="table_mat"/>
      <geom name="table_leg4" type="box" size="0.03 0.03 0.355" pos="-0.6 -0.55 -0.395" material="table_mat"/>
      <!-- the belt's frame, a flat strip along y (visual only) -->
      <geom name="belt" type="box" size="0.09 0.45 0.001" pos="0.2 0.05 0.001" material="belt_mat"
            contype="0" conaffinity="0"/>
    </body>

    <!-- The pallet on the conveyor: slides along -y (the joint's axis). -->
    <body name="pallet" pos="0.55 0.30 0.005">
      <joint name="conveyor" type="slide" axis="0 -1 0" range="-0.1 0.6" damping="1"/>
      <geom name="pallet_geom" type="box" size="0.08 0.08 0.005" mass="1.0" material="pallet_mat"
            friction="1.5 0.02 0.001"/>
    </body>

    <!-- The glass: cylinder r = 0.034 m, height 0.30 m, 0.2 kg, on the pallet.
         Body frame = {o1}: centre of the cylinder, z along its axis. -->
    <body name="glass" pos="0.55 0.30 0.16">
      <freejoint name="glass_free"/>
      <geom name="glass_geom" type="cylinder" size="0.034 0.15" mass="0.2" material="glass_mat"
            condim="4" friction="1.5 0.02 0.001"/>
    </body>

    <camera name="overview" pos="1.3 -0.95 0.85" xyaxes="0.7250 0.6887 0 -0.2551 0.2685 0.9289" fovy="45"/>
    <camera name="side" pos="0.4 -1.3 0.45" xyaxes="1 0 0 0 0.1065 0.9943" fovy="50"/>
  </worldbody>

  <contact>
    <exclude body1="table" body2="pallet"/>
  </contact>

  <actuator>
    <!-- the conveyor's drive: force = 400 (0.02 - v) N, whatever ctrl is -->
    <general name="conveyor_drive" joint="conveyor" gainprm="0" biastype="affine"
             biasprm="8 0 -400" ctrllimited="false"/>
  </actuator>
</mujoco>
