<?xml version="1.0"?>
<!-- OP3-like upper body for humanlike. Written by the humanlike developers (BSD-3-Clause, see LICENSE)
     by robots/op3/generate_urdf.py from the numbers of ROBOTIS op3_description (Apache-2.0);
     primitive geometry, see README.md. -->
<robot name="op3">
  <material name="op3_grey"><color rgba="0.55 0.55 0.58 1"/></material>
  <material name="op3_dark"><color rgba="0.25 0.25 0.28 1"/></material>
  <material name="op3_light"><color rgba="0.85 0.85 0.85 1"/></material>
  <link name="body">
    <inertial>
      <origin xyz="-0.01 0 0.045" rpy="0 0 0"/>
      <mass value="1.34928"/>
      <inertia ixx="3.024636e-03" ixy="0" ixz="0" iyy="2.811000e-03" iyz="0" izz="2.035164e-03"/>
    </inertial>
    <visual>
      <origin xyz="-0.01 0 0.045" rpy="0 0 0"/>
      <geometry><box size="0.09 0.1 0.13"/></geometry>
      <material name="op3_dark"/>
    </visual>
  </link>
  <link name="r_sho_pitch_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.01176"/>
      <inertia ixx="1.000000e-06" ixy="0" ixz="0" iyy="1.000000e-06" iyz="0" izz="1.000000e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0216"/></geometry>
      <material name="op3_grey"/>
    </visual>
  </link>
  <link name="r_sho_roll_link">
    <inertial>
      <origin xyz="0 -0.0452 0" rpy="0 0 0"/>
      <mass value="0.17758"/>
      <inertia ixx="1.353183e-04" ixy="0" ixz="0" iyy="2.876796e-05" iyz="0" izz="1.353183e-04"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.0452 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.018" length="0.0904"/></geometry>
      <material name="op3_grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0198"/></geometry>
      <material name="op3_grey"/>
    </visual>
  </link>
  <link name="r_el_link">
    <inertial>
      <origin xyz="0 -0.075 0" rpy="0 0 0"/>
      <mass value="0.04127"/>
      <inertia ixx="7.970269e-05" ixy="0" ixz="0" iyy="4.642875e-06" iyz="0" izz="7.970269e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.075 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.015" length="0.15"/></geometry>
      <material name="op3_grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.018"/></geometry>
      <material name="op3_grey"/>
    </visual>
  </link>
  <link name="r_hand">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="op3_light"/>
    </visual>
  </link>
  <link name="l_sho_pitch_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.01176"/>
      <inertia ixx="1.000000e-06" ixy="0" ixz="0" iyy="1.000000e-06" iyz="0" izz="1.000000e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0216"/></geometry>
      <material name="op3_grey"/>
    </visual>
  </link>
  <link name="l_sho_roll_link">
    <inertial>
      <origin xyz="0 0.0452 0" rpy="0 0 0"/>
      <mass value="0.17758"/>
      <inertia ixx="1.353183e-04" ixy="0" ixz="0" iyy="2.876796e-05" iyz="0" izz="1.353183e-04"/>
    </inertial>
    <visual>
      <origin xyz="0 0.0452 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.018" length="0.0904"/></geometry>
      <material name="op3_grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0198"/></geometry>
      <material name="op3_grey"/>
    </visual>
  </link>
  <link name="l_el_link">
    <inertial>
      <origin xyz="0 0.075 0" rpy="0 0 0"/>
      <mass value="0.04127"/>
      <inertia ixx="7.970269e-05" ixy="0" ixz="0" iyy="4.642875e-06" iyz="0" izz="7.970269e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0.075 0" rpy="1.570796327 0 0"/>
      <geometry><cylinder radius="0.015" length="0.15"/></geometry>
      <material name="op3_grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.018"/></geometry>
      <material name="op3_grey"/>
    </visual>
  </link>
  <link name="l_hand">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="op3_light"/>
    </visual>
  </link>
  <link name="head_pan_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.01176"/>
      <inertia ixx="1.000000e-06" ixy="0" ixz="0" iyy="1.000000e-06" iyz="0" izz="1.000000e-06"/>
    </inertial>
  </link>
  <link name="head_tilt_link">
    <inertial>
      <origin xyz="0.005 -0.019 0.035" rpy="0 0 0"/>
      <mass value="0.13631"/>
      <inertia ixx="1.559046e-04" ixy="0" ixz="0" iyy="1.365940e-04" iyz="0" izz="1.647079e-04"/>
    </inertial>
    <visual>
      <origin xyz="0.005 -0.019 0.035" rpy="0 0 0"/>
      <geometry><box size="0.08 0.09 0.075"/></geometry>
      <material name="op3_dark"/>
    </visual>
  </link>
  <link name="cam_optical"/>
  <joint name="r_sho_pitch" type="revolute">
    <parent link="body"/>
    <child link="r_sho_pitch_link"/>
    <origin xyz="-0.001 -0.06 0.111" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.570796" upper="1.570796" effort="4.1" velocity="4.8"/>
  </joint>
  <joint name="r_sho_roll" type="revolute">
    <parent link="r_sho_pitch_link"/>
    <child link="r_sho_roll_link"/>
    <origin xyz="0.019 -0.0285 -0.01" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-1.570796" upper="0.942478" effort="4.1" velocity="4.8"/>
  </joint>
  <joint name="r_el" type="revolute">
    <parent link="r_sho_roll_link"/>
    <child link="r_el_link"/>
    <origin xyz="0 -0.0904 -0.0001" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.570796" upper="1.570796" effort="4.1" velocity="4.8"/>
  </joint>
  <joint name="l_sho_pitch" type="revolute">
    <parent link="body"/>
    <child link="l_sho_pitch_link"/>
    <origin xyz="-0.001 0.06 0.111" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.570796" upper="1.570796" effort="4.1" velocity="4.8"/>
  </joint>
  <joint name="l_sho_roll" type="revolute">
    <parent link="l_sho_pitch_link"/>
    <child link="l_sho_roll_link"/>
    <origin xyz="0.019 0.0285 -0.01" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.942478" upper="1.570796" effort="4.1" velocity="4.8"/>
  </joint>
  <joint name="l_el" type="revolute">
    <parent link="l_sho_roll_link"/>
    <child link="l_el_link"/>
    <origin xyz="0 0.0904 -0.0001" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.570796" upper="1.570796" effort="4.1" velocity="4.8"/>
  </joint>
  <joint name="head_pan" type="revolute">
    <parent link="body"/>
    <child link="head_pan_link"/>
    <origin xyz="-0.001 0 0.1365" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.570796" upper="1.570796" effort="4.1" velocity="4.8"/>
  </joint>
  <joint name="head_tilt" type="revolute">
    <parent link="head_pan_link"/>
    <child link="head_tilt_link"/>
    <origin xyz="0.01 0.019 0.0285" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.570796" upper="1.570796" effort="4.1" velocity="4.8"/>
  </joint>
  <joint name="r_hand_joint" type="fixed">
    <parent link="r_el_link"/>
    <child link="r_hand"/>
    <origin xyz="0 -0.15 0" rpy="0 0 0"/>
  </joint>
  <joint name="l_hand_joint" type="fixed">
    <parent link="l_el_link"/>
    <child link="l_hand"/>
    <origin xyz="0 0.15 0" rpy="0 0 0"/>
  </joint>
  <joint name="cam_joint" type="fixed">
    <parent link="head_tilt_link"/>
    <child link="cam_optical"/>
    <origin xyz="0.01425 -0.019 0.04975" rpy="-1.570796327 0 -1.570796327"/>
  </joint>
</robot>
