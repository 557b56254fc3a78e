<?xml version="1.0"?>
<!-- A single link (pendulum) on a revolute joint about -y, moving in the vertical x-z plane.
     Rod of length 0.5 m and mass 1 kg with its centre of mass at mid-length; q = 0 is
     horizontal along +x, positive q lifts the tip. Used by tests that need closed forms. -->
<robot name="one_link">
  <link name="base_link"/>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="50" velocity="5"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="0.0208333333333333" iyz="0" izz="0.0208333333333333"/>
    </inertial>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="link1"/>
    <child link="tool"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
