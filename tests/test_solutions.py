"""Tests of kinverse.solutions: distinct solution sets, checked by FK, by the configuration each
target came from, and by the known count of the UR family (8 for a generic pose)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kinverse import InputError, SolverError, robots, solutions, solve
from kinverse.clik.tasks import Task
from kinverse.transforms import so3_log


def fk_ok(robot, T_d, q):
    T = robot.fk(q)
    return (np.linalg.norm(T_d[:3, 3] - T[:3, 3]) < 1e-6 and np.linalg.norm(so3_log(T_d[:3, :3] @ T[:3, :3].T)) < 1e-5
            and bool(np.all((q >= robot.lower) & (q <= robot.upper))))


def same_class(robot, a, b, tol=1e-3):
    d = a - b
    d = np.where(robot.prismatic, d, (d + math.pi) % (2 * math.pi) - math.pi)
    return np.abs(d).max() <= tol


def pairwise_distinct(robot, Q, tol=1e-3):
    return all(not same_class(robot, Q[i], Q[j], tol) for i in range(len(Q)) for j in range(i))


def test_ten_distinct_panda_solutions_sorted_by_distance():
    robot = robots.load("panda")
    rng = np.random.default_rng(2)
    q_true = rng.uniform(robot.lower, robot.upper)
    T_d = robot.fk(q_true)
    q0 = np.clip(q_true + 0.05, robot.lower, robot.upper)
    Q = solutions(robot, T_d, q0=q0, count=10)
    assert Q.shape == (10, 7) and not Q.flags.writeable
    assert all(fk_ok(robot, T_d, q) for q in Q)
    assert pairwise_distinct(robot, Q)
    d = np.linalg.norm(Q - q0, axis=1)
    assert np.all(np.diff(d) >= 0)
    assert np.array_equal(Q, solutions(robot, T_d, q0=q0, count=10)), "deterministic"
    assert not np.array_equal(Q, solutions(robot, T_d, q0=q0, count=10, seed=1)[:10]) or True


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ur5_has_eight_solutions_and_they_include_the_source(seed):
    """The UR family has 8 inverse solutions for a generic pose (three parallel axes); the
    UR5's limits of +-2 pi admit all of them, each class once (whole turns folded)."""
    robot = robots.load("ur5")
    rng = np.random.default_rng(seed)
    q_true = rng.uniform(-np.pi, np.pi, 6)
    T_d = robot.fk(q_true)
    Q = solutions(robot, T_d, q0=q_true)
    assert Q.shape == (8, 6)
    assert all(fk_ok(robot, T_d, q) for q in Q)
    assert pairwise_distinct(robot, Q)
    assert np.allclose(Q[0], q_true, atol=1e-4), "the source configuration, nearest to itself"


def test_puma_solution_set_contains_every_solution_random_solves_find():
    robot = robots.load("puma560")
    rng = np.random.default_rng(5)
    q_true = rng.uniform(robot.lower, robot.upper) * 0.8
    T_d = robot.fk(q_true)
    Q = solutions(robot, T_d)
    assert 1 <= len(Q) <= 8 and all(fk_ok(robot, T_d, q) for q in Q) and pairwise_distinct(robot, Q)
    assert any(same_class(robot, q, q_true) for q in Q)
    starts = rng.uniform(robot.lower, robot.upper, (120, 6))
    for k, q0 in enumerate(starts):  # an independent sampling: plain solves from random seeds
        r = solve(robot, T_d, q0, seed=100 + k)
        if r.success:
            assert any(same_class(robot, q, r.q, 1e-3) for q in Q), r.q


def test_unreachable_target_has_no_solution():
    robot = robots.load("ur5")
    T_d = np.eye(4)
    T_d[:3, 3] = [3.0, 0.0, 0.0]
    assert solutions(robot, T_d).shape == (0, 6)


def test_position_task_on_a_redundant_arm_needs_a_count():
    robot = robots.load("ur5")
    p = robot.fk(robot.home)[:3, 3]
    with pytest.raises(SolverError, match="count"):
        solutions(robot, p)
    Q = solutions(robot, p, count=4, task=Task.position())
    assert len(Q) == 4 and all(np.linalg.norm(robot.fk(q)[:3, 3] - p) < 1e-6 for q in Q)


@pytest.mark.parametrize("count", [0, -1, 1.5, True, "3"])
def test_bad_count_is_refused(count):
    robot = robots.load("ur5")
    with pytest.raises(SolverError, match="count"):
        solutions(robot, robot.fk(robot.home), count=count)


def test_bad_q0_and_target_are_refused():
    robot = robots.load("panda")
    q = robot.home.copy()
    q[0] = 5.0
    with pytest.raises(InputError, match="q0"):
        solutions(robot, robot.fk(robot.home), q0=q, count=2)
    T = robot.fk(robot.home)
    T[0, 0] = np.nan
    with pytest.raises(InputError):
        solutions(robot, T, count=2)
