"""Reliability of the solvers and loops: random robots, numerical edge cases, bounds,
concurrency and determinism, and the CLI's target and path files (issue 7, second part).

Every result is re-checked independently of the solver: errors by numpy from FK
(:func:`pose_errors`), limits against ``robot.lower`` / ``robot.upper``. Budgets are small
so the file runs in well under a minute on a loaded 2-core machine; the figures of
``docs/reliability.md`` come from ``benchmarks/bench_reliability.py``.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import subprocess
import sys
import threading
import time
import tracemalloc
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import RandomDH, dh_robots, joint_values

import kinverse
from kinverse import (
    DampedLeastSquares,
    DHRow,
    JacobianTranspose,
    PseudoInverse,
    Robot,
    Task,
    cli,
    converge,
    robots,
    solve,
    solve_batch,
    track,
)
from kinverse import trajectories as tr
from kinverse.solve import METHODS, REASONS
from kinverse.transforms import rot_x, rot_y, so3_log

# The iterative methods: "analytic" solves only arms with a closed form and has no iterations
# or budgets; tests/test_analytic.py covers it.
METHODS = tuple(m for m in METHODS if m != "analytic")

ROOT = Path(__file__).resolve().parents[1]
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
# Small budgets: the point is the flag and the values, not the solve rate.
SMALL = {"max_iterations": 150, "max_restarts": 2, "time_budget": 0.5}
PUMA = robots.load("puma560")
A2, A3, D3, D4 = 0.4318, 0.0203, 0.15005, 0.4318  # the shipped standard DH table


def pose_errors(T_d, T, task=None):
    """(position [m], orientation [rad]) error norms on the task's rows, by numpy."""
    rows = (0, 1, 2, 3, 4, 5) if task is None else task.rows
    dp = (T_d[:3, 3] - T[:3, 3])[[r for r in rows if r < 3]]
    w = so3_log(T_d[:3, :3] @ T[:3, :3].T)[[r - 3 for r in rows if r >= 3]]
    return float(np.linalg.norm(dp)), float(np.linalg.norm(w))


def inside(robot, q):
    return bool(np.all((q >= robot.lower) & (q <= robot.upper)))


def assert_sound(robot, target, result, task=None, slack=1.0 + 1e-9):
    """Finite values; success exactly when the re-checked errors meet the tolerances."""
    assert np.all(np.isfinite(result.q)) and result.q.shape == (robot.dof,)
    assert math.isfinite(result.position_error) and math.isfinite(result.orientation_error)
    assert inside(robot, result.q), "a result outside the joint limits"
    assert type(result.success) is bool and type(result.iterations) is int
    assert result.reason in REASONS and (result.reason == "converged") == result.success
    T_d = target if np.shape(target) == (4, 4) else np.block([[np.eye(3), np.reshape(target, (3, 1))],
                                                               [np.zeros((1, 3)), np.ones((1, 1))]])
    task = result.task if task is None else task
    p, o = pose_errors(T_d, robot.fk(result.q), task)
    # The reported errors are those of the returned q.
    assert p == pytest.approx(result.position_error, rel=1e-6, abs=1e-12)
    assert o == pytest.approx(result.orientation_error, rel=1e-6, abs=1e-9)
    if result.success:
        assert p <= 1e-6 * slack and o <= 1e-5 * slack


def two_link(a1=1.0, a2=0.5):
    """Planar 2R arm: its workspace is the annulus |a1 - a2| <= r <= a1 + a2 (a hole r < 0.5)."""
    return Robot.from_dh([DHRow(a=a1, lower=-np.pi, upper=np.pi), DHRow(a=a2, lower=-np.pi, upper=np.pi)],
                         name="two-link")


def rotated(T, axis, angle):
    out = T.copy()
    out[:3, :3] = ({"x": rot_x, "y": rot_y}[axis])(angle) @ T[:3, :3]
    return out


# ---------------------------------------------------------------------- 1. random robots
@SETTINGS
@given(model=dh_robots(), seed=st.integers(0, 2**32 - 1), method=st.sampled_from(METHODS),
       pose=st.booleans())
def test_every_method_on_random_robots_gives_a_sound_result(model, seed, method, pose):
    robot = model.robot()
    rng = np.random.default_rng(seed)
    T = robot.fk(joint_values(model, rng))
    target = T if pose else T[:3, 3]
    q0 = joint_values(model, rng)
    result = solve(robot, target, q0, method=method, seed=seed, **SMALL)
    assert_sound(robot, target, result)
    assert result.iterations <= SMALL["max_iterations"] and result.restarts <= SMALL["max_restarts"]


