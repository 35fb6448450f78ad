"""Random robots, property-tested, and named numerical edge cases of the kinematic core.

Random DH chains of 1 to 30 joints (both conventions, revolute and prismatic, zero
lengths, parallel and perpendicular axes, random base and tool) are checked against
computations that do not use kinverse's kinematics: the textbook DH product, central
finite differences, and a URDF written one DH factor per joint (tests/strategies.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import numeric_jacobian
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import dh_fk, dh_robots, dh_to_urdf, joint_values

from kinverse import DHRow, Joint, Robot, robots, singularity_report
from kinverse.kinematics import POSITION_ROWS

SETTINGS = settings(max_examples=75, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def assert_rigid(T, atol=1e-12):
    T = np.asarray(T)
    R = T[..., :3, :3]
    eye = np.broadcast_to(np.eye(3), R.shape)
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), eye, atol=atol)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=atol)
    np.testing.assert_array_equal(T[..., 3, :], np.broadcast_to([0.0, 0.0, 0.0, 1.0], T[..., 3, :].shape))
    assert np.all(np.isfinite(T))


def fd_tolerance(model_or_reach, dof):
    """Central differences with h = 1e-6: truncation ~ h^2 reach, rounding ~ eps reach / h."""
    reach = model_or_reach if isinstance(model_or_reach, float) else model_or_reach.reach()
    return 1e-7 * (1.0 + reach) * math.sqrt(dof)


# ---------------------------------------------------------------------- random robots
@SETTINGS
@given(model=dh_robots(), seed=st.integers(0, 2**32 - 1))
def test_fk_is_rigid_and_equals_dh_product(model, seed):
    robot = model.robot()
    q = joint_values(model, np.random.default_rng(seed))
    T = robot.fk(q)
    assert_rigid(T, atol=1e-12 * (1 + model.dof))
    np.testing.assert_allclose(T, dh_fk(model, q), atol=1e-12 * (1 + model.reach()) * model.dof)


@SETTINGS
@given(model=dh_robots(), seed=st.integers(0, 2**32 - 1))
def test_jacobian_matches_central_differences(model, seed):
    robot = model.robot()
    q = joint_values(model, np.random.default_rng(seed))
    np.testing.assert_allclose(robot.jacobian(q), numeric_jacobian(robot, q),
                               atol=fd_tolerance(model, model.dof))


@SETTINGS
@given(model=dh_robots(), seed=st.integers(0, 2**32 - 1))
def test_dh_and_equivalent_urdf_agree(model, seed):
    dh = model.robot()
    urdf = Robot.from_urdf(dh_to_urdf(model))
    assert urdf.dof == dh.dof
    assert urdf.joint_kinds == dh.joint_kinds
    np.testing.assert_array_equal(urdf.lower, dh.lower)
    np.testing.assert_array_equal(urdf.upper, dh.upper)
    Q = joint_values(model, np.random.default_rng(seed), 5)
    T_dh, J_dh = dh.fk_jacobian(Q)
    T_urdf, J_urdf = urdf.fk_jacobian(Q)
    tol = 1e-12 * (1 + model.reach()) * (1 + model.dof)
    np.testing.assert_allclose(T_urdf, T_dh, atol=tol)
    np.testing.assert_allclose(J_urdf, J_dh, atol=tol)


@SETTINGS
@given(model=dh_robots(), seed=st.integers(0, 2**32 - 1), count=st.integers(1, 6))
def test_batched_equals_single(model, seed, count):
    robot = model.robot()
    Q = joint_values(model, np.random.default_rng(seed), count)
    T, J = robot.fk_jacobian(Q)
    assert T.shape == (count, 4, 4) and J.shape == (count, 6, model.dof)
    np.testing.assert_array_equal(robot.fk(Q), T)
    np.testing.assert_array_equal(robot.jacobian(Q[None]), J[None])
    for k in range(count):
        Tk, Jk = robot.fk_jacobian(Q[k])
        np.testing.assert_array_equal(Tk, T[k])
        np.testing.assert_array_equal(Jk, J[k])


@SETTINGS
@given(model=dh_robots(max_dof=12), seed=st.integers(0, 2**32 - 1),
       rows=st.sampled_from([None, POSITION_ROWS, (3, 4, 5), (0, 1), (0, 2, 5)]),
       tolerance=st.sampled_from([1e-9, 1e-6, 1e-3]))
def test_singularity_report_is_consistent(model, seed, rows, tolerance):
    robot = model.robot()
    q = joint_values(model, np.random.default_rng(seed))
    report = singularity_report(robot, q, rows=rows, tolerance=tolerance)
    J = robot.jacobian(q)[list(report.rows)]
    sigma = np.linalg.svd(J, compute_uv=False)
    np.testing.assert_allclose(report.singular_values, sigma, atol=1e-12 * max(1.0, sigma[0]))
    if sigma[0] > 0:
        assert report.rank == np.linalg.matrix_rank(J, tol=tolerance * sigma[0])
    assert report.full_rank == min(J.shape)
    assert report.singular == (report.rank < report.full_rank)
    norms = np.linalg.norm(J, axis=0)
    for i in report.null_columns:
        assert norms[i] <= tolerance * norms.max() + 1e-300
    for i in set(range(robot.dof)) - set(report.null_columns):
        assert norms[i] > tolerance * norms.max()
    for i, k in report.collinear_pairs:
        cosine = abs(J[:, i] @ J[:, k]) / (norms[i] * norms[k])
        assert 1 - cosine <= tolerance
    if J.shape[0] <= J.shape[1]:
        np.testing.assert_allclose(report.manipulability, np.prod(sigma), rtol=1e-9, atol=1e-300)
    else:
        assert report.manipulability == 0.0


# ---------------------------------------------------------------------- PUMA 560 singularities
PUMA = robots.load("puma560")
A2, A3, D3, D4 = 0.4318, 0.0203, 0.15005, 0.4318  # Corke's standard DH table, kinverse/robot_data


def puma_reach_in_arm_plane(q2, q3):
    """(X, Y) of the wrist centre in frame 1, derived by hand from the standard DH table.

    o4 = o2 + d3 z2 + a3 x3 + d4 z3 with x3 = (c23, s23, 0), z3 = (-s23, c23, 0):
    X = a2 c2 + a3 c23 - d4 s23 (horizontal, along x1), Y = a2 s2 + a3 s23 + d4 c23
    (vertical); the offset d3 is along z1, horizontal and perpendicular to X.
    """
    return (A2 * math.cos(q2) + A3 * math.cos(q2 + q3) - D4 * math.sin(q2 + q3),
            A2 * math.sin(q2) + A3 * math.sin(q2 + q3) + D4 * math.cos(q2 + q3))


def puma_shoulder_q(q3=-0.8):
    """q2 with X = 0: the wrist centre's horizontal distance from the q1 axis equals d3."""
    # X = c2 (a2 + a3 c3 - d4 s3) - s2 (a3 s3 + d4 c3) = 0
    P = A2 + A3 * math.cos(q3) - D4 * math.sin(q3)
    Q = A3 * math.sin(q3) + D4 * math.cos(q3)
    q2 = math.atan2(P, Q)
    return np.array([0.3, q2, q3, 0.4, 0.7, -0.2])


