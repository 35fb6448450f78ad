"""Controllers: each law against an independent numpy formula, invariants, bad parameters."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import random_q
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import kinverse as kv
from kinverse import robots
from kinverse.clik.controllers import JointLimitAvoidance, ManipulabilityGradient, jacobian_derivative
from kinverse.exceptions import InputError, SolverError

CONTROLLERS = {
    "transpose": lambda: kv.JacobianTranspose(2.0),
    "robust": lambda: kv.JacobianTranspose(2.0, robust=True),
    "robust_ff": lambda: kv.JacobianTranspose(2.0, robust=True, feedforward=True),
    "pinv": lambda: kv.PseudoInverse(2.0),
    "dls": lambda: kv.DampedLeastSquares(2.0, damping=1e-3),
    "dls_w": lambda: kv.DampedLeastSquares(2.0, damping=1e-2, rule="manipulability", threshold=0.05),
    "dls_s": lambda: kv.DampedLeastSquares(2.0, damping=1e-2, rule="singular_value", threshold=0.05),
}

# Away from subnormals, where numpy.linalg.norm underflows to 0.
finite = st.floats(-2.0, 2.0, allow_nan=False).filter(lambda x: x == 0 or abs(x) > 1e-100)


@pytest.mark.parametrize("name", CONTROLLERS)
@settings(max_examples=30, deadline=None)
@given(J=arrays(float, (3, 5), elements=finite))
def test_zero_error_gives_zero_rate(name, J):
    c = CONTROLLERS[name]()
    qdot = c.joint_velocity(np.zeros(5), J, np.zeros(3), np.zeros(3))
    assert qdot.shape == (5,)
    assert np.all(qdot == 0.0)


@settings(max_examples=60, deadline=None)
@given(J=arrays(float, (3, 6), elements=finite), e=arrays(float, 3, elements=finite),
       k=arrays(float, 6, elements=st.floats(0.1, 10.0)), scale=st.sampled_from([1.0, 1e-3, 1e-9, 0.0]))
def test_robust_rate_bounded_by_k_times_error(J, e, k, scale):
    J = J.copy()
    J[:, 2] *= scale  # a weak or null column
    c = kv.JacobianTranspose(k, robust=True, threshold=0.01)
    qdot = c.joint_velocity(np.zeros(6), J, e, np.zeros(3))
    assert np.all(np.isfinite(qdot))
    assert np.all(np.abs(qdot) <= k * np.linalg.norm(e) * (1 + 1e-12) + 1e-300)
    assert np.all(c.applied_gains(J) <= k / 0.01 * (1 + 1e-12))


def test_transpose_laws_match_numpy(rng):
    J = rng.normal(size=(3, 7))
    e = rng.normal(size=3)
    k = rng.uniform(0.5, 2.0, 7)
    plain = kv.JacobianTranspose(k).joint_velocity(np.zeros(7), J, e, np.zeros(3))
    np.testing.assert_allclose(plain, np.diag(k) @ J.T @ e, rtol=1e-13)
    robust = kv.JacobianTranspose(k, robust=True, threshold=1e-3).joint_velocity(np.zeros(7), J, e, np.zeros(3))
    norms = np.sqrt((J**2).sum(axis=0))
    np.testing.assert_allclose(robust, (k / norms) * (J.T @ e), rtol=1e-13)  # Eq. (2.4)


def test_null_column_robust_scheme():
    """A null column (shoulder singularity): no division by zero, that joint does not move."""
    robot = robots.load("dexter").lock({0: 0.0})
    q = np.array([0.3, np.pi / 2, 0.0])  # on the q2 axis: ||j_2|| = 0 (NOTES section 3)
    J = robot.jacobian(q)[:3]
    assert np.linalg.norm(J[:, 0]) < 1e-12
    c = kv.JacobianTranspose(3.0, robust=True, threshold=0.02)
    qdot = c.joint_velocity(q, J, np.array([0.1, -0.2, 0.05]), np.zeros(3))
    assert np.all(np.isfinite(qdot))
    assert abs(qdot[0]) < 1e-12
    gains = c.applied_gains(J)
    assert gains[0] == pytest.approx(3.0 / 0.02)
    assert np.all(gains <= 3.0 / 0.02)


def test_feedforward_reproduces_scalar_task_velocity(rng):
    """For m = 1, alpha Jᵀ ẋ has task velocity exactly ẋ (the line search is exact)."""
    J = rng.normal(size=(1, 4))
    xdot = np.array([0.3])
    qdot = kv.JacobianTranspose(1.0, feedforward=True).joint_velocity(np.zeros(4), J, np.zeros(1), xdot)
    np.testing.assert_allclose(J @ qdot, xdot, rtol=1e-12)


def test_feedforward_capped_near_singularity():
    J = np.array([[1.0, 0.0], [0.0, 1e-8], [0.0, 0.0]])
    c = kv.JacobianTranspose(1.0, feedforward=True, threshold=0.1)
    qdot = c.joint_velocity(np.zeros(2), J, np.zeros(3), np.array([0.0, 1.0, 0.0]))
    assert np.all(np.isfinite(qdot)) and np.abs(qdot).max() <= 1.0 / 0.1**2 * 1e-8 * 1.0001


def test_pseudo_inverse_matches_numpy(rng):
    J = rng.normal(size=(3, 7))
    e, xdot = rng.normal(size=3), rng.normal(size=3)
    qdot = kv.PseudoInverse(4.0).joint_velocity(np.zeros(7), J, e, xdot)
    np.testing.assert_allclose(qdot, np.linalg.pinv(J) @ (xdot + 4.0 * e), rtol=1e-10)
    np.testing.assert_allclose(J @ qdot, xdot + 4.0 * e, rtol=1e-10)


@pytest.mark.parametrize("criterion", ["limits", "manipulability", "callable"])
def test_null_space_term_does_not_disturb_the_task(criterion, rng):
    robot = robots.load("panda")
    task = kv.Task.position()
    q = random_q(robot, rng)
    null = {"limits": JointLimitAvoidance(robot, 5.0),
            "manipulability": ManipulabilityGradient(robot, task, 5.0),
            "callable": lambda q: np.sin(q) + 1.0}[criterion]
    J = robot.jacobian(q)[:3]
    e, xdot = rng.normal(size=3), rng.normal(size=3)
    with_null = kv.PseudoInverse(2.0, null_space=null).joint_velocity(q, J, e, xdot)
    without = kv.PseudoInverse(2.0).joint_velocity(q, J, e, xdot)
    q0dot = null(q)
    P = np.eye(7) - np.linalg.pinv(J) @ J
    assert np.linalg.norm(q0dot) > 1e-6
    np.testing.assert_allclose(J @ (P @ q0dot), 0.0, atol=1e-12)  # J (I - J†J) q̇0 ≈ 0
    np.testing.assert_allclose(J @ with_null, J @ without, atol=1e-10)
    np.testing.assert_allclose(with_null - without, P @ q0dot, atol=1e-10)


def test_null_space_must_return_right_shape():
    c = kv.PseudoInverse(1.0, null_space=lambda q: np.zeros(3))
    with pytest.raises(InputError, match="null-space"):
        c.joint_velocity(np.zeros(7), np.ones((3, 7)), np.ones(3), np.zeros(3))


@pytest.mark.parametrize("name", ["panda", "puma560", "stanford", "dexter", "ur5"])
def test_jacobian_derivative_against_finite_differences(name, rng):
    robot = robots.load(name)
    q = random_q(robot, rng)
    dJ = jacobian_derivative(robot.jacobian(q), robot.prismatic)
    h = 1e-6
    for i in range(robot.dof):
        dq = np.zeros(robot.dof)
        dq[i] = h
        fd = (robot.jacobian(q + dq) - robot.jacobian(q - dq)) / (2 * h)
        np.testing.assert_allclose(dJ[i], fd, atol=1e-7)


@pytest.mark.parametrize("name,task", [("panda", kv.Task.position()), ("panda", kv.Task.pose()),
                                       ("stanford", kv.Task.position()), ("planar3r", kv.Task.select(["x", "y"]))])
def test_manipulability_gradient_against_finite_differences(name, task, rng):
    robot = robots.load(name)
    crit = ManipulabilityGradient(robot, task, 1.0)
    q = random_q(robot, rng)
    J = robot.jacobian(q)[list(task.rows)]
    assert crit.manipulability(q) == pytest.approx(np.sqrt(np.linalg.det(J @ J.T)), rel=1e-9)
    h = 1e-6
    fd = np.array([(crit.manipulability(q + h * np.eye(robot.dof)[i]) - crit.manipulability(q - h * np.eye(robot.dof)[i]))
                   / (2 * h) for i in range(robot.dof)])
    np.testing.assert_allclose(crit.gradient(q), fd, atol=1e-7)


def test_joint_limit_avoidance_is_the_gradient_of_liegeois_criterion(rng):
    robot = robots.load("panda")
    lo, hi = robot.lower, robot.upper

    def w(q):
        return -np.sum(((q - (lo + hi) / 2) / (hi - lo)) ** 2) / (2 * robot.dof)

    q = random_q(robot, rng)
    h = 1e-6
    fd = np.array([(w(q + h * np.eye(7)[i]) - w(q - h * np.eye(7)[i])) / (2 * h) for i in range(7)])
    np.testing.assert_allclose(JointLimitAvoidance(robot, 1.0)(q), fd, atol=1e-9)


def test_damped_least_squares_rules(rng):
    J = rng.normal(size=(3, 6))
    e = rng.normal(size=3)
    c = kv.DampedLeastSquares(1.5, damping=0.1)
    expected = J.T @ np.linalg.solve(J @ J.T + 0.1 * np.eye(3), 1.5 * e)
    np.testing.assert_allclose(c.joint_velocity(np.zeros(6), J, e, np.zeros(3)), expected, rtol=1e-12)
    sv = np.linalg.svd(J, compute_uv=False)
    w = np.prod(sv)
    big = kv.DampedLeastSquares(1.0, damping=0.2, rule="manipulability", threshold=2 * w)
    assert big.damping_at(J) == pytest.approx(0.2 * 0.25)  # k0 (1 - w/w0)^2
    assert kv.DampedLeastSquares(1.0, damping=0.2, rule="manipulability", threshold=0.5 * w).damping_at(J) == 0.0
    chi = kv.DampedLeastSquares(1.0, damping=0.2, rule="singular_value", threshold=2 * sv[-1])
    assert chi.damping_at(J) == pytest.approx(0.2 * 0.75)  # (1 - (s/eps)^2) lambda_max^2
    # At an exact singularity the damped inverse stays finite and bounded.
    Js = J.copy()
    Js[2] = 0.0
    qdot = kv.DampedLeastSquares(1.0, damping=0.1, rule="singular_value", threshold=0.1).joint_velocity(
        np.zeros(6), Js, np.array([0.0, 0.0, 1.0]), np.zeros(3))
    assert np.all(np.isfinite(qdot)) and np.allclose(qdot, 0.0)


@pytest.mark.parametrize("make", [
    lambda: kv.JacobianTranspose(0.0),
    lambda: kv.JacobianTranspose(-1.0),
    lambda: kv.JacobianTranspose([1.0, np.nan]),
    lambda: kv.JacobianTranspose("fast"),
    lambda: kv.JacobianTranspose(1.0, robust=True, threshold=0.0),
    lambda: kv.JacobianTranspose(1.0, threshold=-1e-3),
    lambda: kv.PseudoInverse(0.0),
    lambda: kv.PseudoInverse(1.0, null_space="joint limits"),
    lambda: kv.DampedLeastSquares(1.0, damping=-1e-3),
    lambda: kv.DampedLeastSquares(1.0, rule="adaptive"),
    lambda: kv.DampedLeastSquares(-2.0),
    lambda: kv.DampedLeastSquares(1.0, threshold=0.0),
    lambda: JointLimitAvoidance(robots.load("panda"), 0.0),
    lambda: ManipulabilityGradient(robots.load("panda"), kv.Task.position_and_axis("z")),
])
def test_bad_parameters_raise_solver_error(make):
    with pytest.raises(SolverError):
        make()


def test_unknown_rule_lists_valid_ones():
    with pytest.raises(SolverError, match="manipulability"):
        kv.DampedLeastSquares(1.0, rule="adaptive")


def test_gain_count_must_match_joints():
    with pytest.raises(SolverError, match="3 entries but 7"):
        kv.JacobianTranspose([1.0, 2.0, 3.0]).joint_velocity(np.zeros(7), np.ones((3, 7)), np.ones(3), np.zeros(3))


def test_controllers_are_frozen():
    c = kv.JacobianTranspose(1.0)
    with pytest.raises(AttributeError):
        c.gains = 2.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        c.gains[...] = 3.0


@pytest.mark.parametrize("shape", [(3, 7), (6, 7), (6, 6), (2, 2), (2, 3), (6, 2), (1, 4)])
def test_compiled_small_svd_matches_numpy(shape, rng):
    """The one-sided Jacobi SVD behind the compiled pseudo-inverse and DLS laws."""
    from kinverse.clik.laws._kernels import small_svd

    for rank_deficient in (False, True):
        J = rng.normal(size=shape)
        if rank_deficient and min(shape) > 1:
            J[0] = 0.0  # a zero row, as the compiled loop pads unselected task rows
            J[:, -1] = J[:, 0]  # two equal columns
        m, n = shape
        r = min(m, n)
        U, S, V = np.empty((m, r)), np.empty(r), np.empty((n, r))
        small_svd(J, U, S, V)
        np.testing.assert_allclose(S, np.linalg.svd(J, compute_uv=False), atol=1e-13)
        np.testing.assert_allclose((U * S) @ V.T, J, atol=1e-13)
        kept = S > 1e-12
        np.testing.assert_allclose(V[:, kept].T @ V[:, kept], np.eye(kept.sum()), atol=1e-12)
        np.testing.assert_allclose(U[:, kept].T @ U[:, kept], np.eye(kept.sum()), atol=1e-12)
