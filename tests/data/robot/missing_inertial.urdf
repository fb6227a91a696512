<?xml version="1.0"?>
<!-- the moving link a has no inertial -->
<robot name="bad">
  <link name="base"/>
  <link name="a"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="a"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/>
  </joint>
</robot>
