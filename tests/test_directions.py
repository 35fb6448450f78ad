"""Partial targets: which task directions a configuration can move (kinverse.task_directions and the
``directions`` of a failed solve), checked against the Jacobian computed independently."""

from __future__ import annotations

import numpy as np
import pytest

from kinverse import InputError, robots, solve, task_directions
from kinverse.clik.tasks import Task
from kinverse.transforms import so3_log


def test_a_locked_joint_leaves_one_unreachable_direction_holding_the_error():
    ur5 = robots.load("ur5")
    arm = ur5.lock({5: 0.0})
    T_d = ur5.fk(np.array([0.1, -1.2, 1.4, -1.6, -1.5, 0.7]))  # needs the locked joint at 0.7
    r = solve(arm, T_d, max_restarts=20)
    assert not r.success and r.directions is not None
    d = r.directions
    assert d.rank == 5 and d.unreachable.shape == (1, 6) and not d.full_rank
    J = arm.jacobian(r.q)  # independent: the unreachable direction is orthogonal to every column
    assert np.abs(d.unreachable @ J).max() < 1e-6
    T = arm.fk(r.q)
    e = np.concatenate([T_d[:3, 3] - T[:3, 3], so3_log(T_d[:3, :3] @ T[:3, :3].T)])
    assert np.allclose(d.error, e)
    assert d.error_achieved < 1e-5 < d.error_unreachable  # what is left, no motion from q reduces
    assert abs(d.error_unreachable - np.linalg.norm(e)) < 1e-5
    assert "unreachable:" in d.describe()


def test_a_planar_arm_on_a_full_pose_reports_the_out_of_plane_directions():
    robot = robots.load("planar3r")
    T_d = robot.fk(np.array([0.3, 0.4, -0.2]))
    T_d[2, 3] += 0.1  # out of the plane
    r = solve(robot, T_d, task=Task.pose(), max_restarts=3)
    assert not r.success
    d = r.directions
    assert d.rank == 3 and len(d.unreachable) == 3
    # The plane's directions (x, y, rz) are achieved; z, rx, ry are not.
    span = d.achieved.T @ d.achieved
    assert np.allclose(np.diag(span), [1, 1, 0, 0, 0, 1], atol=1e-9)
    assert d.error_unreachable == pytest.approx(0.1, abs=1e-6)


def test_success_has_no_report_and_singular_configurations_lose_rank():
    ur5 = robots.load("ur5")
    q = np.array([0.1, -1.2, 1.4, -1.6, -1.5, 0.7])
    assert solve(ur5, ur5.fk(q)).directions is None
    d = task_directions(ur5, ur5.home, ur5.fk(ur5.home))  # home is stretched out: singular
    assert d.rank < 6 and d.error_unreachable < 1e-12
    assert d.singular_values.shape == (6,) and np.all(np.diff(d.singular_values) <= 1e-12)


def test_bad_input():
    ur5 = robots.load("ur5")
    with pytest.raises(InputError):
        task_directions(ur5, ur5.home[:3], ur5.fk(ur5.home))
    with pytest.raises(InputError):
        task_directions(ur5, ur5.home, np.zeros((4, 4)))
    with pytest.raises(InputError, match="axis"):
        task_directions(ur5, ur5.home, ur5.fk(ur5.home), Task.position_and_axis("z"))


@pytest.mark.parametrize("position_only", [False, True])
def test_failed_rows_of_a_batch_carry_the_directions_solve_gives(position_only):
    from kinverse import solve_batch

    ur5 = robots.load("ur5")
    arm = ur5.lock({5: 0.0})
    rng = np.random.default_rng(5)
    Q = rng.uniform(-2.0, 2.0, (6, 6))
    Q[::2, 5] = 0.0  # even rows reachable by the locked arm, odd rows need joint 6 away from 0
    targets = ur5.fk(Q)
    if position_only:
        targets = targets[:, :3, 3] + np.array([0.0, 0.0, 2.0]) * (np.arange(6) % 2)[:, None]  # odd rows out of reach
    given = targets.copy()
    batch = solve_batch(arm, targets, max_restarts=20)
    targets[...] = 0.0  # the batch kept its own copy of the failed targets
    assert not batch.success.all() and batch.success.any()
    for i in range(len(batch)):
        row, alone = batch[i], solve(arm, given[i], max_restarts=20, seed=int(batch.seeds[i]))
        assert row.success == alone.success
        if row.success:
            assert row.directions is None
            continue
        assert row.directions is not None and alone.directions is not None
        np.testing.assert_allclose(row.directions.error, alone.directions.error, atol=1e-12)
        assert row.directions.rank == alone.directions.rank
    last = batch[-1]
    assert (last.directions is None) == batch.success[-1]
    with pytest.raises(IndexError):
        batch[len(batch)]


def test_a_failed_solve_returns_before_working_out_its_directions_and_every_reader_sees_them(monkeypatch):
    import copy
    import dataclasses
    import pickle

    from kinverse.solve import directions as module

    ur5 = robots.load("ur5")
    arm = ur5.lock({5: 0.0})
    T_d = ur5.fk(np.array([0.1, -1.2, 1.4, -1.6, -1.5, 0.7]))
    real = module.task_directions
    calls = []
    monkeypatch.setattr(module, "task_directions", lambda *a: calls.append(a) or real(*a))
    results = [solve(arm, T_d, max_restarts=5, seed=s) for s in range(5)]
    assert not any(r.success for r in results)
    assert calls == []  # the solves returned without the report
    r = results[0]
    d = r.directions
    assert len(calls) == 1 and r.directions is d  # worked out once, then kept
    expected = real(arm, r.q, T_d)  # the report of the result's own q, worked out apart
    assert d.rank == expected.rank == 5
    np.testing.assert_array_equal(d.error, expected.error)
    np.testing.assert_array_equal(d.unreachable, expected.unreachable)
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.directions = None  # type: ignore[misc]
    # Each reader works the report out: repr, asdict, replace, copy and pickle.
    assert "directions=TaskDirections(rows=(0, 1, 2, 3, 4, 5), rank=5" in repr(results[1])
    assert dataclasses.asdict(results[2])["directions"]["rank"] == 5
    assert dataclasses.replace(results[3], time=0.0).directions.rank == 5
    assert copy.deepcopy(results[4]).directions.rank == 5
    fresh = solve(arm, T_d, max_restarts=5, seed=9)
    back = pickle.loads(pickle.dumps(fresh))
    assert type(back.__dict__["directions"]) is module.TaskDirections  # the report, not the robot
    np.testing.assert_array_equal(back.directions.error, fresh.directions.error)
    assert solve(ur5, T_d).directions is None  # a success still has none


def test_a_failed_batch_row_works_out_its_directions_when_read(monkeypatch):
    from kinverse import solve_batch
    from kinverse.solve import directions as module

    ur5 = robots.load("ur5")
    arm = ur5.lock({5: 0.0})
    T_d = ur5.fk(np.array([0.1, -1.2, 1.4, -1.6, -1.5, 0.7]))
    batch = solve_batch(arm, T_d[None], max_restarts=5)
    real = module.task_directions
    calls = []
    monkeypatch.setattr(module, "task_directions", lambda *a: calls.append(a) or real(*a))
    row = batch[0]
    assert calls == [] and not row.success
    assert row.directions.rank == 5 and len(calls) == 1
