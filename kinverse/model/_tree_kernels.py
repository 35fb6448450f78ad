"""Compiled forward kinematics and frame Jacobians of a kinematic tree.

Private: the public entry points are the methods of :class:`kinverse.Model`. The tree arrives
as two arrays, frames in topological order (a parent before its children):

- ``frames`` (m, 4, 4): frame k's origin relative to its parent frame, with the last row
  replaced by (axis x, axis y, axis z, kind): kind 0 fixed, 1 revolute, 2 prismatic.
- ``links`` (m, 4): parent index (-1 for the world), coordinate index (-1 when fixed),
  multiplier and offset; a moving frame turns or slides by ``multiplier * q[index] + offset``.

A frame's pose is its parent's pose, then its origin, then its motion, as in
:mod:`kinverse.model._kernels`; the Jacobian column of a joint ancestor of frame f is
``(z x (p_f - o), z)`` (revolute) or ``(z, 0)`` (prismatic), times the multiplier, added to
the column of its coordinate.
"""

from __future__ import annotations

import math

from numba import njit

_OPTIONS = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}


@njit(inline="always", **_OPTIONS)
def _poses(frames, links, q, out, needed):
    # Scalars rather than small arrays, as in _kernels._chain_walk: numba keeps them in registers.
    # needed (m,) bool: frames whose poses are wanted (ancestors included); others are skipped.
    for k in range(frames.shape[0]):
        if not needed[k]:
            continue
        o = frames[k]
        parent = int(links[k, 0])
        if parent < 0:
            a00, a01, a02, px = o[0, 0], o[0, 1], o[0, 2], o[0, 3]
            a10, a11, a12, py = o[1, 0], o[1, 1], o[1, 2], o[1, 3]
            a20, a21, a22, pz = o[2, 0], o[2, 1], o[2, 2], o[2, 3]
        else:
            P = out[parent]
            r00, r01, r02 = P[0, 0], P[0, 1], P[0, 2]
            r10, r11, r12 = P[1, 0], P[1, 1], P[1, 2]
            r20, r21, r22 = P[2, 0], P[2, 1], P[2, 2]
            a00 = r00 * o[0, 0] + r01 * o[1, 0] + r02 * o[2, 0]
            a01 = r00 * o[0, 1] + r01 * o[1, 1] + r02 * o[2, 1]
            a02 = r00 * o[0, 2] + r01 * o[1, 2] + r02 * o[2, 2]
            a10 = r10 * o[0, 0] + r11 * o[1, 0] + r12 * o[2, 0]
            a11 = r10 * o[0, 1] + r11 * o[1, 1] + r12 * o[2, 1]
            a12 = r10 * o[0, 2] + r11 * o[1, 2] + r12 * o[2, 2]
            a20 = r20 * o[0, 0] + r21 * o[1, 0] + r22 * o[2, 0]
            a21 = r20 * o[0, 1] + r21 * o[1, 1] + r22 * o[2, 1]
            a22 = r20 * o[0, 2] + r21 * o[1, 2] + r22 * o[2, 2]
            px = P[0, 3] + r00 * o[0, 3] + r01 * o[1, 3] + r02 * o[2, 3]
            py = P[1, 3] + r10 * o[0, 3] + r11 * o[1, 3] + r12 * o[2, 3]
            pz = P[2, 3] + r20 * o[0, 3] + r21 * o[1, 3] + r22 * o[2, 3]
        kind = o[3, 3]
        if kind != 0.0:
            value = links[k, 2] * q[int(links[k, 1])] + links[k, 3]
            ux, uy, uz = o[3, 0], o[3, 1], o[3, 2]
            if kind == 2.0:
                px += (a00 * ux + a01 * uy + a02 * uz) * value
                py += (a10 * ux + a11 * uy + a12 * uz) * value
                pz += (a20 * ux + a21 * uy + a22 * uz) * value
            else:
                cs = math.cos(value)
                sn = math.sin(value)
                if ux == 0.0 and uy == 0.0 and uz == 1.0:
                    a00, a01 = a00 * cs + a01 * sn, a01 * cs - a00 * sn
                    a10, a11 = a10 * cs + a11 * sn, a11 * cs - a10 * sn
                    a20, a21 = a20 * cs + a21 * sn, a21 * cs - a20 * sn
                else:
                    v = 1.0 - cs
                    m00, m01, m02 = cs + v * ux * ux, v * ux * uy - sn * uz, v * ux * uz + sn * uy
                    m10, m11, m12 = v * uy * ux + sn * uz, cs + v * uy * uy, v * uy * uz - sn * ux
                    m20, m21, m22 = v * uz * ux - sn * uy, v * uz * uy + sn * ux, cs + v * uz * uz
                    a00, a01, a02 = (a00 * m00 + a01 * m10 + a02 * m20, a00 * m01 + a01 * m11 + a02 * m21,
                                     a00 * m02 + a01 * m12 + a02 * m22)
                    a10, a11, a12 = (a10 * m00 + a11 * m10 + a12 * m20, a10 * m01 + a11 * m11 + a12 * m21,
                                     a10 * m02 + a11 * m12 + a12 * m22)
                    a20, a21, a22 = (a20 * m00 + a21 * m10 + a22 * m20, a20 * m01 + a21 * m11 + a22 * m21,
                                     a20 * m02 + a21 * m12 + a22 * m22)
        f = out[k]
        f[0, 0], f[0, 1], f[0, 2], f[0, 3] = a00, a01, a02, px
        f[1, 0], f[1, 1], f[1, 2], f[1, 3] = a10, a11, a12, py
        f[2, 0], f[2, 1], f[2, 2], f[2, 3] = a20, a21, a22, pz
        f[3, 0], f[3, 1], f[3, 2], f[3, 3] = 0.0, 0.0, 0.0, 1.0