@SETTINGS
@given(model=dh_robots(max_dof=12), seed=st.integers(0, 2**32 - 1), method=st.sampled_from(METHODS))
def test_batch_rows_on_random_robots_are_sound(model, seed, method):
    robot = model.robot()
    rng = np.random.default_rng(seed)
    targets = robot.fk(joint_values(model, rng, 3))
    batch = solve_batch(robot, targets, method=method, seed=seed, workers=2, max_iterations=60,
                        max_restarts=1)
    for i in range(3):
        assert_sound(robot, targets[i], batch[i])


def random_model(rng: np.random.Generator, dof: int) -> RandomDH:
    """A random DH robot drawn by numpy (for a measured rate over a fixed sample)."""
    rows = []
    for _ in range(dof):
        kind = "prismatic" if rng.random() < 0.2 else "revolute"
        rows.append((float(rng.uniform(-0.5, 0.5)), float(rng.choice([0.0, np.pi / 2, -np.pi / 2,
                                                                     rng.uniform(-np.pi, np.pi)])),
                     float(rng.uniform(-0.5, 0.5)), float(rng.uniform(-np.pi, np.pi)), kind, False))
    return RandomDH(tuple(rows), "standard", ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), ((0.0, 0.0, 0.1), (0.0, 0.0, 0.0)))


def test_round_trip_rate_of_lm_on_random_six_to_nine_joint_robots():
    """FK-IK-FK: target = f(q*) for q* within the limits; measured 100 % (60 of 60 robots)."""
    rng = np.random.default_rng(2026)
    solved = total = 0
    while total < 60:
        model = random_model(rng, int(rng.integers(6, 10)))
        robot = model.robot()
        q_true = joint_values(model, rng)
        # Non-degenerate: full pose rank at the target (else the robot is redrawn).
        if np.linalg.svd(robot.jacobian(q_true), compute_uv=False)[-1] < 1e-3:
            continue
        T_d = robot.fk(q_true)
        result = solve(robot, T_d, seed=total, time_budget=2.0)
        assert_sound(robot, T_d, result)
        solved += result.success
        total += 1
    assert solved / total >= 0.95, f"lm solved {solved} of {total} reachable targets"


CONTROLLERS = {
    "transpose": lambda: JacobianTranspose(5.0),
    "transpose-robust": lambda: JacobianTranspose(5.0, robust=True),
    "pinv": lambda: PseudoInverse(20.0),
    "dls": lambda: DampedLeastSquares(20.0, damping=1e-3),
    "dls-singular-value": lambda: DampedLeastSquares(20.0, damping=1e-2, rule="singular_value"),
}


@SETTINGS
@given(model=dh_robots(), seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(sorted(CONTROLLERS)),
       gain=st.sampled_from([1.0, 100.0, 1e4]))
def test_track_on_random_robots_is_finite_or_diverged(model, seed, kind, gain):
    """Any gain (1e4 is far past the stability bound): finite arrays, or "diverged" with a step."""
    robot = model.robot()
    rng = np.random.default_rng(seed)
    q0 = joint_values(model, rng)
    p0 = robot.fk(q0)[:3, 3]
    trajectory = tr.line(p0, p0 + rng.uniform(-0.3, 0.3, 3), 0.05, 1e-3)
    law = CONTROLLERS[kind]()
    law = type(law)(**{**{f: getattr(law, f) for f in law.__dataclass_fields__}, "gains": gain * law.gains})
    moving = robot.moving_rows
    task = Task.select([r for r in range(3) if moving[r]]) if moving[:3].any() else None
    if task is None:
        return  # a robot that cannot move its tool point (e.g. one joint on the tool axis)
    result = track(robot, trajectory, q0, law, task=task)
    for a in (result.q, result.qdot, result.error, result.error_norm, result.gains):
        assert np.all(np.isfinite(a))
    assert result.status in ("completed", "diverged")
    if result.status == "diverged":
        assert isinstance(result.diverged_at, int) and result.steps == result.diverged_at
    else:
        assert result.diverged_at is None and result.steps == len(trajectory)
    assert np.all((result.q >= robot.lower) & (result.q <= robot.upper))


