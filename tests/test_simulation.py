"""The closed loop: off-line convergence, tracking, limits, divergence, the step API, bad input.

Documented budgets (also in docs/clik.md): targets are f(q*) for q* uniform within the
limits shrunk by 0.5 rad or a quarter of the range (away from the clamps, where the transpose scheme, a gradient
descent, can stall on a box-constrained local minimum) with a well-conditioned task Jacobian (σ_min / σ_max > 0.05); starts are
q* + U(-0.5, 0.5) rad (clipped to the limits); tolerance 1e-5 on ‖e‖; T = 1 (gains are
step sizes); transpose gains at half the discrete-time bound at q0, at most 20,000
iterations; pseudo-inverse and DLS gain 0.5, at most 300 iterations.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROBOT_NAMES
from helpers import random_q

import kinverse as kv
from kinverse import robots
from kinverse import trajectories as tr
from kinverse.exceptions import InputError, SolverError
from kinverse.transforms import so3_log

KINDS = ["transpose", "robust", "pinv", "dls", "dls_manipulability"]


def task_for(robot):
    return kv.Task.select(["x", "y"]) if robot.name.startswith("planar") else kv.Task.position()


def controller(kind, robot, q0, task):
    if kind == "transpose":
        return kv.stability.transpose_at_fraction(robot, q0, 1.0, 0.5, task)
    if kind == "robust":
        return kv.stability.transpose_at_fraction(robot, q0, 1.0, 0.5, task, robust=True)
    if kind == "pinv":
        return kv.PseudoInverse(0.5)
    if kind == "dls":
        return kv.DampedLeastSquares(0.5, damping=1e-3)
    return kv.DampedLeastSquares(0.5, damping=1e-2, rule="manipulability", threshold=0.01)


def well_conditioned_target(robot, task, rng):
    lower = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    upper = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    margin = np.minimum(0.5, 0.25 * (upper - lower))
    lower, upper = lower + margin, upper - margin
    while True:
        q = rng.uniform(lower, upper)
        sv = np.linalg.svd(robot.jacobian(q)[list(task.rows)], compute_uv=False)
        if sv[-1] > 0.05 * sv[0]:
            return q


class Delegate:
    """Not a JacobianTranspose instance: forces the Python loop, for cross-checking the compiled one."""

    def __init__(self, law):
        self.law = law

    def joint_velocity(self, q, J, e, xdot):
        return self.law.joint_velocity(q, J, e, xdot)

    def applied_gains(self, J):
        return self.law.applied_gains(J)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_converges_from_random_starts(name, kind, rng):
    robot = robots.load(name)
    task = task_for(robot)
    for _ in range(4):
        q_star = well_conditioned_target(robot, task, rng)
        q0 = np.clip(q_star + rng.uniform(-0.5, 0.5, robot.dof), robot.lower, robot.upper)
        budget = 20000 if kind in ("transpose", "robust") else 300
        res = kv.converge(robot, robot.fk(q_star), q0, controller(kind, robot, q0, task), task=task,
                          tolerance=1e-5, max_iterations=budget)
        assert res.status == "converged", (name, kind, res)
        assert res.error_norm[-1] <= 1e-5
        # Independent check of the reported error: f(q) from forward kinematics.
        p = robot.fk(res.q[-1])[:3, 3]
        p_d = robot.fk(q_star)[:3, 3]
        assert np.linalg.norm((p_d - p)[list(task.rows)]) == pytest.approx(res.error_norm[-1], rel=1e-9, abs=1e-15)
        assert robot.within_limits(res.q[-1])


@pytest.mark.parametrize("name", ["panda", "ur5", "puma560"])
def test_pseudo_inverse_from_uniform_random_starts_without_limits(name, rng):
    robot = robots.load(name)
    for _ in range(4):
        q_star, q0 = random_q(robot, rng), random_q(robot, rng)
        res = kv.converge(robot, robot.fk(q_star), q0, kv.PseudoInverse(0.5), task=kv.Task.position(),
                          tolerance=1e-6, max_iterations=300, limits="ignore")
        assert res.status == "converged"


def test_zero_steady_state_error_for_a_constant_target():
    """The Lemma: with ẋ̂ = 0 the error goes to zero (here to rounding)."""
    robot = robots.load("panda")
    q_star = robot.home + 0.2
    res = kv.converge(robot, robot.fk(q_star), robot.home, kv.JacobianTranspose(0.5, robust=True),
                      tolerance=1e-13, max_iterations=20000)
    assert res.status == "converged" and res.error_norm[-1] <= 1e-13
    # The same through track on a constant trajectory: the error keeps falling to zero.
    N = 3000
    traj = tr.Trajectory(np.arange(N) * 1e-3, np.broadcast_to(robot.fk(q_star), (N, 4, 4)), np.zeros((N, 6)))
    run = kv.track(robot, traj, robot.home, kv.JacobianTranspose(200.0, robust=True))
    assert run.error_norm[-1] < 1e-9 * run.error_norm[0]


def _dexter_set1():
    """NOTES section 3, set 1: q1 locked, a line 15 cm from the shoulder axis."""
    robot = robots.load("dexter").lock({0: 0.0})
    traj = tr.line([-0.4, 0.15, 0.2], [0.4, 0.15, 0.2], 8.0, 1e-3, profile="linear")
    q0 = kv.converge(robot, traj.poses[0], np.array([0.3, -0.5, 1.0]), kv.PseudoInverse(1.0),
                     max_iterations=100).q[-1]
    return robot, traj, q0


@pytest.mark.parametrize("robust", [False, True])
def test_tracking_error_shrinks_as_gain_grows(robust):
    robot, traj, q0 = _dexter_set1()
    peaks = [kv.track(robot, traj, q0, kv.JacobianTranspose(k, robust=robust, threshold=0.02)).error_norm.max()
             for k in (20.0, 50.0, 200.0)]
    assert peaks[0] > peaks[1] > peaks[2]
    assert peaks[2] < 0.3 * peaks[0]


def test_robust_gains_reduce_the_tracking_error_near_the_shoulder_singularity():
    """The paper's claim (Fig. 3.2a), with a generous margin: peak error at least halved."""
    robot, traj, q0 = _dexter_set1()
    plain = kv.track(robot, traj, q0, kv.JacobianTranspose(50.0, threshold=0.02))
    robust = kv.track(robot, traj, q0, kv.JacobianTranspose(50.0, robust=True, threshold=0.02))
    assert robust.error_norm.max() < 0.5 * plain.error_norm.max()
    # The shoulder joint gets the larger gain (Eq. 2.3): ‖j_2‖ <= 0.43 m < 1 along the line.
    assert np.all(robust.gains[:, 0] > plain.gains[:, 0])


