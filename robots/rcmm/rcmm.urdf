<?xml version="1.0"?>
<!--
  RCMM: the three-joint remote-centre-of-motion mechanism of the reference paper
  ("Extended high-gain observer based adaptive control of flexible-joint surgical robot"),
  built from its D-H table (Appendix, Table 7, standard D-H):

      joint   alpha_i   a_i   d_i   theta_i
        1      106 deg   0     0     q1      (revolute)
        2       74 deg   0     0     q2      (revolute)
        3       51 deg   0     d3    0       (prismatic)

  All three joint axes meet at the remote centre O, the origin of every frame.
  Standard D-H: {i} = {i-1} Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i); joint i moves about / along z_{i-1}.
  In this file the frame of link i has its z axis on the axis of joint i, i.e. link i = D-H frame {i}
  without its trailing Rx(alpha_i); that rotation is the <origin> of the next joint:
      base  = {0}
      link1 = {0} Rz(q1)
      link2 = link1 Rx(alpha1) Rz(q2)
      link3 = link2 Rx(alpha2) Tz(d3)          (origin = instrument tip; z = instrument shaft = z2)
      tool  = link3 Rx(alpha3)                 (= D-H frame {3}; its z is NOT the shaft)
  At d3 = 0 the tip is at O (the incision point); d3 > 0 pushes the tip along +z2 into the patient.

  Mounting (joint "mount", world -> base, rpy = (pi/2, 0, 0)): base y0 = world +z (up), base z0 = world -y,
  so the joint-1 axis is horizontal and q1 = 0 is the upright posture with the mechanism above O.
  This is the mounting implied by the paper's gravity regressor (Y15 = s1; Y16, Y25 carry the full
  g sin(alpha), g cos(alpha) = 9.42, 2.60). Reasoning and verification: docs/paper-notes.md.

  Masses: m1 = 5.92 kg, m2 = 2.22 kg (paper, section III); link 3 is "light": 0.35 kg (our choice).
  Inertials are composites of simple solids (dimensions below), computed about the centre of mass
  in link-frame axes. Visual shapes are schematic; only link3 has collision geometry (shaft, carriage).
  Units: SI (m, kg, rad, N, N.m, s).
