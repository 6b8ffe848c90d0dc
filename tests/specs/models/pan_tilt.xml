<!--
  A pan-tilt unit carrying a laser range finder, for the estimator's tests
  (tests/test_estimator.py): pan about z at 0.2 m, tilt about y; the site `laser` at the
  tilt axis has its z axis (the ray) along +x at q = 0.
-->
<mujoco model="pan_tilt">
  <compiler angle="radian" autolimits="true"/>
  <worldbody>
    <body name="pan_link" pos="0 0 0.2">
      <joint name="pan" type="hinge" axis="0 0 1" range="-1.5 1.5"/>
      <inertial pos="0 0 0" mass="0.2" diaginertia="1e-4 1e-4 1e-4"/>
      <geom type="cylinder" size="0.03 0.01"/>
      <body name="tilt_link" pos="0 0 0">
        <joint name="tilt" type="hinge" axis="0 1 0" range="-1 1"/>
        <inertial pos="0 0 0" mass="0.1" diaginertia="1e-5 1e-5 1e-5"/>
        <geom type="box" size="0.02 0.01 0.01"/>
        <site name="laser" pos="0.02 0 0" quat="0.7071067811865476 0 0.7071067811865476 0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="pan" joint="pan" kp="10"/>
    <position name="tilt" joint="tilt" kp="10"/>
  </actuator>
</mujoco>
