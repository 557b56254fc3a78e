<?xml version="1.0"?>
<!--
  dexter.urdf : 8-DOF "Dexter-like" cable-driven anthropomorphic arm, elastic_joint library
  (elastic-pin).  NOT the manufacturer's data: a plausible stand-in for the arm of
  Zollo, Siciliano, De Luca, Guglielmelli, Dario, ASME JDSMC 2005, section 5
  (8 revolute joints: a 2-DOF trunk, then a 6-DOF anthropomorphic arm; kinematically
  redundant for the 6-D pose task).  Joint stiffnesses (Table 1), rotor inertias and
  dampings are in the sidecar dexter.json, not here.

  Frames / conventions
    * base_link is fixed at the origin (no floating joint); gravity is -z.  The base frame
      is the top of the mounting flange on the joint-1 axis; the arm is meant to be mounted on
      a pedestal or table edge, so the workspace below z = 0 is free.
    * Every joint frame is parallel to the world frame at q = 0.  At q = 0 the column and the
      trunk are vertical (+z) and the arm (upper arm, forearm, wrist, tool) is stretched
      horizontally along +x at height z = 0.4 m.
    * All revolute axes are positive axes (right-hand rule): yaw joints about +z, pitch joints
      about +y (so a positive trunk pitch leans the trunk towards +x, a positive shoulder /
      elbow / wrist pitch turns the distal part downwards, towards -z, when it points along +x),
      roll joints about +x, the local link axis.
    * Frame "tool" (fixed joint tool_joint, link "tool" without inertia) is 0.05 m beyond the
      wrist-roll axis intersection; its x axis is the approach direction (the wrist-roll axis),
      so at q = 0 the tool frame coincides in orientation with the world frame.

  Structure (lengths in m, masses in kg; link i is the body moved by joint i)
    joint1  base yaw        axis 0 0 1   origin (0 0 0)            limits [-2.90,  2.90] rad | link1  2.50 kg  rotating column, solid cylinder r 0.07 m, length 0.2 m
    joint2  trunk pitch     axis 0 1 0   origin (0 0 0.2)          limits [-1.00,  1.00] rad | link2  3.50 kg  trunk carrying the (assumed) cable-drive motors of joints 3-8, box 0.14 x 0.18 x 0.15 m
    joint3  shoulder yaw    axis 0 0 1   origin (0 0 0.15)         limits [-2.60,  2.60] rad | link3  1.20 kg  shoulder yaw housing, cylinder r 0.065 m, length 0.10 m
    joint4  shoulder pitch  axis 0 1 0   origin (0 0 0.05)         limits [-2.00,  2.00] rad | link4  0.80 kg  shoulder pitch body, cylinder r 0.055 m, length 0.1 m along x
    joint5  upper-arm roll  axis 1 0 0   origin (0.1 0 0)          limits [-2.90,  2.90] rad | link5  1.30 kg  upper arm, cylinder r 0.045 m, length 0.35 m along x
    joint6  elbow pitch     axis 0 1 0   origin (0.35 0 0)         limits [-2.50,  2.50] rad | link6  0.90 kg  forearm, cylinder r 0.035 m, length 0.45 m along x
    joint7  wrist pitch     axis 0 1 0   origin (0.45 0 0)         limits [-1.90,  1.90] rad | link7  0.35 kg  wrist pitch body, cylinder r 0.035 m, length 0.07 m along x
    joint8  wrist roll      axis 1 0 0   origin (0.05 0 0)         limits [-2.90,  2.90] rad | link8  0.50 kg  wrist roll flange + two-finger gripper, box 0.05 x 0.14 x 0.06 m
    tool    fixed, 0.05 m along link8 x                                 | tool   massless frame
    moving mass total 11.05 kg (base_link carries no inertia: it does not move).
    Lengths: column 0.2, trunk 0.15, shoulder offset 0.05, upper arm 0.45 (0.1 + 0.35, the
    roll joint5 sits 0.1 from the shoulder), forearm 0.45, wrist 0.05, wrist-roll axis to tool 0.05;
    shoulder (joint4) to tool = 1 m, trunk pivot (joint2) to tool = 1.2 m.
    The distal links are light because the motors of joints 3-8 are assumed to sit on the
    trunk (link2), driving the joints through steel cables and pulleys (cable-driven design).

  Inertial data: every link is a homogeneous solid cylinder or box with the stated mass and
  dimensions, centre of mass in the middle of the segment, principal axes along the link
  frame (so the inertia tensors are positive definite and satisfy the triangle inequality).

  Task used to size the kinematics (checked numerically with Pinocchio, see dexter.json):
    start pose x0 : tool at [0.65, 0.45, 0.0] m, RPY [0, 0, 0] (Zollo section 5 prints x0 = [0.65 0.45 0 0];
                    the orientation is read as RPY 0)
                    q0 = [1.0204, 0.2000, 0.2112, 0.5421, 1.3057, -1.0398, -0.3064, -0.8102] rad
    goal pose  xd : tool at [0.75, -0.06, 0.35] m, RPY [0, -pi/4, 0]
                    (R = Rz(yaw) Ry(pitch) Rx(roll), pinocchio.rpy convention)
    straight line x0 -> xd (position and RPY linear, 200 samples) tracked by pseudo-inverse
    closed-loop IK started from q0 ends at
                    q_d = [0.4597, 0.2044, -0.5625, 0.7571, 0.0111, -1.5016, -0.2188, 0.1443] rad
    smallest singular value of the 6x8 geometric Jacobian (LOCAL_WORLD_ALIGNED): 0.206 at q0,
    >= 0.190 along the path, 0.250 at q_d; every joint stays >= 0.79 rad inside its limits.
