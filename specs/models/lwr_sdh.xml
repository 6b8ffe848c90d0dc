<!--
  KUKA LWR4+ arm (7 dof) with a Schunk SDH-like three-fingered hand (8 dof).
  Robot ONLY: fixed base at the world origin, no free joints, no other objects.
  Read by MuJoCo (included from pinch_scene.xml) and by Pinocchio
  (pinocchio.buildModelFromMJCF) for the kinematics.  Every number and its source:
  docs/models.md.  Angles are in radians, lengths in metres, masses in kg.

  Conventions (fixed, other code depends on them):
    arm_j1..arm_j7 axes z, y, z, y, z, y, z; q = 0 points the arm straight up.
    Hand joints: f1_rot, f1_base, f1_distal, f2_rot, f2_base, f2_distal, f3_base, f3_distal
    (tree order; the synergy order of paper eq. 15 is f1_base, f1_distal, f2_base,
    f2_distal, f3_base, f3_distal, f1_rot, f2_rot and is set by name in the spec).
    Base 0 = finger straight along the approach axis, base -pi/2 = finger swung outward,
    lying in the palm plane; positive base / distal angles close the finger.
    Palm frame (= pinch / envelope site orientation): z along the approach direction,
    x from the thumb (finger 3) towards fingers 1 and 2, y = z x x.
