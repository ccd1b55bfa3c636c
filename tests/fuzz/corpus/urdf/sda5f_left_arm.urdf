<?xml version="1.0"?>
<robot name="sda5f_left_arm">
  <link name="base_link">
    <inertial>
      <origin xyz="0.045 0 0.3648" rpy="0 0 0" />
      <mass value="40" />
      <inertia ixx="2.07439" ixy="0" ixz="0" iyy="2.07439" iyz="0" izz="0.6" />
    </inertial>
  </link>
  <link name="torso_link_b1">
    <inertial>
      <origin xyz="0.1 0 0.1" rpy="0 0 0" />
      <mass value="15" />
      <inertia ixx="0.1625" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1625" />
    </inertial>
  </link>
  <joint name="torso_joint_b1" type="revolute">
    <parent link="base_link" />
    <child link="torso_link_b1" />
    <origin xyz="0.045 0 0.7296" rpy="0 0 0" />
    <axis xyz="0 0 1" />
    <limit lower="-2.957" upper="2.957" effort="100" velocity="3.14" />
  </joint>
  <joint name="arm_left_joint_1_s" type="revolute">
    <parent link="torso_link_b1" />
    <child link="arm_left_link_1_s" />
    <origin xyz="0.150 0.101 0.1704" rpy="-1.5707963268 0.0 0" />
    <axis xyz="0 0 1" />
    <limit lower="-1.57" upper="4.71" effort="100" velocity="3.48" />
  </joint>
  <link name="arm_left_link_1_s">
    <inertial>
      <origin xyz="0.00975 0 0.071" rpy="0 0.1364703689 0" />
      <mass value="4.5" />
      <inertia ixx="0.0124572" ixy="0" ixz="0" iyy="0.0124572" iyz="0" izz="0.00950625" />
    </inertial>
  </link>
  <joint name="arm_left_joint_2_l" type="revolute">
    <parent link="arm_left_link_1_s" />
    <child link="arm_left_link_2_l" />
    <origin xyz="0.0195 0.0 0.142" rpy="-1.5707963268 0 -1.5707963268" />
    <axis xyz="0 0 1" />
    <limit lower="-1.9" upper="1.9" effort="100" velocity="3.48" />
  </joint>
  <link name="arm_left_link_2_l">
    <inertial>
      <origin xyz="0 -0.0825 -0.00975" rpy="0 1.688432497 -1.570796327" />
      <mass value="4" />
      <inertia ixx="0.0128018" ixy="0" ixz="0" iyy="0.0128018" iyz="0" izz="0.0072" />
    </inertial>
  </link>
  <joint name="arm_left_joint_3_e" type="revolute">
    <parent link="arm_left_link_2_l" />
    <child link="arm_left_link_3_e" />
    <origin xyz="0.0 -0.165 -0.0195" rpy="-1.5707963268 0 3.14" />
    <axis xyz="0 0 1" />
    <limit lower="-2.95" upper="2.95" effort="100" velocity="3.48" />
  </joint>
  <link name="arm_left_link_3_e">
    <inertial>
      <origin xyz="-0.0425 0.0085 0.0525" rpy="0 0.6901305104 2.944197094" />
      <mass value="3.5" />
      <inertia ixx="0.00805408" ixy="0" ixz="0" iyy="0.00805408" iyz="0" izz="0.00529375" />
    </inertial>
  </link>
  <joint name="arm_left_joint_4_u" type="revolute">
    <parent link="arm_left_link_3_e" />
    <child link="arm_left_link_4_u" />
    <origin xyz="-0.085 0.017 0.105" rpy="-1.5707963268 0 0" />
    <axis xyz="0 0 1" />
    <limit lower="-1.57" upper="2" effort="100" velocity="3.48" />
  </joint>
  <link name="arm_left_link_4_u">
    <inertial>
      <origin xyz="-0.067 -0.03 -0.0085" rpy="0 1.686071336 -2.720602079" />
      <mass value="3" />
      <inertia ixx="0.00733625" ixy="0" ixz="0" iyy="0.00733625" iyz="0" izz="0.00375" />
    </inertial>
  </link>
  <joint name="arm_left_joint_5_r" type="revolute">
    <parent link="arm_left_link_4_u" />
    <child link="arm_left_link_5_r" />
    <origin xyz="-0.134 -0.060 -0.017" rpy="-1.5707963268 0 -1.5707963268" />
    <axis xyz="0 0 1" />
    <limit lower="-3.13" upper="3.13" effort="14.7" velocity="3.48" />
  </joint>
  <link name="arm_left_link_5_r">
    <inertial>
      <origin xyz="0 0.0075 -0.068" rpy="0 3.031742535 1.570796327" />
      <mass value="2.5" />
      <inertia ixx="0.00516583" ixy="0" ixz="0" iyy="0.00516583" iyz="0" izz="0.00253125" />
    </inertial>
  </link>
  <joint name="arm_left_joint_6_b" type="revolute">
    <parent link="arm_left_link_5_r" />
    <child link="arm_left_link_6_b" />
    <origin xyz="0 0.015 -0.136" rpy="0 1.5707963268 -1.5707963268" />
    <axis xyz="0 0 1" />
    <limit lower="-1.9" upper="1.9" effort="14.7" velocity="4" />
  </joint>
  <link name="arm_left_link_6_b">
    <inertial>
      <origin xyz="0.074 0 0.0075" rpy="0 1.469789882 0" />
      <mass value="1.5" />
      <inertia ixx="0.00336612" ixy="0" ixz="0" iyy="0.00336612" iyz="0" izz="0.0012" />
    </inertial>
  </link>
  <joint name="arm_left_joint_7_t" type="revolute">
    <parent link="arm_left_link_6_b" />
    <child link="arm_left_link_7_t" />
    <origin xyz="0.148 0.0 0.015" rpy="-1.5707963268 0 1.5707963268" />
    <axis xyz="0 0 1" />
    <limit lower="-3.13" upper="3.13" effort="7.35" velocity="6.1" />
  </joint>
  <link name="arm_left_link_7_t">
    <inertial>
      <origin xyz="0 0 -0.025" rpy="0 3.141592654 0" />
      <mass value="0.8" />
      <inertia ixx="0.000486667" ixy="0" ixz="0" iyy="0.000486667" iyz="0" izz="0.00064" />
    </inertial>
  </link>
  <joint name="arm_left_joint_tool0" type="fixed">
    <parent link="arm_left_link_7_t" />
    <child link="arm_left_link_tool0" />
    <origin xyz="0 0 -0.05" rpy="0 3.14 0" />
  </joint>
  <link name="arm_left_link_tool0">
    <inertial>
      <origin xyz="0 0 0.01" rpy="0 0 0" />
      <mass value="0.1" />
      <inertia ixx="3.39583e-05" ixy="0" ixz="0" iyy="3.39583e-05" iyz="0" izz="6.125e-05" />
    </inertial>
  </link>
  <joint name="arm_left_joint_ft_sensor" type="fixed">
    <parent link="arm_left_link_tool0" />
    <child link="arm_left_link_ft_sensor" />
    <origin xyz="0 0 0" rpy="0 0 0" />
  </joint>
  <link name="arm_left_link_ft_sensor">
    <inertial>
      <origin xyz="0 0 0.0375" rpy="0 0 0" />
      <mass value="0.3" />
      <inertia ixx="0.0002325" ixy="0" ixz="0" iyy="0.0002325" iyz="0" izz="0.00018375" />
    </inertial>
  </link>
  <joint name="arm_left_joint_ball" type="fixed">
    <parent link="arm_left_link_ft_sensor" />
    <child link="arm_left_ball" />
    <origin xyz="0 0 0.105" rpy="0 0 0" />
  </joint>
  <link name="arm_left_ball">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="0.2" />
      <inertia ixx="7.2e-05" ixy="0" ixz="0" iyy="7.2e-05" iyz="0" izz="7.2e-05" />
    </inertial>
  </link>
</robot>
