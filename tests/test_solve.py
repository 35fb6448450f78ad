"""Tests of kinverse.solve and kinverse.solve_batch: FK-IK-FK round trips re-checked by an
independent error computation, unreachable targets, determinism, budgets and bad input."""

from __future__ import annotations

import subprocess
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from conftest import ROBOT_NAMES
from helpers import random_q
from hypothesis import given, settings
from hypothesis import strategies as st

import kinverse
from kinverse import DHRow, InputError, Robot, SolverError, robots, solve, solve_batch
from kinverse.clik.tasks import Task
from kinverse.transforms import rot_z, so3_log

ROOT = Path(__file__).resolve().parents[1]
LIMIT_MODES = ["reject", "project"]


def pose_errors(T_d, T):
    """Position [m] and orientation [rad] error, computed with numpy (not the solver)."""
    return float(np.linalg.norm(T_d[:3, 3] - T[:3, 3])), float(np.linalg.norm(so3_log(T_d[:3, :3] @ T[:3, :3].T)))


def inside(robot, q):
    return bool(np.all((q >= robot.lower) & (q <= robot.upper)))


def two_link(a1=1.0, a2=0.5, lower2=-np.pi, upper2=np.pi):
    """A planar 2R arm with unequal links: its workspace is the annulus |a1-a2| <= r <= a1+a2."""
    return Robot.from_dh([DHRow(a=a1, lower=-np.pi, upper=np.pi), DHRow(a=a2, lower=lower2, upper=upper2)],
                         name="two-link")


# ---------------------------------------------------------------------- round trips
@pytest.mark.parametrize("joint_limits", LIMIT_MODES)
@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_pose_round_trip_every_robot(name, joint_limits):
    robot = robots.load(name)
    rng = np.random.default_rng(7)
    for q_true in random_q(robot, rng, 6):
        T_d = robot.fk(q_true)
        result = solve(robot, T_d, joint_limits=joint_limits, seed=3)
        assert result.success and result.reason == "converged", (name, result)
        p, o = pose_errors(T_d, robot.fk(result.q))
        assert p < 1e-6 and o < 1e-5
        assert abs(p - result.position_error) < 1e-9 and abs(o - result.orientation_error) < 1e-9
        assert inside(robot, result.q)
        assert result.method == "lm" and result.task.name == "pose"


CLIK_METHODS = ["pinv", "dls", "transpose", "transpose-robust"]
PLANAR_ROWS = {"planar2r": ["x", "y"], "planar3r": ["x", "y", "rz"]}


@pytest.mark.parametrize("method", CLIK_METHODS)
@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_clik_methods_converge_every_robot(name, method):
    """The CLIK schemes run off-line: the inverse family on the pose, the transpose family
    on the position (the paper's case, where it converges in hundreds of steps)."""
    robot = robots.load(name)
    rng = np.random.default_rng(21)
    if name in PLANAR_ROWS:
        task = Task.select(PLANAR_ROWS[name] if method in ("pinv", "dls") else ["x", "y"])
    else:
        task = Task.pose() if method in ("pinv", "dls") else Task.position()
    for q_true in random_q(robot, rng, 3):
        T_d = robot.fk(q_true)
        result = solve(robot, T_d, task=task, method=method, seed=4)
        assert result.success and result.method == method, (name, method, result.reason)
        T = robot.fk(result.q)
        rows = list(task.rows)
        full = np.concatenate([T_d[:3, 3] - T[:3, 3], so3_log(T_d[:3, :3] @ T[:3, :3].T)])
        assert np.abs(full[[r for r in rows if r < 3]]).max(initial=0) < 1e-6
        assert np.abs(full[[r for r in rows if r >= 3]]).max(initial=0) < 1e-5
        assert inside(robot, result.q)