-->
<mujoco model="lwr_sdh">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="lwr_sdh">
      <joint limited="true" damping="0.5" armature="0.1"/>
      <!-- Robot geoms: contype 2 / conaffinity 1 => no robot-robot contacts at all,
           but contacts with world geoms (contype 1 / conaffinity 1, see pinch_scene.xml). -->
      <geom contype="2" conaffinity="1" condim="3" friction="0.8 0.01 0.0001"
            rgba="0.85 0.45 0.1 1"/>
      <site group="4" rgba="1 0 0 0.6" size="0.008"/>
      <default class="arm_joint">
        <joint damping="2.0" armature="0.3"/>
      </default>
      <default class="hand_joint">
        <joint damping="0.05" armature="0.002"/>
      </default>
      <default class="hand_geom">
        <geom rgba="0.55 0.55 0.6 1"/>
      </default>
      <default class="finger_pad">
        <geom condim="4" friction="1.5 0.02 0.001" solref="0.005 1" solimp="0.95 0.99 0.001"
              rgba="0.25 0.25 0.28 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="lwr_base" childclass="lwr_sdh" pos="0 0 0">
      <inertial pos="0 0 0.055" mass="2.0" diaginertia="0.0045 0.0045 0.0049"/>
      <geom name="lwr_base_geom" type="cylinder" size="0.07 0.055" pos="0 0 0.055"/>

      <body name="arm_link1" pos="0 0 0.11">
        <joint name="arm_j1" class="arm_joint" type="hinge" axis="0 0 1" range="-2.9671 2.9671"/>
        <inertial pos="0 0 0.12" mass="2.7" diaginertia="0.0114 0.0114 0.0049"/>
        <geom name="arm_link1_geom" type="capsule" size="0.06 0.06" pos="0 0 0.12"/>

        <body name="arm_link2" pos="0 0 0.20">
          <joint name="arm_j2" class="arm_joint" type="hinge" axis="0 1 0" range="-2.0944 2.0944"/>
          <inertial pos="0 0 0.10" mass="2.7" diaginertia="0.0114 0.0114 0.0049"/>
          <geom name="arm_link2_geom" type="capsule" size="0.06 0.07" pos="0 0 0.10"/>

          <body name="arm_link3" pos="0 0 0.20">
            <joint name="arm_j3" class="arm_joint" type="hinge" axis="0 0 1" range="-2.9671 2.9671"/>
            <inertial pos="0 0 0.10" mass="2.5" diaginertia="0.0106 0.0106 0.0045"/>
            <geom name="arm_link3_geom" type="capsule" size="0.06 0.07" pos="0 0 0.10"/>

            <body name="arm_link4" pos="0 0 0.20">
              <joint name="arm_j4" class="arm_joint" type="hinge" axis="0 1 0" range="-2.0944 2.0944"/>
              <inertial pos="0 0 0.10" mass="2.5" diaginertia="0.0106 0.0106 0.0045"/>
              <geom name="arm_link4_geom" type="capsule" size="0.06 0.07" pos="0 0 0.10"/>

              <body name="arm_link5" pos="0 0 0.20">
                <joint name="arm_j5" class="arm_joint" type="hinge" axis="0 0 1" range="-2.9671 2.9671"/>
                <inertial pos="0 0 0.09" mass="1.7" diaginertia="0.0068 0.0068 0.0027"/>
                <geom name="arm_link5_geom" type="capsule" size="0.05 0.05" pos="0 0 0.08"/>

                <body name="arm_link6" pos="0 0 0.19">
                  <joint name="arm_j6" class="arm_joint" type="hinge" axis="0 1 0" range="-2.0944 2.0944"/>
                  <inertial pos="0 0 0.0" mass="1.6" diaginertia="0.0030 0.0030 0.0026"/>
                  <geom name="arm_link6_geom" type="sphere" size="0.045"/>

                  <body name="arm_link7" pos="0 0 0">
                    <joint name="arm_j7" class="arm_joint" type="hinge" axis="0 0 1" range="-2.9671 2.9671"/>
                    <inertial pos="0 0 0.06" mass="0.3" diaginertia="0.0003 0.0003 0.0004"/>
                    <geom name="arm_link7_geom" type="cylinder" size="0.04 0.024" pos="0 0 0.054"/>
                    <site name="flange" pos="0 0 0.078"/>

                    <!-- SDH palm, rigidly mounted on the flange (no joint). -->
                    <body name="sdh_palm" pos="0 0 0.078">
                      <inertial pos="0 0 0.045" mass="1.28" diaginertia="0.0017 0.0017 0.0019"/>
                      <geom name="sdh_palm_geom" class="hand_geom" type="box" size="0.06 0.04 0.045" pos="0 0 0.045"/>
                      <!-- pinch: midway between the fingertip pads with all base/distal
                           joints at 0 (fingers straight and parallel). -->
                      <site name="pinch" pos="0 0 0.234"/>
                      <!-- envelope: centre of a fully wrapped object, above the palm. -->
                      <site name="envelope" pos="0 0 0.135"/>

                      <!-- Finger 1 (side by side with finger 2, at +x, +y). -->
                      <body name="f1_knuckle" pos="0.044 0.025 0.10">
                        <joint name="f1_rot" class="hand_joint" type="hinge" axis="0 0 1" range="-1.5708 1.5708"/>
                        <inertial pos="0 0 0" mass="0.02" diaginertia="2e-6 2e-6 2e-6"/>
                        <body name="f1_proximal" pos="0 0 0">
                          <joint name="f1_base" class="hand_joint" type="hinge" axis="0 -1 0" range="-1.6581 1.6581"/>
                          <inertial pos="0 0 0.043" mass="0.13" diaginertia="9.0e-5 9.0e-5 8.0e-6"/>
                          <geom name="f1_proximal_geom" class="finger_pad" type="capsule" size="0.011 0.03225" pos="0 0 0.04325"/>
                          <body name="f1_distal_link" pos="0 0 0.0865">
                            <joint name="f1_distal" class="hand_joint" type="hinge" axis="0 -1 0" range="-1.5708 1.5708"/>
                            <inertial pos="0 0 0.03" mass="0.08" diaginertia="3.2e-5 3.2e-5 5.0e-6"/>
                            <geom name="f1_distal_geom" class="finger_pad" type="capsule" size="0.011 0.02875" pos="0 0 0.02875"/>
                            <!-- f1_tip: on the pad (the side that closes onto an object), at the
                                 height of the pinch point along the segment; z the pad's
                                 outward normal, x along the finger. -->
                            <site name="f1_tip" pos="-0.011 0 0.0475" xyaxes="0 0 1 0 1 0"/>
                          </body>
                        </body>
                      </body>

                      <!-- Finger 2 (at +x, -y). -->
                      <body name="f2_knuckle" pos="0.044 -0.025 0.10">
                        <joint name="f2_rot" class="hand_joint" type="hinge" axis="0 0 -1" range="-1.5708 1.5708"/>
                        <inertial pos="0 0 0" mass="0.02" diaginertia="2e-6 2e-6 2e-6"/>
                        <body name="f2_proximal" pos="0 0 0">
                          <joint name="f2_base" class="hand_joint" type="hinge" axis="0 -1 0" range="-1.6581 1.6581"/>
                          <inertial pos="0 0 0.043" mass="0.13" diaginertia="9.0e-5 9.0e-5 8.0e-6"/>
                          <geom name="f2_proximal_geom" class="finger_pad" type="capsule" size="0.011 0.03225" pos="0 0 0.04325"/>
                          <body name="f2_distal_link" pos="0 0 0.0865">
                            <joint name="f2_distal" class="hand_joint" type="hinge" axis="0 -1 0" range="-1.5708 1.5708"/>
                            <inertial pos="0 0 0.03" mass="0.08" diaginertia="3.2e-5 3.2e-5 5.0e-6"/>
                            <geom name="f2_distal_geom" class="finger_pad" type="capsule" size="0.011 0.02875" pos="0 0 0.02875"/>
                            <!-- f2_tip: on the pad (the side that closes onto an object), at the
                                 height of the pinch point along the segment; z the pad's
                                 outward normal, x along the finger. -->
                            <site name="f2_tip" pos="-0.011 0 0.0475" xyaxes="0 0 1 0 1 0"/>
                          </body>
                        </body>
                      </body>

                      <!-- Finger 3: the thumb, at -x, opposite to fingers 1 and 2. -->
                      <body name="f3_proximal" pos="-0.044 0 0.10">
                        <joint name="f3_base" class="hand_joint" type="hinge" axis="0 1 0" range="-1.6581 1.6581"/>
                        <inertial pos="0 0 0.043" mass="0.13" diaginertia="9.0e-5 9.0e-5 8.0e-6"/>
                        <geom name="f3_proximal_geom" class="finger_pad" type="capsule" size="0.011 0.03225" pos="0 0 0.04325"/>
                        <body name="f3_distal_link" pos="0 0 0.0865">
                          <joint name="f3_distal" class="hand_joint" type="hinge" axis="0 1 0" range="-1.5708 1.5708"/>
                          <inertial pos="0 0 0.03" mass="0.08" diaginertia="3.2e-5 3.2e-5 5.0e-6"/>
                          <geom name="f3_distal_geom" class="finger_pad" type="capsule" size="0.011 0.02875" pos="0 0 0.02875"/>
                          <!-- f3_tip: as f1_tip, on the thumb's pad (it closes towards +x). -->
                          <site name="f3_tip" pos="0.011 0 0.0475" xyaxes="0 0 1 0 -1 0"/>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- Position servos for all 15 joints, named like the joints, ctrlrange = joint range.
         forcerange: LWR4+ joint torque limits; SDH proximal/distal torque (docs/models.md). -->
    <position name="arm_j1" joint="arm_j1" kp="2000" ctrlrange="-2.9671 2.9671" forcerange="-176 176"/>
    <position name="arm_j2" joint="arm_j2" kp="2000" ctrlrange="-2.0944 2.0944" forcerange="-176 176"/>
    <position name="arm_j3" joint="arm_j3" kp="1000" ctrlrange="-2.9671 2.9671" forcerange="-100 100"/>
    <position name="arm_j4" joint="arm_j4" kp="1000" ctrlrange="-2.0944 2.0944" forcerange="-100 100"/>
    <position name="arm_j5" joint="arm_j5" kp="500" ctrlrange="-2.9671 2.9671" forcerange="-100 100"/>
    <position name="arm_j6" joint="arm_j6" kp="300" ctrlrange="-2.0944 2.0944" forcerange="-38 38"/>
    <position name="arm_j7" joint="arm_j7" kp="300" ctrlrange="-2.9671 2.9671" forcerange="-38 38"/>
    <position name="f1_rot" joint="f1_rot" kp="10" ctrlrange="-1.5708 1.5708" forcerange="-2.1 2.1"/>
    <position name="f1_base" joint="f1_base" kp="20" ctrlrange="-1.6581 1.6581" forcerange="-2.1 2.1"/>
    <position name="f1_distal" joint="f1_distal" kp="10" ctrlrange="-1.5708 1.5708" forcerange="-1.4 1.4"/>
    <position name="f2_rot" joint="f2_rot" kp="10" ctrlrange="-1.5708 1.5708" forcerange="-2.1 2.1"/>
    <position name="f2_base" joint="f2_base" kp="20" ctrlrange="-1.6581 1.6581" forcerange="-2.1 2.1"/>
    <position name="f2_distal" joint="f2_distal" kp="10" ctrlrange="-1.5708 1.5708" forcerange="-1.4 1.4"/>
    <position name="f3_base" joint="f3_base" kp="20" ctrlrange="-1.6581 1.6581" forcerange="-2.1 2.1"/>
    <position name="f3_distal" joint="f3_distal" kp="10" ctrlrange="-1.5708 1.5708" forcerange="-1.4 1.4"/>
  </actuator>

  <custom>
    <!-- Joint velocity limits in rad/s, read by the itasc-dsl compiler.
         Arm: KUKA LWR4+ data sheet (110, 110, 128, 128, 204, 184, 184 deg/s).
         Hand: project choice, 1.5 rad/s (docs/models.md). -->
    <numeric name="itasc/velocity_limit/arm_j1" data="1.9199"/>
    <numeric name="itasc/velocity_limit/arm_j2" data="1.9199"/>
    <numeric name="itasc/velocity_limit/arm_j3" data="2.2340"/>
    <numeric name="itasc/velocity_limit/arm_j4" data="2.2340"/>
    <numeric name="itasc/velocity_limit/arm_j5" data="3.5605"/>
    <numeric name="itasc/velocity_limit/arm_j6" data="3.2114"/>
    <numeric name="itasc/velocity_limit/arm_j7" data="3.2114"/>
    <numeric name="itasc/velocity_limit/f1_rot" data="1.5"/>
    <numeric name="itasc/velocity_limit/f1_base" data="1.5"/>
    <numeric name="itasc/velocity_limit/f1_distal" data="1.5"/>
    <numeric name="itasc/velocity_limit/f2_rot" data="1.5"/>
    <numeric name="itasc/velocity_limit/f2_base" data="1.5"/>
    <numeric name="itasc/velocity_limit/f2_distal" data="1.5"/>
    <numeric name="itasc/velocity_limit/f3_base" data="1.5"/>
    <numeric name="itasc/velocity_limit/f3_distal" data="1.5"/>
  </custom>
</mujoco>