@njit(inline="always", **_OPTIONS)
def _jacobian(frames, links, poses, target, J):
    for r in range(6):
        for c in range(J.shape[1]):
            J[r, c] = 0.0
    px, py, pz = poses[target, 0, 3], poses[target, 1, 3], poses[target, 2, 3]
    a = target
    while a >= 0:
        o = frames[a]
        if o[3, 3] != 0.0:
            T = poses[a]
            ux, uy, uz = o[3, 0], o[3, 1], o[3, 2]
            zx = T[0, 0] * ux + T[0, 1] * uy + T[0, 2] * uz
            zy = T[1, 0] * ux + T[1, 1] * uy + T[1, 2] * uz
            zz = T[2, 0] * ux + T[2, 1] * uy + T[2, 2] * uz
            k = int(links[a, 1])
            m = links[a, 2]
            if o[3, 3] == 2.0:
                J[0, k] += m * zx
                J[1, k] += m * zy
                J[2, k] += m * zz
            else:
                dx, dy, dz = px - T[0, 3], py - T[1, 3], pz - T[2, 3]
                J[0, k] += m * (zy * dz - zz * dy)
                J[1, k] += m * (zz * dx - zx * dz)
                J[2, k] += m * (zx * dy - zy * dx)
                J[3, k] += m * zx
                J[4, k] += m * zy
                J[5, k] += m * zz
        a = int(links[a, 0])


@njit(**_OPTIONS)
def poses_batch(frames, links, Q, out, needed):
    """World poses out (N, m, 4, 4) of the needed frames for configurations Q (N, n)."""
    for i in range(Q.shape[0]):
        _poses(frames, links, Q[i], out[i], needed)


@njit(**_OPTIONS)
def poses_jacobians_batch(frames, links, Q, targets, out, J, needed):
    """Poses out (N, m, 4, 4) and Jacobians J (N, k, 6, n) of the frames ``targets`` (k,)."""
    for i in range(Q.shape[0]):
        _poses(frames, links, Q[i], out[i], needed)
        for t in range(targets.shape[0]):
            _jacobian(frames, links, out[i], targets[t], J[i, t])


@njit(inline="always", **_OPTIONS)
def _finite(q):
    for i in range(q.shape[0]):
        v = q[i]
        if v - v != 0.0:  # NaN or infinite
            return False
    return True


@njit(**_OPTIONS)
def poses_one(frames, links, q, out, needed):
    """World poses out (m, 4, 4) of the needed frames for one q (n,); False if q is not finite."""
    if not _finite(q):
        return False
    _poses(frames, links, q, out, needed)
    return True


@njit(**_OPTIONS)
def jacobians_one(frames, links, q, targets, scratch, J, needed):
    """Jacobians J (k, 6, n) of the frames ``targets`` for one q; poses into scratch (m, 4, 4)."""
    if not _finite(q):
        return False
    _poses(frames, links, q, scratch, needed)
    for t in range(targets.shape[0]):
        _jacobian(frames, links, scratch, targets[t], J[t])
    return True