# ---------------------------------------------------------------------- 2. named edge cases
def puma_singular(case):
    q3 = -0.8
    if case == "shoulder":  # the wrist centre on the q1 axis' cylinder of radius d3
        q2 = math.atan2(A2 + A3 * math.cos(q3) - D4 * math.sin(q3), A3 * math.sin(q3) + D4 * math.cos(q3))
        return np.array([0.3, q2, q3, 0.4, 0.7, -0.2]), 1
    if case == "elbow":  # the arm stretched: a3 s3 + d4 c3 = 0
        return np.array([0.3, 0.5, math.atan2(-D4, A3), 0.4, 0.7, -0.2]), 2
    return np.array([0.3, 0.5, q3, 0.4, 0.0, -0.2]), 4  # wrist: q5 = 0


@pytest.mark.parametrize("offset", [0.0, 1e-9])
@pytest.mark.parametrize("case", ["shoulder", "elbow", "wrist"])
def test_puma_singular_targets_are_solved_by_lm(case, offset):
    q, moved = puma_singular(case)
    q[moved] += offset
    # The singularity is real (rank deficit), else the test would test nothing.
    assert np.linalg.svd(PUMA.jacobian(q), compute_uv=False)[-1] < 1e-6
    T_d = PUMA.fk(q)
    # From a start away from the target, so the solver has to reach the singular pose.
    result = solve(PUMA, T_d, PUMA.home, seed=1)
    assert result.success, (result.reason, result.position_error, result.orientation_error)
    assert_sound(PUMA, T_d, result)


@pytest.mark.parametrize("method", ["pinv", "dls"])
@pytest.mark.parametrize("case", ["shoulder", "elbow", "wrist"])
def test_puma_singular_targets_with_the_clik_methods_are_sound(case, method):
    q, _ = puma_singular(case)
    T_d = PUMA.fk(q)
    q0 = np.clip(q + 0.2, PUMA.lower, PUMA.upper)
    assert_sound(PUMA, T_d, solve(PUMA, T_d, q0, method=method, max_iterations=600))


BOUNDARY_REACH = {"lm": 1e-6, "pinv": 1e-6, "dls": 1e-5, "transpose": 5e-3, "transpose-robust": 5e-3}


def test_workspace_boundary_targets():
    """The stretched 2R arm (r = a1 + a2 = 1.5 m): targets exactly on the outer boundary."""
    arm = two_link()
    xy = Task.select(["x", "y"])
    for method in METHODS:
        for target in ([1.5, 0.0, 0.0], [0.0, -1.5, 0.0]):
            result = solve(arm, target, [0.3, 0.4], task=xy, method=method, max_iterations=3000)
            assert_sound(arm, target, result)
            # Measured: lm and pinv converge (1e-6 m in 10-12 steps); dls's damping stalls at
            # 1.8e-6 m and the transpose schemes (gradient descent, J^T e -> 0 as the arm
            # stretches) at 0.5-1.7 mm after 3000 steps.
            assert result.position_error < BOUNDARY_REACH[method], (method, result)
            if method in ("lm", "pinv"):
                assert result.success


@pytest.mark.parametrize("method", METHODS)
def test_unreachable_targets_are_results_with_a_reason(method):
    arm = two_link()
    xy = Task.select(["x", "y"])
    cases = [
        (arm, [0.2, 0.0, 0.0], xy, 0.3),  # inside the hole r < 0.5: closest reach 0.3 away
        (arm, [5.0, 0.0, 0.0], xy, 3.5),  # far: the stretched arm is 3.5 away
        # Near the PUMA's base axis: the wrist centre cannot come within d3 of it.
        (PUMA, [0.0, 0.0, 0.3], Task.position(), None),
        (PUMA, [10.0, -3.0, 2.0], Task.position(), None),
    ]
    for robot, target, task, closest in cases:
        start = time.perf_counter()
        result = solve(robot, target, task=task, method=method, max_iterations=400, max_restarts=3,
                       time_budget=1.0)
        elapsed = time.perf_counter() - start
        assert not result.success and result.reason in ("unreachable", "iteration_budget", "time_budget",
                                                         "joint_limits")
        assert_sound(robot, target, result)
        assert elapsed < 3.0
        if closest is not None and method in ("lm", "pinv", "dls"):
            assert result.position_error == pytest.approx(closest, abs=1e-3)


