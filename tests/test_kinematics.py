import math

import numpy as np
import pytest
from helpers import numeric_jacobian, random_q

import kinverse
from kinverse import InputError, robots
from kinverse.kinematics import column_norms, condition_number, manipulability, singular_values

# Near-singular configurations per robot: a few joints placed at a singularity, plus 1e-7.
NEAR_SINGULAR = {
    "planar2r": [0.3, 1e-7],
    "planar3r": [0.3, 1e-7, 1e-7],
    "puma560": [0.2, 0.4, -0.3, 0.5, 1e-7, 0.3],          # wrist: q5 = 0
    "stanford": [0.2, 0.3, 0.6, 0.1, 1e-7, 0.2],           # wrist: q5 = 0
    "dexter": [0.1, 0.2, math.pi / 2 - 1e-7, 1e-7],         # on the q2 axis, arm stretched
    "panda": [0.0, 0.2, 0.0, -1e-7 - 0.0698, 0.0, 1.5, 0.0],
    "iiwa14": [0.1, 1e-7, 0.2, 1e-7, 0.3, 1e-7, 0.0],       # stretched: q2 = q4 = q6 = 0
    "ur5": [0.1, -0.5, 1e-7, -0.4, 1e-7, 0.2],              # elbow stretched, wrist aligned
}


def test_near_singular_table_covers_every_robot():
    assert set(NEAR_SINGULAR) == set(robots.names())


def test_jacobian_matches_finite_differences(robot, rng):
    for q in list(random_q(robot, rng, 20)) + [np.array(NEAR_SINGULAR[robot.name])]:
        np.testing.assert_allclose(robot.jacobian(q), numeric_jacobian(robot, q), atol=2e-8)


def test_pose_is_a_rigid_transform(robot, rng):
    T = robot.fk(random_q(robot, rng, 200))
    R = T[:, :3, :3]
    np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-13)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-13)
    np.testing.assert_array_equal(T[:, 3], np.broadcast_to([0, 0, 0, 1], (200, 4)))


# Reference poses from the literature (NOTES section 7) and from pinocchio on the upstream URDFs.
REFERENCE_POSITIONS = [
    ("puma560", [0, 0, 0, 0, 0, 0], [0.4521, -0.15005, 0.4318]),
    ("puma560", [0, math.pi / 4, math.pi, 0, math.pi / 4, 0], [0.596303, -0.15005, -0.014354]),
    ("stanford", [0, 0, 0, 0, 0, 0], [0, 0.1337, 0.412]),
    ("dexter", [0, 0, 0, 0], [0, 0.8, 0.5]),
    ("dexter", [0.2, 0.3, 0.4, -0.8], [-0.0178, 0.7039, 0.5]),
    ("dexter", [0, 0, math.pi / 2, 0], [0, 0, 1.3]),
    ("ur5", [0, 0, 0, 0, 0, 0], [0.81725, 0.19145, -0.005491]),
    ("iiwa14", [0] * 7, [0, 0, 1.261]),
    ("panda", [0, 0, 0, -1.5708, 0, 1.8675, 0], [0.58193843647, 0, 0.654902001121]),
]


@pytest.mark.parametrize("name, q, p", REFERENCE_POSITIONS)
def test_reference_positions(name, q, p):
    decimals = min(len(f"{abs(v):.12g}".split(".")[-1]) if "." in f"{v:.12g}" else 12 for v in p if v != 0) if any(p) else 12
    np.testing.assert_allclose(robots.load(name).fk(q)[:3, 3], p, atol=0.6 * 10.0 ** -min(decimals, 11))


def test_puma_qz_orientation_is_identity():
    np.testing.assert_allclose(robots.load("puma560").fk(np.zeros(6))[:3, :3], np.eye(3), atol=1e-15)


def test_panda_reference_orientation():
    # pinocchio 4.1.0 on example-robot-data 6.0.0's panda.urdf at the mid-limit configuration.
    R = robots.load("panda").fk([0, 0, 0, -1.5708, 0, 1.8675, 0])[:3, :3]
    expected = [[0.956306502235, 0, 0.292365992863], [0, -1, 0], [0.292365992863, 0, -0.956306502235]]
    np.testing.assert_allclose(R, expected, atol=1e-11)


@pytest.mark.parametrize("q1, q2", [(0.3, 0.7), (-1.0, 2.0), (0.0, 1e-9)])
def test_planar_2r_closed_form(q1, q2):
    robot = robots.load("planar2r")
    T, J = robot.fk_jacobian([q1, q2])
    np.testing.assert_allclose(T[:2, 3], [math.cos(q1) + math.cos(q1 + q2), math.sin(q1) + math.sin(q1 + q2)],
                               atol=1e-15)
    expected = [[-math.sin(q1) - math.sin(q1 + q2), -math.sin(q1 + q2)],
                [math.cos(q1) + math.cos(q1 + q2), math.cos(q1 + q2)]]
    np.testing.assert_allclose(J[:2], expected, atol=1e-15)
    assert math.isclose(np.linalg.det(J[:2]), math.sin(q2), abs_tol=1e-15)  # a1 a2 sin q2
    np.testing.assert_allclose(J[5], [1, 1])
    assert math.isclose(manipulability(J, rows=[0, 1]), abs(math.sin(q2)), abs_tol=1e-15)