def puma_elbow_q():
    """q3 with the forearm (a3, d4) collinear with the upper arm: a3 s3 + d4 c3 = 0, stretched."""
    return np.array([0.3, 0.5, math.atan2(-D4, A3), 0.4, 0.7, -0.2])


def puma_wrist_q():
    return np.array([0.3, 0.5, -0.8, 0.4, 0.0, -0.2])


def test_puma_model_matches_hand_derivation():
    """The closed forms above describe the shipped model (else the cases below test nothing)."""
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = rng.uniform(PUMA.lower, PUMA.upper)
        p = PUMA.fk(q)[:3, 3]
        X, Y = puma_reach_in_arm_plane(q[1], q[2])
        assert math.isclose(math.hypot(p[0], p[1]), math.hypot(X, D3), abs_tol=1e-12)
        assert math.isclose(p[2], Y, abs_tol=1e-12)


CASES = {
    # name: (configuration, rows, expected rank at the singularity)
    "shoulder": (puma_shoulder_q(), POSITION_ROWS, 2),
    "elbow": (puma_elbow_q(), POSITION_ROWS, 2),
    "wrist": (puma_wrist_q(), None, 5),
}


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("offset", [0.0, 1e-9, -1e-9])
def test_puma_singularities_detected_and_jacobian_exact(case, offset):
    q, rows, rank = CASES[case]
    q = q.copy()
    moved = {"shoulder": 1, "elbow": 2, "wrist": 4}[case]
    q[moved] += offset
    assert PUMA.within_limits(q)
    if case == "shoulder":
        p = PUMA.fk(q)[:3, 3]
        assert abs(math.hypot(p[0], p[1]) - D3) <= 1e-9 + 1e-12  # on the cylinder of radius d3
    report = singularity_report(PUMA, q, rows=rows, tolerance=1e-6)
    assert report.singular and report.rank == rank, report.describe()
    assert report.condition_number > 1e5
    if case == "wrist":
        assert (3, 5) in report.collinear_pairs  # joints 4 and 6 aligned
    np.testing.assert_allclose(PUMA.jacobian(q), numeric_jacobian(PUMA, q), atol=1e-8)
    # Away from it the same measure reports a regular configuration.
    q_far = q.copy()
    q_far[moved] += 0.3
    assert not singularity_report(PUMA, q_far, rows=rows, tolerance=1e-6).singular