def test_feedforward_reduces_tracking_error():
    robot, traj, q0 = _dexter_set1()
    fb = kv.track(robot, traj, q0, kv.JacobianTranspose(50.0, robust=True, threshold=0.02))
    ff = kv.track(robot, traj, q0, kv.JacobianTranspose(50.0, robust=True, threshold=0.02, feedforward=True))
    assert ff.error_norm.max() < 0.5 * fb.error_norm.max()


def test_compiled_and_python_loops_agree():
    robot = robots.load("panda")
    T0 = robot.fk(robot.home)
    traj = tr.circle(T0[:3, 3] - [0.1, 0, 0], 0.1, [0, 0, 1], 1.0, 1e-3)
    laws = (kv.JacobianTranspose(30.0, robust=True), kv.JacobianTranspose(30.0, feedforward=True),
            kv.PseudoInverse([30.0, 20.0, 10.0]),
            kv.DampedLeastSquares(30.0, damping=1e-2, rule="singular_value", threshold=0.2),
            kv.DampedLeastSquares(30.0, damping=1e-2, rule="manipulability", threshold=0.2))
    for law in laws:
        fast = kv.track(robot, traj, robot.home, law)
        slow = kv.track(robot, traj, robot.home, Delegate(law))
        assert fast.gains.shape == slow.gains.shape
        np.testing.assert_allclose(fast.q, slow.q, atol=1e-10)
        np.testing.assert_allclose(fast.error, slow.error, atol=1e-12)
        np.testing.assert_allclose(fast.gains, slow.gains, rtol=1e-12)
    # A pose task (6 rows) and a planar x-y task (zero rows padded in the compiled loop).
    for robot_, task, law in ((robot, kv.Task.pose(), kv.PseudoInverse(20.0)),
                              (robots.load("planar3r"), kv.Task.select(["x", "y"]),
                               kv.DampedLeastSquares(20.0, damping=1e-2, rule="manipulability", threshold=0.5))):
        T1 = robot_.fk(robot_.home)
        t = np.arange(500) * 1e-3
        poses = np.broadcast_to(T1, (500, 4, 4)).copy()
        poses[:, :3, 3] += np.outer(t, [0.1, -0.1, 0.0])
        path = tr.sampled(t, poses)
        fast = kv.track(robot_, path, robot_.home, law, task=task)
        slow = kv.track(robot_, path, robot_.home, Delegate(law), task=task)
        np.testing.assert_allclose(fast.q, slow.q, atol=1e-10)


