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
def _poses(frames, links, q, out):
    for k in range(frames.shape[0]):
        o = frames[k]
        f = out[k]
        parent = int(links[k, 0])
        if parent < 0:
            for r in range(3):
                for c in range(4):
                    f[r, c] = o[r, c]
        else:
            P = out[parent]
            for r in range(3):
                for c in range(4):
                    f[r, c] = P[r, 0] * o[0, c] + P[r, 1] * o[1, c] + P[r, 2] * o[2, c]
                f[r, 3] += P[r, 3]
        f[3, 0], f[3, 1], f[3, 2], f[3, 3] = 0.0, 0.0, 0.0, 1.0
        kind = o[3, 3]
        if kind == 0.0:
            continue
        value = links[k, 2] * q[int(links[k, 1])] + links[k, 3]
        ux, uy, uz = o[3, 0], o[3, 1], o[3, 2]
        if kind == 2.0:
            for r in range(3):
                f[r, 3] += (f[r, 0] * ux + f[r, 1] * uy + f[r, 2] * uz) * value
            continue
        cs = math.cos(value)
        sn = math.sin(value)
        if ux == 0.0 and uy == 0.0 and uz == 1.0:
            for r in range(3):
                a0, a1 = f[r, 0], f[r, 1]
                f[r, 0], f[r, 1] = a0 * cs + a1 * sn, a1 * cs - a0 * sn
            continue
        v = 1.0 - cs
        m00, m01, m02 = cs + v * ux * ux, v * ux * uy - sn * uz, v * ux * uz + sn * uy
        m10, m11, m12 = v * uy * ux + sn * uz, cs + v * uy * uy, v * uy * uz - sn * ux
        m20, m21, m22 = v * uz * ux - sn * uy, v * uz * uy + sn * ux, cs + v * uz * uz
        for r in range(3):
            a0, a1, a2 = f[r, 0], f[r, 1], f[r, 2]
            f[r, 0] = a0 * m00 + a1 * m10 + a2 * m20
            f[r, 1] = a0 * m01 + a1 * m11 + a2 * m21
            f[r, 2] = a0 * m02 + a1 * m12 + a2 * m22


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
def poses_batch(frames, links, Q, out):
    """World poses out (N, m, 4, 4) of every frame for configurations Q (N, n)."""
    for i in range(Q.shape[0]):
        _poses(frames, links, Q[i], out[i])


@njit(**_OPTIONS)
def poses_jacobians_batch(frames, links, Q, targets, out, J):
    """Poses out (N, m, 4, 4) and Jacobians J (N, k, 6, n) of the frames ``targets`` (k,)."""
    for i in range(Q.shape[0]):
        _poses(frames, links, Q[i], out[i])
        for t in range(targets.shape[0]):
            _jacobian(frames, links, out[i], targets[t], J[i, t])