# ---------------------------------------------------------------------- small and large chains
def test_one_joint_robots():
    rev = Robot.from_dh([DHRow(a=0.5)])
    T = rev.fk([0.7])
    np.testing.assert_allclose(T[:3, 3], [0.5 * math.cos(0.7), 0.5 * math.sin(0.7), 0.0], atol=1e-15)
    np.testing.assert_allclose(rev.jacobian([0.7])[:, 0],
                               [-0.5 * math.sin(0.7), 0.5 * math.cos(0.7), 0, 0, 0, 1], atol=1e-15)
    pri = Robot.from_dh([DHRow(kind="prismatic", lower=0, upper=1)])
    np.testing.assert_allclose(pri.fk([0.25])[:3, 3], [0, 0, 0.25])
    np.testing.assert_allclose(pri.jacobian([0.25])[:, 0], [0, 0, 1, 0, 0, 0])
    report = singularity_report(pri, [0.25])
    assert report.rank == 1 and report.full_rank == 1 and not report.singular


def test_prismatic_only_robot_is_a_translation():
    # Three slides along x, y and z, the last one also from a DH row.
    slides = (Joint("x", "prismatic", axis=(1.0, 0.0, 0.0)), Joint("y", "prismatic", axis=(0.0, 1.0, 0.0)),
              Joint("z", "prismatic", axis=(0.0, 0.0, 1.0)))
    tool = np.eye(4)
    tool[:3, 3] = (0.1, 0.2, 0.3)
    robot = Robot(slides, tool=tool)
    rng = np.random.default_rng(2)
    for q in rng.uniform(-2, 2, (10, 3)):
        T, J = robot.fk_jacobian(q)
        np.testing.assert_array_equal(T[:3, :3], np.eye(3))  # orientation never changes
        np.testing.assert_allclose(T[:3, 3], q + (0.1, 0.2, 0.3), atol=1e-15)
        np.testing.assert_array_equal(J, np.vstack([np.eye(3), np.zeros((3, 3))]))
    assert singularity_report(robot, np.zeros(3), rows=POSITION_ROWS).rank == 3
    report = singularity_report(robot, np.zeros(3))  # of 6 rows: rotation impossible
    assert report.rank == 3 and report.full_rank == 3 and not report.singular
    dh = Robot.from_dh([DHRow(kind="prismatic", d=0.5)])
    np.testing.assert_allclose(dh.fk([0.25])[:3, 3], [0, 0, 0.75])


