<!-- Written by tests/data/idle/generate.py: edit it there. -->
<robot name="rod_elbow_fivebar">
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
  <joint name="a_x" type="revolute">
    <parent link="proximal_1"/><child link="a_bx"/>
    <origin xyz="0.09 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="a_bx">
  </link>
  <joint name="a_y" type="revolute">
    <parent link="a_bx"/><child link="a_by"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="a_by">
  </link>
  <joint name="a_z" type="revolute">
    <parent link="a_by"/><child link="rod"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="rod">
    <inertial>
      <origin xyz="0.0318198051534 0.0318198051534 0" rpy="0 0 0.785398163397"/>
      <mass value="0.08"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="6e-05" iyz="0" izz="6e-05"/>
    </inertial>
  </link>
  <joint name="tip_1_joint" type="fixed">
    <parent link="rod"/><child link="tip_1"/>
    <origin xyz="0.0636396103068 0.0636396103068 0" rpy="0 0 0"/>
  </joint>
  <link name="tip_1">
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
  <joint name="tip_2_joint" type="fixed">
    <parent link="distal_2"/><child link="tip_2"/>
    <origin xyz="0.09 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip_2">
  </link>
  <joint name="x" type="prismatic">
    <parent link="base"/><child link="platform_x"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="platform_x">
  </link>
  <joint name="y" type="prismatic">
    <parent link="platform_x"/><child link="platform"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="platform">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
</robot>
