<?xml version="1.0"?>
<!--
  4-joint arm (PRRR): base transform Rot_y(+pi/2) (origin of joint1, from root 'world'),
  then standard DH rows (theta, d, a, alpha, type):
  (pi/2, q1, 0, -pi/2, P) (q2, 0.5, 0, pi/2, R) (q3, 0, 0.4, 0, R) (q4, 0, 0.4, 0, R).
  Limits: q1 in [-0.5, 0.5] m, revolute +-pi. Velocity 1.0, effort 0.
  Derivation: A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i) = M_i(q_i) F_i with
  F_i = Rz(theta_const) Tz(d_const) Tx(a) Rx(alpha) -> origin xyz=(a cos th, a sin th, d),
  rpy=(alpha, 0, th). Joint i (axis z) has origin F_(i-1); F_n is the fixed
  joint tool_joint -> link 'tool'. Kinematics only (no visuals/collisions/inertials).
-->
<robot name="dexter">
  <link name="world"/>
  <joint name="joint1" type="prismatic">
    <parent link="world"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" velocity="1.0" effort="0"/>
  </joint>
  <link name="link1"/>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 1.5707963267948966"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="1.0" effort="0"/>
  </joint>
  <link name="link2"/>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 0.5" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="1.0" effort="0"/>
  </joint>
  <link name="link3"/>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="1.0" effort="0"/>
  </joint>
  <link name="link4"/>
  <joint name="tool_joint" type="fixed">
    <parent link="link4"/>
    <child link="tool"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
