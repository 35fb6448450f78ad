"""kinverse's CLIK as the joint-reference generator of a MuJoCo-simulated arm, at 1 kHz.

A PUMA 560 (``examples/data/puma560_position.xml``: gravity-compensated links, a position
servo on every joint, MuJoCo's 1 ms step) follows a straight line of its tool through the
wrist singularity (q5 = 0, where the axes of joints 4 and 6 line up). Every millisecond the
singularity-robust Jacobian transpose (Eq. 2.3-2.4) takes one closed-loop step from the
previous reference and sends the new joint values to the servos; MuJoCo integrates the
dynamics. The script compares three errors along the line: the kinematic loop's own tracking
error ``p_d - f(q_ref)``, the physical one ``p_d - p_sim`` of the simulated tool, and the servo
lag ``f(q_ref) - p_sim``, and draws them (needs the ``plot`` extra) beside the smallest singular value of J.

Needs MuJoCo: ``pip install 'kinverse[mjcf]'`` (or ``pip install mujoco``).
"""

from __future__ import annotations

import os
import pathlib
import sys

import numpy as np

import kinverse
from kinverse import Task, robots, trajectories

HERE = pathlib.Path(__file__).resolve().parent
MODEL = HERE / "data" / "puma560_position.xml"
QUICK = os.environ.get("KINVERSE_EXAMPLES_QUICK") == "1"

try:
    import mujoco
except ImportError:
    sys.exit("this example needs MuJoCo: pip install mujoco")

out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "example-output")

# -- the same arm twice: MuJoCo's model, and kinverse's --------------------------------
model = mujoco.MjModel.from_xml_path(str(MODEL))
data = mujoco.MjData(model)
if hasattr(kinverse.Robot, "from_mjcf"):
    robot = kinverse.Robot.from_mjcf(MODEL, tip_link="tool")
else:  # the DH model the MJCF file was written from, with its 0.1 m tool site
    robot = robots.load("puma560").with_tool(np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.1], [0, 0, 0, 1.0]]))
site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "tool")

# The two descriptions must agree before one drives the other.
rng = np.random.default_rng(0)
for q in rng.uniform(robot.lower, robot.upper, (20, robot.dof)):
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    T = robot.fk(q)
    assert np.abs(data.site_xpos[site] - T[:3, 3]).max() < 1e-9, "MJCF and kinverse disagree on the tool position"
    assert np.abs(data.site_xmat[site].reshape(3, 3) - T[:3, :3]).max() < 1e-9

# -- a line through the wrist singularity --------------------------------------------
# The tool keeps the orientation it has at q_mid, where q5 = 0, and moves 10 cm along a line
# through that pose: at fixed orientation the wrist must pass (close to) q5 = 0 on the way.
q_mid = np.array([0.2, 0.6, -0.9, 0.5, 0.0, 0.3])
T_mid = robot.fk(q_mid)
direction = np.array([0.0, 1.0, 0.0])
p_a, p_b = T_mid[:3, 3] - 0.05 * direction, T_mid[:3, 3] + 0.05 * direction
duration = 2.0 if QUICK else 3.0
dt = model.opt.timestep  # 1 ms: one CLIK step per physics step
line = trajectories.line(p_a, p_b, duration=duration, dt=dt, orientation=T_mid[:3, :3])
task = Task.pose()
start = kinverse.solve(robot, line.poses[0], q0=q_mid, seed=0)
assert start.success, start.reason
q_a = start.q
law = kinverse.JacobianTranspose(100.0, robust=True, threshold=0.02)
loop = kinverse.ClosedLoop(robot, law, task=task, dt=dt)

# -- the 1 kHz loop: CLIK step -> servo references -> physics step ----------------------
data.qpos[:] = q_a
data.qvel[:] = 0.0
data.ctrl[:] = q_a
mujoco.mj_forward(model, data)
q_ref = q_a.copy()
N = line.poses.shape[0]
p_d = line.poses[:, :3, 3]
p_ref = np.empty((N, 3))
p_sim = np.empty((N, 3))
Q_ref = np.empty((N, robot.dof))
for k in range(N):
    _, q_ref = loop.step(q_ref, line.poses[k], line.twists[k])
    data.ctrl[:] = q_ref
    mujoco.mj_step(model, data)
    Q_ref[k] = q_ref
    p_ref[k] = robot.fk(q_ref)[:3, 3]
    p_sim[k] = data.site_xpos[site]

kinematic = np.linalg.norm(p_d - p_ref, axis=1)
physical = np.linalg.norm(p_d - p_sim, axis=1)
lag = np.linalg.norm(p_ref - p_sim, axis=1)
sigma_min = kinverse.singular_values(robot.jacobian(Q_ref))[:, -1]
closest = int(np.argmin(np.abs(Q_ref[:, 4])))
print(f"line of {np.linalg.norm(p_b - p_a) * 1000:.0f} mm at fixed orientation in {duration:g} s, "
      f"{N} steps of {dt * 1000:g} ms")
print(f"wrist: q5 from {q_a[4]:+.2f} to {Q_ref[-1, 4]:+.2f} rad, |q5| min {abs(Q_ref[closest, 4]):.4f} rad "
      f"at t = {line.t[closest]:.3f} s (j4 and j6 collinear at q5 = 0)")
print(f"kinematic error |p_d - f(q_ref)|: max {kinematic.max() * 1000:.2f} mm, final {kinematic[-1] * 1000:.2f} mm")
print(f"physical error  |p_d - p_sim|:    max {physical.max() * 1000:.2f} mm, final {physical[-1] * 1000:.2f} mm")
print(f"servo lag       |f(q_ref) - p_sim|: max {lag.max() * 1000:.2f} mm")
print(f"smallest singular value of J: min {sigma_min.min():.2e} (at the singularity), start {sigma_min[0]:.3f}")
# The servos follow the references closely, so the physics inherits the kinematic loop's
# accuracy; a gross mismatch means the references were not physically followable.
assert abs(Q_ref[closest, 4]) < 0.05, "the line should pass the wrist singularity"
assert kinematic.max() < 0.02 and lag.max() < 0.01, "tracking in physics failed"

try:
    from matplotlib.figure import Figure
except ImportError:
    print("matplotlib is not installed (pip install 'kinverse[plot]'): no figure")
else:
    out.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=(7, 5), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ax1.plot(line.t, kinematic * 1000, label="kinematic |p_d - f(q_ref)|")
    ax1.plot(line.t, physical * 1000, label="physical |p_d - p_sim| (MuJoCo)")
    ax1.plot(line.t, lag * 1000, ":", label="servo lag |f(q_ref) - p_sim|")
    ax1.set_ylabel("error [mm]")
    ax1.legend(fontsize=8)
    ax1.set_title(f"PUMA 560 through the wrist singularity: robust transpose, k = {law.gains:g}, "
                  f"eps = {law.threshold:g} m, T = 1 ms", fontsize=9)
    ax2.plot(line.t, sigma_min, label="smallest singular value of J (6 x 6)")
    ax2.plot(line.t, np.abs(Q_ref[:, 4]), "--", label="|q5| [rad] (0: joints 4 and 6 aligned)")
    ax2.set_xlabel("t [s]")
    ax2.legend(fontsize=8)
    fig.savefig(out / "mujoco_clik.png", dpi=110)
    print(f"figure: {out / 'mujoco_clik.png'}")