def test_puma_cannot_bring_its_tool_near_the_base_axis_without_the_wrist():
    """The hole in the PUMA's wrist-centre workspace: lm with the wrist locked at zero is a
    4-link arm whose wrist centre stays at least d3 from the q1 axis."""
    arm = PUMA.lock({3: 0.0, 4: 0.0, 5: 0.0})
    target = np.array([0.02, 0.0, 0.2])
    result = solve(arm, target, max_restarts=20)
    assert not result.success and result.reason == "unreachable"
    assert_sound(arm, target, result)
    # No configuration puts the wrist centre nearer the axis than d3 (independent sampling).
    rng = np.random.default_rng(3)
    radii = np.linalg.norm(arm.fk(rng.uniform(arm.lower, arm.upper, (5000, 3)))[:, :2, 3], axis=1)
    assert radii.min() >= D3 - 1e-9
    assert result.position_error >= D3 - 0.02 - 1e-9


@pytest.mark.parametrize("method", METHODS)
def test_small_and_odd_robots(method):
    """A 1-joint robot, a prismatic-only robot and a 30-joint chain: reachable targets solved."""
    one = Robot.from_dh([DHRow(a=0.5, lower=-2.0, upper=2.0)], name="one")
    cartesian = Robot.from_dh([
        {"kind": "prismatic", "alpha": -math.pi / 2, "lower": -1, "upper": 1},
        {"kind": "prismatic", "alpha": -math.pi / 2, "theta": -math.pi / 2, "lower": -1, "upper": 1},
        {"kind": "prismatic", "lower": -1, "upper": 1}], name="cartesian")
    chain = Robot.from_dh([DHRow(a=0.05, alpha=(math.pi / 2 if i % 2 else 0.0), lower=-2.0, upper=2.0)
                           for i in range(30)], name="thirty")
    budget = {"max_iterations": 3000, "max_restarts": 5, "time_budget": 5.0}
    for robot, q_true, pose in ((one, [0.7], True), (cartesian, [0.3, -0.2, 0.5], True),
                                (chain, np.linspace(-0.5, 0.5, 30), method in ("lm", "pinv", "dls"))):
        T = robot.fk(q_true)
        target = T if pose else T[:3, 3]
        result = solve(robot, target, method=method, **budget)
        assert_sound(robot, target, result)
        assert result.success, (robot.name, result)


@pytest.mark.parametrize("method", METHODS)
def test_q0_at_the_joint_limits(method):
    for name in ("panda", "puma560"):
        robot = robots.load(name)
        q_true = robot.lower + 0.3 * (robot.upper - robot.lower)
        T_d = robot.fk(q_true)
        for q0 in (robot.lower.copy(), robot.upper.copy()):
            result = solve(robot, T_d, q0, method=method, max_iterations=400, max_restarts=2)
            assert_sound(robot, T_d, result)
        # Also a target whose solution has joints exactly on their limits.
        T_edge = robot.fk(robot.upper)
        result = solve(robot, T_edge, robot.home, method=method, max_iterations=400, max_restarts=2)
        assert_sound(robot, T_edge, result)
        if method == "lm":  # with its default budget (2 restarts are too few on the Panda)
            assert solve(robot, T_edge, robot.home).success


@pytest.mark.parametrize("method", ["lm", "pinv", "dls"])
@pytest.mark.parametrize("axis", ["x", "y"])
def test_half_turn_orientation_error(method, axis):
    """Target = f(q0) turned by pi about a world axis through the tool: log(R) at its branch cut."""
    robot = robots.load("panda")
    q0 = np.array([0.2, -0.3, 0.1, -1.8, 0.1, 1.6, 0.3])
    T_d = rotated(robot.fk(q0), axis, math.pi)
    T_d[:3, 3] = robot.fk(q0)[:3, 3]
    result = solve(robot, T_d, q0, method=method, max_iterations=2000)
    assert_sound(robot, T_d, result)
    assert result.success, result


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("name", ["puma560", "panda", "planar2r"])
def test_target_equal_to_the_current_pose_takes_zero_iterations(method, name):
    robot = robots.load(name)
    q0 = robot.lower + 0.4 * (robot.upper - robot.lower)
    T = robot.fk(q0)
    task = Task.select(["x", "y"]) if name == "planar2r" else None
    target = T[:3, 3] if name == "planar2r" else T
    result = solve(robot, target, q0, method=method, task=task)
    assert result.success and result.iterations == 0 and result.restarts == 0
    assert np.array_equal(result.q, q0)


# ---------------------------------------------------------------------- 3. bounds
@pytest.mark.parametrize("method", METHODS)
def test_iteration_budget_is_exact(method):
    robot = robots.load("ur5")
    for budget in (1, 7, 50):
        result = solve(robot, [3.0, 1.0, 0.0], method=method, max_iterations=budget, max_restarts=100)
        assert result.iterations <= budget
        assert_sound(robot, [3.0, 1.0, 0.0], result)
    result = solve(robot, [3.0, 1.0, 0.0], method=method, max_iterations=10**6, max_restarts=3)
    assert result.restarts <= 3


