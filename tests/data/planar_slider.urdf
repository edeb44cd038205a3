<?xml version="1.0"?>
<!-- A body on a planar joint and one on a floating joint: neither may be actuated. Test data. -->
<robot name="planar_slider">
  <link name="base"/>
  <joint name="slide" type="planar">
    <parent link="base"/><child link="slider"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <link name="slider"/>
  <joint name="float" type="floating">
    <parent link="base"/><child link="flyer"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="flyer"/>
</robot>