def test_step_api_is_one_step_of_track(rng):
    robot = robots.load("panda")
    law = kv.JacobianTranspose(20.0, robust=True)
    traj = tr.line(robot.fk(robot.home), robot.fk(robot.home + 0.1), 0.01, 1e-3)
    run = kv.track(robot, traj, robot.home, law, task=kv.Task.pose())
    for kind in (law, Delegate(law)):
        loop = kv.ClosedLoop(robot, kind, kv.Task.pose(), dt=1e-3)
        qdot, q_next = loop.step(run.q[3], traj.poses[3], traj.twists[3])
        np.testing.assert_allclose(qdot, run.qdot[3], atol=1e-12)
        np.testing.assert_allclose(q_next, run.q[4], atol=1e-12)


def test_step_api_bad_input():
    robot = robots.load("panda")
    loop = kv.ClosedLoop(robot, kv.JacobianTranspose(1.0), dt=1e-3)
    with pytest.raises(InputError):
        loop.step(np.zeros(6), np.eye(4))
    with pytest.raises(InputError):
        loop.step(np.full(7, np.nan), np.eye(4))
    with pytest.raises(InputError):
        loop.step(robot.home, np.eye(3))


@pytest.mark.parametrize("name", ["ur5", "panda", "puma560"])
@pytest.mark.parametrize("kind", ["robust", "pinv", "dls"])
def test_pose_task_converges_from_near_half_turn(name, kind, rng):
    """Orientation error about 178 degrees: the last joint turned by 3.1 rad."""
    robot = robots.load(name)
    q_star = {"ur5": np.array([0.3, -1.2, 1.5, -1.0, 1.2, 0.0]), "panda": robot.home.copy(),
              "puma560": np.array([0.2, 0.8, -0.6, 0.3, 0.9, 0.0])}[name]  # away from singularities
    q_star[-1] = -1.55
    q0 = q_star.copy()
    q0[-1] = 1.55
    q0[:-1] += rng.uniform(-0.05, 0.05, robot.dof - 1)
    T_d = robot.fk(q_star)
    angle = np.linalg.norm(so3_log(T_d[:3, :3] @ robot.fk(q0)[:3, :3].T))
    assert angle > np.deg2rad(170)
    task = kv.Task.pose()
    law = {"robust": kv.stability.transpose_at_fraction(robot, q_star, 1.0, 0.5, task, robust=True),
           "pinv": kv.PseudoInverse(0.5), "dls": kv.DampedLeastSquares(0.5, damping=1e-3)}[kind]
    res = kv.converge(robot, T_d, q0, law, task=task, tolerance=1e-6,
                      max_iterations=20000 if kind == "robust" else 300)
    assert res.status == "converged", res


