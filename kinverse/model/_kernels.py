"""Compiled kernels of forward kinematics and the geometric Jacobian.

Private: the public entry points are the methods of :class:`kinverse.Robot`. The chain
arrives packed (``chain``), because each array argument costs numba's dispatcher about
0.1 us. Two layouts, told apart by their numba type when a kernel compiles (the small
overloads :func:`joints_of`, :func:`joint_values`, :func:`joint_jacobian`,
:func:`fold_jacobian`, :func:`chain_dof` and :func:`coordinate_prismatic` are resolved
then), so that a kernel compiled for a plain chain holds no code of the coupled one (which
had made every plain walk about 12 % slower, and every kernel longer to compile):

- *plain* (every joint is its own coordinate), one array of shape (n + 2, 4, 4): ``chain[i]``
  for i < n is joint i's origin with its last row replaced by (axis x, axis y, axis z, 1.0 if
  prismatic else 0.0); ``chain[n]`` is the base and ``chain[n + 1]`` the tool transform.
- *coupled* (some joints mimic others), a tuple ``(joints, coupling, kinds)`` for m moving
  joints and n coordinates: ``joints`` (m + 2, 4, 4) is the plain layout of the moving joints;
  ``coupling`` (m, 3) holds each joint's ``value = multiplier * q[index] + offset`` as
  (index, multiplier, offset); ``kinds`` (n,) is 1.0 where coordinate c is prismatic. A
  coupled joint's motion enters column ``index`` of the Jacobian, scaled by its multiplier.

Every kernel is compiled with ``nogil`` (batches can run on threads) and ``cache``. The ones
other kernels call (``fk``, ``fk_jacobian``, ``rotate``, ``pose_error``, ``rotation_log``,
``all_finite``) are inlined into their callers, here and in other modules: numba links a call
to another compiled function to whichever copy of it the process loaded first, and two copies
may differ in the last bit, which made solver results depend on what had run before. An
inlined copy lives in its caller's cache, which numba checks against the caller's file only;
:mod:`kinverse._numba_cache` stamps each cache with the files its code comes from as well.
The kernels Python calls with one configuration are in :mod:`kinverse.model._single`.

The state of the chain is kept in scalars (a rotation r00..r22 and a position px..pz)
rather than small arrays: numba then keeps it in registers, with no allocation per joint.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinverse.model._layout import chain_dof, fold_jacobian, joint_jacobian, joint_values, joints_of

_OPTIONS = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}


@njit(inline="always", **_OPTIONS)
def all_finite(q):
    for i in range(q.shape[0]):
        v = q[i]
        if not (v == v) or v == math.inf or v == -math.inf:
            return False
    return True


@njit(inline="always", **_OPTIONS)
def rotate(a00, a01, a02, a10, a11, a12, a20, a21, a22, ux, uy, uz, c, s):
    """``A @ M``: a rotation A (row by row) times the turn M about the unit axis u, where
    ``c``, ``s`` are the angle's cosine and sine; the one joint motion of chains and trees.

    About a coordinate axis (+ or -), as for every DH and most URDF joints, the product mixes
    two columns of A; otherwise M is Rodrigues' ``c I + s [u]x + (1 - c) u u^T``.
    """
    if ux == 0.0 and uy == 0.0 and (uz == 1.0 or uz == -1.0):
        s = s * uz
        return (a00 * c + a01 * s, a01 * c - a00 * s, a02,
                a10 * c + a11 * s, a11 * c - a10 * s, a12,
                a20 * c + a21 * s, a21 * c - a20 * s, a22)
    if uy == 0.0 and uz == 0.0 and (ux == 1.0 or ux == -1.0):
        s = s * ux
        return (a00, a01 * c + a02 * s, a02 * c - a01 * s,
                a10, a11 * c + a12 * s, a12 * c - a11 * s,
                a20, a21 * c + a22 * s, a22 * c - a21 * s)
    if ux == 0.0 and uz == 0.0 and (uy == 1.0 or uy == -1.0):
        s = s * uy
        return (a00 * c - a02 * s, a01, a02 * c + a00 * s,
                a10 * c - a12 * s, a11, a12 * c + a10 * s,
                a20 * c - a22 * s, a21, a22 * c + a20 * s)
    v = 1.0 - c
    m00, m01, m02 = c + v * ux * ux, v * ux * uy - s * uz, v * ux * uz + s * uy
    m10, m11, m12 = v * uy * ux + s * uz, c + v * uy * uy, v * uy * uz - s * ux
    m20, m21, m22 = v * uz * ux - s * uy, v * uz * uy + s * ux, c + v * uz * uz
    return (a00 * m00 + a01 * m10 + a02 * m20, a00 * m01 + a01 * m11 + a02 * m21,
            a00 * m02 + a01 * m12 + a02 * m22,
            a10 * m00 + a11 * m10 + a12 * m20, a10 * m01 + a11 * m11 + a12 * m21,
            a10 * m02 + a11 * m12 + a12 * m22,
            a20 * m00 + a21 * m10 + a22 * m20, a20 * m01 + a21 * m11 + a22 * m21,
            a20 * m02 + a21 * m12 + a22 * m22)


@njit(inline="always", **_OPTIONS)
def _chain_walk(chain, q, T_out, J_out, frames_out, mode):
    """Walk the chain once; mode 0 = pose only, 1 = pose and Jacobian, 2 = pose and frames.

    Joint i: ``T_i = T_{i-1} @ origins[i] @ motion(axes[i], q[i])``, motion a rotation
    about (revolute) or a translation along (prismatic) the unit axis of the joint frame.
    """
    n = q.shape[0]
    base = chain[n]
    tool = chain[n + 1]
    r00, r01, r02, px = base[0, 0], base[0, 1], base[0, 2], base[0, 3]
    r10, r11, r12, py = base[1, 0], base[1, 1], base[1, 2], base[1, 3]
    r20, r21, r22, pz = base[2, 0], base[2, 1], base[2, 2], base[2, 3]
    for i in range(n):
        o = chain[i]
        # T <- T @ origin
        a00 = r00 * o[0, 0] + r01 * o[1, 0] + r02 * o[2, 0]
        a01 = r00 * o[0, 1] + r01 * o[1, 1] + r02 * o[2, 1]
        a02 = r00 * o[0, 2] + r01 * o[1, 2] + r02 * o[2, 2]
        a10 = r10 * o[0, 0] + r11 * o[1, 0] + r12 * o[2, 0]
        a11 = r10 * o[0, 1] + r11 * o[1, 1] + r12 * o[2, 1]
        a12 = r10 * o[0, 2] + r11 * o[1, 2] + r12 * o[2, 2]
        a20 = r20 * o[0, 0] + r21 * o[1, 0] + r22 * o[2, 0]
        a21 = r20 * o[0, 1] + r21 * o[1, 1] + r22 * o[2, 1]
        a22 = r20 * o[0, 2] + r21 * o[1, 2] + r22 * o[2, 2]
        qx = px + r00 * o[0, 3] + r01 * o[1, 3] + r02 * o[2, 3]
        qy = py + r10 * o[0, 3] + r11 * o[1, 3] + r12 * o[2, 3]
        qz = pz + r20 * o[0, 3] + r21 * o[1, 3] + r22 * o[2, 3]
        ux, uy, uz = o[3, 0], o[3, 1], o[3, 2]
        prismatic = o[3, 3] != 0.0
        # The joint axis in the base frame; the joint's own motion leaves it unchanged.
        zx = a00 * ux + a01 * uy + a02 * uz
        zy = a10 * ux + a11 * uy + a12 * uz
        zz = a20 * ux + a21 * uy + a22 * uz
        if mode == 1:
            if prismatic:
                J_out[0, i] = zx
                J_out[1, i] = zy
                J_out[2, i] = zz
                J_out[3, i] = 0.0
                J_out[4, i] = 0.0
                J_out[5, i] = 0.0
            else:
                # Joint origin kept in the linear rows until the tool position is known.
                J_out[0, i] = qx
                J_out[1, i] = qy
                J_out[2, i] = qz
                J_out[3, i] = zx
                J_out[4, i] = zy
                J_out[5, i] = zz
        if prismatic:
            d = q[i]
            px, py, pz = qx + zx * d, qy + zy * d, qz + zz * d
            r00, r01, r02 = a00, a01, a02
            r10, r11, r12 = a10, a11, a12
            r20, r21, r22 = a20, a21, a22
        else:
            c = math.cos(q[i])
            s = math.sin(q[i])
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotate(
                a00, a01, a02, a10, a11, a12, a20, a21, a22, ux, uy, uz, c, s)
            px, py, pz = qx, qy, qz
        if mode == 2:
            f = frames_out[i]
            f[0, 0], f[0, 1], f[0, 2], f[0, 3] = r00, r01, r02, px
            f[1, 0], f[1, 1], f[1, 2], f[1, 3] = r10, r11, r12, py
            f[2, 0], f[2, 1], f[2, 2], f[2, 3] = r20, r21, r22, pz
            f[3, 0], f[3, 1], f[3, 2], f[3, 3] = 0.0, 0.0, 0.0, 1.0
    t = tool
    T_out[0, 0] = r00 * t[0, 0] + r01 * t[1, 0] + r02 * t[2, 0]
    T_out[0, 1] = r00 * t[0, 1] + r01 * t[1, 1] + r02 * t[2, 1]
    T_out[0, 2] = r00 * t[0, 2] + r01 * t[1, 2] + r02 * t[2, 2]
    T_out[1, 0] = r10 * t[0, 0] + r11 * t[1, 0] + r12 * t[2, 0]
    T_out[1, 1] = r10 * t[0, 1] + r11 * t[1, 1] + r12 * t[2, 1]
    T_out[1, 2] = r10 * t[0, 2] + r11 * t[1, 2] + r12 * t[2, 2]
    T_out[2, 0] = r20 * t[0, 0] + r21 * t[1, 0] + r22 * t[2, 0]
    T_out[2, 1] = r20 * t[0, 1] + r21 * t[1, 1] + r22 * t[2, 1]
    T_out[2, 2] = r20 * t[0, 2] + r21 * t[1, 2] + r22 * t[2, 2]
    ex = px + r00 * t[0, 3] + r01 * t[1, 3] + r02 * t[2, 3]
    ey = py + r10 * t[0, 3] + r11 * t[1, 3] + r12 * t[2, 3]
    ez = pz + r20 * t[0, 3] + r21 * t[1, 3] + r22 * t[2, 3]
    T_out[0, 3] = ex
    T_out[1, 3] = ey
    T_out[2, 3] = ez
    T_out[3, 0] = 0.0
    T_out[3, 1] = 0.0
    T_out[3, 2] = 0.0
    T_out[3, 3] = 1.0
    if mode == 1:
        for i in range(n):
            if chain[i, 3, 3] == 0.0:
                # Revolute column: z_i x (p - o_i)  (linear), z_i (angular).
                dx = ex - J_out[0, i]
                dy = ey - J_out[1, i]
                dz = ez - J_out[2, i]
                zx, zy, zz = J_out[3, i], J_out[4, i], J_out[5, i]
                J_out[0, i] = zy * dz - zz * dy
                J_out[1, i] = zz * dx - zx * dz
                J_out[2, i] = zx * dy - zy * dx


@njit(inline="always", **_OPTIONS)
def fk(chain, q, T_out):
    """Tool pose into T_out (4, 4); False when q has the wrong length or NaN or infinity."""
    if q.shape[0] != chain_dof(chain) or not all_finite(q):
        return False
    _chain_walk(joints_of(chain), joint_values(chain, q), T_out, T_out, T_out[np.newaxis], 0)
    return True


@njit(inline="always", **_OPTIONS)
def fk_jacobian(chain, q, T_out, J_out):
    """Tool pose into T_out (4, 4) and Jacobian into J_out (6, n); False on a bad q."""
    if q.shape[0] != chain_dof(chain) or J_out.shape[1] != q.shape[0] or not all_finite(q):
        return False
    J_joints = joint_jacobian(chain, J_out)
    _chain_walk(joints_of(chain), joint_values(chain, q), T_out, J_joints, T_out[np.newaxis], 1)
    fold_jacobian(chain, J_joints, J_out)
    return True


@njit(**_OPTIONS)
def frames(chain, q, T_out, frames_out):
    """Joint frames after each joint's motion into frames_out (m, 4, 4), tool pose into T_out."""
    if q.shape[0] != chain_dof(chain) or not all_finite(q):
        return False
    _chain_walk(joints_of(chain), joint_values(chain, q), T_out, T_out, frames_out, 2)
    return True


