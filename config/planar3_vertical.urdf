<?xml version="1.0"?>
<!-- fjr 3-joint planar arm for a vertical plane, chosen for issue 11
     (no published source): uniform rods l = (0.5, 0.4, 0.3) m, m = (2, 1.5, 1) kg,
     COM at mid-length, Izz = Iyy = m l^2/12, Ixx = m r^2/2 with r = 3 cm (filled in: the
     planar motion does not see Ixx, Iyy). Joints about z, motion in the x-y plane: use
     gravity (0, -9.81, 0) m/s2. Frame "tip" at the end of link 3. SI units, radians.
     Written by config/make_urdfs.py.
-->
<robot name="fjr_planar3">
  <material name="fjr_base"><color rgba="0.3 0.3 0.35 1.0"/></material>
  <material name="fjr_link"><color rgba="0.95 0.55 0.1 1.0"/></material>
  <material name="fjr_joint"><color rgba="0.2 0.4 0.8 1.0"/></material>
  <material name="fjr_tip"><color rgba="0.85 0.1 0.1 1.0"/></material>
  <link name="base_link">
    <visual><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><box size="0.09 0.09 0.09"/></geometry><material name="fjr_base"/></visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit effort="1000" velocity="100" lower="-1000" upper="1000"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.25 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="2.0"/>
      <inertia ixx="0.0009" ixy="0.0" ixz="0.0" iyy="0.041666666666666664" iyz="0.0" izz="0.041666666666666664"/>
    </inertial>
    <visual><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.045" length="0.18"/></geometry><material name="fjr_joint"/></visual>
    <visual><origin xyz="0.25 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/><geometry><cylinder radius="0.03" length="0.5"/></geometry><material name="fjr_link"/></visual>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.5 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit effort="1000" velocity="100" lower="-1000" upper="1000"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.2 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="1.5"/>
      <inertia ixx="0.000675" ixy="0.0" ixz="0.0" iyy="0.020000000000000004" iyz="0.0" izz="0.020000000000000004"/>
    </inertial>
    <visual><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.045" length="0.18"/></geometry><material name="fjr_joint"/></visual>
    <visual><origin xyz="0.2 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/><geometry><cylinder radius="0.03" length="0.4"/></geometry><material name="fjr_link"/></visual>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit effort="1000" velocity="100" lower="-1000" upper="1000"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.15 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.00045" ixy="0.0" ixz="0.0" iyy="0.0075" iyz="0.0" izz="0.0075"/>
    </inertial>
    <visual><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.045" length="0.18"/></geometry><material name="fjr_joint"/></visual>
    <visual><origin xyz="0.15 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/><geometry><cylinder radius="0.03" length="0.3"/></geometry><material name="fjr_link"/></visual>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="link3"/>
    <child link="tip"/>
    <origin xyz="0.3 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="tip">
    <visual><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><sphere radius="0.045"/></geometry><material name="fjr_tip"/></visual>
  </link>
</robot>