def test_thirty_joint_planar_chain_matches_closed_form():
    n = 30
    lengths = np.linspace(0.05, 0.2, n)
    robot = Robot.from_dh([DHRow(a=float(a)) for a in lengths])
    q = np.random.default_rng(3).uniform(-1, 1, n)
    phi = np.cumsum(q)
    T, J = robot.fk_jacobian(q)
    np.testing.assert_allclose(T[:2, 3], [lengths @ np.cos(phi), lengths @ np.sin(phi)], atol=1e-13)
    assert math.isclose(math.atan2(T[1, 0], T[0, 0]), math.remainder(phi[-1], 2 * math.pi), abs_tol=1e-12)
    # Column i: rotation about z through joint i, of the rest of the chain.
    for i in range(n):
        tail = lengths[i:] @ np.stack([np.cos(phi[i:]), np.sin(phi[i:])], axis=1)
        np.testing.assert_allclose(J[:2, i], [-tail[1], tail[0]], atol=1e-13)
    np.testing.assert_allclose(J, numeric_jacobian(robot, q), atol=fd_tolerance(float(lengths.sum()), n))
    report = singularity_report(robot, q, rows=(0, 1, 5))
    assert report.rank == 3


@pytest.mark.parametrize("name", robots.names())
def test_joint_values_at_their_limits(name):
    robot = robots.load(name)
    lower = np.where(np.isfinite(robot.lower), robot.lower, -math.pi)
    upper = np.where(np.isfinite(robot.upper), robot.upper, math.pi)
    for q in (lower, upper):
        assert robot.within_limits(q)
        T, J = robot.fk_jacobian(q)
        assert_rigid(T)
        np.testing.assert_allclose(J, numeric_jacobian(robot, q), atol=1e-7)
    bounded = np.flatnonzero(np.isfinite(robot.upper))
    if bounded.size:
        q = upper.copy()
        q[bounded[0]] = np.nextafter(q[bounded[0]], np.inf)
        assert not robot.within_limits(q)
        assert robot.within_limits(q, tolerance=1e-12)


@pytest.mark.parametrize("name", robots.names())
def test_huge_joint_values_still_give_rigid_transforms(name):
    robot = robots.load(name)
    q = np.where(robot.prismatic, 0.0, 1e6) + np.arange(robot.dof)
    T = robot.fk(q)
    assert_rigid(T, atol=1e-12)
    # Same pose as the angles reduced modulo 2 pi; 1e6 rad carries ~1e-10 of rounding.
    reduced = np.where(robot.prismatic, q, np.remainder(q, 2 * math.pi))
    np.testing.assert_allclose(T, robot.fk(reduced), atol=1e-8)
    big = np.where(robot.prismatic, 0.0, 1e15)
    assert_rigid(robot.fk(big), atol=1e-12)


def test_singularity_report_with_subnormal_link_lengths():
    """Found by hypothesis: a 1e-308 m link made sigma_max / sigma_min overflow (a
    RuntimeWarning, an error under the test settings) and column products underflow."""
    robot = Robot.from_dh([DHRow(a=1.1125369292536007e-308), DHRow()])
    for rows in (None, POSITION_ROWS):
        report = singularity_report(robot, [1.0956935, -1.84170629], rows=rows, tolerance=1e-9)
        assert report.singular and report.condition_number == math.inf
    tiny = Robot.from_dh([DHRow(a=1e-300), DHRow(a=1e-300)])
    report = singularity_report(tiny, [0.3, 0.4], rows=(0, 1))
    assert report.rank == 2 and not report.collinear_pairs and math.isfinite(report.condition_number)