@pytest.mark.parametrize("method", METHODS)
def test_time_budget_overrun_is_small(method):
    """Budget 1 ms on unreachable targets; the overrun is measured in the benchmark (docs)."""
    robot = robots.load("panda")
    calls = 40 if method == "lm" else 8
    solve(robot, [3.0, 0.0, 0.0], method=method, time_budget=1e-3)  # loads the kernels: not the budget's time
    overruns = []
    for i in range(calls):
        start = time.perf_counter()
        result = solve(robot, [3.0, 0.0, float(i) / calls], method=method, time_budget=1e-3,
                       max_iterations=10**9, max_restarts=10**6, seed=i)
        overruns.append(time.perf_counter() - start - 1e-3)
        assert result.reason == "time_budget" and not result.success
        assert_sound(robot, [3.0, 0.0, float(i) / calls], result)
    # Generous: a loaded 2-core machine; the benchmark's p99 is a fraction of a millisecond.
    assert max(overruns) < 0.05, max(overruns)


def test_converge_honours_its_budgets():
    robot = robots.load("panda")
    far = np.eye(4)
    far[:3, 3] = [3.0, 0.0, 0.5]
    for law in (JacobianTranspose(0.1), PseudoInverse(0.5), DampedLeastSquares(0.5)):
        run = converge(robot, far, robot.home, law, max_iterations=37, divergence=1e6)
        assert run.status == "max_iterations" and run.steps == 38
        start = time.perf_counter()
        run = converge(robot, far, robot.home, law, max_iterations=10**7, time_budget=0.01, divergence=1e6)
        assert run.status == "time_budget" and time.perf_counter() - start < 0.5
        assert np.all(np.isfinite(run.q))


def test_batch_memory_grows_no_more_than_its_outputs():
    """1,000,000 targets are in the benchmark; here 200,000 vs 20,000 (each solved in zero
    iterations: the point is the batch's bookkeeping, not the solver)."""
    robot = robots.load("planar2r")
    task = Task.select(["x", "y"])
    p = robot.fk(robot.home)[:3, 3]
    peaks = {}
    for N in (20_000, 200_000):
        targets = np.broadcast_to(p, (N, 3)).copy()
        solve_batch(robot, targets[:10], task=task, workers=2)  # compile / warm up outside the trace
        tracemalloc.start()
        base = tracemalloc.get_traced_memory()[0]
        result = solve_batch(robot, targets, task=task, workers=2)
        peaks[N] = tracemalloc.get_traced_memory()[1] - base
        tracemalloc.stop()
        assert result.success.all()
        outputs = sum(getattr(result, f).nbytes for f in ("q", "success", "position_error", "orientation_error",
                                                          "iterations", "restarts", "reason", "time", "seeds"))
        del result
    per_target = (peaks[200_000] - peaks[20_000]) / 180_000
    out_per_target = outputs / 200_000
    # Outputs and the stats rows they are cut from (6 floats): nothing else scales with N.
    assert per_target <= out_per_target + 6 * 8 + 8, (per_target, out_per_target)


# ---------------------------------------------------------------------- 4. concurrency, determinism
def _jobs():
    rng = np.random.default_rng(5)
    random_robot = random_model(rng, 7).robot()
    jobs = []
    for robot in (robots.load("ur5"), robots.load("panda"), random_robot):
        targets = robot.fk(rng.uniform(np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi),
                                       (6, robot.dof)))
        for method in ("lm", "pinv", "dls", "transpose-robust"):
            jobs.append((robot, targets, method))
    return jobs


def _run_job(job):
    robot, targets, method = job
    budget = {"max_iterations": 300, "max_restarts": 3}
    singles = [solve(robot, targets[i], method=method, seed=10 + i, **budget) for i in range(2)]
    batch = solve_batch(robot, targets, method=method, seed=10, workers=2, chunk_size=2, **budget)
    return b"".join([s.q.tobytes() + np.float64([s.position_error, s.orientation_error, s.iterations]).tobytes()
                     for s in singles] + [batch.q.tobytes(), batch.iterations.tobytes(), batch.reason.tobytes(),
                                          batch.position_error.tobytes()])