@njit(**_OPTIONS)
def fk_batch(chain, Q, T_out):
    """Tool poses (N, 4, 4) for configurations Q (N, n); index of the first bad row or -1."""
    for k in range(Q.shape[0]):
        if not fk(chain, Q[k], T_out[k]):
            return k
    return -1


@njit(**_OPTIONS)
def fk_jacobian_batch(chain, Q, T_out, J_out):
    """Tool poses (N, 4, 4) and Jacobians (N, 6, n); index of the first bad row or -1."""
    for k in range(Q.shape[0]):
        if not fk_jacobian(chain, Q[k], T_out[k], J_out[k]):
            return k
    return -1


@njit(inline="always", **_OPTIONS)
def rotation_log(R, out):
    """Rotation vector (3,) of a rotation matrix R (3, 3) into out; angle in [0, pi].

    The same formulas as :func:`kinverse.transforms.so3_log`: Taylor terms near the
    identity and the symmetric part near a half turn, where angle / (2 sin angle) fails.
    """
    vx = R[2, 1] - R[1, 2]
    vy = R[0, 2] - R[2, 0]
    vz = R[1, 0] - R[0, 1]
    s = 0.5 * math.sqrt(vx * vx + vy * vy + vz * vz)
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    theta = math.atan2(s, c)
    if theta < 1e-7:
        f = 0.5 * (1.0 + theta * theta / 6.0)
        out[0], out[1], out[2] = f * vx, f * vy, f * vz
    elif theta < math.pi - 1e-4:
        f = theta / (2.0 * s)
        out[0], out[1], out[2] = f * vx, f * vy, f * vz
    else:
        b0 = 0.5 * (R[0, 0] + R[0, 0]) - c
        b1 = 0.5 * (R[1, 1] + R[1, 1]) - c
        b2 = 0.5 * (R[2, 2] + R[2, 2]) - c
        k = 0
        if b1 > b0 and b1 >= b2:
            k = 1
        elif b2 > b0 and b2 > b1:
            k = 2
        bkk = max((b0, b1, b2)[k], 1e-300)
        ax = (0.5 * (R[k, 0] + R[0, k]) - (c if k == 0 else 0.0)) / math.sqrt(bkk)
        ay = (0.5 * (R[k, 1] + R[1, k]) - (c if k == 1 else 0.0)) / math.sqrt(bkk)
        az = (0.5 * (R[k, 2] + R[2, k]) - (c if k == 2 else 0.0)) / math.sqrt(bkk)
        norm = math.sqrt(ax * ax + ay * ay + az * az)
        ax, ay, az = ax / norm, ay / norm, az / norm
        if ax * vx + ay * vy + az * vz < 0.0:
            ax, ay, az = -ax, -ay, -az
        out[0], out[1], out[2] = theta * ax, theta * ay, theta * az


@njit(inline="always", **_OPTIONS)
def pose_error(T_d, T, out):
    """The 6-D pose error [p_d - p; log(R_d R^T)] into out (6,), world frame."""
    out[0] = T_d[0, 3] - T[0, 3]
    out[1] = T_d[1, 3] - T[1, 3]
    out[2] = T_d[2, 3] - T[2, 3]
    R = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            R[i, j] = T_d[i, 0] * T[j, 0] + T_d[i, 1] * T[j, 1] + T_d[i, 2] * T[j, 2]
    rotation_log(R, out[3:])
