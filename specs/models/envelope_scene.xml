<!--
  Scene of the envelope-grasp scenario (docs/envelope.md, specs/envelope_grasp.itasc):
  the LWR4+ + SDH robot (lwr_sdh.xml) with its base at the world origin on the table
  (top at z = 0), a stand (a thin post with a square ring of four capsules on top) and a
  ball resting in the ring. The ball (r = 0.04 m, 0.15 kg) is a free body named `ball`:
  its body frame is the ball's centre, identity orientation at rest.
  Ball centre height: ring axis at 0.20 m, ring half side 0.01 m, capsule r 0.003 m:
  0.20 + sqrt((0.04 + 0.003)^2 - 0.01^2) = 0.2418 m. The stand stays out of the
  fingers' lanes: fingers 1 and 2 sweep |y| in [0.014, 0.036] m (the ring ends at 0.013),
  the thumb |x| >= 0.023 m once closed.
-->
<mujoco model="envelope_scene">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10" noslip_iterations="4"/>

  <include file="lwr_sdh.xml"/>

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
    <material name="stand_mat" rgba="0.35 0.35 0.38 1"/>
    <material name="ball_mat" rgba="0.9 0.45 0.1 1"/>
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

    <!-- Stand: base plate, post (r = 0.008 m) and a square ring of capsules at z = 0.20
         (half side 0.01 m, r = 0.003 m) on which the ball rests at four points. -->
    <body name="stand" pos="0.55 0 0">
      <geom name="stand_plate" type="cylinder" size="0.05 0.005" pos="0 0 0.005" material="stand_mat"/>
      <geom name="stand_post" type="cylinder" size="0.008 0.0975" pos="0 0 0.1025" material="stand_mat"/>
      <geom name="stand_ring1" type="capsule" size="0.003" fromto="0.01 -0.01 0.2 0.01 0.01 0.2" material="stand_mat"/>
      <geom name="stand_ring2" type="capsule" size="0.003" fromto="-0.01 -0.01 0.2 -0.01 0.01 0.2" material="stand_mat"/>
      <geom name="stand_ring3" type="capsule" size="0.003" fromto="-0.01 0.01 0.2 0.01 0.01 0.2" material="stand_mat"/>
      <geom name="stand_ring4" type="capsule" size="0.003" fromto="-0.01 -0.01 0.2 0.01 -0.01 0.2" material="stand_mat"/>
    </body>

    <!-- The ball: r = 0.04 m, 0.15 kg. Body frame = the spec's {o1}: the ball's centre. -->
    <body name="ball" pos="0.55 0 0.2418">
      <freejoint name="ball_free"/>
      <geom name="ball_geom" type="sphere" size="0.04" mass="0.15" material="ball_mat"
            condim="4" friction="1.5 0.02 0.001"/>
    </body>

    <camera name="overview" pos="1.3 -0.95 0.85" xyaxes="0.7250 0.6887 0 -0.2551 0.2685 0.9289" fovy="45"/>
    <camera name="side" pos="0.5 -1.1 0.35" xyaxes="1 0 0 0 0.1 0.995" fovy="45"/>
    <!-- Close-up of the stand and the hand (snapshots in docs/envelope.md). -->
    <camera name="closeup" pos="0.74 -0.56 0.40" xyaxes="0.9470 0.3213 0 -0.0431 0.1270 0.9910" fovy="50"/>
  </worldbody>
</mujoco>