def test_threads_give_the_bits_of_serial_calls():
    jobs = _jobs()
    serial = [_run_job(j) for j in jobs]
    barrier = threading.Barrier(6)

    def work(offset):
        barrier.wait()
        return [(i, _run_job(jobs[i])) for i in range(offset, len(jobs), 6)]

    with ThreadPoolExecutor(6) as pool:
        for chunk in pool.map(work, range(6)):
            for i, bits in chunk:
                assert bits == serial[i], f"job {i} ({jobs[i][2]}) differs under threads"
    # And the batch equals solve row by row.
    robot, targets, _ = jobs[0]
    batch = solve_batch(robot, targets, method="pinv", seed=3, max_iterations=300, max_restarts=3)
    for i in range(len(targets)):
        single = solve(robot, targets[i], method="pinv", seed=3 + i, max_iterations=300, max_restarts=3)
        assert single.q.tobytes() == batch.q[i].tobytes()


def digest() -> str:
    """SHA-256 of batch results (three methods, two robots) and of two track records."""
    h = hashlib.sha256()
    for name in ("ur5", "panda"):
        robot = robots.load(name)
        rng = np.random.default_rng(11)
        T = robot.fk(rng.uniform(np.maximum(robot.lower, -3), np.minimum(robot.upper, 3), (8, robot.dof)))
        for method in ("lm", "dls", "transpose-robust"):
            b = solve_batch(robot, T, method=method, seed=7, workers=2, max_iterations=300, max_restarts=3)
            for a in (b.q, b.iterations, b.position_error):
                h.update(a.tobytes())
        p = robot.fk(robot.home)[:3, 3]
        line = tr.line(p, p + [0.1, -0.1, 0.05], 0.3, 1e-3)
        for law in (JacobianTranspose(20.0, robust=True), DampedLeastSquares(30.0, rule="singular_value")):
            run = track(robot, line, robot.home, law)
            h.update(run.q.tobytes())
            h.update(run.error.tobytes())
    return h.hexdigest()


def test_same_bits_across_processes_and_hash_seeds():
    code = "import sys; sys.path[:0] = ['tests']; from test_reliability_solvers import digest; print(digest())"
    digests = {digest()}
    for hash_seed in ("0", "12345"):
        out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True,
                             env={"PYTHONPATH": str(ROOT), "PATH": os.environ.get("PATH", "/usr/bin"),
                                  "PYTHONHASHSEED": hash_seed, "HOME": os.environ.get("HOME", "/tmp")})
        digests.add(out.stdout.strip().splitlines()[-1])
    assert len(digests) == 1, digests


def test_track_is_deterministic_under_threads():
    robot = robots.load("puma560")
    p = robot.fk(robot.home)[:3, 3]
    line = tr.line(p, p + [0.15, 0.1, -0.1], 0.5, 1e-3)
    laws = [JacobianTranspose(30.0, robust=True), PseudoInverse(40.0), DampedLeastSquares(40.0)]
    serial = [track(robot, line, robot.home, law).q.tobytes() for law in laws]
    with ThreadPoolExecutor(6) as pool:
        results = list(pool.map(lambda k: track(robot, line, robot.home, laws[k % 3]).q.tobytes(), range(12)))
    for k, bits in enumerate(results):
        assert bits == serial[k % 3]


# ---------------------------------------------------------------------- 6. CLI target and path files
def run_cli(capsys, *argv):
    code = cli.main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def assert_one_line_error(code, err, *fragments):
    assert code == 2, err
    assert err.startswith("error:") and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    for f in fragments:
        assert f in err, err


@pytest.mark.parametrize("argv, fragment", [
    (["--xyz", "nan", "0", "0"], "finite"),
    (["--xyz", "1e400", "0", "0"], "finite"),
    (["--xyz", "0.4", "0"], "expected 3"),
    (["--xyz", "0.4", "0", "0.2", "--quat", "0", "0", "0", "0"], "unit norm"),
    (["--xyz", "0.4", "0", "0.2", "--quat", "1", "0", "0", "nan"], "finite"),
    (["--xyz", "0.4", "0", "0.2", "--matrix", *["0"] * 16], "matrix"),
    (["--xyz", "0.4", "0", "0.2", "--rpy", "0", "0"], "expected 3"),
    (["--xyz", "0.4", "0", "0.2", "--q0", "0", "0"], "q0"),
    (["--xyz", "0.4", "0", "0.2", "--q0", *["9"] * 7], "limits"),
    (["--xyz", "0.4", "0", "0.2", "--method", "magic"], "magic"),
    (["--xyz", "0.4", "0", "0.2", "--tolerance", "0"], "positive"),
    (["--xyz", "0.4", "0", "0.2", "--time-budget", "-1"], "positive"),
])
def test_ik_bad_targets_exit_2_with_one_line(capsys, argv, fragment):
    code, _, err = run_cli(capsys, "ik", "panda", *argv)
    assert_one_line_error(code, err)
    assert fragment.lower() in err.lower(), err


