"""A robot from a Denavit-Hartenberg table: forward kinematics, Jacobian, singularities.

The three-link planar arm of Siciliano et al. (2009), Sec. 2.9.1, written as a standard DH
table, checked against its closed form, then two DH conventions for the same arm.

Run: python examples/dh_model.py
"""

import numpy as np

import kinverse
from kinverse import DHRow, Robot

# Standard DH: A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i); q adds to theta (revolute).
a = (0.5, 0.4, 0.3)  # link lengths [m]
arm = Robot.from_dh(
    [DHRow(a=a[0], lower=-np.pi, upper=np.pi, name="shoulder"),
     DHRow(a=a[1], lower=-np.pi, upper=np.pi, name="elbow"),
     DHRow(a=a[2], lower=-np.pi, upper=np.pi, name="wrist")],
    convention="standard",
    name="planar3r",
)
q = np.array([0.3, -0.6, 0.9])
T = arm.fk(q)  # (4, 4) tool pose [m]
J = arm.jacobian(q)  # (6, 3), rows [vx vy vz wx wy wz], world frame

# Closed form: x = sum a_i cos(q_1 + ... + q_i), y = sum a_i sin(...), phi = sum q_i.
angles = np.cumsum(q)
closed = np.array([np.sum(a * np.cos(angles)), np.sum(a * np.sin(angles)), 0.0])
print("tool position [m]:", T[:3, 3].round(6), "closed form:", closed.round(6))
assert np.allclose(T[:3, 3], closed, atol=1e-12)

# The x-y rows of J at q, and the manipulability of the planar task (x, y, rz rows).
rows = (0, 1, 5)
print("J (x, y, rz rows):\n", J[list(rows)].round(4))
print("manipulability of the planar task:", round(kinverse.manipulability(J, rows), 6))

# Stretched out (q2 = q3 = 0) the arm is singular: the report names the collinear columns.
report = kinverse.singularity_report(arm, [0.3, 0.0, 0.0], rows=(0, 1))
print(report.describe(arm.joint_names))
assert report.singular

# The same arm in modified (Craig) DH: A_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i),
# with the last link length moved into the tool transform.
craig = Robot.from_dh(
    [DHRow(a=0.0), DHRow(a=a[0]), DHRow(a=a[1])],
    convention="modified",
    tool=kinverse.transforms.translation(a[2], 0.0, 0.0),
    name="planar3r-modified",
)
assert np.allclose(craig.fk(q), T, atol=1e-12)
print("modified DH gives the same pose: ok")