@pytest.mark.parametrize("method", CLIK_METHODS)
def test_clik_methods_share_the_restart_policy(method):
    robot = robots.load("ur5")
    target = np.array([2.0, 0.0, 0.3])  # out of reach
    result = solve(robot, target, method=method, max_restarts=2, attempt_iterations=50)
    assert not result.success and result.restarts == 2 and result.iterations <= 150
    assert result.reason in ("unreachable", "iteration_budget", "joint_limits") and inside(robot, result.q)
    again = solve(robot, target, method=method, max_restarts=2, attempt_iterations=50)
    assert again.q.tobytes() == result.q.tobytes()
    at_start = solve(robot, robot.fk(robot.home), method=method)
    assert at_start.success and at_start.iterations == 0
    batch = solve_batch(robot, robot.fk(random_q(robot, np.random.default_rng(2), 3))[:, :3, 3], method=method,
                        workers=2, chunk_size=1, seed=9)
    assert batch.success.all()
    assert batch.q[1].tobytes() == solve(robot, batch_target(robot, 1), method=method, seed=10).q.tobytes()


def batch_target(robot, i):
    return robot.fk(random_q(robot, np.random.default_rng(2), 3))[i, :3, 3]


@pytest.mark.parametrize("name", ["panda", "ur5", "puma560", "stanford", "dexter", "planar3r"])
def test_position_target(name):
    robot = robots.load(name)
    rng = np.random.default_rng(11)
    for q_true in random_q(robot, rng, 5):
        p_d = robot.fk(q_true)[:3, 3]
        result = solve(robot, p_d, seed=1, task=Task.select(["x", "y"]) if name == "planar3r" else None)
        assert result.success
        rows = [0, 1] if name == "planar3r" else [0, 1, 2]
        assert np.linalg.norm(robot.fk(result.q)[rows, 3] - p_d[rows]) < 1e-6
        assert result.orientation_error == 0.0
        assert inside(robot, result.q)


def test_prismatic_joint_stays_in_its_limits():
    robot = robots.load("stanford")
    rng = np.random.default_rng(5)
    for q_true in random_q(robot, rng, 10):
        result = solve(robot, robot.fk(q_true), seed=2)
        assert result.success
        assert robot.lower[2] <= result.q[2] <= robot.upper[2]


def test_masked_and_weighted_tasks():
    robot = robots.load("panda")
    rng = np.random.default_rng(3)
    q_true = random_q(robot, rng)
    T_d = robot.fk(q_true)
    # Position plus yaw only: the rows x, y, z, rz of the pose error vanish.
    masked = Task.select(["x", "y", "z", "rz"])
    result = solve(robot, T_d, task=masked, seed=0)
    assert result.success and result.task is masked
    full = np.empty(6)
    T = robot.fk(result.q)
    full[:3] = T_d[:3, 3] - T[:3, 3]
    full[3:] = so3_log(T_d[:3, :3] @ T[:3, :3].T)
    assert np.abs(full[:3]).max() < 1e-6 and abs(full[5]) < 1e-5
    # Weighted pose: weights change the path, not the solution set.
    result = solve(robot, T_d, task=Task.pose(position_weight=2.0, orientation_weight=0.3), seed=0)
    assert result.success
    p, o = pose_errors(T_d, robot.fk(result.q))
    assert p < 1e-6 and o < 1e-5


def test_position_and_axis_task():
    robot = robots.load("ur5")
    rng = np.random.default_rng(4)
    for q_true in random_q(robot, rng, 4):
        T_d = robot.fk(q_true) @ np.block([[rot_z(0.7), np.zeros((3, 1))], [np.zeros((1, 3)), np.ones((1, 1))]])
        result = solve(robot, T_d, task=Task.position_and_axis("z"), seed=0)
        assert result.success
        T = robot.fk(result.q)
        assert np.linalg.norm(T[:3, 3] - T_d[:3, 3]) < 1e-6
        angle = np.arccos(np.clip(T[:3, 2] @ T_d[:3, 2], -1, 1))
        assert angle < 1e-4
        assert abs(angle - result.orientation_error) < 1e-6


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=6, max_size=6), st.integers(0, 2**32))
def test_fk_ik_fk_property(fractions, seed):
    robot = robots.load("puma560")
    q_true = robot.lower + np.array(fractions) * (robot.upper - robot.lower)
    T_d = robot.fk(q_true)
    result = solve(robot, T_d, seed=seed)
    assert result.success
    p, o = pose_errors(T_d, robot.fk(result.q))
    assert p < 1e-6 and o < 1e-5 and inside(robot, result.q)