def test_ik_huge_and_unreachable_targets_exit_1_with_a_reason(capsys):
    for xyz in (["1e6", "0", "0"], ["0", "0", "-50"]):
        code, out, err = run_cli(capsys, "ik", "panda", "--json", "--xyz", *xyz, "--position-only",
                                 "--max-restarts", "2")
        assert code == 1, err
        summary = json.loads(out)
        assert summary["success"] is False and summary["reason"]
        assert all(math.isfinite(v) for v in summary["q"])


PATHS = {
    "huge-span.csv": ("t,x,y,z\n0,0.3,0.1,0.4\n9e6,0.3,0.1,0.4\n", "steps"),
    "negative-then-back.csv": ("t,x,y,z\n-1,0.3,0.1,0.4\n0,0.3,0.1,0.4\n-0.5,0.3,0.1,0.4\n", "strictly increase"),
    "header-only.csv": ("t,x,y,z\n", "at least two samples"),
    "no-header.csv": ("0,0.3,0.1,0.4\n1,0.3,0.1,0.4\n", "columns must be"),
    "nul.csv": ("t,x,y,z\n0,0.3,0.1,0.4\n1,0.3,\x00,0.4\n", "path file"),
    "far.csv": ("t,x,y,z\n0,50,0,0\n1,60,0,0\n", "no start configuration"),
    "empty-list.json": ("[]", "JSON list of objects"),
    "null.json": ("null", "path file"),
    "huge-number.json": ('[{"t": 0, "x": 0.3, "y": 0.1, "z": 0.4}, {"t": 1, "x": 1e300, "y": 0, "z": 0}]', "beyond"),
    "neg-time.json": ('[{"t": 1, "x": 0.3, "y": 0.1, "z": 0.4}, {"t": 0, "x": 0.3, "y": 0.1, "z": 0.4}]',
                      "strictly increase"),
    "inf-time.json": ('[{"t": 0, "x": 0.3, "y": 0.1, "z": 0.4}, {"t": Infinity, "x": 0.3, "y": 0.1, "z": 0.4}]',
                      "non-finite t"),
    "quat-zero.csv": ("t,x,y,z,qw,qx,qy,qz\n0,0.3,0.1,0.4,0,0,0,0\n1,0.3,0.1,0.4,1,0,0,0\n", "quaternion"),
}


# CLI defects found here are kept visible as strict xfails, so a fix shows up as a failure
# until the entry is removed (docs/reliability.md).
CLI_GAPS: dict[str, str] = {}  # fixed: the --out folder was created before the path was checked


def _path_cases():
    for name in sorted(PATHS):
        marks = pytest.mark.xfail(strict=True, reason=CLI_GAPS[name]) if name in CLI_GAPS else ()
        yield pytest.param(name, id=name, marks=marks)


@pytest.mark.parametrize("name", list(_path_cases()))
def test_track_refuses_bad_path_files_in_one_line(capsys, tmp_path, name):
    text, fragment = PATHS[name]
    (tmp_path / name).write_text(text)
    out = tmp_path / "out"
    start = time.perf_counter()
    code, _, err = run_cli(capsys, "track", "panda", "--path", tmp_path / name, "--out", out, "--no-plots")
    assert time.perf_counter() - start < 20.0
    assert_one_line_error(code, err)
    assert fragment.lower() in err.lower(), err
    assert not out.exists(), "bad input, yet the output folder was created"


def test_track_path_shorter_than_one_step_names_the_file_and_dt(capsys, tmp_path):
    (tmp_path / "tiny.csv").write_text("t,x,y,z\n0,0.3,0.1,0.4\n1e-300,0.3,0.1,0.4\n")
    code, _, err = run_cli(capsys, "track", "panda", "--path", tmp_path / "tiny.csv", "--out", tmp_path / "o",
                           "--no-plots")
    assert_one_line_error(code, err)
    assert "path file" in err and "--dt" in err, err