def test_clamp_keeps_joints_within_limits_and_records_it():
    robot = robots.load("panda")
    q_star = robot.home.copy()
    q_star[3] = -0.2  # near the upper limit of joint 4 (-0.0698)
    target = robot.fk(q_star)
    target[2, 3] += 0.5  # pulls the elbow past its limit
    res = kv.converge(robot, target, robot.home, kv.PseudoInverse(0.5), tolerance=1e-6, max_iterations=200)
    assert np.all(res.q >= robot.lower) and np.all(res.q <= robot.upper)
    assert any(ev.kind == "clamped" for ev in res.events)
    np.testing.assert_allclose(res.q[1:], res.q[:-1] + res.dt * res.qdot[:-1], atol=1e-12)


def test_null_space_limit_avoidance_keeps_away_from_limits():
    """Holding a position, the Liégeois term moves the joints toward mid-range in the null space."""
    robot = robots.load("panda")
    q0 = robot.home + np.array([1.0, 0.5, -1.0, -0.8, 1.0, 1.0, 1.5])
    T0 = robot.fk(q0)
    traj = tr.line(T0, T0, 5.0, 1e-2)
    plain = kv.track(robot, traj, q0, kv.PseudoInverse(20.0))
    avoid = kv.track(robot, traj, q0, kv.PseudoInverse(20.0), limits="null_space", limit_gain=500.0)

    def spread(q):  # minus Liégeois' criterion, times 2n
        mid = (robot.lower + robot.upper) / 2
        return np.sum(((q - mid) / (robot.upper - robot.lower)) ** 2)

    assert spread(plain.q[-1]) == pytest.approx(spread(q0), rel=1e-6)
    assert spread(avoid.q[-1]) < 0.7 * spread(q0)
    # Not disturbed beyond the Euler drift of a fast self-motion (J changes within a step).
    assert avoid.error_norm.max() < 3e-3 and avoid.error_norm[-1] < 1e-9
    with pytest.raises(SolverError, match="PseudoInverse"):
        kv.track(robot, traj, robot.home, kv.JacobianTranspose(1.0), limits="null_space")


def test_diverging_run_stops_and_reports_the_step():
    robot = robots.load("panda")
    target = robot.fk(robot.home + 0.05)
    res = kv.converge(robot, target, robot.home, kv.PseudoInverse(2.5), max_iterations=500, limits="ignore")
    assert res.status == "diverged" and not res.success
    assert isinstance(res.diverged_at, int) and 0 < res.diverged_at < 500
    assert res.q.shape[0] == res.diverged_at
    assert np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.error))
    T0 = robot.fk(robot.home)
    traj = tr.line(T0, T0, 1.0, 1e-2)
    run = kv.track(robot, traj, robot.home + 0.05, kv.JacobianTranspose(5000.0), limits="ignore", divergence=0.5)
    assert run.status == "diverged" and run.diverged_at is not None and run.steps == run.diverged_at
    assert np.all(np.isfinite(run.q))


def test_result_record():
    robot, traj, q0 = _dexter_set1()
    res = kv.track(robot, traj, q0, kv.JacobianTranspose(50.0, robust=True, threshold=0.02))
    N, n = len(traj), robot.dof
    assert res.status == "completed" and res.diverged_at is None and res.steps == N
    assert res.q.shape == res.qdot.shape == res.gains.shape == (N, n)
    assert res.error.shape == res.desired.shape == res.actual.shape == (N, 3)
    np.testing.assert_allclose(res.desired - res.actual, res.error, atol=1e-12)
    np.testing.assert_allclose(res.error_norm, np.linalg.norm(res.error, axis=1))
    np.testing.assert_allclose(res.desired, traj.positions)
    for arr in (res.t, res.q, res.qdot, res.error, res.error_norm, res.gains, res.desired, res.actual):
        with pytest.raises(ValueError):
            arr[0] = 0.0
    assert "robust=True" in res.controller and res.dt == pytest.approx(1e-3)
    # The line passes 15 cm from the q2 axis, above the 2 cm threshold: no singular events.
    assert not [e for e in res.events if e.kind == "singular"]
    # Through the singularity: the shoulder column vanishes and is recorded.
    close = tr.line([-0.3, 0.005, 0.2], [0.3, 0.005, 0.2], 4.0, 1e-3, profile="linear")
    q_start = kv.converge(robot, close.poses[0], q0, kv.PseudoInverse(1.0), max_iterations=100).q[-1]
    run = kv.track(robot, close, q_start, kv.JacobianTranspose(50.0, robust=True, threshold=0.02))
    assert run.status == "completed"
    assert any(e.kind == "singular" and e.joint == 0 for e in run.events)
    assert np.all(run.gains[:, 0] <= 50.0 / 0.02 * (1 + 1e-12))


