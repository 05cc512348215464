<?xml version="1.0"?>
<robot name="upu5dof">
  <link name="base_link"><visual><origin xyz="0.0 0.0 -0.005" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.5773502691896258" length="0.01"/></geometry><material name="c0.5_0.5_0.5_1"><color rgba="0.5 0.5 0.5 1"/></material></visual><collision><origin xyz="0.0 0.0 -0.005" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.5773502691896258" length="0.01"/></geometry></collision></link>
  <joint name="alpha" type="revolute">
    <origin xyz="0.0 0.5773502691896258 0.0" rpy="0.0 0.0 0.0"/>
    <parent link="base_link"/>
    <child link="upu_r1_link"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-0.6" upper="0.6" effort="200000.0" velocity="0.5"/>
  </joint>
  <link name="upu_r1_link"></link>
  <joint name="upu_tilt" type="revolute">
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <parent link="upu_r1_link"/>
    <child link="upu_cylinder"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0.0" velocity="10.0"/>
  </joint>
  <link name="upu_cylinder"><visual><origin xyz="0.0 0.0 0.375" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.03" length="0.75"/></geometry><material name="c0.9_0.6_0.1_1"><color rgba="0.9 0.6 0.1 1"/></material></visual><collision><origin xyz="0.0 0.0 0.375" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.03" length="0.75"/></geometry></collision></link>
  <joint name="r2" type="prismatic">
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <parent link="upu_cylinder"/>
    <child link="upu_rod"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="1.0" upper="1.3" effort="800000.0" velocity="0.2"/>
  </joint>
  <link name="upu_rod"><visual><origin xyz="0.0 0.0 -0.325" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.02" length="0.65"/></geometry><material name="c0.9_0.6_0.1_1"><color rgba="0.9 0.6 0.1 1"/></material></visual><collision><origin xyz="0.0 0.0 -0.325" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.02" length="0.65"/></geometry></collision></link>
  <joint name="upu_r3" type="revolute">
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <parent link="upu_rod"/>
    <child link="upu_r3_link"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0.0" velocity="10.0"/>
  </joint>
  <link name="upu_r3_link"></link>
  <joint name="lambda" type="revolute">
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <parent link="upu_r3_link"/>
    <child link="upu_r4_link"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-0.6" upper="0.6" effort="500000.0" velocity="0.5"/>
  </joint>
  <link name="upu_r4_link"></link>
  <joint name="platform_fixed" type="fixed">
    <origin xyz="-0.0 -0.34641016151377546 -0.0" rpy="0.0 0.0 0.0"/>
    <parent link="upu_r4_link"/>
    <child link="platform"/>
  </joint>
  <link name="platform"><visual><origin xyz="0.0 0.0 0.005" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.34641016151377546" length="0.01"/></geometry><material name="c0.1_0.4_0.9_1"><color rgba="0.1 0.4 0.9 1"/></material></visual><collision><origin xyz="0.0 0.0 0.005" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.34641016151377546" length="0.01"/></geometry></collision><visual><origin xyz="0.0 0.0 0.07500000000000001" rpy="0.0 3.141592653589793 0.0"/><geometry><cylinder radius="0.005" length="0.05"/></geometry><material name="c0.8_0.8_0.85_1"><color rgba="0.8 0.8 0.85 1"/></material></visual><collision><origin xyz="0.0 0.0 0.07500000000000001" rpy="0.0 3.141592653589793 0.0"/><geometry><cylinder radius="0.005" length="0.05"/></geometry></collision><visual><origin xyz="0.0 0.0 0.03" rpy="0.0 3.141592653589793 0.0"/><geometry><cylinder radius="0.04" length="0.04"/></geometry><material name="c0.3_0.3_0.35_1"><color rgba="0.3 0.3 0.35 1"/></material></visual><collision><origin xyz="0.0 0.0 0.03" rpy="0.0 3.141592653589793 0.0"/><geometry><cylinder radius="0.04" length="0.04"/></geometry></collision></link>
  <joint name="sps1_x" type="revolute">
    <origin xyz="0.5 -0.2886751345948129 0.0" rpy="0.0 0.0 0.0"/>
    <parent link="base_link"/>
    <child link="sps1_ux"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0.0" velocity="10.0"/>
  </joint>
  <link name="sps1_ux"></link>
  <joint name="sps1_y" type="revolute">
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <parent link="sps1_ux"/>
    <child link="sps1_cylinder"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0.0" velocity="10.0"/>
  </joint>
  <link name="sps1_cylinder"><visual><origin xyz="0.0 0.0 0.375" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.03" length="0.75"/></geometry><material name="c0.9_0.6_0.1_1"><color rgba="0.9 0.6 0.1 1"/></material></visual><collision><origin xyz="0.0 0.0 0.375" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.03" length="0.75"/></geometry></collision></link>
  <joint name="r1" type="prismatic">
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <parent link="sps1_cylinder"/>
    <child link="sps1_rod"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="1.0" upper="1.3" effort="800000.0" velocity="0.2"/>
  </joint>
  <link name="sps1_rod"><visual><origin xyz="0.0 0.0 -0.325" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.02" length="0.65"/></geometry><material name="c0.9_0.6_0.1_1"><color rgba="0.9 0.6 0.1 1"/></material></visual><collision><origin xyz="0.0 0.0 -0.325" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.02" length="0.65"/></geometry></collision></link>
  <joint name="sps3_x" type="revolute">
    <origin xyz="-0.5 -0.2886751345948129 0.0" rpy="0.0 0.0 0.0"/>
    <parent link="base_link"/>
    <child link="sps3_ux"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0.0" velocity="10.0"/>
  </joint>
  <link name="sps3_ux"></link>
  <joint name="sps3_y" type="revolute">
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <parent link="sps3_ux"/>
    <child link="sps3_cylinder"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0.0" velocity="10.0"/>
  </joint>
  <link name="sps3_cylinder"><visual><origin xyz="0.0 0.0 0.375" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.03" length="0.75"/></geometry><material name="c0.9_0.6_0.1_1"><color rgba="0.9 0.6 0.1 1"/></material></visual><collision><origin xyz="0.0 0.0 0.375" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.03" length="0.75"/></geometry></collision></link>
  <joint name="r3" type="prismatic">
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <parent link="sps3_cylinder"/>
    <child link="sps3_rod"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="1.0" upper="1.3" effort="800000.0" velocity="0.2"/>
  </joint>
  <link name="sps3_rod"><visual><origin xyz="0.0 0.0 -0.325" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.02" length="0.65"/></geometry><material name="c0.9_0.6_0.1_1"><color rgba="0.9 0.6 0.1 1"/></material></visual><collision><origin xyz="0.0 0.0 -0.325" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.02" length="0.65"/></geometry></collision></link>
</robot>
