"""Two-stage CLIK (wrist detected from geometry, compiled against the Python step, the gain
bound) and joint velocity limits in the loop."""

from __future__ import annotations

import numpy as np
import pytest

import kinverse as kv
from kinverse import robots, stability
from kinverse import trajectories as tr
from kinverse.clik.laws import wrist_centre
from kinverse.exceptions import SolverError

PUMA = robots.load("puma560")
Q0 = np.array([0.2, 0.8, -0.6, 0.3, 0.9, 0.1])


class Python(kv.Law):
    def __init__(self, law):
        self.law = law

    def joint_velocity(self, q, J, e, xdot_d):
        return self.law.joint_velocity(q, J, e, xdot_d)

    def applied_gains(self, J):
        return self.law.applied_gains(J)

    def loop_matrix(self, J, q=None):
        return self.law.loop_matrix(J, q)


def _stage(kind, k):
    return {"transpose": lambda: kv.JacobianTranspose(k), "robust": lambda: kv.JacobianTranspose(k, robust=True),
            "pinv": lambda: kv.PseudoInverse(k), "dls": lambda: kv.DampedLeastSquares(k, damping=1e-4)}[kind]()


@pytest.mark.parametrize("name", ["puma560", "stanford"])
def test_wrist_centre_is_where_the_last_three_axes_meet(name):
    robot = robots.load(name)
    c = wrist_centre(robot)
    rng = np.random.default_rng(1)
    for q in rng.uniform(-1, 1, (5, 6)):
        T, J = robot.fk_jacobian(q)
        x = T[:3, 3] + T[:3, :3] @ c
        for i in (3, 4, 5):  # the point lies on each axis: its velocity from joint i is zero
            w, v = J[3:, i], J[:3, i]
            assert np.linalg.norm(v + np.cross(w, x - T[:3, 3])) < 1e-9


@pytest.mark.parametrize("name,match", [("ur5", "do not meet"), ("panda", "6-joint"), ("dexter", "6-joint")])
def test_robots_without_a_spherical_wrist_are_refused(name, match):
    law = kv.TwoStage(kv.PseudoInverse(1.0), kv.PseudoInverse(1.0))
    with pytest.raises(SolverError, match=match):
        kv.ClosedLoop(robots.load(name), law, kv.Task.pose())


@pytest.mark.parametrize("kinds", [("pinv", "pinv"), ("robust", "dls"), ("transpose", "robust"), ("dls", "pinv")])
def test_two_stage_compiled_matches_its_python_step_and_tracks(kinds):
    law = kv.TwoStage(_stage(kinds[0], 30.0), _stage(kinds[1], 30.0))
    loop = kv.ClosedLoop(PUMA, law, kv.Task.pose())
    assert loop.compiled
    traj = tr.line(PUMA.fk(Q0), PUMA.fk(Q0 + 0.1), 0.3, 1e-3)
    fast = kv.track(PUMA, traj, Q0, law, task=kv.Task.pose())
    slow = kv.track(PUMA, traj, Q0, Python(loop.law), task=kv.Task.pose())
    assert fast.status == "completed"
    np.testing.assert_allclose(fast.q, slow.q, atol=1e-10)
    np.testing.assert_allclose(fast.gains, slow.gains, rtol=1e-12)


@pytest.mark.parametrize("name", ["puma560", "stanford"])
def test_two_stage_converges_to_a_pose(name):
    robot = robots.load(name)
    q_star = np.array([0.3, 0.6, 0.4 if name == "stanford" else -0.5, 0.4, 0.8, -0.3])
    law = kv.TwoStage(kv.PseudoInverse(0.5), kv.PseudoInverse(0.5))
    run = kv.converge(robot, robot.fk(q_star), q_star + 0.1, law, task=kv.Task.pose(), tolerance=1e-9,
                      max_iterations=300)
    assert run.status == "converged"
    np.testing.assert_allclose(robot.fk(run.q[-1]), robot.fk(q_star), atol=1e-8)


