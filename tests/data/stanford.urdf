<?xml version="1.0"?>
<!--
  Stanford arm (V. Scheinman), standard DH as in roboticstoolbox-python 1.5.0
  rtb.models.DH.Stanford(). DH rows (theta, d, a, alpha, type):
  (q1, 0.412, 0, -pi/2, R) (q2, 0.154, 0, pi/2, R) (-pi/2, q3, 0.0203, 0, P)
  (q4, 0, 0, -pi/2, R) (q5, 0, 0, pi/2, R) (q6, 0, 0, 0, R).
  qlim (rtb): +-170 deg for q1, q2, q4, q6; q3 in [0.3048, 1.27] m; q5 +-90 deg.
  Velocity limits unknown (rtb has no qdlim): 1.0; effort 0.
  Derivation: A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i) = M_i(q_i) F_i with
  F_i = Rz(theta_const) Tz(d_const) Tx(a) Rx(alpha) -> origin xyz=(a cos th, a sin th, d),
  rpy=(alpha, 0, th). Joint i (axis z) has origin F_(i-1); F_n is the fixed
  joint tool_joint -> link 'tool'. Kinematics only (no visuals/collisions/inertials).
-->
<robot name="stanford">
  <link name="base_link"/>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="1.0" effort="0"/>
  </joint>
  <link name="link1"/>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.412" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="1.0" effort="0"/>
  </joint>
  <link name="link2"/>
  <joint name="joint3" type="prismatic">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 0.154" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.3048" upper="1.27" velocity="1.0" effort="0"/>
  </joint>
  <link name="link3"/>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0 -0.0203 0" rpy="0 0 -1.5707963267948966"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="1.0" effort="0"/>
  </joint>
  <link name="link4"/>
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" velocity="1.0" effort="0"/>
  </joint>
  <link name="link5"/>
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="1.0" effort="0"/>
  </joint>
  <link name="link6"/>
  <joint name="tool_joint" type="fixed">
    <parent link="link6"/>
    <child link="tool"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
