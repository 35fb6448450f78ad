import math

import numpy as np
import pytest
from helpers import numeric_jacobian, random_q
from hypothesis import given, settings
from hypothesis import strategies as st

from kinverse import DHRow, InputError, Joint, ModelError, Robot, robots
from kinverse.transforms import rot_x, rot_z, transform


def dh_matrix_standard(theta, d, a, alpha):
    """Textbook standard DH link transform, written independently of the library."""
    ct, st_, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array([[ct, -st_ * ca, st_ * sa, a * ct], [st_, ct * ca, -ct * sa, a * st_],
                     [0, sa, ca, d], [0, 0, 0, 1]])


def dh_matrix_modified(theta, d, a, alpha):
    """Craig's modified DH link transform (a, alpha of the previous link)."""
    ct, st_, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array([[ct, -st_, 0, a], [st_ * ca, ct * ca, -sa, -sa * d],
                     [st_ * sa, ct * sa, ca, ca * d], [0, 0, 0, 1]])


dh_rows = st.lists(
    st.tuples(st.floats(-1, 1), st.floats(-math.pi, math.pi), st.floats(-1, 1), st.floats(-math.pi, math.pi),
              st.sampled_from(["revolute", "prismatic"])),
    min_size=1, max_size=8,
)


@settings(max_examples=60, deadline=None)
@given(dh_rows, st.sampled_from(["standard", "modified"]), st.integers(0, 2**31))
def test_dh_matches_textbook_product(rows, convention, seed):
    table = [DHRow(a=a, alpha=al, d=d, theta=th, kind=k) for a, al, d, th, k in rows]
    robot = Robot.from_dh(table, convention=convention)
    q = np.random.default_rng(seed).uniform(-2, 2, len(rows))
    T = np.eye(4)
    link = dh_matrix_standard if convention == "standard" else dh_matrix_modified
    for (a, al, d, th, k), qi in zip(rows, q):
        theta, dist = (th + qi, d) if k == "revolute" else (th, d + qi)
        T = T @ link(theta, dist, a, al)
    np.testing.assert_allclose(robot.fk(q), T, atol=1e-12)


def test_prismatic_moves_tool_along_its_axis_by_its_displacement(rng):
    robot = robots.load("stanford")
    q = random_q(robot, rng)
    T, J = robot.fk_jacobian(q)
    dq = np.zeros(6)
    dq[2] = 0.123
    moved = robot.fk(q + dq)
    np.testing.assert_allclose(moved[:3, 3] - T[:3, 3], 0.123 * J[:3, 2], atol=1e-12)
    np.testing.assert_allclose(moved[:3, :3], T[:3, :3], atol=1e-12)
    assert math.isclose(np.linalg.norm(J[:3, 2]), 1.0)


def test_revolute_column_is_axis_cross_lever(rng):
    robot = robots.load("panda")
    q = random_q(robot, rng)
    frames = robot.frames(q)
    T, J = robot.fk_jacobian(q)
    for i, joint in enumerate(robot.joints):
        z = frames[i][:3, :3] @ joint.axis
        o = frames[i][:3, 3]
        np.testing.assert_allclose(J[:3, i], np.cross(z, T[:3, 3] - o), atol=1e-12)
        np.testing.assert_allclose(J[3:, i], z, atol=1e-12)


def test_base_and_tool_transforms(rng):
    robot = robots.load("puma560")
    base = transform(rot_z(0.3), [0.1, -0.2, 0.7])
    tool = transform(rot_x(-0.4), [0, 0, 0.15])
    moved = robot.with_base(base).with_tool(robot.tool @ tool)
    q = random_q(robot, rng)
    np.testing.assert_allclose(moved.fk(q), base @ robot.fk(q) @ tool, atol=1e-12)
    np.testing.assert_allclose(moved.jacobian(q), numeric_jacobian(moved, q), atol=1e-7)


def test_lock_equals_original_with_joints_held(rng):
    robot = robots.load("panda")
    locked = robot.lock({"panda_joint1": 0.3, 6: -0.5})
    assert locked.dof == 5
    assert locked.joint_names == robot.joint_names[1:6]
    for _ in range(10):
        q = random_q(locked, rng)
        full = np.concatenate([[0.3], q, [-0.5]])
        np.testing.assert_allclose(locked.fk(q), robot.fk(full), atol=1e-12)
        np.testing.assert_allclose(locked.jacobian(q), robot.jacobian(full)[:, 1:6], atol=1e-12)


def test_lock_dexter_rail_like_the_paper():
    dexter = robots.load("dexter")
    arm = dexter.lock({"q1_rail": 0.0})
    assert arm.joint_names == ("q2_waist", "q3_shoulder", "q4_elbow")
    np.testing.assert_allclose(arm.fk([0.3, 0.4, -0.8]), dexter.fk([0.0, 0.3, 0.4, -0.8]), atol=1e-15)


