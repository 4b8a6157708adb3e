<!-- A two-wheel-plus-caster robot as users write them: degrees, a floor and a light for the viewer,
     every geom contype=0 conaffinity=1, velocity servos on the wheels. Written for the tests of
     file robots: mass 1.0 + 2 x 0.1 + 0.05 = 1.25 kg, wheel radius 0.04 m, track 0.2 m. -->
<mujoco model="caster_bot">
  <option timestep="0.002"/>
  <default>
    <geom contype="0" conaffinity="1"/>
  </default>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="ground" type="plane" size="5 5 0.1"/>
    <body name="base" pos="0 0 0.04">
      <freejoint/>
      <geom name="shell" type="box" size="0.1 0.07 0.02" pos="0 0 0.02" mass="1.0"/>
      <geom name="caster" type="sphere" size="0.02" pos="-0.08 0 -0.02" mass="0.05" condim="1" friction="0 0 0"/>
      <body name="left_wheel" pos="0 0.1 0">
        <joint name="left_hinge" type="hinge" axis="0 1 0"/>
        <geom type="cylinder" size="0.04 0.01" euler="90 0 0" mass="0.1"/>
      </body>
      <body name="right_wheel" pos="0 -0.1 0">
        <joint name="right_hinge" type="hinge" axis="0 1 0"/>
        <geom type="cylinder" size="0.04 0.01" euler="90 0 0" mass="0.1"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="left_servo" joint="left_hinge" kv="0.5"/>
    <velocity name="right_servo" joint="right_hinge" kv="0.5"/>
  </actuator>
</mujoco>
