<robot name="arm6">
  <!-- written by robots/arm6/make_arm6.py -->
  <link name="base_link">
    <visual><origin xyz="0 0 0.05"/><geometry><mesh filename="package://arm6_description/meshes/base.stl"/></geometry></visual>
    <collision><origin xyz="0 0 0.05"/><geometry><mesh filename="package://arm6_description/meshes/base.stl"/></geometry></collision>
  </link>
  <link name="link1">
    <inertial><origin xyz="0 0 0.1"/><mass value="3.0"/><inertia ixx="1.360000e-02" ixy="0" ixz="0" iyy="1.360000e-02" iyz="0" izz="7.200000e-03"/></inertial>
    <visual><origin xyz="0 0 0.1"/><geometry><mesh filename="package://arm6_description/meshes/link1.stl"/></geometry></visual>
    <collision name="link1_shell"><origin xyz="0 0 0.1"/><geometry><mesh filename="package://arm6_description/meshes/link1.stl"/></geometry></collision>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base_link"/><child link="link1"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="150.0" velocity="3.0"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="0 0 0.2"/><mass value="3.0"/><inertia ixx="4.250000e-02" ixy="0" ixz="0" iyy="4.250000e-02" iyz="0" izz="5.000000e-03"/></inertial>
    <visual><origin xyz="0 0 0.2"/><geometry><mesh filename="package://arm6_description/meshes/link2.stl"/></geometry></visual>
    <collision name="link2_shell"><origin xyz="0 0 0.2"/><geometry><mesh filename="package://arm6_description/meshes/link2.stl"/></geometry></collision>
  </link>
  <joint name="j2" type="revolute">
    <parent link="link1"/><child link="link2"/><origin xyz="0 0 0.2"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="150.0" velocity="3.0"/>
  </joint>
  <link name="link3">
    <inertial><origin xyz="0 0 0.175"/><mass value="2.0"/><inertia ixx="2.148333e-02" ixy="0" ixz="0" iyy="2.148333e-02" iyz="0" izz="2.133333e-03"/></inertial>
    <visual><origin xyz="0 0 0.175"/><geometry><mesh filename="package://arm6_description/meshes/link3_ascii.stl"/></geometry></visual>
    <collision name="link3_shell"><origin xyz="0 0 0.175"/><geometry><mesh filename="package://arm6_description/meshes/link3_ascii.stl"/></geometry></collision>
  </link>
  <joint name="j3" type="revolute">
    <parent link="link2"/><child link="link3"/><origin xyz="0 0 0.4"/><axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="80.0" velocity="3.0"/>
  </joint>
  <link name="link4">
    <inertial><origin xyz="0 0 0.05"/><mass value="0.8"/><inertia ixx="9.933333e-04" ixy="0" ixz="0" iyy="9.933333e-04" iyz="0" izz="6.533333e-04"/></inertial>
    <visual><origin xyz="0 0 0.05"/><geometry><mesh filename="package://arm6_description/meshes/link4.obj"/></geometry></visual>
    <collision name="link4_shell"><origin xyz="0 0 0.05"/><geometry><mesh filename="package://arm6_description/meshes/link4.obj"/></geometry></collision>
  </link>
  <joint name="j4" type="revolute">
    <parent link="link3"/><child link="link4"/><origin xyz="0 0 0.35"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="30.0" velocity="3.0"/>
  </joint>
  <link name="link5">
    <inertial><origin xyz="0 0 0.04"/><mass value="0.6"/><inertia ixx="5.000000e-04" ixy="0" ixz="0" iyy="5.000000e-04" iyz="0" izz="3.600000e-04"/></inertial>
    <visual><origin xyz="0 0 0.04"/><geometry><mesh filename="package://arm6_description/meshes/link5.dae"/></geometry></visual>
    <collision name="link5_shell"><origin xyz="0 0 0.04"/><geometry><mesh filename="package://arm6_description/meshes/link5.dae"/></geometry></collision>
  </link>
  <joint name="j5" type="revolute">
    <parent link="link4"/><child link="link5"/><origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="20.0" velocity="3.0"/>
  </joint>
  <link name="link6">
    <inertial><origin xyz="0 0 0.03"/><mass value="0.3"/><inertia ixx="1.300000e-04" ixy="0" ixz="0" iyy="1.300000e-04" iyz="0" izz="8.000000e-05"/></inertial>
    <visual><origin xyz="0 0 0.03"/><geometry><mesh filename="package://arm6_description/meshes/tool_mm.dae" scale="0.001 0.001 0.001"/></geometry></visual>
    <collision name="link6_shell"><origin xyz="0 0 0.03"/><geometry><mesh filename="package://arm6_description/meshes/tool_mm.dae" scale="0.001 0.001 0.001"/></geometry></collision>
  </link>
  <joint name="j6" type="revolute">
    <parent link="link5"/><child link="link6"/><origin xyz="0 0 0.08"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="10.0" velocity="3.0"/>
  </joint>
  <link name="tcp"/>
  <joint name="tcp_fixed" type="fixed"><parent link="link6"/><child link="tcp"/><origin xyz="0 0 0.06"/></joint>
</robot>
