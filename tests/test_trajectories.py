"""Trajectories: shapes, endpoints, twists against finite differences, validation."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import random_q
from hypothesis import given, settings
from hypothesis import strategies as st
from pathfile_reference import rotation_rates_per_sample

from kinverse import robots
from kinverse import trajectories as tr
from kinverse.exceptions import InputError
from kinverse.transforms import rot_x, rot_z, so3_exp, so3_log, transform


def _fd_velocity(traj):
    return np.gradient(traj.positions, traj.t, axis=0)


def _fd_angular(traj):
    R = traj.poses[:, :3, :3]
    w = np.array([so3_log(R[k + 1] @ R[k - 1].T) / (traj.t[k + 1] - traj.t[k - 1]) for k in range(1, len(traj) - 1)])
    return w


@pytest.mark.parametrize("profile", ["quintic", "trapezoidal", "linear"])
def test_scaling_endpoints_and_derivative(profile):
    tau = np.linspace(0, 1, 2001)
    s, ds = tr.PROFILES[profile](tau)
    assert s[0] == pytest.approx(0.0) and s[-1] == pytest.approx(1.0)
    assert np.all(np.diff(s) >= -1e-15)
    fd = np.gradient(s, tau)
    np.testing.assert_allclose(ds[1:-1], fd[1:-1], atol=2e-3 if profile != "trapezoidal" else 3e-3)


def test_quintic_rest_to_rest():
    _, ds = tr.quintic([0.0, 1.0])
    assert ds.tolist() == [0.0, 0.0]


@pytest.mark.parametrize("profile", ["quintic", "trapezoidal", "linear"])
def test_line_positions_and_velocity(profile):
    a, b = np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.2, 0.1])
    traj = tr.line(a, b, 2.0, 1e-3, profile=profile)
    assert len(traj) == 2001 and traj.dt == pytest.approx(1e-3)
    np.testing.assert_allclose(traj.positions[0], a)
    np.testing.assert_allclose(traj.positions[-1], b, atol=1e-12)
    # Straight: every point on the segment.
    d = (traj.positions - a) @ (b - a) / np.dot(b - a, b - a)
    np.testing.assert_allclose(traj.positions, a + d[:, None] * (b - a), atol=1e-12)
    np.testing.assert_allclose(traj.twists[1:-1, :3], _fd_velocity(traj)[1:-1], atol=2e-3)
    assert np.all(traj.twists[:, 3:] == 0)
    np.testing.assert_allclose(traj.poses[:, :3, :3], np.broadcast_to(np.eye(3), (2001, 3, 3)))


def test_line_between_poses_slerps_orientation():
    T0 = transform(rot_x(0.3), [0.2, 0.0, 0.4])
    T1 = transform(rot_z(2.5) @ rot_x(-0.4), [0.4, 0.1, 0.3])
    traj = tr.line(T0, T1, 1.0, 1e-3)
    np.testing.assert_allclose(traj.poses[0], T0, atol=1e-12)
    np.testing.assert_allclose(traj.poses[-1], T1, atol=1e-9)
    np.testing.assert_allclose(traj.twists[1:-1, 3:], _fd_angular(traj), atol=1e-4)
    # The rotation axis is fixed in the world frame: R(s) R0ᵀ keeps the axis of R1 R0ᵀ.
    axis = so3_log(T1[:3, :3] @ T0[:3, :3].T)
    mid = so3_log(traj.poses[500, :3, :3] @ T0[:3, :3].T)
    np.testing.assert_allclose(np.cross(mid, axis), 0.0, atol=1e-9)


def test_line_holds_given_orientation():
    R = rot_x(0.7)
    traj = tr.line([0, 0, 0], [1, 0, 0], 1.0, 0.1, orientation=R)
    np.testing.assert_allclose(traj.poses[:, :3, :3], np.broadcast_to(R, (11, 3, 3)))


def test_circle_geometry_and_velocity():
    c, r, n = np.array([0.4, 0.0, 0.3]), 0.1, np.array([0.0, 1.0, 1.0]) / np.sqrt(2)
    traj = tr.circle(c, r, n, 2.0, 1e-3, turns=1.0, profile="linear")
    rel = traj.positions - c
    np.testing.assert_allclose(np.linalg.norm(rel, axis=1), r, atol=1e-12)
    np.testing.assert_allclose(rel @ n, 0.0, atol=1e-12)
    np.testing.assert_allclose(traj.positions[0], traj.positions[-1], atol=1e-12)
    np.testing.assert_allclose(traj.twists[1:-1, :3], _fd_velocity(traj)[1:-1], atol=1e-4)
    assert np.linalg.norm(traj.twists[1000, :3]) == pytest.approx(2 * np.pi * r / 2.0, rel=1e-9)


def test_arc_sweeps_the_angle():
    traj = tr.arc([0, 0, 0], [1, 0, 0.5], np.pi / 2, [0, 0, 1], 1.0, 0.01)
    np.testing.assert_allclose(traj.positions[-1], [0, 1, 0], atol=1e-12)


def test_sampled_twists_by_finite_differences():
    t = np.linspace(0, 1, 1001)
    p = np.stack([np.sin(t), t**2, np.zeros_like(t)], axis=1)
    R = np.stack([so3_exp([0.0, 0.0, 0.8 * ti]) for ti in t])
    poses = np.broadcast_to(np.eye(4), (1001, 4, 4)).copy()
    poses[:, :3, :3], poses[:, :3, 3] = R, p
    traj = tr.sampled(t, poses)
    np.testing.assert_allclose(traj.twists[1:-1, :3], np.stack([np.cos(t), 2 * t, 0 * t], 1)[1:-1], atol=1e-5)
    np.testing.assert_allclose(traj.twists[:, 5], 0.8, atol=1e-9)
    assert tr.sampled(t, p).poses.shape == (1001, 4, 4)


def test_joint_path_matches_forward_kinematics(rng):
    robot = robots.load("panda")
    t = np.linspace(0, 1, 501)
    q0, q1 = random_q(robot, rng), random_q(robot, rng)
    Q = q0 + np.outer(t, q1 - q0) * 0.2
    traj = tr.joint_path(robot, t, Q)
    np.testing.assert_allclose(traj.poses[250], robot.fk(Q[250]), atol=1e-12)
    np.testing.assert_allclose(traj.twists[1:-1, :3], _fd_velocity(traj)[1:-1], atol=1e-4)
    np.testing.assert_allclose(traj.twists[1:-1, 3:], _fd_angular(traj), atol=1e-4)


@settings(max_examples=25, deadline=None)
@given(duration=st.floats(0.05, 5.0), dt=st.floats(1e-3, 0.05))
def test_line_times_cover_duration(duration, dt):
    traj = tr.line([0, 0, 0], [1, 1, 1], duration, dt)
    assert traj.t[0] == 0.0 and traj.t[-1] >= duration - 1e-9 * duration
    assert np.all(np.diff(traj.t) > 0)
    np.testing.assert_allclose(traj.positions[-1], [1, 1, 1], atol=1e-12)


def test_arrays_are_read_only():
    traj = tr.line([0, 0, 0], [1, 0, 0], 1.0, 0.1)
    for arr in (traj.t, traj.poses, traj.twists):
        with pytest.raises(ValueError):
            arr[0] = 0.0


def _good():
    return np.arange(3.0), np.broadcast_to(np.eye(4), (3, 4, 4)).copy(), np.zeros((3, 6))


@pytest.mark.parametrize("case,match", [
    ("nan_t", "NaN"), ("nan_pose", "NaN"), ("non_monotonic", "strictly increasing"),
    ("pose_shape", r"shape \(3, 4, 4\)"), ("twist_shape", r"shape \(3, 6\)"), ("non_rigid", "rigid"),
])
def test_bad_trajectories(case, match):
    t, poses, twists = _good()
    if case == "nan_t":
        t[1] = np.nan
    elif case == "nan_pose":
        poses[1, 0, 3] = np.nan
    elif case == "non_monotonic":
        t[2] = 1.0
    elif case == "pose_shape":
        poses = poses[:2]
    elif case == "twist_shape":
        twists = np.zeros((3, 3))
    elif case == "non_rigid":
        poses[1, 0, 0] = 2.0
    with pytest.raises(InputError, match=match):
        tr.Trajectory(t, poses, twists)


@pytest.mark.parametrize("call", [
    lambda: tr.line([0, 0, 0], [1, 0], 1.0, 0.1),
    lambda: tr.line([0, 0, 0], [1, 0, np.nan], 1.0, 0.1),
    lambda: tr.line([0, 0, 0], [1, 0, 0], -1.0, 0.1),
    lambda: tr.line([0, 0, 0], [1, 0, 0], 1.0, 0.0),
    lambda: tr.line([0, 0, 0], [1, 0, 0], 1.0, 0.1, profile="cubic"),
    lambda: tr.line([0, 0, 0], np.eye(4), 1.0, 0.1),
    lambda: tr.circle([0, 0, 0], 0.0, [0, 0, 1], 1.0, 0.1),
    lambda: tr.circle([0, 0, 0], 0.1, [0, 0, 0], 1.0, 0.1),
    lambda: tr.arc([0, 0, 0], [0, 0, 1], 1.0, [0, 0, 1], 1.0, 0.1),
    lambda: tr.sampled([0.0, 1.0, 0.5], np.zeros((3, 3))),
    lambda: tr.sampled([0.0, 1.0, 2.0], np.zeros((2, 3))),
    lambda: tr.joint_path(robots.load("panda"), [0.0, 1.0], np.zeros((2, 6))),
    lambda: tr.trapezoidal([0.5], blend=0.7),
])
def test_bad_constructor_input(call):
    with pytest.raises(InputError):
        call()


# ---------------------------------------------------------------------- batched SO(3), vectorized rates
def _rotations_with_edge_angles(rng, n):
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = rng.uniform(0, np.pi, n)
    angles[:6] = [0.0, 1e-12, 1e-8, 1e-7, np.pi - 1e-5, np.pi]
    return axes * angles[:, None]


def test_batched_exp_and_log_equal_the_scalar_ones():
    from kinverse.transforms import so3_exp_batch, so3_log_batch

    w = _rotations_with_edge_angles(np.random.default_rng(4), 200)
    R = so3_exp_batch(w)
    np.testing.assert_allclose(R, np.stack([so3_exp(v) for v in w]), rtol=0, atol=1e-14)
    np.testing.assert_allclose(so3_log_batch(R), np.stack([so3_log(r) for r in R]), rtol=0, atol=1e-12)


def test_sampled_rates_equal_the_per_sample_loop():
    rng = np.random.default_rng(9)
    t = np.cumsum(rng.uniform(0.01, 0.1, 60))
    poses = np.tile(np.eye(4), (60, 1, 1))
    poses[:, :3, :3] = np.stack([so3_exp(v) for v in np.cumsum(rng.normal(0, 0.4, (60, 3)), axis=0)])
    traj = tr.sampled(t, poses)
    np.testing.assert_allclose(traj.twists[:, 3:], rotation_rates_per_sample(t, poses[:, :3, :3]),
                               rtol=0, atol=1e-12)


def test_sampled_builds_what_the_public_constructor_accepts_and_freezes_it():
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.01, 0.1, 30))
    poses = np.stack([transform(so3_exp(rng.normal(size=3)), rng.uniform(-1, 1, 3)) for _ in t])
    given = poses.copy()
    traj = tr.sampled(t, poses)
    again = tr.Trajectory(traj.t, traj.poses, traj.twists)  # the public checks accept it unchanged
    for a, b in ((traj.t, again.t), (traj.poses, again.poses), (traj.twists, again.twists)):
        assert np.array_equal(a, b) and not a.flags.writeable
    assert poses.flags.writeable and np.array_equal(poses, given)  # the caller's array untouched


def test_sampled_refuses_twists_that_overflow():
    with pytest.raises(InputError, match="twists"):
        tr.sampled([0.0, 1e-300], [[-1e308, 0.0, 0.0], [1e308, 0.0, 0.0]])


def test_a_nan_end_point_is_named_as_nan_not_as_a_shape():
    with pytest.raises(InputError, match=r"line start \(.*\) contains NaN or infinite values"):
        tr.line([np.nan, 0.0, 0.0], [0.0, 0.0, 0.0], 1.0, 0.1)
    with pytest.raises(InputError, match=r"must have shape \(3,\), got shape \(2,\)"):
        tr.line([0.0, 0.0], [0.0, 0.0, 0.0], 1.0, 0.1)
    with pytest.raises(InputError, match="circle centre|circle center|NaN"):
        tr.circle([0.0, np.inf, 0.0], 0.1, [0.0, 0.0, 1.0], 1.0, 0.1)
