<?xml version="1.0"?>
<!--
  two_link.urdf : planar two-link arm in a VERTICAL plane, elastic_joint library (elastic-pin).
  Joint stiffnesses, rotor inertias and dampings are in the sidecar two_link.json, not here.

  Frames / sign convention
    * base_link is fixed at the origin (no floating joint); gravity is -z (Pinocchio default).
    * The arm moves in the x-z plane: both revolute axes are "0 -1 0" (the -y axis), so that
      q = 0 is the arm stretched horizontally along +x, and a positive q rotates the link from
      +x towards +z (positive q lifts the tip upwards).  With joint1 at the origin:
          tool = ( l1 cos q1 + l2 cos(q1 + q2),  0,  l1 sin q1 + l2 sin(q1 + q2) )
    * Frame "tool" (fixed joint tool_joint, link "tool" without inertia) is at the tip of link2,
      orientation equal to link2's frame (x along the link).

  Parameters (SI units)
    link1 : length l1 = 0.5 m, mass m1 = 2.0 kg, centre of mass at x = 0.25 m (mid-link)
    link2 : length l2 = 0.5 m, mass m2 = 1.0 kg, centre of mass at x = 0.25 m (mid-link)
    inertia about the centre of mass, slender rod along the link x axis:
      link1 : ixx = 1e-4 (along the link),  iyy = izz = m1 l1^2 / 12 = 0.0416667 kg m^2
      link2 : ixx = 1e-4 (along the link),  iyy = izz = m2 l2^2 / 12 = 0.0208333 kg m^2
    Only iyy (about the joint axis) enters the planar dynamics, e.g.
      M22 = m2 l2^2 / 3 = 0.0833333 kg m^2,
      M11 = m1 l1^2/3 + m2 (l1^2 + l2^2/3 + l1 l2 cos q2),   M12 = m2 (l2^2/3 + l1 l2 cos q2 / 2).
    total moving mass 3.0 kg (base_link and tool carry no inertia).
    limits : q in [-pi, pi] for both joints; effort 40 / 20 N m; velocity 3 rad/s.
-->
<robot name="two_link">

  <material name="base_grey"><color rgba="0.40 0.40 0.42 1"/></material>
  <material name="dark_grey"><color rgba="0.25 0.25 0.27 1"/></material>
  <material name="blue"><color rgba="0.20 0.36 0.72 1"/></material>
  <material name="light_grey"><color rgba="0.78 0.78 0.80 1"/></material>
  <material name="orange"><color rgba="0.95 0.55 0.10 1"/></material>

  <link name="base_link">
    <!-- pedestal below the joint-1 axis; fixed, so no inertial -->
    <visual><origin xyz="0 0 -0.15" rpy="0 0 0"/><geometry><box size="0.08 0.08 0.26"/></geometry><material name="base_grey"/></visual>
    <visual><origin xyz="0 0.03 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.04" length="0.04"/></geometry><material name="dark_grey"/></visual>
    <collision><origin xyz="0 0 -0.15" rpy="0 0 0"/><geometry><box size="0.08 0.08 0.26"/></geometry></collision>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="40" velocity="3"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="0.041666666666666664" iyz="0" izz="0.041666666666666664"/>
    </inertial>
    <visual><origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.025" length="0.5"/></geometry><material name="blue"/></visual>
    <visual><origin xyz="0.5 -0.025 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.035" length="0.1"/></geometry><material name="dark_grey"/></visual>
    <collision><origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.025" length="0.5"/></geometry></collision>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="20" velocity="3"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="0.020833333333333332" iyz="0" izz="0.020833333333333332"/>
    </inertial>
    <visual><origin xyz="0.25 -0.05 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.02" length="0.5"/></geometry><material name="light_grey"/></visual>
    <collision><origin xyz="0.25 -0.05 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.02" length="0.5"/></geometry></collision>
  </link>

  <!-- tool frame at the tip of link2; massless -->
  <joint name="tool_joint" type="fixed">
    <parent link="link2"/>
    <child link="tool"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>

  <link name="tool">
    <visual><origin xyz="0 -0.05 0" rpy="0 0 0"/><geometry><sphere radius="0.03"/></geometry><material name="orange"/></visual>
  </link>

</robot>
