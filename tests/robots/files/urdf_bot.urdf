<?xml version="1.0"?>
<!-- A URDF differential robot with cylinder wheels and a spherical caster link, as a ROS
     description package has it. Mass 2.0 + 2 x 0.25 + 0.1 = 2.6 kg, wheel radius 0.06 m, track 0.3 m. -->
<robot name="urdf_bot">
  <link name="base_link">
    <inertial><origin xyz="0 0 0.05"/><mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.012" iyz="0" izz="0.018"/></inertial>
    <collision><origin xyz="0 0 0.05"/><geometry><box size="0.26 0.2 0.06"/></geometry></collision>
  </link>
  <link name="caster_link">
    <inertial><mass value="0.1"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
    <collision><geometry><sphere radius="0.03"/></geometry></collision>
  </link>
  <joint name="caster_joint" type="fixed">
    <parent link="base_link"/><child link="caster_link"/><origin xyz="-0.1 0 -0.03"/>
  </joint>
  <link name="left_wheel_link">
    <inertial><mass value="0.25"/><inertia ixx="2.5e-4" ixy="0" ixz="0" iyy="4.5e-4" iyz="0" izz="2.5e-4"/></inertial>
    <collision><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.06" length="0.03"/></geometry></collision>
  </link>
  <link name="right_wheel_link">
    <inertial><mass value="0.25"/><inertia ixx="2.5e-4" ixy="0" ixz="0" iyy="4.5e-4" iyz="0" izz="2.5e-4"/></inertial>
    <collision><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.06" length="0.03"/></geometry></collision>
  </link>
  <joint name="left_wheel_joint" type="continuous">
    <parent link="base_link"/><child link="left_wheel_link"/><origin xyz="0 0.15 0"/><axis xyz="0 1 0"/>
  </joint>
  <joint name="right_wheel_joint" type="continuous">
    <parent link="base_link"/><child link="right_wheel_link"/><origin xyz="0 -0.15 0"/><axis xyz="0 1 0"/>
  </joint>
</robot>
