"""Tests of kinverse.retime: limits respected, the geometric path kept, time-optimality against the
closed-form bang-bang time of a single-joint move, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from kinverse import InputError, SolverError, retime, robots, solve_path

pytest.importorskip("toppra")


def test_limits_are_respected_and_the_path_is_kept():
    robot = robots.load("ur5")
    Q = np.linspace([0.1, -1.2, 1.4, -1.6, -1.5, 0.2], [1.6, -1.0, 1.0, -1.4, -1.3, 2.6], 50)
    timed = retime(robot, Q)
    assert np.all(np.abs(timed.qdot) <= robot.velocity_limits * (1 + 1e-3))
    assert np.all(np.abs(timed.qddot) <= timed.acceleration * (1 + 1e-3))
    assert np.allclose(timed.q[0], Q[0]) and np.allclose(timed.q[-1], Q[-1], atol=1e-6)
    assert np.allclose(timed.qdot[0], 0, atol=1e-6) and np.allclose(timed.qdot[-1], 0, atol=1e-3)
    # On the straight joint line: each sample's deviation from the line through Q[0] and Q[-1].
    d = (Q[-1] - Q[0]) / np.linalg.norm(Q[-1] - Q[0])
    rel = timed.q - Q[0]
    off_line = rel - np.outer(rel @ d, d)
    assert np.abs(off_line).max() < 1e-6
    assert np.all(np.diff(timed.t) > 0) and abs(timed.t[-1] - timed.duration) < 1e-12
    # At least one joint saturates somewhere: the timing is as fast as the limits allow.
    assert (np.abs(timed.qdot) / robot.velocity_limits).max() > 0.99


@pytest.mark.parametrize("length, v, a", [(2.0, 1.0, 2.0), (0.1, 1.0, 2.0)])
def test_single_joint_move_takes_the_bang_bang_time(length, v, a):
    """Rest to rest over L: L/v + v/a when the velocity limit is reached, else 2 sqrt(L/a)."""
    robot = robots.load("planar2r")
    Q = np.zeros((40, 2))
    Q[:, 0] = np.linspace(-0.5 * length, 0.5 * length, 40)
    timed = retime(robot, Q, velocity=v, acceleration=a, dt=1e-3, grid=400)
    optimal = length / v + v / a if length > v * v / a else 2 * np.sqrt(length / a)
    assert abs(timed.duration - optimal) < 0.02 * optimal
    assert np.abs(timed.q[:, 1]).max() < 1e-9


def test_a_solved_path_is_retimed():
    robot = robots.load("panda")
    T0 = robot.fk(robot.home)
    poses = np.tile(T0, (60, 1, 1))
    poses[:, 1, 3] += np.linspace(0.0, 0.2, 60)
    path = solve_path(robot, poses, robot.home)
    timed = retime(robot, path.q)
    assert path.continuous and timed.duration > 0
    assert np.linalg.norm(robot.fk(timed.q[-1])[:3, 3] - poses[-1, :3, 3]) < 1e-4


def test_bad_input_is_refused():
    robot = robots.load("ur5")
    Q = np.linspace(np.zeros(6), np.full(6, 0.5), 10)
    with pytest.raises(InputError, match="q_path"):
        retime(robot, Q[:, :5])
    with pytest.raises(InputError, match="does not move"):
        retime(robot, np.zeros((5, 6)))
    bad = Q.copy()
    bad[3, 0] = np.nan
    with pytest.raises(InputError):
        retime(robot, bad)
    for kwargs in ({"velocity": 0.0}, {"velocity": -1.0}, {"acceleration": [1.0, 2.0]}, {"dt": 0.0}):
        with pytest.raises(SolverError):
            retime(robot, Q, **kwargs)
    far = Q.copy()
    far[2, 1] = 10.0
    with pytest.raises(InputError, match="outside the joint limits"):
        retime(robot, far)
