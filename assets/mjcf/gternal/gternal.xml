<mujoco model="gternal">
  <!-- The Robotarium's GTernal (release V2.0.0 of its simulator): a diff-drive robot with wheel
       encoders, an IMU and seven time-of-flight rangefinders. Published and estimated numbers: README.md. -->
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="gternal">
      <geom mass="0"/>
      <site group="5" size="0.003"/>
      <default class="chassis">
        <!-- ROBOT_DIAMETER 0.11 m, its centre CENTER_OFFSET = 0.01 m ahead of the axle -->
        <geom type="cylinder" size="0.055 0.012" pos="0.01 0 0.014" group="3" contype="2" conaffinity="3"/>
        <default class="chassis_visual">
          <geom group="2" contype="0" conaffinity="0" material="gternal_shell"/>
        </default>
      </default>
      <default class="wheel">
        <!-- Reflected rotor inertia N^2 J_rotor = 100.37^2 * 3e-9 = 3.02224107e-5 on the joint (README: "Motor"). -->
        <joint type="hinge" axis="0 1 0" armature="3.02224107e-5" damping="1e-5" frictionloss="0"/>
        <!-- A sphere of the wheel radius: one contact point on the wheel plane (diffdrive README, "Why a sphere wheel"). -->
        <geom type="sphere" size="0.016 0.003" zaxis="0 1 0" mass="0.005" group="3" contype="0" conaffinity="1"/>
        <default class="wheel_visual">
          <geom type="cylinder" group="2" contype="0" conaffinity="0" mass="0" material="gternal_tyre"/>
        </default>
      </default>
      <default class="caster">
        <!-- Frictionless ball caster: priority 1 makes its condim/friction win over the floor's. -->
        <geom type="sphere" size="0.006" pos="-0.04 0 -0.01" condim="1" priority="1" friction="0 0 0"
              group="3" contype="0" conaffinity="1"/>
        <default class="caster_visual">
          <geom group="2" contype="0" conaffinity="0" condim="3" priority="0" material="gternal_tyre"/>
        </default>
      </default>
      <default class="motor">
        <!-- DC gearmotor in voltage form, motor-side constants: gainprm = K/R = 2e-3/10, biasprm[2] = -K^2/R,
             forcerange = K*Imax = 2e-3*0.3 (motor torque), ctrl = volts; gear = MOTOR_GEAR_RATIO. -->
        <general gear="100.37" gaintype="fixed" gainprm="2e-4" biastype="affine" biasprm="0 0 -4e-7"
                 ctrlrange="-6 6" forcerange="-6e-4 6e-4"/>
      </default>
      <default class="tof">
        <!-- time-of-flight rangefinder: the ray leaves the site along its +z axis, 20 mm above the axle -->
        <site type="sphere" size="0.003"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="gternal_shell" rgba="0.95 0.8 0.1 1"/>
    <material name="gternal_tyre" rgba="0.1 0.1 0.1 1"/>
  </asset>

  <worldbody>
    <body name="chassis" pos="0 0 0.016" childclass="gternal">
      <freejoint name="root"/>
      <!-- 0.24 kg (estimate); CoM 12 mm behind the axle so the rear caster carries load (README: "Mass"). -->
      <inertial pos="-0.012 0 0.01" mass="0.24" diaginertia="1.995e-4 1.995e-4 3.63e-4"/>
      <geom name="chassis" class="chassis"/>
      <geom class="chassis_visual"/>
      <geom name="caster" class="caster"/>
      <geom class="caster_visual"/>
      <site name="origin" pos="0 0 0"/>
      <site name="lookahead" pos="0.05 0 0"/>
      <!-- IMU_ORIENTATION: (0.0594 - 0.00319, 0.0344628 - 0.0475) m from the axle centre, heading 0 -->
      <site name="imu" pos="0.05621 -0.0130372 0.01"/>
      <!-- DISTANCE_SENSORS_ORIENTATION: (x, y, heading) of the seven sensors, heading about z -->
      <site name="tof_0" class="tof" pos="-0.04 0.04 0.02" zaxis="-1 0 0"/>
      <site name="tof_1" class="tof" pos="0 0.06 0.02" zaxis="0 1 0"/>
      <site name="tof_2" class="tof" pos="0.04 0.05 0.02" zaxis="0.70710678 0.70710678 0"/>
      <site name="tof_3" class="tof" pos="0.05 0 0.02" zaxis="1 0 0"/>
      <site name="tof_4" class="tof" pos="0.04 -0.05 0.02" zaxis="0.70710678 -0.70710678 0"/>
      <site name="tof_5" class="tof" pos="0 -0.06 0.02" zaxis="0 -1 0"/>
      <site name="tof_6" class="tof" pos="-0.04 -0.04 0.02" zaxis="-1 0 0"/>
      <!-- BASE_LENGTH 0.11 m between the wheels -->
      <body name="wheel_left" pos="0 0.055 0">
        <joint name="wheel_left" class="wheel"/>
        <geom name="wheel_left" class="wheel"/>
        <geom class="wheel_visual"/>
      </body>
      <body name="wheel_right" pos="0 -0.055 0">
        <joint name="wheel_right" class="wheel"/>
        <geom name="wheel_right" class="wheel"/>
        <geom class="wheel_visual"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="motor_left" class="motor" joint="wheel_left"/>
    <general name="motor_right" class="motor" joint="wheel_right"/>
  </actuator>

  <sensor>
    <framepos name="pos" objtype="site" objname="origin"/>
    <framequat name="quat" objtype="site" objname="origin"/>
    <velocimeter name="vel" site="origin"/>
    <gyro name="gyro" site="origin"/>
    <jointvel name="wheel_left_vel" joint="wheel_left"/>
    <jointvel name="wheel_right_vel" joint="wheel_right"/>
    <!-- the Robotarium's sensors (formation_mj/robotarium reads them) -->
    <jointpos name="wheel_left_pos" joint="wheel_left"/>
    <jointpos name="wheel_right_pos" joint="wheel_right"/>
    <accelerometer name="imu_acc" site="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <magnetometer name="imu_mag" site="imu"/>
    <rangefinder name="tof_0" site="tof_0"/>
    <rangefinder name="tof_1" site="tof_1"/>
    <rangefinder name="tof_2" site="tof_2"/>
    <rangefinder name="tof_3" site="tof_3"/>
    <rangefinder name="tof_4" site="tof_4"/>
    <rangefinder name="tof_5" site="tof_5"/>
    <rangefinder name="tof_6" site="tof_6"/>
  </sensor>
</mujoco>
