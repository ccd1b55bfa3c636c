<?xml version="1.0"?>
<robot name="mixed">
  <link name="base"><inertial><origin xyz="0.01 0 0" rpy="0 0.2 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>
  <link name="slider"><inertial><origin xyz="0.01 0 0" rpy="0 0.2 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>
  <link name="wrist"><inertial><origin xyz="0.01 0 0" rpy="0 0.2 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>
  <link name="flange"><inertial><origin xyz="0.01 0 0" rpy="0 0.2 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>
  <link name="ball"><inertial><origin xyz="0.01 0 0" rpy="0 0.2 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>
  <joint name="lift" type="prismatic"><parent link="base"/><child link="slider"/><origin xyz="0 0 0.5" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="0" upper="0.3" effort="100" velocity="0.5"/></joint>
  <joint name="turn" type="continuous"><parent link="slider"/><child link="wrist"/><origin xyz="0.1 0 0" rpy="1.5707963 0 0.3"/><axis xyz="0 1 0"/><limit effort="5" velocity="3"/></joint>
  <joint name="tilt" type="revolute"><parent link="wrist"/><child link="flange"/><origin xyz="0 0.2 0" rpy="0 -0.4 1.2"/><axis xyz="1 1 0"/><limit lower="-1" upper="1.5" effort="5" velocity="1"/></joint>
  <joint name="tool" type="fixed"><parent link="flange"/><child link="ball"/><origin xyz="0 0 0.05" rpy="3.14159 0 0"/><axis xyz="1 0 0"/></joint>
</robot>
