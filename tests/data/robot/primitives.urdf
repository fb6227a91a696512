<?xml version="1.0"?>
<!-- valid: all collision primitive types, capsule included (urdfdom itself has no capsule) -->
<robot name="primitives">
  <link name="base"><collision><geometry><box size="0.2 0.4 0.1"/></geometry></collision></link>
  <link name="a">
    <inertial><origin xyz="0 0 0.1"/><mass value="1.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <collision><origin xyz="0 0 0.1"/><geometry><sphere radius="0.05"/></geometry></collision>
    <collision><origin xyz="0 0 0.2" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.04" length="0.2"/></geometry></collision>
    <collision><geometry><capsule radius="0.03" length="0.12"/></geometry></collision>
    <collision><geometry><mesh filename="package://x/meshes/a.stl" scale="0.001 0.001 0.001"/></geometry></collision>
  </link>
  <joint name="j1" type="continuous"><parent link="base"/><child link="a"/><origin xyz="0 0 0.3"/><axis xyz="0 1 0"/></joint>
</robot>
