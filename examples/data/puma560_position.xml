<!-- PUMA 560 for MuJoCo, written for kinverse's examples/mujoco_clik.py.
     Kinematics: the standard DH table of kinverse's built-in "puma560" (Corke's Robotics
     Toolbox model, d1 = 0), each body placed by the DH transform of its joint; a 0.1 m tool
     site along the flange z axis. Masses and inertias are rough cylinders (assumed, for
     simulation only); gravity is compensated per body (gravcomp) and the joints are driven
     by position servos, as an industrial controller would track joint references. -->
<mujoco model="puma560_position">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>
  <default>
    <joint damping="2" armature="0.05"/>
    <geom type="capsule" size="0.04" rgba="0.75 0.75 0.8 1" contype="0" conaffinity="0"/>
    <position kp="4000" kv="120" forcerange="-400 400"/>
  </default>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom type="plane" size="2 2 0.1" pos="0 0 -0.7" rgba="0.3 0.3 0.35 1"/>
    <body name="link1" pos="0 0 0" quat="1 0 0 0" gravcomp="1">
      <joint name="joint1" type="hinge" axis="0 0 1" range="-2.792526803 2.792526803"/>
      <inertial pos="0 0 0" mass="4" diaginertia="0.05 0.05 0.05"/>
      <geom type="sphere" size="0.05"/>
      <body name="link2" pos="0 0 0" quat="0.7071067812 0.7071067812 0 0" gravcomp="1">
        <joint name="joint2" type="hinge" axis="0 0 1" range="-0.7853981634 3.926990817"/>
        <inertial pos="0 0 0" mass="17" diaginertia="0.05 0.05 0.05"/>
        <geom fromto="0 0 0 0.4318 0 0.15005"/>
        <body name="link3" pos="0.4318 0 0.15005" quat="1 0 0 0" gravcomp="1">
          <joint name="joint3" type="hinge" axis="0 0 1" range="-3.926990817 0.7853981634"/>
          <inertial pos="0 0 0" mass="5" diaginertia="0.05 0.05 0.05"/>
          <geom fromto="0 0 0 0.0203 0.4318 2.644012439e-17"/>
          <body name="link4" pos="0.0203 0.4318 2.644012439e-17" quat="0.7071067812 -0.7071067812 0 0" gravcomp="1">
            <joint name="joint4" type="hinge" axis="0 0 1" range="-1.919862177 2.967059728"/>
            <inertial pos="0 0 0" mass="1" diaginertia="0.05 0.05 0.05"/>
            <geom type="sphere" size="0.05"/>
            <body name="link5" pos="0 0 0" quat="0.7071067812 0.7071067812 0 0" gravcomp="1">
              <joint name="joint5" type="hinge" axis="0 0 1" range="-1.745329252 1.745329252"/>
              <inertial pos="0 0 0" mass="0.6" diaginertia="0.05 0.05 0.05"/>
              <geom type="sphere" size="0.05"/>
              <body name="link6" pos="0 0 0" quat="0.7071067812 -0.7071067812 0 0" gravcomp="1">
                <joint name="joint6" type="hinge" axis="0 0 1" range="-4.64257581 4.64257581"/>
                <inertial pos="0 0 0" mass="0.3" diaginertia="0.05 0.05 0.05"/>
                <geom fromto="0 0 0 0 0 0.1"/>
                <site name="tool" pos="0 0 0.1" size="0.01"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="joint1_servo" joint="joint1"/>
    <position name="joint2_servo" joint="joint2"/>
    <position name="joint3_servo" joint="joint3"/>
    <position name="joint4_servo" joint="joint4"/>
    <position name="joint5_servo" joint="joint5"/>
    <position name="joint6_servo" joint="joint6"/>
  </actuator>
</mujoco>
