<?xml version="1.0"?>
<!--
  Universal Robots UR5 (base_link -> tool0), kinematics only.
  Source package: example-robot-data 6.0.0 (PyPI, cmeel build)
  Upstream file: share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    (from ros-industrial/universal_robot ur_description, kinetic-devel)
  License of the upstream description: BSD (ur_description README in
    example-robot-data; the example-robot-data repository itself is BSD-3-Clause).
  Dropped side branches (they would be extra leaves / an extra root):
    world + world_joint (identity), base + base_link-base_fixed_joint,
    ee_link + ee_fixed_joint (ee_link hangs off wrist_3_link beside tool0).
  kinematics only: visuals, collisions and inertials removed
  (also removed: dynamics, gazebo, transmission tags). Numbers copied verbatim.
-->
<robot name="ur5">
  <link name="base_link"/>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0.0 0.0 0.089159" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.28318530718" upper="6.28318530718" velocity="3.15" effort="150.0"/>
  </joint>
  <link name="shoulder_link"/>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0.0 0.13585 0.0" rpy="0.0 1.57079632679 0.0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.28318530718" upper="6.28318530718" velocity="3.15" effort="150.0"/>
  </joint>
  <link name="upper_arm_link"/>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="0.0 -0.1197 0.425" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159265359" upper="3.14159265359" velocity="3.15" effort="150.0"/>
  </joint>
  <link name="forearm_link"/>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="0.0 0.0 0.39225" rpy="0.0 1.57079632679 0.0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.28318530718" upper="6.28318530718" velocity="3.2" effort="28.0"/>
  </joint>
  <link name="wrist_1_link"/>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0.0 0.093 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.28318530718" upper="6.28318530718" velocity="3.2" effort="28.0"/>
  </joint>
  <link name="wrist_2_link"/>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0.0 0.0 0.09465" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.28318530718" upper="6.28318530718" velocity="3.2" effort="28.0"/>
  </joint>
  <link name="wrist_3_link"/>
  <joint name="wrist_3_link-tool0_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool0"/>
    <origin xyz="0 0.0823 0" rpy="-1.57079632679 0 0"/>
  </joint>
  <link name="tool0"/>
</robot>