def test_two_stage_gain_bound_is_that_of_its_stages():
    law = kv.TwoStage(kv.PseudoInverse(10.0), kv.PseudoInverse(4.0))
    assert stability.gain_bound(PUMA, Q0, 1e-3, law, kv.Task.pose()) == pytest.approx(2 / (1e-3 * 10.0))
    dt = 0.01
    c = stability.gain_bound(PUMA, Q0, dt, kv.TwoStage(kv.JacobianTranspose(1.0), kv.JacobianTranspose(1.0)),
                             kv.Task.pose())
    T_d = PUMA.fk(Q0)
    q0 = Q0 + 1e-4
    for frac, status in ((0.9, "converged"), (1.1, "diverged")):
        law = kv.TwoStage(kv.JacobianTranspose(frac * c), kv.JacobianTranspose(frac * c))
        run = kv.converge(PUMA, T_d, q0, law, dt=dt, task=kv.Task.pose(), tolerance=1e-11, max_iterations=20000,
                          limits="ignore")
        assert run.status == status


def test_two_stage_needs_the_pose_task():
    with pytest.raises(SolverError, match="Task.pose"):
        kv.ClosedLoop(PUMA, kv.TwoStage(kv.PseudoInverse(1.0), kv.PseudoInverse(1.0)), kv.Task.position())


# ---------------------------------------------------------------------- velocity limits
@pytest.mark.parametrize("policy", ["scale", "clip"])
@pytest.mark.parametrize("compiled", [True, False])
def test_velocity_limits_hold_and_are_recorded(policy, compiled):
    robot = robots.load("panda")
    law = kv.PseudoInverse(200.0) if compiled else Python(kv.PseudoInverse(200.0))
    target = robot.fk(robot.home + 0.4)
    free = kv.converge(robot, target, robot.home, law, dt=1e-3, task=kv.Task.pose(), max_iterations=200)
    run = kv.converge(robot, target, robot.home, law, dt=1e-3, task=kv.Task.pose(), max_iterations=200,
                      velocity_limits=policy)
    vmax = robot.velocity_limits
    assert np.abs(free.qdot).max(axis=0).max() > 1.5 * vmax.max()  # the limits bind
    assert np.all(np.abs(run.qdot) <= vmax * (1 + 1e-12))
    kinds = {e.kind for e in run.events}
    assert f"velocity_{'scaled' if policy == 'scale' else 'clipped'}" in kinds
    if policy == "scale":  # the direction of the free step is kept
        qd = kv.PseudoInverse(200.0).joint_velocity(robot.home, kv.Task.pose().linearize(
            target, *robot.fk_jacobian(robot.home))[1], kv.Task.pose().error(target, robot.fk(robot.home)),
            np.zeros(6))
        cos = qd @ run.qdot[0] / np.linalg.norm(qd) / np.linalg.norm(run.qdot[0])
        assert cos == pytest.approx(1.0, abs=1e-12)
        assert np.isclose(np.abs(run.qdot[0]) / vmax, 1.0).any()


def test_velocity_limits_compiled_equals_python():
    robot = robots.load("panda")
    traj = tr.line(robot.fk(robot.home), robot.fk(robot.home + 0.3), 0.2, 1e-3)
    for policy in ("scale", "clip"):
        fast = kv.track(robot, traj, robot.home, kv.JacobianTranspose(400.0), velocity_limits=policy)
        slow = kv.track(robot, traj, robot.home, Python(kv.JacobianTranspose(400.0)), velocity_limits=policy)
        np.testing.assert_allclose(fast.q, slow.q, atol=1e-10)


def test_velocity_policy_bad_values():
    with pytest.raises(SolverError, match="velocity_limits"):
        kv.ClosedLoop(PUMA, kv.PseudoInverse(1.0), velocity_limits="slow")
    unlimited = kv.Robot.from_dh([kv.DHRow(a=1.0), kv.DHRow(a=1.0)], name="free") if hasattr(kv.Robot, "from_dh") \
        else None
    if unlimited is not None and not np.all(np.isfinite(unlimited.velocity_limits)):
        with pytest.raises(SolverError, match="velocity limit"):
            kv.ClosedLoop(unlimited, kv.PseudoInverse(1.0), kv.Task.select(["x", "y"]), velocity_limits="scale")
