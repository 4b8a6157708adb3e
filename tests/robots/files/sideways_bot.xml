<!-- A differential robot whose file has forward along -y: the wheels sit on the x axis (left at +x),
     the axle midpoint 0.03 m off the body origin, the mass 0.016 m behind it, on the caster side. Mass 0.8 + 2 x 0.1 = 1.0 kg, wheel radius 0.03 m,
     track 0.16 m; a frictionless caster at +y, behind the axle. -->
<mujoco model="sideways_bot">
  <compiler angle="radian"/>
  <worldbody>
    <body name="frame" pos="0 0 0.03">
      <freejoint/>
      <geom name="plate" type="box" size="0.06 0.09 0.015" pos="0 0.05 0.02" mass="0.8"/>
      <geom name="ball" type="sphere" size="0.015" pos="0 0.1 -0.015" mass="0" condim="1" friction="0 0 0"/>
      <body name="wl" pos="0.08 0.03 0"><joint name="jl" axis="1 0 0"/>
        <geom type="cylinder" size="0.03 0.008" zaxis="1 0 0" mass="0.1"/></body>
      <body name="wr" pos="-0.08 0.03 0"><joint name="jr" axis="1 0 0"/>
        <geom type="cylinder" size="0.03 0.008" zaxis="1 0 0" mass="0.1"/></body>
    </body>
  </worldbody>
</mujoco>
