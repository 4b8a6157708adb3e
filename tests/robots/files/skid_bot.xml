<!-- A four-wheel skid-steer base, no caster: a frictionless condim=1 chassis as some published models
     have. Mass 3.0 + 4 x 0.2 = 3.8 kg, wheel radius 0.05 m, track 0.26 m, wheelbase 0.2 m. -->
<mujoco model="skid_bot">
  <compiler angle="radian"/>
  <worldbody>
    <body name="chassis_link" pos="0 0 0.05">
      <freejoint/>
      <geom name="body" type="box" size="0.15 0.1 0.03" pos="0 0 0.04" mass="3.0" condim="1"/>
      <body name="fl" pos="0.1 0.13 0"><joint name="fl_joint" axis="0 1 0"/>
        <geom type="cylinder" size="0.05 0.02" zaxis="0 1 0" mass="0.2"/></body>
      <body name="rl" pos="-0.1 0.13 0"><joint name="rl_joint" axis="0 1 0"/>
        <geom type="cylinder" size="0.05 0.02" zaxis="0 1 0" mass="0.2"/></body>
      <body name="fr" pos="0.1 -0.13 0"><joint name="fr_joint" axis="0 -1 0"/>
        <geom type="cylinder" size="0.05 0.02" zaxis="0 1 0" mass="0.2"/></body>
      <body name="rr" pos="-0.1 -0.13 0"><joint name="rr_joint" axis="0 -1 0"/>
        <geom type="cylinder" size="0.05 0.02" zaxis="0 1 0" mass="0.2"/></body>
    </body>
  </worldbody>
</mujoco>