def test_converge_on_a_locked_robot_matches_the_full_one():
    full = robots.load("dexter")
    locked = full.lock({"q1_rail": 0.1})
    q_star = np.array([0.3, 0.4, -0.8])
    res = kv.converge(locked, locked.fk(q_star), np.array([0.1, 0.2, -0.5]), kv.PseudoInverse(1.0))
    assert res.status == "converged"
    np.testing.assert_allclose(full.fk(np.r_[0.1, res.q[-1]])[:3, 3], full.fk(np.r_[0.1, q_star])[:3, 3], atol=1e-6)


def test_time_budget_stops_the_run():
    robot = robots.load("panda")
    target = robot.fk(robot.home + 0.3)
    res = kv.converge(robot, target, robot.home, kv.JacobianTranspose(1e-4), tolerance=1e-12,
                      max_iterations=10**7, time_budget=0.01)
    assert res.status == "time_budget" and 64 <= res.steps < 10**7
    slow = kv.converge(robot, target, robot.home, Delegate(kv.JacobianTranspose(1e-4)), tolerance=1e-12,
                       max_iterations=10**6, time_budget=0.01)
    assert slow.status == "time_budget"


def test_max_iterations_is_reported():
    robot = robots.load("panda")
    res = kv.converge(robot, robot.fk(robot.home + 0.3), robot.home, kv.JacobianTranspose(1e-3),
                      max_iterations=10)
    assert res.status == "max_iterations" and res.steps == 11 and not res.success


# ---------------------------------------------------------------------- bad input
@pytest.fixture
def setup():
    robot = robots.load("panda")
    T0 = robot.fk(robot.home)
    return robot, tr.line(T0, T0, 0.1, 1e-3), kv.JacobianTranspose(1.0)


def test_bad_sampling_time(setup):
    robot, traj, law = setup
    for dt in (0.0, -1e-3, np.nan):
        with pytest.raises(SolverError, match="dt"):
            kv.track(robot, traj, robot.home, law, dt=dt)
        with pytest.raises(SolverError, match="dt"):
            kv.converge(robot, traj.poses[0], robot.home, law, dt=dt)
    with pytest.raises(SolverError, match="differs"):
        kv.track(robot, traj, robot.home, law, dt=2e-3)


def test_q0_outside_limits(setup):
    robot, traj, law = setup
    q = robot.home.copy()
    q[3] = 0.5
    with pytest.raises(InputError, match="outside the joint limits"):
        kv.track(robot, traj, q, law)
    with pytest.raises(InputError, match="outside the joint limits"):
        kv.converge(robot, traj.poses[0], q, law)
    assert kv.track(robot, traj, q, law, limits="ignore").steps == len(traj)
    with pytest.raises(InputError):
        kv.track(robot, traj, np.zeros(6), law)
    with pytest.raises(InputError):
        kv.converge(robot, traj.poses[0], [np.nan] * 7, law)


def test_six_row_task_on_planar_arm():
    robot = robots.load("planar2r")
    with pytest.raises(SolverError, match="cannot move"):
        kv.converge(robot, robot.fk([0.1, 0.2]), [0.0, 0.5], kv.PseudoInverse(1.0), task=kv.Task.pose())
    with pytest.raises(SolverError, match="cannot move"):
        kv.converge(robot, robot.fk([0.1, 0.2]), [0.0, 0.5], kv.PseudoInverse(1.0))  # z row of a position task


