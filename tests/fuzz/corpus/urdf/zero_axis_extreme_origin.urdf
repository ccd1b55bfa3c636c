<robot name="zero_axis">
  <link name="a"><inertial><origin xyz="0.01 0 0" rpy="0 0.2 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>
  <link name="b"><inertial><origin xyz="0.01 0 0" rpy="0 0.2 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>
  <link name="c"><inertial><origin xyz="0.01 0 0" rpy="0 0.2 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 0"/><limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <joint name="j2" type="prismatic"><parent link="b"/><child link="c"/><origin xyz="1e300 0 -1e-300" rpy="1e9 -7 0"/><axis xyz="0 0 1e-320"/><limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
</robot>
