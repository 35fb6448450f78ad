import math

import numpy as np
import pytest
from helpers import random_q
from hypothesis import given, settings
from hypothesis import strategies as st

from kinverse import SolverError, robots
from kinverse.clik.tasks import Task
from kinverse.transforms import so3_exp, transform

TASKS = [Task.position(), Task.pose(), Task.orientation(), Task.select(["x", "y"]),
         Task.select([0, 1, 2, 5], [1.0, 2.0, 0.5, 0.1]), Task.position_and_axis("z"),
         Task.position_and_axis("x", axis_weight=0.3)]


@pytest.mark.parametrize("task", TASKS, ids=lambda t: t.name)
def test_error_derivative_matches_task_jacobian(task, rng):
    """de/dt = xdot_d - J_task qdot, checked by finite differences along a joint motion
    and a motion of the target."""
    robot = robots.load("panda")
    q = random_q(robot, rng)
    T, J = robot.fk_jacobian(q)
    if task.axis is None and task.has_orientation:
        # The log-map error's derivative is -omega only for small errors: test near the target.
        T_d = transform(so3_exp(rng.normal(size=3) * 1e-5) @ T[:3, :3], T[:3, 3] + 0.1)
        atol = 1e-4
    else:
        T_d = robot.fk(random_q(robot, rng))
        atol = 1e-6
    qdot = rng.normal(size=7)
    twist = rng.normal(size=6)
    h = 1e-6

    def error_at(s):
        T_target = transform(so3_exp(twist[3:] * s) @ T_d[:3, :3], T_d[:3, 3] + twist[:3] * s)
        return task.error(T_target, robot.fk(q + qdot * s))

    numeric = (error_at(h) - error_at(-h)) / (2 * h)
    e, J_task, xdot = task.linearize(T_d, T, J, twist)
    np.testing.assert_allclose(e, task.error(T_d, T))
    np.testing.assert_allclose(numeric, xdot - J_task @ qdot, atol=atol)
    assert J_task.shape == (task.m, 7) and e.shape == (task.m,) and xdot.shape == (task.m,)


@given(st.floats(1e-9, math.pi - 1e-9))
@settings(max_examples=50, deadline=None)
def test_pose_error_is_the_rotation_vector(angle):
    axis = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
    R = so3_exp([0.3, 0.2, -0.1])
    T = transform(R, [0.1, 0.2, 0.3])
    T_d = transform(so3_exp(angle * axis) @ R, [0.4, 0.2, 0.0])
    e = Task.pose().error(T_d, T)
    np.testing.assert_allclose(e[:3], [0.3, 0.0, -0.3], atol=1e-15)
    np.testing.assert_allclose(e[3:], angle * axis, atol=1e-9)


def test_weights_scale_rows():
    T = np.eye(4)
    T_d = transform(np.eye(3), [1.0, 2.0, 3.0])
    task = Task.select(["x", "z"], [2.0, 0.5])
    np.testing.assert_allclose(task.error(T_d, T), [2.0, 1.5])
    _, J_task, _ = task.linearize(T_d, T, np.arange(18.0).reshape(6, 3))
    np.testing.assert_allclose(J_task, [[0, 2, 4], [3, 3.5, 4]])


def test_axis_task_ignores_rotation_about_the_axis():
    T = np.eye(4)
    T_d = transform(so3_exp([0, 0, 1.2]), [0, 0, 0])  # turned about z only
    np.testing.assert_allclose(Task.position_and_axis("z").error(T_d, T), np.zeros(6), atol=1e-15)
    assert np.linalg.norm(Task.pose().error(T_d, T)) > 1.0


@pytest.mark.parametrize(
    "build, match",
    [(lambda: Task.select(["q"]), "unknown task row"), (lambda: Task.select([7]), "indices 0-5"),
     (lambda: Task.select([0, 0]), "distinct"), (lambda: Task.select([0], [1, 2]), "weights"),
     (lambda: Task.select([0], [-1.0]), "positive"), (lambda: Task(np.zeros(6)), "at least one"),
     (lambda: Task(np.ones(5)), "6 finite"), (lambda: Task.position_and_axis("w"), "axis must be"),
     (lambda: Task(np.full(6, np.nan)), "6 finite")],
)
def test_bad_tasks(build, match):
    with pytest.raises(SolverError, match=match):
        build()


def test_task_the_robot_cannot_have():
    planar = robots.load("planar2r")
    with pytest.raises(SolverError, match=r"\['z', 'rx', 'ry'\]"):
        Task.pose().check_robot(planar)
    Task.select(["x", "y"]).check_robot(planar)
    Task.select(["x", "y", "rz"]).check_robot(planar)
    Task.pose().check_robot(robots.load("panda"))
