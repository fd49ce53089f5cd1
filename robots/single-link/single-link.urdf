<?xml version="1.0"?>
<!--
  Single flexible-joint link (the classical example of M. W. Spong, "Modeling and control of
  elastic joint robots", ASME J. Dyn. Sys. Meas. Control 109, 1987).

  One revolute joint "joint" about the horizontal y axis of the root frame (gravity is -z).
  The link's centre of mass is at (0, 0, -l) in the link frame, l = 0.5 m, so q = 0 hangs straight
  down and the gravity torque is G(q) = m g l sin q = 4.905 sin q N.m (g = 9.81 m/s^2).
  The link is a compact body of mass m = 1 kg with an isotropic radius of gyration of 0.1 m about
  its centre of mass (I_c = m (0.1 m)^2 = 0.01 kg.m^2 about every axis; e.g. a uniform solid
  sphere of radius 0.1 m * sqrt(5/2) = 0.1581 m), carried by a massless arm.
  Link inertia about the joint axis: I = I_yy,c + m l^2 = 0.01 + 0.25 = 0.26 kg.m^2.
  Closed forms and natural frequencies: robots/single-link/README.md. Units: SI.
-->
<robot name="single-link">

  <link name="world"/>

  <joint name="joint" type="revolute">
    <parent link="world"/>
    <child link="link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <!-- a benchmark, not hardware: one full turn either way so that swing-up and
         upright (q = pi) experiments stay inside the limits -->
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="20" velocity="20"/>
  </joint>

  <link name="link">
    <inertial>
      <origin xyz="0 0 -0.5" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
    <visual>
      <!-- arm (drawn only; massless in the model) -->
      <origin xyz="0 0 -0.25" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.5"/></geometry>
    </visual>
    <visual>
      <origin xyz="0 0 -0.5" rpy="0 0 0"/>
      <geometry><sphere radius="0.1581"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 -0.5" rpy="0 0 0"/>
      <geometry><sphere radius="0.1581"/></geometry>
    </collision>
  </link>

</robot>