def test_target_at_current_pose_takes_no_iterations():
    robot = robots.load("iiwa14")
    q0 = np.array([0.1, -0.4, 0.3, 1.2, -0.2, 0.5, 0.0])
    result = solve(robot, robot.fk(q0), q0)
    assert result.success and result.iterations == 0 and result.restarts == 0
    assert np.array_equal(result.q, q0)
    assert solve(robot, robot.fk(robot.home)).iterations == 0  # q0=None starts at home


# ---------------------------------------------------------------------- unreachable
def test_far_target_returns_closest_configuration():
    robot = robots.load("panda")
    target = np.array([3.0, 0.0, 0.5])
    result = solve(robot, target, max_restarts=20)
    assert not result.success and result.reason == "unreachable"
    assert inside(robot, result.q) and np.all(np.isfinite(result.q))
    reach = np.linalg.norm(robot.fk(result.q)[:3, 3] - target)
    assert abs(reach - result.position_error) < 1e-9
    # The closest point is the stretched arm: about |target - shoulder| - arm length away.
    assert result.position_error < np.linalg.norm(robot.fk(robot.home)[:3, 3] - target)
    assert 1.8 < result.position_error < 2.3


def test_target_in_the_workspace_hole():
    robot = two_link(1.0, 0.5)
    # Radius 0.2 lies inside the hole r < |a1 - a2| = 0.5: the closest reach is 0.3 away.
    result = solve(robot, [0.2, 0.0, 0.0], task=Task.select(["x", "y"]), max_restarts=10)
    assert not result.success and result.reason == "unreachable"
    assert result.position_error == pytest.approx(0.3, abs=1e-4)
    assert np.linalg.norm(robot.fk(result.q)[:2, 3] - [0.2, 0.0]) == pytest.approx(0.3, abs=1e-4)


def test_target_reachable_only_outside_the_limits():
    robot = two_link(1.0, 1.0, lower2=0.2, upper2=1.0)
    # Elbow angle +-2.0 reaches this point; both lie outside [0.2, 1.0].
    q_out = np.array([0.3, 2.0])
    p_d = robot.fk(q_out)[:3, 3]
    result = solve(robot, p_d, task=Task.select(["x", "y"]), max_restarts=10)
    assert not result.success and result.reason == "joint_limits"
    assert inside(robot, result.q)


# ---------------------------------------------------------------------- determinism
def _hard_targets(robot, count=12):
    rng = np.random.default_rng(99)
    return robot.fk(random_q(robot, rng, count))


def test_same_seed_same_bits_and_seeds_matter():
    robot = robots.load("panda")
    targets = _hard_targets(robot)
    first = [solve(robot, T, seed=5) for T in targets]
    second = [solve(robot, T, seed=5) for T in targets]
    for a, b in zip(first, second):
        assert a.q.tobytes() == b.q.tobytes() and a.iterations == b.iterations and a.restarts == b.restarts
    assert any(r.restarts > 0 for r in first), "no target exercised the restarts"
    other = [solve(robot, T, seed=6) for T in targets]
    assert any(a.q.tobytes() != b.q.tobytes() for a, b, in zip(first, other) if a.restarts or b.restarts)


def test_batch_matches_solve_and_ignores_workers_and_chunks():
    robot = robots.load("panda")
    targets = _hard_targets(robot, 40)
    reference = solve_batch(robot, targets, seed=17, workers=1, chunk_size=1000)
    for workers, chunk in [(2, 1), (2, 7), (3, 16), (1, 3)]:
        other = solve_batch(robot, targets, seed=17, workers=workers, chunk_size=chunk)
        for field in ("q", "success", "position_error", "orientation_error", "iterations", "restarts", "reason"):
            assert getattr(other, field).tobytes() == getattr(reference, field).tobytes(), (workers, chunk, field)
    assert np.array_equal(reference.seeds, 17 + np.arange(40, dtype=np.uint64))
    for i in (0, 13, 39):
        single = solve(robot, targets[i], seed=int(reference.seeds[i]))
        assert single.q.tobytes() == reference.q[i].tobytes()
        assert (single.iterations, single.restarts, single.reason) == (
            reference.iterations[i], reference.restarts[i], reference.reason_names[i])
        assert reference[i].q.tobytes() == single.q.tobytes()
    assert reference.success.all() and reference.success_rate == 1.0 and len(reference) == 40


