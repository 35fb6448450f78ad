"""A robot from a URDF: the chain between two links, limits, a locked joint.

URDF joints are "fixed origin, then motion about an axis", the form kinverse uses inside,
so a URDF loads exactly. Give ``Robot.from_urdf`` a path or the XML text itself; choose the
chain with ``base_link`` and ``tip_link`` (the default tip is the single leaf link).

Run: python examples/urdf_model.py
"""

import numpy as np

import kinverse
from kinverse import Robot

URDF = """<?xml version="1.0"?>
<robot name="scara_like">
  <link name="base"/><link name="column"/><link name="arm1"/><link name="arm2"/><link name="tool"/>
  <link name="camera"/>
  <joint name="lift" type="prismatic">
    <parent link="base"/><child link="column"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="0.4" velocity="0.5" effort="100"/>
  </joint>
  <joint name="shoulder" type="revolute">
    <parent link="column"/><child link="arm1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" velocity="3" effort="50"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="arm1"/><child link="arm2"/>
    <origin xyz="0.35 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" velocity="3" effort="50"/>
  </joint>
  <joint name="flange" type="fixed">
    <parent link="arm2"/><child link="tool"/>
    <origin xyz="0.25 0 -0.05" rpy="3.14159265358979 0 0"/>
  </joint>
  <joint name="camera_mount" type="fixed">
    <parent link="arm1"/><child link="camera"/>
    <origin xyz="0.1 0 0.05" rpy="0 0 0"/>
  </joint>
</robot>
"""

# Two leaves (tool, camera): the tip must be named.
try:
    Robot.from_urdf(URDF)
except kinverse.URDFError as exc:
    print("without tip_link:", exc)

robot = Robot.from_urdf(URDF, base_link="base", tip_link="tool")
print(robot, robot.joint_names, robot.joint_kinds)
print("limits [m or rad]:", list(zip(robot.lower.tolist(), robot.upper.tolist())))

q = np.array([0.2, 0.5, -0.8])
T = robot.fk(q)
# Closed form of this SCARA: planar 2R in x-y, lift plus fixed offsets in z.
expected = [0.35 * np.cos(0.5) + 0.25 * np.cos(0.5 - 0.8), 0.35 * np.sin(0.5) + 0.25 * np.sin(0.5 - 0.8),
            0.3 + 0.2 + 0.1 - 0.05]
print("tool position [m]:", T[:3, 3].round(6))
assert np.allclose(T[:3, 3], expected, atol=1e-12)

# Lock the lift at 0.1 m: a planar 2R arm whose FK equals the original's with lift = 0.1.
planar = robot.lock({"lift": 0.1})
print(planar, planar.joint_names)
assert np.allclose(planar.fk([0.5, -0.8]), robot.fk([0.1, 0.5, -0.8]), atol=1e-12)

# The chain to the camera is a different robot from the same file.
camera = Robot.from_urdf(URDF, tip_link="camera")
print("camera chain:", camera.joint_names, "camera position:", camera.fk([0.2, 0.5])[:3, 3].round(4))
