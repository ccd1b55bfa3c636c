<?xml version="1.0"?>
<robot name="two_arms">
  <link name="torso"><inertial><origin xyz="0.01 0 0" rpy="0 0.2 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>
  <link name="la1"><inertial><origin xyz="0.01 0 0" rpy="0 0.2 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>
  <link name="la2"><inertial><origin xyz="0.01 0 0" rpy="0 0.2 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>
  <link name="lball"><inertial><origin xyz="0.01 0 0" rpy="0 0.2 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>
  <link name="ra1"><inertial><origin xyz="0.01 0 0" rpy="0 0.2 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>
  <link name="ra2"><inertial><origin xyz="0.01 0 0" rpy="0 0.2 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>
  <link name="rball"><inertial><origin xyz="0.01 0 0" rpy="0 0.2 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>
  <joint name="l1" type="revolute"><parent link="torso"/><child link="la1"/><origin xyz="0 0.1 0.2" rpy="-1.5707963 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <joint name="l2" type="revolute"><parent link="la1"/><child link="la2"/><origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <joint name="lb" type="fixed"><parent link="la2"/><child link="lball"/><origin xyz="0.2 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/></joint>
  <joint name="r1" type="revolute"><parent link="torso"/><child link="ra1"/><origin xyz="0 -0.1 0.2" rpy="1.5707963 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <joint name="r2" type="revolute"><parent link="ra1"/><child link="ra1"/><origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <joint name="rb" type="fixed"><parent link="ra2"/><child link="rball"/><origin xyz="0.2 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/></joint>
</robot>
