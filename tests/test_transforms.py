import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from kinverse import InputError
from kinverse import transforms as tf

vectors = arrays(np.float64, 3, elements=st.floats(-3.0, 3.0))
angles = st.floats(-math.pi, math.pi)


def is_rotation(R):
    return np.allclose(R @ R.T, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(R), 1.0)


@given(vectors)
def test_exp_is_a_rotation(w):
    assert is_rotation(tf.so3_exp(w))


@given(vectors, st.sampled_from([1.0, 1e-3, 1e-7, 1e-10]))
def test_log_inverts_exp_including_tiny_angles(w, scale):
    w = w * scale
    if np.linalg.norm(w) >= math.pi - 1e-9:
        return
    np.testing.assert_allclose(tf.so3_log(tf.so3_exp(w)), w, atol=1e-12 + 1e-9 * np.linalg.norm(w))


@given(vectors, st.floats(0.0, 1e-6))
def test_log_near_half_turn(axis, offset):
    if np.linalg.norm(axis) < 1e-3:
        return
    axis = axis / np.linalg.norm(axis)
    angle = math.pi - offset
    w = tf.so3_log(tf.so3_exp(angle * axis))
    assert math.isclose(np.linalg.norm(w), angle, abs_tol=1e-9)
    # At exactly pi, +axis and -axis are the same rotation.
    np.testing.assert_allclose(tf.so3_exp(w), tf.so3_exp(angle * axis), atol=1e-9)


@given(angles, st.floats(-1.5, 1.5), angles)
def test_rpy_round_trip(roll, pitch, yaw):
    R = tf.rpy_to_matrix(roll, pitch, yaw)
    assert is_rotation(R)
    np.testing.assert_allclose(tf.rpy_to_matrix(*tf.matrix_to_rpy(R)), R, atol=1e-12)


def test_rpy_is_fixed_axis_xyz():
    R = tf.rpy_to_matrix(0.1, 0.2, 0.3)
    np.testing.assert_allclose(R, tf.rot_z(0.3) @ tf.rot_y(0.2) @ tf.rot_x(0.1))


@given(vectors)
def test_quaternion_round_trip(w):
    R = tf.so3_exp(w)
    quat = tf.matrix_to_quaternion(R)
    assert quat[0] >= 0 and math.isclose(np.linalg.norm(quat), 1.0)
    np.testing.assert_allclose(tf.quaternion_to_matrix(quat), R, atol=1e-12)


def test_quaternion_order_is_wxyz():
    # A quarter turn about z: w = cos(pi/4), z = sin(pi/4).
    np.testing.assert_allclose(tf.matrix_to_quaternion(tf.rot_z(math.pi / 2)),
                               [math.sqrt(0.5), 0, 0, math.sqrt(0.5)], atol=1e-15)


@given(vectors, vectors)
def test_invert(w, p):
    T = tf.transform(tf.so3_exp(w), p)
    np.testing.assert_allclose(T @ tf.invert(T), np.eye(4), atol=1e-12)


@pytest.mark.parametrize(
    "bad",
    [np.eye(3), np.full((4, 4), np.nan), np.diag([1.0, 1.0, -1.0, 1.0]), np.diag([2.0, 1.0, 1.0, 1.0]),
     np.vstack([np.eye(4)[:3], [0, 0, 1, 1]])],
)
def test_as_pose_rejects_non_rigid(bad):
    with pytest.raises(InputError):
        tf.as_pose(bad)


def test_bad_quaternion():
    with pytest.raises(InputError, match="unit norm"):
        tf.quaternion_to_matrix([1, 1, 0, 0])


def test_conversions_refuse_what_is_not_a_rotation():
    for R in (np.zeros((3, 3)), np.ones((3, 3)), 2 * np.eye(3), np.diag([1.0, 1.0, -1.0])):
        with pytest.raises(InputError, match="rotation R is not a rotation matrix"):
            tf.matrix_to_quaternion(R)
        with pytest.raises(InputError, match="rotation R is not a rotation matrix"):
            tf.matrix_to_rpy(R)
    R = tf.rpy_to_matrix(0.1, -0.4, 2.0)
    assert np.allclose(tf.quaternion_to_matrix(tf.matrix_to_quaternion(R)), R)


def test_the_batched_maps_check_their_arguments():
    for bad, match in ((None, "must be real numbers"), ("x", "must be real numbers"), (1j, "complex"),
                       (np.zeros(2), r"shape \(\.\.\., 3\)"), (np.full(3, np.nan), "NaN")):
        with pytest.raises(InputError, match=match):
            tf.so3_exp_batch(bad)
    for bad, match in ((None, "must be real numbers"), (np.zeros(3), r"shape \(\.\.\., 3, 3\)"),
                       (np.zeros((2, 2, 2)), r"shape \(\.\.\., 3, 3\)"), (np.full((1, 3, 3), np.inf), "NaN")):
        with pytest.raises(InputError, match=match):
            tf.so3_log_batch(bad)
    w = np.array([[0.1, -0.2, 0.3], [0.0, 0.0, 3.1]])
    assert np.allclose(tf.so3_log_batch(tf.so3_exp_batch(w)), w)
    assert tf.so3_exp_batch(np.zeros((0, 3))).shape == (0, 3, 3)
