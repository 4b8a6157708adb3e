<!-- A car-like robot as users write them: a chassis frame at the body's centre, mirrored wheel
     axes (the right wheels turn about -y), a floor and a light for the viewer, every geom
     contype=0 conaffinity=1, velocity servos on the rear wheels and a position servo on the steering.
     Rear-wheel drive; the front axle turns as a whole on one vertical hinge (turntable steering,
     +-0.5 rad), carrying two passive wheels. Written for the tests of file robots: mass 2.0 + 2 x 0.1
     + 0.1 + 2 x 0.08 = 2.46 kg, wheel radius 0.045 m, rear track 0.22 m, wheelbase 0.24 m. -->
<mujoco model="car_bot">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002"/>
  <default>
    <geom contype="0" conaffinity="1"/>
    <default class="tyre">
      <geom type="cylinder" size="0.045 0.012" zaxis="0 1 0"/>
    </default>
  </default>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="ground" type="plane" size="5 5 0.1"/>
    <body name="car" pos="0 0 0.045">
      <freejoint/>
      <geom name="body_shell" type="box" size="0.2 0.13 0.015" pos="0 0 0.065" mass="2.0"/>
      <body name="rear_left" pos="-0.12 0.11 0">
        <joint name="rear_left_axle" type="hinge" axis="0 1 0"/>
        <geom class="tyre" mass="0.1"/>
      </body>
      <body name="rear_right" pos="-0.12 -0.11 0">
        <joint name="rear_right_axle" type="hinge" axis="0 -1 0"/>
        <geom class="tyre" mass="0.1"/>
      </body>
      <body name="front_axle" pos="0.12 0 0">
        <joint name="steering" type="hinge" axis="0 0 1" range="-0.5 0.5" armature="1e-3" damping="0.01"/>
        <inertial pos="0 0 0" mass="0.1" diaginertia="4e-4 1e-5 4e-4"/>
        <geom type="box" size="0.006 0.1 0.006" contype="0" conaffinity="0" mass="0"/>
        <body name="front_left" pos="0 0.11 0">
          <joint name="front_left_axle" type="hinge" axis="0 1 0"/>
          <geom class="tyre" mass="0.08"/>
        </body>
        <body name="front_right" pos="0 -0.11 0">
          <joint name="front_right_axle" type="hinge" axis="0 1 0"/>
          <geom class="tyre" mass="0.08"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="rear_left_servo" joint="rear_left_axle" kv="0.5"/>
    <velocity name="rear_right_servo" joint="rear_right_axle" kv="0.5"/>
    <position name="steering_servo" joint="steering" kp="20" ctrlrange="-0.5 0.5"/>
  </actuator>
</mujoco>
