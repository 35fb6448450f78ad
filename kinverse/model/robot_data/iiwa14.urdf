<?xml version="1.0"?>
<!--
  KUKA LBR iiwa 14 R820 (lbr_iiwa_link_0 -> lbr_iiwa_link_7), kinematics only.
  Source package: pybullet 3.2.7 (PyPI), pybullet_data
  Upstream file: pybullet_data/kuka_iiwa/model.urdf (bullet3 repository,
    data/kuka_iiwa/model.urdf; bullet3 is zlib-licensed; the file itself was
    generated from rtkg/lbr_iiwa lbr_iiwa.urdf.xacro and carries the BSD-2-Clause
    notice reproduced below).
  kinematics only: visuals, collisions and inertials removed
  Numbers copied verbatim, except the position limits: upstream writes them rounded to
  11 decimals (2.96705972839 rad), just inside the datasheet's +-170 deg, so a
  configuration at the datasheet's stop was refused. They are written here as the
  datasheet's degrees converted exactly (float64 of deg * pi / 180): A1, A3, A5 +-170 deg,
  A2, A4, A6 +-120 deg, A7 +-175 deg (KUKA, "LBR iiwa 7 R800, LBR iiwa 14 R820
  Specification", Spez LBR iiwa V7, section "Axis data": range of motion).

  Upstream license notice (retained as required; BSD-2-Clause):
  Copyright (c) 2015, Robert Krug & Todor Stoyanov, AASS Research Center,
  Orebro University, Sweden
  All rights reserved.

  Redistribution and use in source and binary forms, with or without
  modification, are permitted provided that the following conditions are
  met:

  1. Redistributions of source code must retain the above copyright notice,
     this list of conditions and the following disclaimer.

  2. Redistributions in binary form must reproduce the above copyright
     notice, this list of conditions and the following disclaimer in the
     documentation and/or other materials provided with the distribution.

  THIS SOFTWARE IS PROVIDED BY THE COPYRIGHT HOLDERS AND CONTRIBUTORS "AS
  IS" AND ANY EXPRESS OR IMPLIED WARRANTIES, INCLUDING, BUT NOT LIMITED TO,
  THE IMPLIED WARRANTIES OF MERCHANTABILITY AND FITNESS FOR A PARTICULAR
  PURPOSE ARE DISCLAIMED. IN NO EVENT SHALL THE COPYRIGHT HOLDER OR
  CONTRIBUTORS BE LIABLE FOR ANY DIRECT, INDIRECT, INCIDENTAL, SPECIAL,
  EXEMPLARY, OR CONSEQUENTIAL DAMAGES (INCLUDING, BUT NOT LIMITED TO,
  PROCUREMENT OF SUBSTITUTE GOODS OR SERVICES; LOSS OF USE, DATA, OR
  PROFITS; OR BUSINESS INTERRUPTION) HOWEVER CAUSED AND ON ANY THEORY OF
  LIABILITY, WHETHER IN CONTRACT, STRICT LIABILITY, OR TORT (INCLUDING
  NEGLIGENCE OR OTHERWISE) ARISING IN ANY WAY OUT OF THE USE OF THIS
  SOFTWARE, EVEN IF ADVISED OF THE POSSIBILITY OF SUCH DAMAGE.
-->
<robot name="lbr_iiwa">
  <link name="lbr_iiwa_link_0"/>
  <joint name="lbr_iiwa_joint_1" type="revolute">
    <parent link="lbr_iiwa_link_0"/>
    <child link="lbr_iiwa_link_1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="10" effort="300"/>
  </joint>
  <link name="lbr_iiwa_link_1"/>
  <joint name="lbr_iiwa_joint_2" type="revolute">
    <parent link="lbr_iiwa_link_1"/>
    <child link="lbr_iiwa_link_2"/>
    <origin xyz="0 0 0.2025" rpy="1.57079632679 0 3.14159265359"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" velocity="10" effort="300"/>
  </joint>
  <link name="lbr_iiwa_link_2"/>
  <joint name="lbr_iiwa_joint_3" type="revolute">
    <parent link="lbr_iiwa_link_2"/>
    <child link="lbr_iiwa_link_3"/>
    <origin xyz="0 0.2045 0" rpy="1.57079632679 0 3.14159265359"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="10" effort="300"/>
  </joint>
  <link name="lbr_iiwa_link_3"/>
  <joint name="lbr_iiwa_joint_4" type="revolute">
    <parent link="lbr_iiwa_link_3"/>
    <child link="lbr_iiwa_link_4"/>
    <origin xyz="0 0 0.2155" rpy="1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" velocity="10" effort="300"/>
  </joint>
  <link name="lbr_iiwa_link_4"/>
  <joint name="lbr_iiwa_joint_5" type="revolute">
    <parent link="lbr_iiwa_link_4"/>
    <child link="lbr_iiwa_link_5"/>
    <origin xyz="0 0.1845 0" rpy="-1.57079632679 3.14159265359 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="10" effort="300"/>
  </joint>
  <link name="lbr_iiwa_link_5"/>
  <joint name="lbr_iiwa_joint_6" type="revolute">
    <parent link="lbr_iiwa_link_5"/>
    <child link="lbr_iiwa_link_6"/>
    <origin xyz="0 0 0.2155" rpy="1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" velocity="10" effort="300"/>
  </joint>
  <link name="lbr_iiwa_link_6"/>
  <joint name="lbr_iiwa_joint_7" type="revolute">
    <parent link="lbr_iiwa_link_6"/>
    <child link="lbr_iiwa_link_7"/>
    <origin xyz="0 0.081 0" rpy="-1.57079632679 3.14159265359 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0543261909900767" upper="3.0543261909900767" velocity="10" effort="300"/>
  </joint>
  <link name="lbr_iiwa_link_7"/>
</robot>
