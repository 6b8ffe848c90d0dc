<mujoco model="nothing">
  <worldbody>
    <body name="base">
      <geom type="box" size="0.1 0.1 0.1"/>
    </body>
  </worldbody>
</mujoco>