def test_concurrent_solves_match_serial():
    robot = robots.load("ur5")
    targets = _hard_targets(robot, 24)
    serial = [solve(robot, T, seed=i).q.tobytes() for i, T in enumerate(targets)]
    barrier = threading.Barrier(4)

    def work(offset):
        barrier.wait()
        return [(i, solve(robot, targets[i], seed=i).q.tobytes()) for i in range(offset, 24, 4)]

    with ThreadPoolExecutor(4) as pool:
        for chunk in pool.map(work, range(4)):
            for i, q in chunk:
                assert q == serial[i]


def test_same_bits_in_another_process():
    robot = robots.load("iiwa14")
    T = _hard_targets(robot, 1)[0]
    here = solve(robot, T, seed=123).q.tobytes().hex()
    code = (
        "import numpy as np, sys; from kinverse import robots, solve; r = robots.load('iiwa14'); "
        f"T = np.array({T.tolist()!r}); print(solve(r, T, seed=123).q.tobytes().hex())"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True,
                         env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert out.stdout.strip() == here


def test_batch_positions_and_per_target_q0():
    robot = robots.load("puma560")
    rng = np.random.default_rng(8)
    Q = random_q(robot, rng, 10)
    positions = robot.fk(Q)[:, :3, 3]
    starts = random_q(robot, rng, 10)
    batch = solve_batch(robot, positions, starts, seeds=np.arange(100, 110), workers=2, chunk_size=3)
    assert batch.success.all() and batch.task.name == "position"
    assert np.abs(robot.fk(batch.q)[:, :3, 3] - positions).max() < 1e-6
    single = solve(robot, positions[4], starts[4], seed=104)
    assert single.q.tobytes() == batch.q[4].tobytes()
    assert not batch.q.flags.writeable
    empty = solve_batch(robot, np.zeros((0, 4, 4)))
    assert len(empty) == 0 and empty.q.shape == (0, 6) and empty.success_rate == 1.0


# ---------------------------------------------------------------------- budgets
def test_iteration_and_restart_budgets():
    robot = robots.load("panda")
    target = np.array([3.0, 0.0, 0.5])
    capped = solve(robot, target, max_iterations=5)
    assert capped.iterations <= 5 and capped.reason == "iteration_budget" and not capped.success
    no_restart = solve(robot, target, max_restarts=0)
    assert no_restart.restarts == 0 and no_restart.reason == "unreachable"
    zero = solve(robot, _hard_targets(robot, 1)[0], max_iterations=0)
    assert zero.iterations == 0 and zero.reason == "iteration_budget"
    assert np.array_equal(zero.q, robot.home)


def test_time_budget_is_honoured():
    robot = robots.load("panda")
    # Load the compiled kernels first: the budget counts the solve, not numba reading its cache.
    solve(robot, robot.fk(robot.home))
    solve_batch(robot, robot.fk(robot.home)[None], workers=2, chunk_size=1)
    budget = 2e-3
    result = solve(robot, [3.0, 0.0, 0.5], max_iterations=10**9, max_restarts=10**9, time_budget=budget)
    assert result.reason == "time_budget" and not result.success
    # The overrun allowance is generous: a shared machine can pause a thread for milliseconds.
    assert budget <= result.time < budget + 50e-3
    batch = solve_batch(robot, np.array([[3.0, 0.0, 0.5]] * 4), max_iterations=10**9, max_restarts=10**9,
                        time_budget=1e-3, workers=2, chunk_size=1)
    assert (batch.reason == 4).all() and np.all(batch.time < 1e-3 + 50e-3)


# ---------------------------------------------------------------------- bad input
def test_bad_targets():
    robot = robots.load("panda")
    T = robot.fk(robot.home)
    skewed = T.copy()
    skewed[0, 0] += 0.01
    nan = T.copy()
    nan[1, 3] = np.nan
    bottom = T.copy()
    bottom[3, 0] = 0.5
    for bad, words in [(skewed, "rotation"), (nan, "NaN"), (bottom, "last row"), (T[:3], "shape"),
                       (np.zeros(2), "shape"), ([np.nan, 0, 0], "NaN"), ("pose", "target")]:
        with pytest.raises(InputError, match=words):
            solve(robot, bad)
    batch = np.repeat(T[np.newaxis], 5, axis=0)
    batch[3] = skewed
    with pytest.raises(InputError, match=r"targets\[3\]"):
        solve_batch(robot, batch)
    with pytest.raises(InputError, match="shape"):
        solve_batch(robot, np.zeros((4, 4)))
    with pytest.raises(InputError, match=r"targets\[1\]"):
        solve_batch(robot, [[0.3, 0, 0.5], [np.inf, 0, 0]])


def test_bad_q0():
    robot = robots.load("panda")
    T = robot.fk(robot.home)
    with pytest.raises(InputError, match=r"shape"):
        solve(robot, T, np.zeros(6))
    with pytest.raises(InputError, match="NaN"):
        solve(robot, T, np.full(7, np.nan))
    outside = np.array(robot.home)
    outside[3] = 0.5
    with pytest.raises(InputError, match="outside the joint limits.*joint4"):
        solve(robot, T, outside)
    with pytest.raises(InputError, match=r"q0\[2\]"):
        solve_batch(robot, np.repeat(T[np.newaxis], 3, axis=0), np.array([robot.home, robot.home, outside]))


@pytest.mark.parametrize("kwargs, words", [
    ({"method": "newton"}, "valid methods are.*'lm'.*'transpose-robust'"),
    ({"position_tolerance": -1e-6}, "position_tolerance"),
    ({"orientation_tolerance": 0.0}, "orientation_tolerance"),
    ({"max_iterations": -1}, "max_iterations"),
    ({"max_restarts": 1.5}, "max_restarts"),
    ({"time_budget": -0.1}, "time_budget"),
    ({"time_budget": np.nan}, "time_budget"),
    ({"seed": -3}, "seed"),
    ({"joint_limits": "clip"}, "valid modes are"),
    ({"task": "pose"}, "Task"),
])
def test_bad_solver_parameters(kwargs, words):
    robot = robots.load("ur5")
    with pytest.raises(SolverError, match=words):
        solve(robot, robot.fk(robot.home), **kwargs)


def test_bad_batch_parameters_and_tasks():
    robot = robots.load("ur5")
    targets = robot.fk(np.zeros((3, 6)))
    for kwargs, words in [({"seeds": [1, 2]}, "seeds"), ({"seeds": [1, -2, 3]}, "non-negative"),
                          ({"workers": 0}, "workers"), ({"chunk_size": 0}, "chunk_size"),
                          ({"method": "gd"}, "valid methods")]:
        with pytest.raises(SolverError, match=words):
            solve_batch(robot, targets, **kwargs)
    with pytest.raises(SolverError, match="position"):
        solve(robot, [0.3, 0.1, 0.2], task=Task.pose())


def test_public_api():
    for name in ("solve", "solve_batch", "SolveResult", "BatchResult", "solutions", "solve_path", "PathResult",
                 "retime", "TimedPath", "task_directions", "TaskDirections"):
        assert name in kinverse.__all__ and hasattr(kinverse, name)
    result = solve(robots.load("planar2r"), robots.load("planar2r").fk([0.3, 0.4]))
    with pytest.raises(AttributeError):
        result.success = False  # frozen
    assert not result.q.flags.writeable


def test_parameter_checks_are_not_fooled_by_equal_values():
    robot = robots.load("ur5")
    T = robot.fk(robot.home)
    assert solve(robot, T, max_restarts=1, max_iterations=1).success
    for kwargs in ({"max_restarts": True}, {"max_restarts": 1.0}, {"max_iterations": 1.0}):
        with pytest.raises(SolverError):
            solve(robot, T, **kwargs)


def test_unlimited_joints():
    robot = Robot.from_dh([DHRow(a=0.5), DHRow(a=0.4), DHRow(a=0.2)], name="free-3r")
    assert np.all(np.isinf(robot.lower))
    rng = np.random.default_rng(6)
    task = Task.select(["x", "y", "rz"])
    for q_true in rng.uniform(-10, 10, (5, 3)):
        T_d = robot.fk(q_true)
        result = solve(robot, T_d, np.zeros(3), task=task, seed=1)
        assert result.success and np.all(np.isfinite(result.q))
        T = robot.fk(result.q)
        assert np.linalg.norm(T[:2, 3] - T_d[:2, 3]) < 1e-6
    far = solve(robot, [2.0, 0.0, 0.0], task=Task.select(["x", "y"]), max_restarts=3)
    assert not far.success and far.reason == "unreachable"
    assert far.position_error == pytest.approx(2.0 - 1.1, abs=1e-6)


# ---------------------------------------------------------------------- targets on the joint stops
def pinned_configurations(robot, rng, N, p=0.4):
    """Uniform within the limits, then each joint on its lower or upper limit with probability p."""
    lo, hi = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    Q = rng.uniform(lo, hi, (N, robot.dof))
    pin = rng.random((N, robot.dof)) < p
    limit = np.where(rng.random((N, robot.dof)) < 0.5, robot.lower, robot.upper)
    pin &= np.isfinite(limit)
    Q[pin] = limit[pin]
    return Q


def _example_robot_data_arm(name):
    import importlib.metadata

    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data (a test extra) is not installed")
    d = str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots"))
    path, base, tip = {"tiago": ("tiago_description/robots/tiago_no_hand.urdf", "torso_lift_link", "arm_7_link"),
                       "talos_left": ("talos_data/robots/talos_reduced.urdf", "torso_2_link", "arm_left_7_link")}[name]
    return Robot.from_urdf(f"{d}/{path}", base, tip)


@pytest.mark.parametrize("name", ["panda", "iiwa14", "puma560", "tiago", "talos_left"])
def test_targets_on_the_joint_stops_are_solved_in_the_default_mode(name):
    """Targets from configurations with joints on their limits: the clip-once-and-reject rule
    solved 74-93 % of them on the redundant arms; bounded steps must solve >= 99.5 %."""
    robot = robots.load(name) if name in ROBOT_NAMES else _example_robot_data_arm(name)
    rng = np.random.default_rng(17)
    Q = pinned_configurations(robot, rng, 200)
    assert (Q == robot.lower).any() and (Q == robot.upper).any()
    targets = robot.fk(Q)
    batch = solve_batch(robot, targets, rng.uniform(np.maximum(robot.lower, -np.pi),
                                                    np.minimum(robot.upper, np.pi), Q.shape), seed=5, workers=2)
    ok = np.zeros(len(Q), dtype=bool)
    for k in range(len(Q)):  # judged by numpy FK errors, not by the solver's claim
        p, o = pose_errors(targets[k], robot.fk(batch.q[k]))
        ok[k] = p < 1e-6 and o < 1e-5 and inside(robot, batch.q[k])
    assert np.array_equal(ok, batch.success)
    assert ok.mean() >= 0.995, (name, ok.mean(), batch.reason_names)
    # Some solutions sit exactly on a stop: the bounded steps hold joints there.
    on_stop = (batch.q == robot.lower) | (batch.q == robot.upper)
    assert on_stop.any()


# ---------------------------------------------------------------------- closest to the seed: max_jump
@pytest.mark.parametrize("name", ["panda", "ur5", "stanford"])
def test_max_jump_is_a_hard_bound(name):
    robot = robots.load(name)
    rng = np.random.default_rng(8)
    lo, hi = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    Q = rng.uniform(lo, hi, (40, robot.dof))
    ref = np.clip(Q + rng.normal(0.0, 0.15, Q.shape), robot.lower, robot.upper)
    bound = rng.uniform(0.05, 0.5, robot.dof)  # per joint
    solved = 0
    for k, T_d in enumerate(robot.fk(Q)):
        for jump in (0.3, bound):
            r = solve(robot, T_d, ref[k], max_jump=jump, seed=k)
            assert np.all(np.abs(r.q - ref[k]) <= jump), "never beyond the bound, not even by rounding"
            assert inside(robot, r.q)
            if r.success:
                solved += 1
                p, o = pose_errors(T_d, robot.fk(r.q))
                assert p < 1e-6 and o < 1e-5
            else:
                assert r.reason == "max_jump", r.reason
    assert solved >= 40  # most of the 80 have a solution within the bound (q_true is 0.15 rad away per joint)


def test_max_jump_refuses_a_far_solution_with_its_reason():
    robot = robots.load("puma560")
    q_ref = np.array([0.2, -0.5, 0.3, 0.1, 0.4, -0.2])
    T_d = robot.fk(q_ref + 0.2)
    free = solve(robot, T_d, q_ref, seed=1)
    assert free.success and np.abs(free.q - q_ref).max() > 0.1
    r = solve(robot, T_d, q_ref, max_jump=0.1, seed=1)
    assert not r.success and r.reason == "max_jump"
    assert np.abs(r.q - q_ref).max() <= 0.1
    # Per-joint: loose where the solution needs it, tight elsewhere.
    ok = solve(robot, T_d, q_ref, max_jump=np.full(6, 0.2 + 1e-9), seed=1)
    assert ok.success and np.abs(ok.q - q_ref).max() <= 0.2 + 1e-9
    p, o = pose_errors(T_d, robot.fk(ok.q))
    assert p < 1e-6 and o < 1e-5


def test_max_jump_folds_whole_turns_of_unlimited_joints():
    robot = Robot.from_dh([DHRow(a=1.0), DHRow(a=0.5)], name="unlimited")
    q_ref = np.array([3.0, 1.0])
    q_true = np.array([3.1 - 2 * np.pi, 1.1])  # the same arm as (3.1, 1.1)
    T_d = robot.fk(q_true)
    r = solve(robot, T_d, q_ref, max_jump=0.2, task=Task.select(["x", "y"]), seed=0)
    assert r.success and np.allclose(r.q, [3.1, 1.1], atol=1e-6)


@pytest.mark.parametrize("method", ["lm", "pinv"])
def test_max_jump_in_batch_matches_single_solves(method):
    robot = robots.load("ur5")
    rng = np.random.default_rng(4)
    Q = random_q(robot, rng, 8)
    ref = np.clip(Q + rng.normal(0.0, 0.08, Q.shape), robot.lower, robot.upper)
    targets = robot.fk(Q)
    batch = solve_batch(robot, targets, ref, max_jump=0.25, seed=3, method=method, workers=2, chunk_size=3)
    for i in range(len(Q)):
        single = solve(robot, targets[i], ref[i], max_jump=0.25, seed=3 + i, method=method)
        assert batch.q[i].tobytes() == single.q.tobytes() and batch.reason_names[i] == single.reason
        if batch.success[i]:
            assert np.abs(batch.q[i] - ref[i]).max() <= 0.25
    assert batch.success.sum() >= 5


@pytest.mark.parametrize("bad", [0.0, -0.1, float("nan"), [0.1, 0.2], "0.1", True])
def test_bad_max_jump_is_refused(bad):
    robot = robots.load("ur5")
    with pytest.raises(SolverError, match="max_jump"):
        solve(robot, robot.fk(robot.home), robot.home, max_jump=bad)
    with pytest.raises(SolverError, match="max_jump"):
        solve_batch(robot, robot.fk(robot.home)[None], robot.home, max_jump=bad)


def test_max_jump_needs_q0_within_the_limits():
    robot = robots.load("panda")
    q = robot.home.copy()
    q[3] = robot.upper[3] + 0.1
    with pytest.raises(InputError, match="q0"):
        solve(robot, robot.fk(robot.home), q, max_jump=0.3)


def test_a_model_with_one_array_target_is_told_how_to_pass_it(baxter):
    _, model = baxter
    pose = np.eye(4)
    with pytest.raises(InputError, match=r"kinverse.Model .*dict \{frame name: pose .*model.chain\(tip_frame\)"):
        solve(model, pose)
    with pytest.raises(InputError, match=r"kinverse.Model .*dict \{frame name: poses \(N, 4, 4\)"):
        solve_batch(model, np.tile(pose, (2, 1, 1)))
    with pytest.raises(InputError, match=r"kinverse.Model .*: take one serial chain"):
        kinverse.solve_path(model, np.tile(pose, (2, 1, 1)), model.home)