def test_planar_2r_both_solutions_reach_1_1():
    robot = robots.load("planar2r")
    for q in ([0, math.pi / 2], [math.pi / 2, -math.pi / 2]):
        np.testing.assert_allclose(robot.fk(q)[:2, 3], [1, 1], atol=1e-15)


def test_dexter_column_norms_closed_form(rng):
    robot = robots.load("dexter")
    for q in random_q(robot, rng, 20):
        L2 = L3 = 0.4
        r = L2 * math.cos(q[2]) + L3 * math.cos(q[2] + q[3])
        p = robot.fk(q)[:3, 3]
        np.testing.assert_allclose(p, [q[0] - r * math.sin(q[1]), r * math.cos(q[1]),
                                       0.5 + L2 * math.sin(q[2]) + L3 * math.sin(q[2] + q[3])], atol=1e-14)
        shoulder = np.array([q[0], 0.0, 0.5])
        norms = column_norms(robot.jacobian(q), rows=[0, 1, 2])
        np.testing.assert_allclose(norms, [1.0, abs(r), np.linalg.norm(p - shoulder), L3], atol=1e-14)
        J3 = robot.jacobian(q)[:3, 1:]
        assert math.isclose(np.linalg.det(J3), -L2 * L3 * math.sin(q[3]) * r, abs_tol=1e-14)


def test_manipulability_equals_sqrt_det(robot, rng):
    q = random_q(robot, rng)
    J = robot.jacobian(q)
    rows = [0, 1] if robot.name.startswith("planar") else [0, 1, 2]
    Jr = J[rows]
    assert math.isclose(manipulability(J, rows), math.sqrt(max(np.linalg.det(Jr @ Jr.T), 0)), rel_tol=1e-9,
                        abs_tol=1e-14)
    sigma = singular_values(J, rows)
    assert math.isclose(condition_number(J, rows), sigma[0] / sigma[-1], rel_tol=1e-12)


def test_batched_measures(rng):
    robot = robots.load("panda")
    J = robot.jacobian(random_q(robot, rng, 5))
    w = manipulability(J)
    assert w.shape == (5,)
    assert math.isclose(w[2], manipulability(J[2]))
    assert column_norms(J).shape == (5, 7)


def test_singularity_report_dexter_shoulder():
    robot = robots.load("dexter")
    report = kinverse.singularity_report(robot, [0, 0, math.pi / 2 - 0.3, 0.6], rows=[0, 1, 2])
    assert report.null_columns == (1,)
    assert not report.singular  # with the rail free, q1 supplies the lost direction
    arm = robot.lock({"q1_rail": 0.0})
    report = kinverse.singularity_report(arm, [0, math.pi / 2 - 0.3, 0.6], rows=[0, 1, 2])
    assert report.null_columns == (0,)
    assert report.singular and report.rank == 2 and report.full_rank == 3
    near = kinverse.singularity_report(arm, [1e-3, math.pi / 2 - 0.3, 0.6], rows=[0, 1, 2])
    assert near.null_columns == (0,) and near.singular  # still on the axis: q2 rotates about it
    away = kinverse.singularity_report(robot, [0, 0.5, 0.3, -0.6], rows=[0, 1, 2])
    assert not away.singular and away.null_columns == () and away.collinear_pairs == ()


def test_singularity_report_planar_elbow():
    robot = robots.load("planar2r")
    report = kinverse.singularity_report(robot, [0.4, 0.0], rows=[0, 1])
    assert report.collinear_pairs == ((0, 1),) and report.rank == 1 and report.manipulability < 1e-15
    tight = kinverse.singularity_report(robot, [0.4, 1e-4], rows=[0, 1], tolerance=1e-12)
    assert not tight.singular
    loose = kinverse.singularity_report(robot, [0.4, 1e-4], rows=[0, 1], tolerance=1e-3)
    assert loose.singular
    assert "elbow" in loose.describe(robot.joint_names)


def test_singularity_report_puma_wrist():
    robot = robots.load("puma560")
    report = kinverse.singularity_report(robot, [0.1, 0.5, -0.4, 0.3, 0.0, 0.2])
    assert report.collinear_pairs == ((3, 5),) and report.rank == 5


@pytest.mark.parametrize("kwargs", [dict(tolerance=0.0), dict(tolerance=2.0), dict(rows=[7]), dict(rows=[])])
def test_singularity_report_bad_input(kwargs):
    with pytest.raises(InputError):
        kinverse.singularity_report(robots.load("puma560"), np.zeros(6), **kwargs)


def test_measures_bad_jacobian():
    with pytest.raises(InputError):
        column_norms(np.zeros(3))


def test_a_jacobian_without_columns_is_singular():
    J = np.zeros((6, 0))
    assert condition_number(J) == math.inf
    assert manipulability(J) == 0.0
    assert np.all(condition_number(np.zeros((2, 6, 0))) == math.inf)


def test_describe_refuses_a_name_list_of_the_wrong_length():
    robot = robots.load("panda")
    report = kinverse.singularity_report(robot, robot.home)  # joints 1 and 3 collinear: named
    assert report.collinear_pairs
    with pytest.raises(InputError, match=r"one joint name per column \(7\), got 1"):
        report.describe(["a"])
    assert "panda_joint1 ~ panda_joint3" in report.describe(robot.joint_names)


def test_huge_jacobians_give_inf_manipulability_without_a_warning():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert manipulability(np.full((6, 6), 1e300) + np.eye(6) * 1e300) == math.inf
