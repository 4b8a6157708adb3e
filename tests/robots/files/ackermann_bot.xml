<!-- A car-like robot with Ackermann steering, as users write them: each front wheel on its own
     steering knuckle (a vertical hinge, +-0.6 rad), a chassis frame at the body's centre, mirrored
     wheel axes (the right wheels turn about -y), a floor and a light for the viewer, every geom
     contype=0 conaffinity=1, velocity servos on the rear wheels and position servos on the knuckles.
     Written for the tests of file robots: mass 2.0 + 2 x 0.1 + 2 x 0.05 + 2 x 0.08 = 2.46 kg, wheel
     radius 0.045 m, rear track 0.22 m, knuckles 0.22 m apart, wheelbase 0.24 m. -->
<mujoco model="ackermann_bot">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <geom contype="0" conaffinity="1"/>
    <default class="tyre">
      <geom type="cylinder" size="0.045 0.012" zaxis="0 1 0"/>
    </default>
    <default class="knuckle">
      <joint type="hinge" axis="0 0 1" range="-0.6 0.6" armature="5e-4" damping="0.01"/>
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
      <body name="knuckle_left" pos="0.12 0.11 0">
        <joint name="steer_left" class="knuckle"/>
        <inertial pos="0 0 0" mass="0.05" diaginertia="2e-5 2e-5 2e-5"/>
        <body name="front_left">
          <joint name="front_left_axle" type="hinge" axis="0 1 0"/>
          <geom class="tyre" mass="0.08"/>
        </body>
      </body>
      <body name="knuckle_right" pos="0.12 -0.11 0">
        <joint name="steer_right" class="knuckle"/>
        <inertial pos="0 0 0" mass="0.05" diaginertia="2e-5 2e-5 2e-5"/>
        <body name="front_right">
          <joint name="front_right_axle" type="hinge" axis="0 -1 0"/>
          <geom class="tyre" mass="0.08"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="rear_left_servo" joint="rear_left_axle" kv="0.5"/>
    <velocity name="rear_right_servo" joint="rear_right_axle" kv="0.5"/>
    <position name="steer_left_servo" joint="steer_left" kp="20" ctrlrange="-0.6 0.6"/>
    <position name="steer_right_servo" joint="steer_right" kp="20" ctrlrange="-0.6 0.6"/>
  </actuator>
</mujoco>
