"""Tests of kinverse.solve_path: continuity (every step within the bound), the source branch
followed, FK at every sample, breaks with their reasons, and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from kinverse import DHRow, InputError, Robot, SolverError, robots, solve, solve_path, trajectories
from kinverse.clik.tasks import Task
from kinverse.transforms import so3_log


def fk_ok(robot, T_d, q, rows=(0, 1, 2, 3, 4, 5)):
    T = robot.fk(q)
    e = np.concatenate([T_d[:3, 3] - T[:3, 3], so3_log(T_d[:3, :3] @ T[:3, :3].T)])[list(rows)]
    inside = np.all((q >= robot.lower) & (q <= robot.upper))
    return bool(np.abs(e[np.array(rows) < 3]).max(initial=0) < 1e-6
                and np.abs(e[np.array(rows) >= 3]).max(initial=0) < 1e-5 and inside)


def smooth_joint_path(robot, rng, N, amplitude=0.5):
    q_mid = 0.5 * (np.maximum(robot.lower, -np.pi) + np.minimum(robot.upper, np.pi))
    q0 = q_mid + rng.uniform(-0.3, 0.3, robot.dof)
    s = np.linspace(0.0, 2.0 * np.pi, N)[:, None]
    return np.clip(q0 + amplitude * np.sin(s * rng.uniform(0.5, 1.5, robot.dof) + rng.uniform(0, 1, robot.dof)),
                   robot.lower, robot.upper)


@pytest.mark.parametrize("name", ["ur5", "puma560", "stanford"])
def test_a_continuous_path_is_followed_on_its_own_branch(name):
    robot = robots.load(name)
    Q = smooth_joint_path(robot, np.random.default_rng(3), 300)
    T = robot.fk(Q)
    result = solve_path(robot, T, Q[0])
    assert result.continuous and result.breaks == ()
    assert np.all(result.steps <= result.max_step.max())
    assert np.abs(result.q - Q).max() < 1e-3, "the branch of the source path, no flip"
    assert all(fk_ok(robot, T[k], result.q[k]) for k in range(0, 300, 7))


def test_redundant_arm_path_has_no_jumps():
    robot = robots.load("panda")
    Q = smooth_joint_path(robot, np.random.default_rng(4), 400, amplitude=0.4)
    T = robot.fk(Q)
    result = solve_path(robot, T, Q[0], max_step=0.05)
    assert result.continuous
    assert np.all(result.steps <= 0.05)
    assert all(fk_ok(robot, T[k], result.q[k]) for k in range(0, 400, 9))


def test_through_the_puma_wrist_singularity_without_a_flip():
    """q5 passes through 0 (wrist singular): the path stays continuous, while per-sample
    solves from random seeds jump between wrist branches."""
    robot = robots.load("puma560")
    qa = np.array([0.3, -0.6, 0.4, 0.5, 0.4, -0.3])
    qb = np.array([0.6, -0.3, 0.2, 0.5, -0.4, -0.3])
    Q = qa + np.linspace(0.0, 1.0, 201)[:, None] * (qb - qa)
    T = robot.fk(Q)
    result = solve_path(robot, T, Q[0])
    assert result.continuous and result.steps.max() < 0.02
    assert np.abs(result.q - Q).max() < 2e-3
    rng = np.random.default_rng(0)
    independent = np.array([solve(robot, T[k], rng.uniform(robot.lower, robot.upper), seed=k).q
                            for k in range(len(T))])
    assert np.abs(np.diff(independent, axis=0)).max() > 1.0


def planar(lower1=-1.0, upper1=1.0):
    return Robot.from_dh([DHRow(a=1.0, lower=lower1, upper=upper1), DHRow(a=0.5, lower=-3.0, upper=3.0)],
                         name="planar-limited")


def test_a_branch_that_runs_into_a_joint_limit_breaks_with_the_continuation():
    robot = planar()
    task = Task.select(["x", "y"])
    q0 = np.array([0.2, -0.8])
    p0 = robot.fk(q0)[:3, 3]
    phi = np.linspace(0.0, 1.2, 121)
    c, s = np.cos(phi), np.sin(phi)
    P = np.stack([c * p0[0] - s * p0[1], s * p0[0] + c * p0[1], np.full_like(phi, p0[2])], axis=1)
    result = solve_path(robot, P, q0, task=task, t=phi)
    assert len(result.breaks) == 1
    brk = result.breaks[0]
    assert brk.reason == "joint_limit"
    assert abs(brk.time - 0.8) < 0.05 and brk.q_before[0] > 0.95
    assert brk.q_after is not None and brk.jump > result.max_step.max()
    assert np.allclose(result.q[brk.index], brk.q_after)
    assert result.success.all()
    steps = result.steps
    assert np.all(np.delete(steps, brk.index - 1) <= result.max_step.max())
    for k in range(len(P)):
        assert np.linalg.norm(robot.fk(result.q[k])[:2, 3] - P[k, :2]) < 1e-6


def test_out_of_reach_samples_break_and_the_path_resumes():
    robot = robots.load("ur5")
    q0 = np.array([0.2, -1.2, 1.3, -1.6, -1.5, 0.3])
    p0 = robot.fk(q0)[:3, 3]
    direction = p0 / np.linalg.norm(p0)
    out_and_back = np.concatenate([np.linspace(0, 1.0, 60), np.linspace(1.0, 0, 60)])
    P = p0 + out_and_back[:, None] * direction  # 1 m further out: beyond the UR5's reach, then back
    result = solve_path(robot, P, q0, task=Task.position())
    reasons = [b.reason for b in result.breaks]
    assert reasons[0] == "out_of_reach" and result.breaks[0].q_after is None
    first = result.breaks[0]
    assert first.resume is not None and first.resume > first.index
    assert not result.success[first.index:first.resume].any()
    assert result.success[first.resume:].all() and result.success[:first.index].all()
    assert not result.continuous


def test_a_coarse_path_breaks_on_the_step():
    robot = robots.load("ur5")
    qa = np.array([0.2, -1.2, 1.3, -1.6, -1.5, 0.3])
    Q = np.array([qa, qa + 0.5])
    result = solve_path(robot, robot.fk(Q), qa, max_step=0.1)
    assert [b.reason for b in result.breaks] == ["step"] and result.breaks[0].index == 1
    assert result.success.all() and np.abs(result.q[1] - Q[1]).max() < 1e-4  # the nearest solution


def test_stop_on_break_leaves_the_rest_unsolved():
    robot = robots.load("ur5")
    qa = np.array([0.2, -1.2, 1.3, -1.6, -1.5, 0.3])
    Q = np.array([qa, qa + 0.05, qa + 0.5, qa + 0.55])
    result = solve_path(robot, robot.fk(Q), qa, max_step=0.1, on_break="stop")
    assert result.success.tolist() == [True, True, True, False]


def test_trajectory_input_carries_its_times():
    robot = robots.load("panda")
    T0 = robot.fk(robot.home)
    line = trajectories.line(T0, T0 @ np.diag([1.0, 1.0, 1.0, 1.0]) + np.array(
        [[0, 0, 0, 0.1], [0, 0, 0, 0.05], [0, 0, 0, 0], [0, 0, 0, 0]]), duration=1.0, dt=0.01)
    result = solve_path(robot, line, robot.home)
    assert result.continuous and np.array_equal(result.t, line.t)


def test_bad_paths_are_refused_with_their_sample():
    robot = robots.load("ur5")
    T = robot.fk(np.tile(robot.home, (5, 1)))
    bad = T.copy()
    bad[2, 0, 3] = np.nan
    with pytest.raises(InputError, match="sample 2"):
        solve_path(robot, bad, robot.home)
    skew = T.copy()
    skew[3, :3, :3] *= 1.1
    with pytest.raises(InputError, match="sample 3"):
        solve_path(robot, skew, robot.home)
    with pytest.raises(InputError, match="duplicate"):
        solve_path(robot, T, robot.home, t=[0.0, 0.1, 0.1, 0.2, 0.3])
    with pytest.raises(InputError, match="q0"):
        solve_path(robot, T, robot.home + 10.0)
    for step in (0.0, -1.0, float("nan")):
        with pytest.raises(SolverError, match="max_jump|max_step"):
            solve_path(robot, T, robot.home, max_step=step)
    with pytest.raises(SolverError, match="on_break"):
        solve_path(robot, T, robot.home, on_break="skip")
