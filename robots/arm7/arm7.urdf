<?xml version="1.0"?>
<!--
  arm7: a generic 7-DoF serial arm with roughly the geometry and mass distribution of a
  KUKA LBR iiwa 14 R820-class arm (not the manufacturer's data: the masses, centres of mass and
  inertias below are round, self-consistent engineering estimates, each link modelled as a
  housing of about its own length and a radius of 55-75 mm, plus small products of inertia).
  Used for the dynamics benchmarks (docs/benchmarks.md) and controller tests.

  Kinematics (zero configuration = arm straight up along +z of the root link "link0"):
    joint  axis (link frame)  origin in parent link  limits (deg)   velocity (deg/s)  effort (N.m)
    j1     +z                 z = 0.1575 m            +-170          85                320
    j2     +y                 z = 0.2025 m            +-120          85                320
    j3     +z                 z = 0.2045 m            +-170          100               176
    j4     -y                 z = 0.2155 m            +-120          75                176
    j5     +z                 z = 0.1845 m            +-170          130               110
    j6     +y                 z = 0.2155 m            +-120          135               40
    j7     +z                 z = 0.0810 m            +-175          135               40
  so base-shoulder 0.36 m, shoulder-elbow 0.42 m, elbow-wrist 0.40 m, wrist-flange 0.126 m.
  All link frames are parallel to the root frame at q = 0 (every joint origin has rpy = 0).

  Masses: link1 4.0, link2 4.0, link3 3.0, link4 2.7, link5 2.2, link6 2.0 kg; link7 0.4 kg
  plus a 1.6 kg tool fixed to the flange, which the loader merges into the joint-7 body
  (2.0 kg in all). link0 is the fixed base: its inertia does not enter the dynamics.
  Every inertia is given about the link's centre of mass in the link frame, kg.m^2, and is
  positive definite with principal moments satisfying the triangle inequality.
  Gravity: -z of link0 (9.81 m/s^2, the loader's default). Units: SI.
-->
<robot name="arm7">

  <link name="link0">
    <inertial>
      <origin xyz="-0.013 0 0.07" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.03"/>
    </inertial>
  </link>

  <joint name="j1" type="revolute">
    <parent link="link0"/>
    <child link="link1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9671" upper="2.9671" velocity="1.4835" effort="320"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0 -0.03 0.12" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.0356" ixy="0" ixz="0" iyy="0.0374" iyz="0.0020" izz="0.0113"/>
    </inertial>
  </link>

  <joint name="j2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.2025" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0944" upper="2.0944" velocity="1.4835" effort="320"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0 0.04 0.06" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.0318" ixy="0" ixz="0" iyy="0.0334" iyz="-0.0015" izz="0.0113"/>
    </inertial>
  </link>

  <joint name="j3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 0.2045" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9671" upper="2.9671" velocity="1.7453" effort="176"/>
  </joint>

  <link name="link3">
    <inertial>
      <origin xyz="0 0.03 0.13" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.0257" ixy="0" ixz="0" iyy="0.0270" iyz="0.0012" izz="0.0063"/>
    </inertial>
  </link>

  <joint name="j4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0 0 0.2155" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.0944" upper="2.0944" velocity="1.3090" effort="176"/>
  </joint>

  <link name="link4">
    <inertial>
      <origin xyz="0 -0.035 0.06" rpy="0 0 0"/>
      <mass value="2.7"/>
      <inertia ixx="0.0181" ixy="0" ixz="0" iyy="0.0190" iyz="-0.0010" izz="0.0057"/>
    </inertial>
  </link>

  <joint name="j5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0.1845" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9671" upper="2.9671" velocity="2.2689" effort="110"/>
  </joint>

  <link name="link5">
    <inertial>
      <origin xyz="0 0.02 0.09" rpy="0 0 0"/>
      <mass value="2.2"/>
      <inertia ixx="0.0125" ixy="0" ixz="0" iyy="0.0132" iyz="0.0008" izz="0.0040"/>
    </inertial>
  </link>

  <joint name="j6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0.2155" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0944" upper="2.0944" velocity="2.3562" effort="40"/>
  </joint>

  <link name="link6">
    <inertial>
      <origin xyz="0 0.01 0.03" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.0051" ixy="0" ixz="0" iyy="0.0053" iyz="0.0003" izz="0.0036"/>
    </inertial>
  </link>

  <joint name="j7" type="revolute">
    <parent link="link6"/>
    <child link="link7"/>
    <origin xyz="0 0 0.081" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0543" upper="3.0543" velocity="2.3562" effort="40"/>
  </joint>

  <link name="link7">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0005"/>
    </inertial>
  </link>

  <!-- flange 0.045 m above joint 7; the tool is rigidly attached (merged into the j7 body) -->
  <joint name="flange" type="fixed">
    <parent link="link7"/>
    <child link="tool"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
  </joint>

  <link name="tool">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="1.6"/>
      <inertia ixx="0.0023" ixy="0" ixz="0" iyy="0.0023" iyz="0" izz="0.0020"/>
    </inertial>
  </link>

</robot>
