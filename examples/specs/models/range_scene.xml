<!--
  Scene of the range-finder scenario (docs/uncertainty.md): the reference robot
  (specs/models/lwr_sdh.xml, unchanged) on the reference table, and the glass of the
  reference scene (r = 0.034 m, h = 0.30 m, 0.2 kg), standing where the spec does not
  expect it: at [0.575, 0.23, 0.15] m, 2.5 cm and 3 cm from its prior [0.55, 0.20] m.
  The range finder is not in this file: the simulator adds a site and a MuJoCo
  `rangefinder` where the spec's sensor frame is (itasc_dsl/sim/sensors.py).
-->
<mujoco model="range_scene">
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
    </body>

    <!-- The glass: cylinder r = 0.034 m, height 0.30 m, 0.2 kg, on the table.
         Body frame = {o1}: centre of the cylinder, z along its axis. -->
    <body name="glass" pos="0.575 0.23 0.15">
      <freejoint name="glass_free"/>
      <geom name="glass_geom" type="cylinder" size="0.034 0.15" mass="0.2" material="glass_mat"
            condim="4" friction="1.5 0.02 0.001"/>
    </body>

    <camera name="overview" pos="1.3 -0.95 0.85" xyaxes="0.7250 0.6887 0 -0.2551 0.2685 0.9289" fovy="45"/>
    <camera name="side" pos="0.4 -1.3 0.45" xyaxes="1 0 0 0 0.1065 0.9943" fovy="50"/>
  </worldbody>

</mujoco>
