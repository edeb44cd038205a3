<?xml version="1.0"?>
<!-- Two RR legs of the DexTAR five-bar (l = 0.09 m, a = 0.118 m) and no platform body:
     the loop is closed between the two leg tips (Gepetto's convention). Test data. -->
<robot name="fivebar_legs">
  <link name="base"/>
  <joint name="q1" type="revolute">
    <parent link="base"/><child link="proximal_1"/>
    <origin xyz="-0.059 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="proximal_1"/>
  <joint name="d1" type="revolute">
    <parent link="proximal_1"/><child link="distal_1"/>
    <origin xyz="0.09 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283" upper="6.283" effort="0" velocity="100"/>
  </joint>
  <link name="distal_1"/>
  <joint name="tip_1_joint" type="fixed">
    <parent link="distal_1"/><child link="tip_1"/><origin xyz="0.09 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip_1"/>
  <joint name="q2" type="revolute">
    <parent link="base"/><child link="proximal_2"/>
    <origin xyz="0.059 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>
  </joint>
  <link name="proximal_2"/>
  <joint name="d2" type="revolute">
    <parent link="proximal_2"/><child link="distal_2"/>
    <origin xyz="0.09 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283" upper="6.283" effort="0" velocity="100"/>
  </joint>
  <link name="distal_2"/>
  <joint name="tip_2_joint" type="fixed">
    <parent link="distal_2"/><child link="tip_2"/><origin xyz="0.09 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip_2"/>
</robot>
