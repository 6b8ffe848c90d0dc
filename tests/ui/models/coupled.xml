<mujoco model="coupled">
  <compiler angle="radian"/>
  <custom><numeric name="itasc/velocity_limit/j1" data="1"/><numeric name="itasc/velocity_limit/j2" data="1"/></custom>
  <worldbody>
    <body name="a"><joint name="j1" range="-1 1"/><geom size="0.1" mass="1"/>
      <body name="b" pos="0 0 0.2"><joint name="j2" range="-1 1"/><geom size="0.1" mass="1"/>
      </body>
    </body>
  </worldbody>
  <tendon><fixed name="tie"><joint joint="j1" coef="1"/><joint joint="j2" coef="-1"/></fixed></tendon>
  <equality><weld name="glue" body1="a" body2="b"/></equality>
</mujoco>