@pytest.mark.parametrize("kwargs,error", [
    ({"limits": "soft"}, SolverError), ({"tolerance": 0.0}, SolverError), ({"max_iterations": 0}, SolverError),
    ({"divergence": -1.0}, SolverError), ({"time_budget": 0.0}, SolverError), ({"task": "pose"}, SolverError),
])
def test_bad_converge_options(setup, kwargs, error):
    robot, traj, law = setup
    with pytest.raises(error):
        kv.converge(robot, traj.poses[0], robot.home, law, **kwargs)


def test_bad_track_arguments(setup):
    robot, traj, law = setup
    with pytest.raises(InputError, match="Trajectory"):
        kv.track(robot, traj.poses, robot.home, law)
    with pytest.raises(SolverError, match="joint_velocity"):
        kv.track(robot, traj, robot.home, "transpose")
    with pytest.raises(InputError):
        kv.converge(robot, np.ones((4, 4)), robot.home, law)
    with pytest.raises(SolverError, match="valid policies"):
        kv.track(robot, traj, robot.home, law, limits="wrap")


@pytest.mark.parametrize("law", [kv.PseudoInverse(0.5), kv.JacobianTranspose(0.3, robust=True)])
def test_position_and_axis_task_runs_the_python_loop(law):
    robot = robots.load("panda")
    q_star = robot.home + np.array([0.2, -0.1, 0.1, -0.2, 0.1, 0.2, 0.0])
    T_d = robot.fk(q_star)
    task = kv.Task.position_and_axis("z")
    res = kv.converge(robot, T_d, robot.home, law, task=task, tolerance=1e-6, max_iterations=5000)
    assert res.status == "converged", res
    T = robot.fk(res.q[-1])
    np.testing.assert_allclose(T[:3, 3], T_d[:3, 3], atol=1e-6)
    np.testing.assert_allclose(T[:3, 2], T_d[:3, 2], atol=1e-5)  # the z axes align
    assert res.desired.shape == (res.steps, 6)
    np.testing.assert_allclose(res.desired[0, 3:], T_d[:3, 2])


def _through_the_singularity():
    robot, _, q0 = _dexter_set1()
    close = tr.line([-0.3, 0.005, 0.2], [0.3, 0.005, 0.2], 4.0, 1e-3, profile="linear")
    q_start = kv.converge(robot, close.poses[0], q0, kv.PseudoInverse(1.0), max_iterations=100).q[-1]
    return robot, close, q_start, kv.JacobianTranspose(50.0, robust=True, threshold=0.02), None


def _into_a_limit():
    robot = robots.load("panda")
    q0 = robot.home.copy()
    q0[3] = robot.upper[3] - 0.5
    q_path = np.linspace(q0, q0 + np.r_[0, 0, 0, 0.52, 0, 0, 0], 300)
    traj = tr.joint_path(robot, np.arange(300) * 1e-2, q_path)
    return robot, traj, q0, kv.PseudoInverse(50.0), kv.Task.pose()


@pytest.mark.parametrize("case", [_through_the_singularity, _into_a_limit])
@pytest.mark.parametrize("block", [1, 7, 64])
def test_events_in_blocks_equal_events_over_the_whole_run(monkeypatch, case, block):
    """Episodes that straddle a block boundary are one event, recorded at their first step."""
    from kinverse.clik import result as result_module

    robot, traj, q0, law, task = case()
    whole = kv.track(robot, traj, q0, law, task=task).events
    assert len({e.kind for e in whole}) >= 2  # there is something to compare
    monkeypatch.setattr(result_module, "_EVENT_BLOCK", block)
    assert kv.track(robot, traj, q0, law, task=task).events == whole


def test_near_limit_events():
    robot, traj, q0, law, task = _into_a_limit()
    res = kv.track(robot, traj, q0, law, task=task)
    limit = [e for e in res.events if e.kind == "limit"]
    assert limit and limit[0].joint == 3
    # Independent: the first step within 1 % of the range of the upper limit.
    span = robot.upper[3] - robot.lower[3]
    first = int(np.flatnonzero(robot.upper[3] - res.q[:, 3] < 0.01 * span)[0])
    assert limit[0].step == first
