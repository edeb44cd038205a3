<!-- Written by tests/data/idle/generate.py: edit it there. -->
<robot name="weld_inertia_fivebar">
  <link name="base">
  </link>
  <joint name="q1" type="revolute">
    <parent link="base"/><child link="proximal_1"/>
    <origin xyz="-0.059 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="proximal_1">
    <inertial>
      <origin xyz="0.045 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0.0137"/>
    </inertial>
  </link>
  <joint name="d1" type="revolute">
    <parent link="proximal_1"/><child link="distal_1"/>
    <origin xyz="0.09 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="distal_1">
    <inertial>
      <origin xyz="0.045 0 0" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="3e-05" iyz="0" izz="3e-05"/>
    </inertial>
  </link>
  <joint name="e1" type="revolute">
    <parent link="distal_1"/><child link="end_1"/>
    <origin xyz="0.09 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="end_1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.51"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.002"/>
    </inertial>
  </link>
  <joint name="q2" type="revolute">
    <parent link="base"/><child link="proximal_2"/>
    <origin xyz="0.059 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="proximal_2">
    <inertial>
      <origin xyz="0.045 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0.0145"/>
    </inertial>
  </link>
  <joint name="d2" type="revolute">
    <parent link="proximal_2"/><child link="distal_2"/>
    <origin xyz="0.09 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="distal_2">
    <inertial>
      <origin xyz="0.045 0 0" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="3e-05" iyz="0" izz="3e-05"/>
    </inertial>
  </link>
  <joint name="e2" type="revolute">
    <parent link="distal_2"/><child link="end_2"/>
    <origin xyz="0.09 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="end_2">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.001"/>
    </inertial>
  </link>
</robot>
