<?xml version="1.0"?>
<!--
  PUMA 560, standard DH after P. Corke (Robotics Toolbox), with d1 = 0
  (rtb.models.DH.Puma560 uses d1 = 0.67183; this file omits that base height).
  DH rows (theta, d, a, alpha): (q1, 0, 0, pi/2) (q2, 0, 0.4318, 0)
  (q3, 0.15005, 0.0203, -pi/2) (q4, 0.4318, 0, pi/2) (q5, 0, 0, -pi/2) (q6, 0, 0, 0).
  Limits (rad): +-2.7925, +-1.9199, +-2.3562, +-4.6426, +-1.7453, +-4.6426
  (NB: rtb 1.5.0's Puma560 qlim differs: j2 [-45,225] deg, j3 [-225,45] deg, j4 [-110,170] deg).
  Limits: rtb 1.5.0 Puma560 qlim. Velocity limits unknown (rtb has no qdlim): 1.0; effort 0.
  Derivation: A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i) = M_i(q_i) F_i with
  F_i = Rz(theta_const) Tz(d_const) Tx(a) Rx(alpha) -> origin xyz=(a cos th, a sin th, d),
  rpy=(alpha, 0, th). Joint i (axis z) has origin F_(i-1); F_n is the fixed
  joint tool_joint -> link 'tool'. Kinematics only (no visuals/collisions/inertials).
-->
<robot name="puma560">
  <link name="base_link"/>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.792526803190927" upper="2.792526803190927" velocity="1.0" effort="0"/>
  </joint>
  <link name="link1"/>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.7853981633974483" upper="3.9269908169872414" velocity="1.0" effort="0"/>
  </joint>
  <link name="link2"/>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4318 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.9269908169872414" upper="0.7853981633974483" velocity="1.0" effort="0"/>
  </joint>
  <link name="link3"/>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.0203 0 0.15005" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.9198621771937625" upper="2.9670597283903604" velocity="1.0" effort="0"/>
  </joint>
  <link name="link4"/>
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0.4318" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7453292519943295" upper="1.7453292519943295" velocity="1.0" effort="0"/>
  </joint>
  <link name="link5"/>
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.642575810304916" upper="4.642575810304916" velocity="1.0" effort="0"/>
  </joint>
  <link name="link6"/>
  <joint name="tool_joint" type="fixed">
    <parent link="link6"/>
    <child link="tool"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