def test_track_accepts_a_crlf_path_file(capsys, tmp_path):
    path = tmp_path / "path.csv"
    path.write_bytes(b"t,x,y,z\r\n0,0.3,0.1,0.4\r\n0.2,0.32,0.1,0.4\r\n")
    code, _, err = run_cli(capsys, "track", "panda", "--path", path, "--out", tmp_path / "o", "--no-plots",
                           "--controller", "pinv")
    assert code in (0, 1) and "Traceback" not in err, err


def test_track_accepts_a_bom_and_crlf_path_file(capsys, tmp_path):
    path = tmp_path / "path.csv"
    path.write_bytes("\ufefft,x,y,z\r\n0,0.3,0.1,0.4\r\n0.2,0.32,0.1,0.4\r\n".encode("utf-8"))
    code, _, err = run_cli(capsys, "track", "panda", "--path", path, "--out", tmp_path / "o", "--no-plots",
                           "--controller", "pinv")
    assert code in (0, 1), err
    assert "Traceback" not in err


@pytest.mark.parametrize("method", ["transpose", "transpose-robust", "pinv", "dls"])
def test_clik_methods_count_the_rows_the_robot_cannot_move(method):
    """A 1-joint arm in the x-y plane: its pose target off the plane is unreachable (not an
    error), and an orientation-only target of a prismatic robot is judged at q0."""
    one = Robot.from_dh([DHRow(a=0.5, lower=-2.0, upper=2.0)], name="one")
    T = one.fk([0.7])
    T[2, 3] += 0.1
    result = solve(one, T, method=method, max_iterations=300, max_restarts=2)
    assert not result.success and result.reason == "unreachable"
    assert result.position_error == pytest.approx(0.1, abs=1e-6)
    assert_sound(one, T, result)
    slide = Robot.from_dh([{"kind": "prismatic", "lower": -1, "upper": 1}], name="slide")
    turned = rotated(slide.fk([0.2]), "x", 0.5)
    for target, success in ((slide.fk([0.2]), True), (turned, False)):
        result = solve(slide, target, [0.4], task=Task.orientation(), method=method)
        assert result.success is success and result.iterations == 0
        assert result.orientation_error == pytest.approx(0.0 if success else 0.5, abs=1e-12)


_ORDER_SCRIPT = """
import hashlib, sys
import numpy as np
import kinverse
from kinverse import robots

def joint(name, parent, child, extra=""):
    return (f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
            '<origin xyz="0.05 0.02 0.3" rpy="0.3 0.2 0.1"/><axis xyz="0 1 0"/>'
            f'<limit lower="-2" upper="2" velocity="2" effort="1"/>{extra}</joint>')

mimic = kinverse.Robot.from_urdf('<robot name="m">' + "".join(f'<link name="{c}"/>' for c in "abcdefg")
                                 + joint("j1", "a", "b") + joint("j2", "b", "c") + joint("j3", "c", "d")
                                 + joint("j4", "d", "e", '<mimic joint="j2" multiplier="0.5" offset="0.1"/>')
                                 + joint("j5", "e", "f") + joint("j6", "f", "g") + "</robot>")
digest = hashlib.sha256()
for robot in (robots.load("panda"), mimic):  # the plain and the coupled (mimic) chain layouts
    Q = np.random.default_rng(3).uniform(robot.lower, robot.upper, (60, robot.dof))
    T = robot.fk(Q)
    if sys.argv[1] == "jacobian-first":
        robot.jacobian(Q[0])  # loads the stand-alone FK + Jacobian kernel before the solver's
    q = np.array([kinverse.solve(robot, T[i], seed=i).q for i in range(60)])
    line = kinverse.trajectories.line(T[0][:3, 3], T[0][:3, 3] + 0.1, duration=0.5, dt=1e-3)
    run = kinverse.track(robot, line, Q[0], kinverse.JacobianTranspose(20.0, robust=True))
    digest.update(q.tobytes() + run.q.tobytes())
print(digest.hexdigest())
"""


def test_results_do_not_depend_on_which_kernels_ran_before():
    """numba resolves a kernel called by another kernel to whichever compiled copy the process
    loaded first; the shared kernels are inlined so that copies cannot differ in the last bit."""
    root = os.path.dirname(os.path.dirname(kinverse.__file__))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([root, os.environ.get("PYTHONPATH", "")])}
    digests = {
        order: subprocess.run([sys.executable, "-c", _ORDER_SCRIPT, order], env=env, capture_output=True,
                              text=True, check=True, timeout=300).stdout.strip()
        for order in ("solver-first", "jacobian-first")
    }
    assert digests["solver-first"] == digests["jacobian-first"]