@pytest.mark.parametrize(
    "values, match",
    [({"nope": 0.0}, "unknown joint"), ({9: 0.0}, "out of range"), ({0: 10.0}, "outside its limits"),
     ({i: v for i, v in enumerate(robots.load("panda").home)}, "every joint"), ({0: float("nan")}, "outside")],
)
def test_lock_bad_input(values, match):
    with pytest.raises(ModelError, match=match):
        robots.load("panda").lock(values)


def test_batched_equals_single(robot, rng):
    Q = random_q(robot, rng, 12).reshape(3, 4, robot.dof)
    T, J = robot.fk_jacobian(Q)
    assert T.shape == (3, 4, 4, 4) and J.shape == (3, 4, 6, robot.dof)
    for idx in np.ndindex(3, 4):
        Ts, Js = robot.fk_jacobian(Q[idx])
        np.testing.assert_array_equal(T[idx], Ts)
        np.testing.assert_array_equal(J[idx], Js)
        np.testing.assert_array_equal(robot.fk(Q[idx]), Ts)
    np.testing.assert_array_equal(robot.fk(Q), T)


def test_caller_arrays_not_modified(robot, rng):
    q = random_q(robot, rng)
    before = q.copy()
    robot.fk_jacobian(q)
    robot.frames(q)
    np.testing.assert_array_equal(q, before)


def test_robot_arrays_are_read_only():
    robot = robots.load("panda")
    for array in (robot.lower, robot.upper, robot.home, robot.joints[0].origin, robot.base):
        with pytest.raises(ValueError):
            array[0] = 1.0


@pytest.mark.parametrize("bad", [np.zeros(5), np.zeros((3, 6)), [[0.0] * 8], np.array([np.nan] * 7),
                                 np.array([0, 0, 0, np.inf, 0, 0, 0]), "abc", 3.0])
def test_bad_q(bad):
    robot = robots.load("panda")
    for method in (robot.fk, robot.jacobian, robot.fk_jacobian, robot.frames):
        with pytest.raises(InputError):
            method(bad)


def test_nan_in_a_batch_row_is_refused():
    robot = robots.load("panda")
    Q = np.zeros((5, 7))
    Q[3, 2] = np.nan
    with pytest.raises(InputError, match="NaN"):
        robot.fk(Q)
    with pytest.raises(InputError, match="NaN"):
        robot.jacobian(Q)


@pytest.mark.parametrize(
    "kwargs, match",
    [(dict(kind="spherical"), "unknown kind"), (dict(axis=(0, 0, 0)), "unit vector"),
     (dict(axis=(0, 0, 2)), "unit vector"), (dict(lower=1.0, upper=0.0), "exceeds"),
     (dict(origin=np.zeros((4, 4))), "rigid"), (dict(axis=(0, np.nan, 1)), "NaN"),
     (dict(velocity=-1.0), "velocity"), (dict(lower=float("nan")), "NaN")],
)
def test_bad_joint(kwargs, match):
    args = dict(name="j", kind="revolute")
    args.update(kwargs)
    with pytest.raises(ModelError, match=match):
        Joint(**args)


@pytest.mark.parametrize(
    "rows, kwargs, match",
    [([DHRow(kind="screw")], {}, "unknown joint type"), ([], {}, "at least one row"),
     ([{"a": 1.0, "bogus": 2}], {}, "unknown fields"), ([DHRow(a=float("inf"))], {}, "finite"),
     ([DHRow()], {"convention": "craig"}, "unknown DH convention"),
     ([DHRow(lower=2.0, upper=1.0)], {}, "exceeds")],
)
def test_bad_dh(rows, kwargs, match):
    with pytest.raises(ModelError, match=match):
        Robot.from_dh(rows, **kwargs)


def test_duplicate_joint_names():
    with pytest.raises(ModelError, match="duplicate"):
        Robot((Joint("a", "revolute"), Joint("a", "revolute")))


def test_within_limits():
    robot = robots.load("panda")
    assert robot.within_limits(robot.home)
    assert not robot.within_limits(robot.upper + 0.01)
    np.testing.assert_array_equal(robot.within_limits(np.stack([robot.lower, robot.upper + 1])), [True, False])


def test_absurd_offsets_refused():
    with pytest.raises(ModelError, match="translation"):
        Joint("j", "revolute", origin=transform(position=[1e300, 0, 0]))
    with pytest.raises(ModelError, match="translation"):
        robots.load("panda").with_base(transform(position=[0, 0, 1e7]))
