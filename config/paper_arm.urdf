<?xml version="1.0"?>
<!-- fjr paper arm, from fjr's config/paper.yaml (the paper's case study):
     l1 = l2 = 1 m, m1 = m2 = 1 kg, lc1 = lc2 = 0.5 m, Izz = 1/12 kg m2 about the COM.
     Filled in (not in the paper; the planar motion does not see them): Iyy = Izz and
     Ixx = 1e-3 kg m2, so that each inertia is positive definite.
     Joints about z, motion in the x-y plane; frame "tip" at the end of link 2.
     K, Jr, motor and gravity (none) are in the config, not here. SI units, radians.
     Written by config/make_urdfs.py.
-->
<robot name="fjr_paper_arm">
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
      <origin xyz="0.5 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0.0" ixz="0.0" iyy="0.08333333333333333" iyz="0.0" izz="0.08333333333333333"/>
    </inertial>
    <visual><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.045" length="0.18"/></geometry><material name="fjr_joint"/></visual>
    <visual><origin xyz="0.5 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/><geometry><cylinder radius="0.03" length="1.0"/></geometry><material name="fjr_link"/></visual>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit effort="1000" velocity="100" lower="-1000" upper="1000"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.5 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0.0" ixz="0.0" iyy="0.08333333333333333" iyz="0.0" izz="0.08333333333333333"/>
    </inertial>
    <visual><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.045" length="0.18"/></geometry><material name="fjr_joint"/></visual>
    <visual><origin xyz="0.5 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/><geometry><cylinder radius="0.03" length="1.0"/></geometry><material name="fjr_link"/></visual>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="1.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="tip">
    <visual><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><sphere radius="0.045"/></geometry><material name="fjr_tip"/></visual>
  </link>
</robot>
