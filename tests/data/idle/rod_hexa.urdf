<!-- Written by tests/data/idle/generate.py: edit it there. -->
<robot name="rod_hexa">
  <link name="base">
  </link>
  <joint name="m1" type="revolute">
    <parent link="base"/><child link="crank_1"/>
    <origin xyz="0.193185165258 -0.0517638090205 0" rpy="0 0 -0.261799387799"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="crank_1">
    <inertial>
      <origin xyz="0.03 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="1e-05" ixy="0" ixz="0" iyy="4e-05" iyz="0" izz="4e-05"/>
    </inertial>
  </link>
  <joint name="u1_x" type="revolute">
    <parent link="crank_1"/><child link="u1_bx"/>
    <origin xyz="0.06 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="u1_bx">
  </link>
  <joint name="u1_y" type="revolute">
    <parent link="u1_bx"/><child link="u1_by"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="u1_by">
  </link>
  <joint name="u1_z" type="revolute">
    <parent link="u1_by"/><child link="rod_1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="rod_1">
    <inertial>
      <origin xyz="0 0 0.13" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="2e-05"/>
    </inertial>
  </link>
  <joint name="tip_1_joint" type="fixed">
    <parent link="rod_1"/><child link="tip_1"/>
    <origin xyz="0 0 0.26" rpy="0 0 0"/>
  </joint>
  <link name="tip_1">
  </link>
  <joint name="m2" type="revolute">
    <parent link="base"/><child link="crank_2"/>
    <origin xyz="0.193185165258 0.0517638090205 0" rpy="0 0 0.261799387799"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="crank_2">
    <inertial>
      <origin xyz="0.03 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="1e-05" ixy="0" ixz="0" iyy="4e-05" iyz="0" izz="4e-05"/>
    </inertial>
  </link>
  <joint name="u2_x" type="revolute">
    <parent link="crank_2"/><child link="u2_bx"/>
    <origin xyz="0.06 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="u2_bx">
  </link>
  <joint name="u2_y" type="revolute">
    <parent link="u2_bx"/><child link="u2_by"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="u2_by">
  </link>
  <joint name="u2_z" type="revolute">
    <parent link="u2_by"/><child link="rod_2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="rod_2">
    <inertial>
      <origin xyz="0 0 0.13" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="2e-05"/>
    </inertial>
  </link>
  <joint name="tip_2_joint" type="fixed">
    <parent link="rod_2"/><child link="tip_2"/>
    <origin xyz="0 0 0.26" rpy="0 0 0"/>
  </joint>
  <link name="tip_2">
  </link>
  <joint name="m3" type="revolute">
    <parent link="base"/><child link="crank_3"/>
    <origin xyz="-0.0517638090205 0.193185165258 0" rpy="0 0 1.83259571459"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="crank_3">
    <inertial>
      <origin xyz="0.03 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="1e-05" ixy="0" ixz="0" iyy="4e-05" iyz="0" izz="4e-05"/>
    </inertial>
  </link>
  <joint name="u3_x" type="revolute">
    <parent link="crank_3"/><child link="u3_bx"/>
    <origin xyz="0.06 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="u3_bx">
  </link>
  <joint name="u3_y" type="revolute">
    <parent link="u3_bx"/><child link="u3_by"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="u3_by">
  </link>
  <joint name="u3_z" type="revolute">
    <parent link="u3_by"/><child link="rod_3"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="rod_3">
    <inertial>
      <origin xyz="0 0 0.13" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="2e-05"/>
    </inertial>
  </link>
  <joint name="tip_3_joint" type="fixed">
    <parent link="rod_3"/><child link="tip_3"/>
    <origin xyz="0 0 0.26" rpy="0 0 0"/>
  </joint>
  <link name="tip_3">
  </link>
  <joint name="m4" type="revolute">
    <parent link="base"/><child link="crank_4"/>
    <origin xyz="-0.141421356237 0.141421356237 0" rpy="0 0 2.35619449019"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="crank_4">
    <inertial>
      <origin xyz="0.03 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="1e-05" ixy="0" ixz="0" iyy="4e-05" iyz="0" izz="4e-05"/>
    </inertial>
  </link>
  <joint name="u4_x" type="revolute">
    <parent link="crank_4"/><child link="u4_bx"/>
    <origin xyz="0.06 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="u4_bx">
  </link>
  <joint name="u4_y" type="revolute">
    <parent link="u4_bx"/><child link="u4_by"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="u4_by">
  </link>
  <joint name="u4_z" type="revolute">
    <parent link="u4_by"/><child link="rod_4"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="rod_4">
    <inertial>
      <origin xyz="0 0 0.13" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="2e-05"/>
    </inertial>
  </link>
  <joint name="tip_4_joint" type="fixed">
    <parent link="rod_4"/><child link="tip_4"/>
    <origin xyz="0 0 0.26" rpy="0 0 0"/>
  </joint>
  <link name="tip_4">
  </link>
  <joint name="m5" type="revolute">
    <parent link="base"/><child link="crank_5"/>
    <origin xyz="-0.141421356237 -0.141421356237 0" rpy="0 0 3.92699081699"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="crank_5">
    <inertial>
      <origin xyz="0.03 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="1e-05" ixy="0" ixz="0" iyy="4e-05" iyz="0" izz="4e-05"/>
    </inertial>
  </link>
  <joint name="u5_x" type="revolute">
    <parent link="crank_5"/><child link="u5_bx"/>
    <origin xyz="0.06 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="u5_bx">
  </link>
  <joint name="u5_y" type="revolute">
    <parent link="u5_bx"/><child link="u5_by"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="u5_by">
  </link>
  <joint name="u5_z" type="revolute">
    <parent link="u5_by"/><child link="rod_5"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="rod_5">
    <inertial>
      <origin xyz="0 0 0.13" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="2e-05"/>
    </inertial>
  </link>
  <joint name="tip_5_joint" type="fixed">
    <parent link="rod_5"/><child link="tip_5"/>
    <origin xyz="0 0 0.26" rpy="0 0 0"/>
  </joint>
  <link name="tip_5">
  </link>
  <joint name="m6" type="revolute">
    <parent link="base"/><child link="crank_6"/>
    <origin xyz="-0.0517638090205 -0.193185165258 0" rpy="0 0 4.45058959259"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="crank_6">
    <inertial>
      <origin xyz="0.03 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="1e-05" ixy="0" ixz="0" iyy="4e-05" iyz="0" izz="4e-05"/>
    </inertial>
  </link>
  <joint name="u6_x" type="revolute">
    <parent link="crank_6"/><child link="u6_bx"/>
    <origin xyz="0.06 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="u6_bx">
  </link>
  <joint name="u6_y" type="revolute">
    <parent link="u6_bx"/><child link="u6_by"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="u6_by">
  </link>
  <joint name="u6_z" type="revolute">
    <parent link="u6_by"/><child link="rod_6"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="rod_6">
    <inertial>
      <origin xyz="0 0 0.13" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="2e-05"/>
    </inertial>
  </link>
  <joint name="tip_6_joint" type="fixed">
    <parent link="rod_6"/><child link="tip_6"/>
    <origin xyz="0 0 0.26" rpy="0 0 0"/>
  </joint>
  <link name="tip_6">
  </link>
  <joint name="platform_joint" type="floating">
    <parent link="base"/><child link="platform"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="platform">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.006" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.011"/>
    </inertial>
  </link>
  <joint name="p1_joint" type="fixed">
    <parent link="platform"/><child link="p1"/>
    <origin xyz="0.0848528137424 -0.0848528137424 0" rpy="0 0 0"/>
  </joint>
  <link name="p1">
  </link>
  <joint name="p2_joint" type="fixed">
    <parent link="platform"/><child link="p2"/>
    <origin xyz="0.0848528137424 0.0848528137424 0" rpy="0 0 0"/>
  </joint>
  <link name="p2">
  </link>
  <joint name="p3_joint" type="fixed">
    <parent link="platform"/><child link="p3"/>
    <origin xyz="0.0310582854123 0.115911099155 0" rpy="0 0 0"/>
  </joint>
  <link name="p3">
  </link>
  <joint name="p4_joint" type="fixed">
    <parent link="platform"/><child link="p4"/>
    <origin xyz="-0.115911099155 0.0310582854123 0" rpy="0 0 0"/>
  </joint>
  <link name="p4">
  </link>
  <joint name="p5_joint" type="fixed">
    <parent link="platform"/><child link="p5"/>
    <origin xyz="-0.115911099155 -0.0310582854123 0" rpy="0 0 0"/>
  </joint>
  <link name="p5">
  </link>
  <joint name="p6_joint" type="fixed">
    <parent link="platform"/><child link="p6"/>
    <origin xyz="0.0310582854123 -0.115911099155 0" rpy="0 0 0"/>
  </joint>
  <link name="p6">
  </link>
</robot>
