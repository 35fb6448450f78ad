"""The discrete-time gain bound: closed forms, the trace bound, and the bound as a threshold."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import random_q

import kinverse as kv
from kinverse import robots, stability
from kinverse.exceptions import InputError, SolverError


def test_plain_bound_is_two_over_t_sigma_max_squared(rng):
    robot = robots.load("panda")
    for q in random_q(robot, rng, 5):
        J = robot.jacobian(q)[:3]
        sigma = np.linalg.svd(J, compute_uv=False)[0]
        c = stability.gain_bound(robot, q, 1e-3, kv.JacobianTranspose(1.0))
        assert c == pytest.approx(2 / (1e-3 * sigma**2), rel=1e-10)
        # A gain vector scales the bound: the multiplier of 2 K is half that of K.
        assert stability.gain_bound(robot, q, 1e-3, kv.JacobianTranspose(2.0)) == pytest.approx(c / 2)


def test_robust_bound_uses_the_normalized_gains(rng):
    robot = robots.load("ur5")
    q = random_q(robot, rng)
    J = robot.jacobian(q)
    K = np.diag(1.0 / np.maximum(np.linalg.norm(J, axis=0), 0.01))
    lam = np.linalg.eigvalsh(J @ K @ J.T).max()
    c = stability.gain_bound(robot, q, 0.01, kv.JacobianTranspose(1.0, robust=True), kv.Task.pose())
    assert c == pytest.approx(2 / (0.01 * lam), rel=1e-10)


@pytest.mark.parametrize("robust", [False, True])
def test_trace_bound_is_sufficient(robust, rng):
    for name in ("panda", "puma560", "stanford", "planar3r"):
        robot = robots.load(name)
        task = kv.Task.select(["x", "y"]) if name.startswith("planar") else kv.Task.position()
        c = kv.JacobianTranspose(rng.uniform(0.5, 2.0, robot.dof), robust=robust)
        for q in random_q(robot, rng, 5):
            assert stability.trace_bound(robot, q, 1e-3, c, task) <= stability.gain_bound(robot, q, 1e-3, c, task) * (
                1 + 1e-12)
            if robust:
                # Normalized columns contribute at most k_i ||j_i|| (NOTES section 2).
                J = robot.jacobian(q)[list(task.rows)]
                tr = np.sum(c.gains * np.linalg.norm(J, axis=0))
                assert stability.trace_bound(robot, q, 1e-3, c, task) >= 2 / (1e-3 * tr) * (1 - 1e-12)


def test_inverse_family_bound():
    robot = robots.load("panda")
    assert stability.gain_bound(robot, robot.home, 0.01, kv.PseudoInverse(5.0)) == pytest.approx(2 / 0.05)
    assert stability.trace_bound(robot, robot.home, 0.01, kv.PseudoInverse([1.0, 5.0, 2.0])) == pytest.approx(40.0)
    c = stability.gain_bound(robot, robot.home, 0.01, kv.DampedLeastSquares(5.0, damping=0.01))
    assert c > 2 / 0.05  # damping slows the loop, so a larger multiplier is stable


CASES = [("planar2r", kv.Task.select(["x", "y"]), np.array([0.4, 1.2])),
         ("panda", kv.Task.position(), None),
         ("puma560", kv.Task.pose(), np.array([0.2, 0.8, -0.6, 0.3, 0.9, 0.1]))]


@pytest.mark.parametrize("name,task,q_star", CASES)
@pytest.mark.parametrize("kind", ["plain", "robust", "pinv"])
def test_gain_just_below_the_bound_converges_just_above_diverges(name, task, q_star, kind, rng):
    robot = robots.load(name)
    q_star = robot.home if q_star is None else q_star
    q0 = q_star + rng.uniform(-1e-3, 1e-3, robot.dof)
    dt = 0.01

    def law(fraction):
        if kind == "pinv":
            return kv.PseudoInverse(fraction * stability.gain_bound(robot, q_star, dt, kv.PseudoInverse(1.0), task))
        return kv.stability.transpose_at_fraction(robot, q_star, dt, fraction, task, robust=kind == "robust")

    below = kv.converge(robot, robot.fk(q_star), q0, law(0.95), dt=dt, task=task, tolerance=1e-10,
                        max_iterations=20000, limits="ignore")
    above = kv.converge(robot, robot.fk(q_star), q0, law(1.05), dt=dt, task=task, tolerance=1e-10,
                        max_iterations=20000, limits="ignore")
    assert below.status == "converged", below
    assert above.status == "diverged", above
    assert above.diverged_at < 1000


def test_normalization_narrows_the_bound_over_the_workspace(rng):
    """Section 2.2's design-tool argument: with robust gains the stable gain depends less on q."""
    for name in ("panda", "ur5", "planar3r"):
        robot = robots.load(name)
        task = kv.Task.select(["x", "y"]) if name.startswith("planar") else kv.Task.position()
        Q = random_q(robot, rng, 100)
        spread = {}
        for robust in (False, True):
            exact, _ = stability.bounds_along(robot, Q, 1e-3, kv.JacobianTranspose(1.0, robust=robust), task)
            spread[robust] = exact.max() / exact.min()
        assert spread[True] < 0.75 * spread[False], (name, spread)


