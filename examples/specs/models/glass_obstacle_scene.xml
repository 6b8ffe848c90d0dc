<!--
  Scene of the collision-avoidance scenario (docs/collision.md,
  examples/specs/avoid_glass.itasc): the LWR4+ + SDH robot on the table of the reference
  scene, and a second glass standing between the hand's start and its target. The glass
  is fixed to the table (no joint), so a hand that runs into it pushes against it.
  Its body frame is the spec's object `obstacle` (centre of the cylinder, z up).
-->
<mujoco model="glass_obstacle_scene">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <include file="../../../specs/models/lwr_sdh.xml"/>

  <visual>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
    <global offwidth="1280" offheight="960"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.82" rgb2="0.72 0.72 0.72"
             width="512" height="512"/>
    <material name="floor_mat" texture="grid" texrepeat="8 8" reflectance="0.05"/>
    <material name="table_mat" rgba="0.55 0.4 0.28 1"/>
    <material name="glass_mat" rgba="0.55 0.75 0.95 0.7"/>
  </asset>

  <worldbody>
    <light name="key" pos="1.0 -1.0 2.5" dir="-0.3 0.3 -1" directional="false" castshadow="true"/>
    <geom name="floor" type="plane" size="3 3 0.1" pos="0 0 -0.75" material="floor_mat"/>
    <body name="table" pos="0.35 0 0">
      <geom name="table_top" type="box" size="0.65 0.6 0.02" pos="0 0 -0.02" material="table_mat"/>
    </body>
    <!-- The obstacle: a tall glass, r = 0.04 m, 0.30 m high, standing on the table. -->
    <body name="obstacle" pos="0.45 0.0 0.15">
      <geom name="obstacle_geom" type="cylinder" size="0.04 0.15" material="glass_mat"/>
    </body>
    <camera name="overview" pos="1.3 -0.95 0.85" xyaxes="0.7250 0.6887 0 -0.2551 0.2685 0.9289" fovy="45"/>
    <camera name="top" pos="0.45 0 1.9" xyaxes="0 -1 0 1 0 0" fovy="45"/>
  </worldbody>
</mujoco>
