<!-- A three-wheel omni robot as users write them: degrees, a floor and a light for the viewer,
     MuJoCo's default collision bits (contype=1 conaffinity=1) on the chassis, rollers that touch only
     the floor (contype=0 conaffinity=1), its own torque motors.
     Three omni wheels at 0, 120 and 240 deg, D = 0.12 m from the centre, each a visual hub and
     2 staggered rows of 6 passive rollers on hinges along the rim tangent (barrel ellipsoids,
     semi-axes 0.01 m across and 0.02 m along the roller, centres 0.03 m from the axle: rolling
     radius 0.03 + 0.01 = 0.04 m; 0.02^2 = 0.01 x 0.04 gives each roller the rim's curvature).
     Written for the tests of file robots: mass 2.5 + 3 x (0.14 + 12 x 0.005) = 3.1 kg. -->
<mujoco model="omni3_bot">
  <compiler angle="degree"/>
  <option timestep="0.002" integrator="implicitfast"/>
  <default>
    <default class="roller">
      <joint type="hinge" axis="0 1 0" damping="1e-5"/>
      <geom type="ellipsoid" size="0.01 0.02 0.01" mass="0.005" friction="0.8 0.005 0.0001" contype="0" conaffinity="1"/>
    </default>
  </default>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="ground" type="plane" size="5 5 0.1"/>
    <body name="base" pos="0 0 0.04">
      <freejoint/>
      <geom name="plate" type="cylinder" size="0.16 0.01" pos="0 0 0.06" mass="2.5"/>
      <body name="wheel_0" pos="0.12 0 0" euler="0 0 0">
        <joint name="wheel_0_axle" type="hinge" axis="1 0 0"/>
        <geom type="cylinder" size="0.02 0.012" euler="0 90 0" mass="0.14" contype="0" conaffinity="0"/>
        <body pos="-0.008 0 -0.03" euler="0 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="-0.008 0.0259808 -0.015" euler="60 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="-0.008 0.0259808 0.015" euler="120 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="-0.008 0 0.03" euler="180 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="-0.008 -0.0259808 0.015" euler="240 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="-0.008 -0.0259808 -0.015" euler="300 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="0.008 0.015 -0.0259808" euler="30 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="0.008 0.03 0" euler="90 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="0.008 0.015 0.0259808" euler="150 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="0.008 -0.015 0.0259808" euler="210 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="0.008 -0.03 0" euler="270 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="0.008 -0.015 -0.0259808" euler="330 0 0"><joint class="roller"/><geom class="roller"/></body>
      </body>
      <body name="wheel_1" pos="-0.06 0.103923048454 0" euler="0 0 120">
        <joint name="wheel_1_axle" type="hinge" axis="1 0 0"/>
        <geom type="cylinder" size="0.02 0.012" euler="0 90 0" mass="0.14" contype="0" conaffinity="0"/>
        <body pos="-0.008 0 -0.03" euler="0 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="-0.008 0.0259808 -0.015" euler="60 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="-0.008 0.0259808 0.015" euler="120 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="-0.008 0 0.03" euler="180 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="-0.008 -0.0259808 0.015" euler="240 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="-0.008 -0.0259808 -0.015" euler="300 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="0.008 0.015 -0.0259808" euler="30 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="0.008 0.03 0" euler="90 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="0.008 0.015 0.0259808" euler="150 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="0.008 -0.015 0.0259808" euler="210 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="0.008 -0.03 0" euler="270 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="0.008 -0.015 -0.0259808" euler="330 0 0"><joint class="roller"/><geom class="roller"/></body>
      </body>
      <body name="wheel_2" pos="-0.06 -0.103923048454 0" euler="0 0 240">
        <joint name="wheel_2_axle" type="hinge" axis="1 0 0"/>
        <geom type="cylinder" size="0.02 0.012" euler="0 90 0" mass="0.14" contype="0" conaffinity="0"/>
        <body pos="-0.008 0 -0.03" euler="0 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="-0.008 0.0259808 -0.015" euler="60 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="-0.008 0.0259808 0.015" euler="120 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="-0.008 0 0.03" euler="180 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="-0.008 -0.0259808 0.015" euler="240 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="-0.008 -0.0259808 -0.015" euler="300 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="0.008 0.015 -0.0259808" euler="30 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="0.008 0.03 0" euler="90 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="0.008 0.015 0.0259808" euler="150 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="0.008 -0.015 0.0259808" euler="210 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="0.008 -0.03 0" euler="270 0 0"><joint class="roller"/><geom class="roller"/></body>
        <body pos="0.008 -0.015 -0.0259808" euler="330 0 0"><joint class="roller"/><geom class="roller"/></body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="drive_0" joint="wheel_0_axle" gear="1" ctrlrange="-1 1"/>
    <motor name="drive_1" joint="wheel_1_axle" gear="1" ctrlrange="-1 1"/>
    <motor name="drive_2" joint="wheel_2_axle" gear="1" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
