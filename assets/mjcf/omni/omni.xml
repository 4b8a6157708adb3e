<mujoco model="omni">
  <!-- Type (3,0) four-omni-wheel robot, Nubot-style "+" layout (seed 000 eq. 5), fast anisotropic-capsule wheels.
       The floor contact of each wheel comes from a <pair> the scene adds (README: "Wheel contact").
       Numbers and their sources: README.md. -->
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="omni">
      <geom mass="0"/>
      <site group="5" size="0.01"/>
      <default class="chassis">
        <geom type="cylinder" size="0.25 0.05" pos="0 0 0.04" group="3" contype="2" conaffinity="3"/>
        <default class="chassis_visual">
          <geom group="2" contype="0" conaffinity="0" material="shell"/>
        </default>
      </default>
      <default class="wheel">
        <!-- Wheel frame: x = axle (radially out), y = drive direction (CCW tangent). A positive rate about -x
             moves the rim contact backwards, so the robot moves along +y. -->
        <joint type="hinge" axis="-1 0 0" armature="1.44e-3" damping="5e-4" frictionloss="0"/>
        <!-- Capsule along the axle: the only primitive whose floor contact frame follows the wheel, so the pair's
             anisotropic friction acts along axle / rim. No dynamic contacts: the pair is the contact. Half-length
             1 nm: its two floor contacts coincide, with no lever between them to scrub (README "Wheel contact").
             Massless: the wheel bodies' <inertial> is the former 1 mm capsule's. -->
        <geom type="capsule" size="0.05 1e-9" zaxis="1 0 0" mass="0" group="3" contype="0" conaffinity="0"/>
        <default class="wheel_visual">
          <geom type="cylinder" size="0.05 0.015" mass="0" group="2" contype="0" conaffinity="0" material="tyre"/>
        </default>
      </default>
      <default class="motor">
        <general gear="12" gaintype="fixed" gainprm="0.03" biastype="affine" biasprm="0 0 -9e-4"
                 ctrlrange="-24 24" forcerange="-0.3 0.3"/>
      </default>
    </default>
  </default>

  <custom>
    <!-- Floor-wheel pair friction: (along the axle = roller direction, along the rim, torsional, rolling x2). -->
    <numeric name="omni_pair_friction" data="0.005 0.8 0.005 0.0001 0.0001"/>
    <!-- The impratio these contacts need: 1 (MuJoCo's default). The arena takes the largest need of its
         robots (diff-drive and car-like tyres: 10, against creep). README "Wheel contact". -->
    <numeric name="arena_impratio" data="1"/>
  </custom>

  <asset>
    <material name="shell" rgba="0.2 0.5 0.8 1"/>
    <material name="tyre" rgba="0.1 0.1 0.1 1"/>
  </asset>

  <worldbody>
    <body name="chassis" pos="0 0 0.05" childclass="omni">
      <freejoint name="root"/>
      <inertial pos="0 0 0.04" mass="18.8" diaginertia="0.29 0.29 0.550768"/>
      <geom name="chassis" class="chassis"/>
      <geom class="chassis_visual"/>
      <site name="origin" pos="0 0 0"/>
      <site name="lookahead" pos="0.2 0 0"/>
      <body name="wheel_0" pos="0.2 0 0">
        <inertial pos="0 0 0" mass="0.3" diaginertia="3.0218446601941749e-4 3.0793980582524271e-4 3.0793980582524271e-4"/>
        <joint name="wheel_0" class="wheel"/>
        <geom name="wheel_0" class="wheel"/>
        <geom class="wheel_visual"/>
      </body>
      <body name="wheel_1" pos="0 0.2 0" quat="0.70710678 0 0 0.70710678">
        <inertial pos="0 0 0" mass="0.3" diaginertia="3.0218446601941749e-4 3.0793980582524271e-4 3.0793980582524271e-4"/>
        <joint name="wheel_1" class="wheel"/>
        <geom name="wheel_1" class="wheel"/>
        <geom class="wheel_visual"/>
      </body>
      <body name="wheel_2" pos="-0.2 0 0" quat="0 0 0 1">
        <inertial pos="0 0 0" mass="0.3" diaginertia="3.0218446601941749e-4 3.0793980582524271e-4 3.0793980582524271e-4"/>
        <joint name="wheel_2" class="wheel"/>
        <geom name="wheel_2" class="wheel"/>
        <geom class="wheel_visual"/>
      </body>
      <body name="wheel_3" pos="0 -0.2 0" quat="0.70710678 0 0 -0.70710678">
        <inertial pos="0 0 0" mass="0.3" diaginertia="3.0218446601941749e-4 3.0793980582524271e-4 3.0793980582524271e-4"/>
        <joint name="wheel_3" class="wheel"/>
        <geom name="wheel_3" class="wheel"/>
        <geom class="wheel_visual"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="motor_0" class="motor" joint="wheel_0"/>
    <general name="motor_1" class="motor" joint="wheel_1"/>
    <general name="motor_2" class="motor" joint="wheel_2"/>
    <general name="motor_3" class="motor" joint="wheel_3"/>
  </actuator>

  <sensor>
    <framepos name="pos" objtype="site" objname="origin"/>
    <framequat name="quat" objtype="site" objname="origin"/>
    <velocimeter name="vel" site="origin"/>
    <gyro name="gyro" site="origin"/>
    <jointvel name="wheel_0_vel" joint="wheel_0"/>
    <jointvel name="wheel_1_vel" joint="wheel_1"/>
    <jointvel name="wheel_2_vel" joint="wheel_2"/>
    <jointvel name="wheel_3_vel" joint="wheel_3"/>
  </sensor>
</mujoco>
