<?xml version="1.0"?>
<!-- Unimation PUMA 560, standard DH, kinematics and inertial parameters from P. Corke,
     Robotics Toolbox for MATLAB, models/mdl_puma560.m (params of 8/95; Corke &
     Armstrong-Helouvry ICRA 1994, after Armstrong, Khatib & Burdick ICRA 1986).
     URDF link i's frame is DH frame i-1 turned by q_i about z.
     Filled in: link 1 mass 1 kg and Ixx = Izz = 0.35 kg m2 (the source has m1 = 0 and
     (0, 0.35, 0)); they enter no joint torque. Frame "flange" is DH frame 6; "tool0" is
     0.1 m along its z (our choice). Use gravity (0, 0, -9.81) m/s2. SI units, radians.
     Written by config/make_urdfs.py.
-->
<robot name="puma560">
  <material name="fjr_base"><color rgba="0.3 0.3 0.35 1.0"/></material>
  <material name="fjr_link"><color rgba="0.95 0.55 0.1 1.0"/></material>
  <material name="fjr_joint"><color rgba="0.2 0.4 0.8 1.0"/></material>
  <material name="fjr_tip"><color rgba="0.85 0.1 0.1 1.0"/></material>
  <link name="base_link">
    <visual><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><box size="0.12 0.12 0.12"/></geometry><material name="fjr_base"/></visual>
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
      <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948966 0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.35" ixy="0.0" ixz="0.0" iyy="0.35" iyz="0.0" izz="0.35"/>
    </inertial>
    <visual><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.06" length="0.24"/></geometry><material name="fjr_joint"/></visual>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948966 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit effort="1000" velocity="100" lower="-1000" upper="1000"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.068 0.006 0.2275" rpy="0.0 0.0 0.0"/>
      <mass value="17.4"/>
      <inertia ixx="0.13" ixy="0.0" ixz="0.0" iyy="0.524" iyz="0.0" izz="0.539"/>
    </inertial>
    <visual><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.06" length="0.24"/></geometry><material name="fjr_joint"/></visual>
    <visual><origin xyz="0.2159 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/><geometry><cylinder radius="0.04" length="0.4318"/></geometry><material name="fjr_link"/></visual>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4318 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit effort="1000" velocity="100" lower="-1000" upper="1000"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.0 0.07 0.16415" rpy="-1.5707963267948966 0.0 0.0"/>
      <mass value="4.8"/>
      <inertia ixx="0.066" ixy="0.0" ixz="0.0" iyy="0.086" iyz="0.0" izz="0.0125"/>
    </inertial>
    <visual><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.06" length="0.24"/></geometry><material name="fjr_joint"/></visual>
    <visual><origin xyz="0.01015 0.0 0.075025" rpy="0.0 0.1344717952821618 0.0"/><geometry><cylinder radius="0.04" length="0.15141694918337245"/></geometry><material name="fjr_link"/></visual>
  </link>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.0203 0.0 0.15005" rpy="-1.5707963267948966 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit effort="1000" velocity="100" lower="-1000" upper="1000"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0.0 1.1634144591899855e-18 0.45080000000000003" rpy="1.5707963267948966 0.0 0.0"/>
      <mass value="0.82"/>
      <inertia ixx="0.0018" ixy="0.0" ixz="0.0" iyy="0.0013" iyz="0.0" izz="0.0018"/>
    </inertial>
    <visual><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.06" length="0.24"/></geometry><material name="fjr_joint"/></visual>
    <visual><origin xyz="0.0 0.0 0.2159" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.04" length="0.4318"/></geometry><material name="fjr_link"/></visual>
  </link>
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0.0 0.0 0.4318" rpy="1.5707963267948966 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit effort="1000" velocity="100" lower="-1000" upper="1000"/>
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="-1.5707963267948966 0.0 0.0"/>
      <mass value="0.34"/>
      <inertia ixx="0.0003" ixy="0.0" ixz="0.0" iyy="0.0004" iyz="0.0" izz="0.0003"/>
    </inertial>
    <visual><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.06" length="0.24"/></geometry><material name="fjr_joint"/></visual>
  </link>
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0.0 0.0 0.0" rpy="-1.5707963267948966 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit effort="1000" velocity="100" lower="-1000" upper="1000"/>
  </joint>
  <link name="link6">
    <inertial>
      <origin xyz="0.0 0.0 0.032" rpy="0.0 0.0 0.0"/>
      <mass value="0.09"/>
      <inertia ixx="0.00015" ixy="0.0" ixz="0.0" iyy="0.00015" iyz="0.0" izz="4e-05"/>
    </inertial>
    <visual><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.06" length="0.24"/></geometry><material name="fjr_joint"/></visual>
  </link>
  <joint name="flange_joint" type="fixed">
    <parent link="link6"/>
    <child link="flange"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="flange">
    <visual><origin xyz="0.0 0.0 0.05" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.02" length="0.1"/></geometry><material name="fjr_link"/></visual>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="flange"/>
    <child link="tool0"/>
    <origin xyz="0.0 0.0 0.1" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="tool0">
    <visual><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><sphere radius="0.04"/></geometry><material name="fjr_tip"/></visual>
  </link>
</robot>