def test_bounds_along_the_dexter_line():
    robot = robots.load("dexter").lock({0: 0.0})
    traj = kv.trajectories.line([-0.4, 0.15, 0.2], [0.4, 0.15, 0.2], 8.0, 0.1, profile="linear")
    q0 = kv.converge(robot, traj.poses[0], np.array([0.3, -0.5, 1.0]), kv.PseudoInverse(1.0),
                     max_iterations=100).q[-1]
    run = kv.track(robot, traj, q0, kv.PseudoInverse(10.0, ))
    plain, _ = stability.bounds_along(robot, run.q, 1e-3, kv.JacobianTranspose(1.0))
    robust, _ = stability.bounds_along(robot, run.q, 1e-3, kv.JacobianTranspose(1.0, robust=True, threshold=0.02))
    assert robust.max() / robust.min() < plain.max() / plain.min()


def test_bad_input():
    robot = robots.load("panda")
    with pytest.raises(SolverError, match="dt"):
        stability.gain_bound(robot, robot.home, 0.0, kv.JacobianTranspose(1.0))
    with pytest.raises(SolverError, match="JacobianTranspose"):
        stability.gain_bound(robot, robot.home, 1e-3, object())
    with pytest.raises(SolverError):
        stability.gain_bound(robot, np.stack([robot.home] * 2), 1e-3, kv.JacobianTranspose(1.0))
    with pytest.raises(SolverError, match="fraction"):
        kv.stability.transpose_at_fraction(robot, robot.home, 1e-3, 0.0)
    with pytest.raises(kv.InputError):
        stability.gain_bound(robot, np.zeros(3), 1e-3, kv.JacobianTranspose(1.0))


def test_loop_matrix_checks_its_jacobian():
    law = kv.PseudoInverse(1.0)
    with pytest.raises(InputError, match=r"J \(the task Jacobian\) must have shape \(m, n\), got \(3,\)"):
        stability.loop_matrix(np.zeros(3), law)
    with pytest.raises(InputError, match="NaN"):
        stability.loop_matrix(np.full((6, 6), np.nan), law)
    with pytest.raises(InputError, match=r"q must have shape \(6,\)"):
        stability.loop_matrix(np.eye(6), law, q=np.zeros(2))
    J = robots.load("ur5").jacobian(np.full(6, 0.4))
    assert np.allclose(stability.loop_matrix(J, law), J @ np.linalg.pinv(J))


def test_a_robot_that_is_not_a_robot_is_an_input_error():
    with pytest.raises(InputError, match="robot must be a kinverse Robot, got str"):
        stability.gain_bound("ur5", np.zeros(6), 1e-3, kv.PseudoInverse(1.0))