-->
<robot name="rcmm">

  <!-- Fixed root (operating-table / passive positioning arm). Massless, no inertial. -->
  <link name="world"/>

  <joint name="mount" type="fixed">
    <parent link="world"/>
    <child link="base"/>
    <!-- Rx(+90 deg): base y0 = world z (up), base z0 = world -y (horizontal), base x0 = world x -->
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
  </joint>

  <!-- D-H frame {0}; origin = remote centre O. Stationary: carries no inertial. -->
  <link name="base"/>

  <joint name="q1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- +-90 deg; effort: ~0.17 N.m motor x N1 = 360; velocity: ~7000 rpm motor / 360 -->
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="60" velocity="2.0"/>
  </joint>

  <!--
    link1 (5.92 kg), in the link-1 frame (z = joint-1 axis):
      - curved bar, 2.00 kg: centreline a circular arc of radius 0.35 m about O from the direction +z
        to the direction -z1 = (0, sin 106, -cos 106) = (0, 0.9613, 0.2756) (74 deg of arc, plane y-z),
        section 0.05 m (radial) x 0.03 m;
      - joint-2 drive unit (motor, harmonic reducer, encoders, housing), 3.92 kg: solid cylinder
        r = 0.05 m, length 0.12 m, on the joint-2 axis, centre 0.37 m from O on the -z1 side.
    Centre of mass (0, 0.3018, 0.1555) m; principal moments 0.00832, 0.10358, 0.10670 kg.m^2.
  -->
  <link name="link1">
    <inertial>
      <origin xyz="0 0.301826 0.155536" rpy="0 0 0"/>
      <mass value="5.92"/>
      <inertia ixx="0.106699" ixy="0" ixz="0" iyy="0.0506613" iyz="0.0473361" izz="0.0612379"/>
    </inertial>
    <visual>
      <!-- joint-2 drive unit -->
      <origin xyz="0 0.355667 0.101986" rpy="1.8500490071139892 0 0"/>
      <geometry><cylinder radius="0.05" length="0.12"/></geometry>
    </visual>
  </link>

  <joint name="q2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <!-- alpha1 = 106 deg -->
    <origin xyz="0 0 0" rpy="1.8500490071139892 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- +-60 deg; effort: ~0.08 N.m motor x N2 = 320; velocity: ~7000 rpm motor / 320 -->
    <limit lower="-1.0471975511965976" upper="1.0471975511965976" effort="25" velocity="2.5"/>
  </joint>

  <!--
    link2 (2.22 kg), in the link-2 frame (z = joint-2 axis z1):
      - curved bar, 1.40 kg: arc of radius 0.25 m about O from the direction -z (= -z1) to the
        direction -z2 = (0, sin 74, -cos 74) = (0, 0.9613, -0.2756) (74 deg of arc, plane y-z),
        section 0.04 m (radial) x 0.025 m;
      - instrument guide rail, 0.50 kg: box 0.03 x 0.02 x 0.28 m along the instrument axis,
        from 0.14 m to 0.42 m from O on the -z2 side (outside the patient);
      - joint-3 drive (motor, gearhead, cable capstan), 0.32 kg: cylinder r = 0.02 m, length 0.05 m,
        on the instrument axis 0.445 m from O.
    Centre of mass (0, 0.2107, -0.1524) m; principal moments 0.00473, 0.03905, 0.04354 kg.m^2.
  -->
  <link name="link2">
    <inertial>
      <origin xyz="0 0.210702 -0.152403" rpy="0 0 0"/>
      <mass value="2.22"/>
      <inertia ixx="0.0435365" ixy="0" ixz="0" iyy="0.009506" iyz="-0.0118794" izz="0.0342737"/>
    </inertial>
    <visual>
      <!-- guide rail -->
      <origin xyz="0 0.269153 -0.077178" rpy="1.2915436464758039 0 0"/>
      <geometry><box size="0.03 0.02 0.28"/></geometry>
    </visual>
    <visual>
      <!-- joint-3 drive -->
      <origin xyz="0 0.427762 -0.122659" rpy="1.2915436464758039 0 0"/>
      <geometry><cylinder radius="0.02" length="0.05"/></geometry>
    </visual>
  </link>

  <joint name="d3" type="prismatic">
    <parent link="link2"/>
    <child link="link3"/>
    <!-- alpha2 = 74 deg; the joint moves along the new z = z2 (instrument axis) -->
    <origin xyz="0 0 0" rpy="1.2915436464758039 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- 0 (tip at the remote centre O) to 0.2 m of insertion; effort in N, velocity in m/s -->
    <limit lower="0.0" upper="0.2" effort="40" velocity="0.2"/>
  </joint>

  <!--
    link3 (0.35 kg): instrument and carriage; origin = instrument tip, z = shaft axis (z2),
    the shaft extends from the tip back along -z through O to the carriage.
      - shaft, 0.10 kg: tube, outer r = 4 mm (8 mm instrument), inner r = 3.2 mm, 0.40 m long,
        z from -0.40 m to 0;
      - carriage + instrument housing, 0.25 kg: box 0.06 x 0.05 x 0.08 m centred at z = -0.36 m.
    Centre of mass (0, 0, -0.3143) m, i.e. 0.3143 - d3 from O, outside the patient.
    For every d3 in [0, 0.2] the shaft (z in [-0.40, 0]) passes through O (z = -d3).
  -->
  <link name="link3">
    <inertial>
      <origin xyz="0 0 -0.314286" rpy="0 0 0"/>
      <mass value="0.35"/>
      <inertia ixx="0.00334798" ixy="0" ixz="0" iyy="0.00337089" iyz="0" izz="0.000128395"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.004" length="0.4"/></geometry>
    </visual>
    <visual>
      <origin xyz="0 0 -0.36" rpy="0 0 0"/>
      <geometry><box size="0.06 0.05 0.08"/></geometry>
    </visual>
    <collision name="shaft">
      <origin xyz="0 0 -0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.004" length="0.4"/></geometry>
    </collision>
    <collision name="carriage">
      <origin xyz="0 0 -0.36" rpy="0 0 0"/>
      <geometry><box size="0.06 0.05 0.08"/></geometry>
    </collision>
  </link>

  <joint name="tool_frame" type="fixed">
    <parent link="link3"/>
    <child link="tool"/>
    <!-- alpha3 = 51 deg: completes D-H frame {3}; origin at the instrument tip -->
    <origin xyz="0 0 0" rpy="0.8901179185171081 0 0"/>
  </joint>

  <!-- D-H frame {3} at the instrument tip. A pure frame: massless, no inertial. -->
  <link name="tool"/>

</robot>