-->
<robot name="dexter">

  <material name="light_grey"><color rgba="0.78 0.78 0.8 1"/></material>
  <material name="dark_grey"><color rgba="0.25 0.25 0.27 1"/></material>
  <material name="blue"><color rgba="0.2 0.36 0.72 1"/></material>
  <material name="orange"><color rgba="0.95 0.55 0.1 1"/></material>
  <material name="base_grey"><color rgba="0.4 0.4 0.42 1"/></material>

  <link name="base_link">
    <!-- mounting flange and motor-housing stub; fixed, so no inertial -->
    <visual><origin xyz="0 0 -0.02" rpy="0 0 0"/><geometry><cylinder radius="0.12" length="0.04"/></geometry><material name="base_grey"/></visual>
    <collision><origin xyz="0 0 -0.02" rpy="0 0 0"/><geometry><cylinder radius="0.12" length="0.04"/></geometry></collision>
  </link>

  <!-- joint1: base yaw -->
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="120" velocity="1.5"/>
  </joint>
  <link name="link1">
    <!-- rotating column, solid cylinder r 0.07 m, length 0.2 m -->
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.0113958" ixy="0" ixz="0" iyy="0.0113958" iyz="0" izz="0.006125"/>
    </inertial>
    <visual><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><cylinder radius="0.07" length="0.2"/></geometry><material name="light_grey"/></visual>
  </link>

  <!-- joint2: trunk pitch -->
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="120" velocity="1.5"/>
  </joint>
  <link name="link2">
    <!-- trunk carrying the (assumed) cable-drive motors of joints 3-8, box 0.14 x 0.18 x 0.15 m -->
    <inertial>
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.0160125" ixy="0" ixz="0" iyy="0.0122792" iyz="0" izz="0.0151667"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.075" length="0.18"/></geometry><material name="dark_grey"/></visual>
    <visual><origin xyz="0 0 0.075" rpy="0 0 0"/><geometry><box size="0.14 0.18 0.15"/></geometry><material name="blue"/></visual>
  </link>

  <!-- joint3: shoulder yaw -->
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 0.15" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="60" velocity="2"/>
  </joint>
  <link name="link3">
    <!-- shoulder yaw housing, cylinder r 0.065 m, length 0.10 m -->
    <inertial>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.0022675" ixy="0" ixz="0" iyy="0.0022675" iyz="0" izz="0.002535"/>
    </inertial>
    <visual><origin xyz="0 0 0.025" rpy="0 0 0"/><geometry><cylinder radius="0.065" length="0.05"/></geometry><material name="light_grey"/></visual>
  </link>

  <!-- joint4: shoulder pitch -->
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="60" velocity="2"/>
  </joint>
  <link name="link4">
    <!-- shoulder pitch body, cylinder r 0.055 m, length 0.1 m along x -->
    <inertial>
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.00121" ixy="0" ixz="0" iyy="0.00127167" iyz="0" izz="0.00127167"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.065" length="0.14"/></geometry><material name="dark_grey"/></visual>
    <visual><origin xyz="0.05 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.055" length="0.1"/></geometry><material name="blue"/></visual>
  </link>

  <!-- joint5: upper-arm roll -->
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.9" upper="2.9" effort="30" velocity="2.5"/>
  </joint>
  <link name="link5">
    <!-- upper arm, cylinder r 0.045 m, length 0.35 m along x -->
    <inertial>
      <origin xyz="0.175 0 0" rpy="0 0 0"/>
      <mass value="1.3"/>
      <inertia ixx="0.00131625" ixy="0" ixz="0" iyy="0.013929" iyz="0" izz="0.013929"/>
    </inertial>
    <visual><origin xyz="0.175 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.045" length="0.35"/></geometry><material name="light_grey"/></visual>
  </link>

  <!-- joint6: elbow pitch -->
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0.35 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="30" velocity="2.5"/>
  </joint>
  <link name="link6">
    <!-- forearm, cylinder r 0.035 m, length 0.45 m along x -->
    <inertial>
      <origin xyz="0.225 0 0" rpy="0 0 0"/>
      <mass value="0.9"/>
      <inertia ixx="0.00055125" ixy="0" ixz="0" iyy="0.0154631" iyz="0" izz="0.0154631"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.05" length="0.11"/></geometry><material name="dark_grey"/></visual>
    <visual><origin xyz="0.225 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.035" length="0.45"/></geometry><material name="blue"/></visual>
  </link>

  <!-- joint7: wrist pitch -->
  <joint name="joint7" type="revolute">
    <parent link="link6"/>
    <child link="link7"/>
    <origin xyz="0.45 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.9" upper="1.9" effort="5" velocity="3"/>
  </joint>
  <link name="link7">
    <!-- wrist pitch body, cylinder r 0.035 m, length 0.07 m along x -->
    <inertial>
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <mass value="0.35"/>
      <inertia ixx="0.000214375" ixy="0" ixz="0" iyy="0.000250104" iyz="0" izz="0.000250104"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.035" length="0.08"/></geometry><material name="dark_grey"/></visual>
    <visual><origin xyz="0.025 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry><material name="light_grey"/></visual>
  </link>

  <!-- joint8: wrist roll -->
  <joint name="joint8" type="revolute">
    <parent link="link7"/>
    <child link="link8"/>
    <origin xyz="0.05 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.9" upper="2.9" effort="5" velocity="3"/>
  </joint>
  <link name="link8">
    <!-- wrist roll flange + two-finger gripper, box 0.05 x 0.14 x 0.06 m -->
    <inertial>
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.00096667" ixy="0" ixz="0" iyy="0.00025417" iyz="0" izz="0.00092083"/>
    </inertial>
    <visual><origin xyz="0.025 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry><material name="light_grey"/></visual>
    <visual><origin xyz="0.04 0 0" rpy="0 0 0"/><geometry><box size="0.02 0.14 0.06"/></geometry><material name="orange"/></visual>
  </link>

  <!-- tool frame: x axis = approach direction (wrist-roll axis); massless -->
  <joint name="tool_joint" type="fixed">
    <parent link="link8"/>
    <child link="tool"/>
    <origin xyz="0.05 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.012"/></geometry><material name="orange"/></visual>
  </link>

</robot>
