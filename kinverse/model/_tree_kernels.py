"""Compiled forward kinematics and frame Jacobians of a kinematic tree.

Private: the public entry points are the methods of :class:`kinverse.Model`. The tree arrives
as two arrays, frames in topological order (a parent before its children):

- ``frames`` (m, 4, 4): frame k's origin relative to its parent frame, with the last row
  replaced by (axis x, axis y, axis z, kind): kind 0 fixed, 1 revolute, 2 prismatic.
- ``links`` (m, 5): parent index (-1 for the world), coordinate index (-1 when fixed),
  multiplier, offset, and 1.0 when the origin's rotation is the identity (else 0.0); a
  moving frame turns or slides by ``multiplier * q[index] + offset``.

A frame's pose is its parent's pose, then its origin, then its motion
(:func:`kinverse.model._kernels.rotate`, shared with the serial chain); the Jacobian column
of a joint ancestor of frame f is ``(z x (p_f - o), z)`` (revolute) or ``(z, 0)``
(prismatic), times the multiplier, added to the column of its coordinate.

Which frames a call computes is a *plan*, an index array: ``plan[0]`` = n, the number of
coordinates (q's length, checked), ``plan[1]`` = t, the number of target frames,
``plan[2:2 + t]`` the targets, then one entry per frame, 1 for a frame to compute (the targets
and their ancestors, or every frame) and 0 for one to skip. One array instead of a mask and
a target list saves a dispatch argument.
"""

from __future__ import annotations

import math
from functools import cache
from typing import Any

import numpy as np
from numba import njit, types

from kinverse.model._kernels import rotate
from kinverse.model._single import ANY_Q

_OPTIONS = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}


@njit(inline="always", **_OPTIONS)
def _poses(frames, links, q, out, needed):
    """World poses into out (m, 4, 4) of the frames k where ``needed[k]`` (m,) is nonzero.

    ``needed`` must hold every ancestor of a needed frame. Scalars rather than small arrays,
    as in :mod:`kinverse.model._kernels`: numba keeps them in registers. The body stays in
    the loop and reads elements by full index: as an inlined helper, or through row views,
    the same code ran 1.5 to 3 times slower.
    """
    for k in range(frames.shape[0]):
        if not needed[k]:
            continue
        parent = int(links[k, 0])
        tx, ty, tz = frames[k, 0, 3], frames[k, 1, 3], frames[k, 2, 3]
        if parent < 0:
            a00, a01, a02, px = frames[k, 0, 0], frames[k, 0, 1], frames[k, 0, 2], tx
            a10, a11, a12, py = frames[k, 1, 0], frames[k, 1, 1], frames[k, 1, 2], ty
            a20, a21, a22, pz = frames[k, 2, 0], frames[k, 2, 1], frames[k, 2, 2], tz
        else:
            r00, r01, r02 = out[parent, 0, 0], out[parent, 0, 1], out[parent, 0, 2]
            r10, r11, r12 = out[parent, 1, 0], out[parent, 1, 1], out[parent, 1, 2]
            r20, r21, r22 = out[parent, 2, 0], out[parent, 2, 1], out[parent, 2, 2]
            px = out[parent, 0, 3] + r00 * tx + r01 * ty + r02 * tz
            py = out[parent, 1, 3] + r10 * tx + r11 * ty + r12 * tz
            pz = out[parent, 2, 3] + r20 * tx + r21 * ty + r22 * tz
            if links[k, 4] != 0.0:  # most URDF origins only translate
                a00, a01, a02 = r00, r01, r02
                a10, a11, a12 = r10, r11, r12
                a20, a21, a22 = r20, r21, r22
            else:
                o00, o01, o02 = frames[k, 0, 0], frames[k, 0, 1], frames[k, 0, 2]
                o10, o11, o12 = frames[k, 1, 0], frames[k, 1, 1], frames[k, 1, 2]
                o20, o21, o22 = frames[k, 2, 0], frames[k, 2, 1], frames[k, 2, 2]
                a00 = r00 * o00 + r01 * o10 + r02 * o20
                a01 = r00 * o01 + r01 * o11 + r02 * o21
                a02 = r00 * o02 + r01 * o12 + r02 * o22
                a10 = r10 * o00 + r11 * o10 + r12 * o20
                a11 = r10 * o01 + r11 * o11 + r12 * o21
                a12 = r10 * o02 + r11 * o12 + r12 * o22
                a20 = r20 * o00 + r21 * o10 + r22 * o20
                a21 = r20 * o01 + r21 * o11 + r22 * o21
                a22 = r20 * o02 + r21 * o12 + r22 * o22
        kind = frames[k, 3, 3]
        if kind != 0.0:
            value = links[k, 2] * q[int(links[k, 1])] + links[k, 3]
            ux, uy, uz = frames[k, 3, 0], frames[k, 3, 1], frames[k, 3, 2]
            if kind == 2.0:
                px += (a00 * ux + a01 * uy + a02 * uz) * value
                py += (a10 * ux + a11 * uy + a12 * uz) * value
                pz += (a20 * ux + a21 * uy + a22 * uz) * value
            else:
                a00, a01, a02, a10, a11, a12, a20, a21, a22 = rotate(
                    a00, a01, a02, a10, a11, a12, a20, a21, a22, ux, uy, uz, math.cos(value), math.sin(value))
        out[k, 0, 0], out[k, 0, 1], out[k, 0, 2], out[k, 0, 3] = a00, a01, a02, px
        out[k, 1, 0], out[k, 1, 1], out[k, 1, 2], out[k, 1, 3] = a10, a11, a12, py
        out[k, 2, 0], out[k, 2, 1], out[k, 2, 2], out[k, 2, 3] = a20, a21, a22, pz
        out[k, 3, 0], out[k, 3, 1], out[k, 3, 2], out[k, 3, 3] = 0.0, 0.0, 0.0, 1.0


@njit(inline="always", **_OPTIONS)
def _jacobian(frames, links, poses, target, J):
    """Jacobian J (6, n) of frame ``target`` from the poses of it and its ancestors."""
    for r in range(6):
        for c in range(J.shape[1]):
            J[r, c] = 0.0
    px, py, pz = poses[target, 0, 3], poses[target, 1, 3], poses[target, 2, 3]
    a = target
    while a >= 0:
        kind = frames[a, 3, 3]
        if kind != 0.0:
            ux, uy, uz = frames[a, 3, 0], frames[a, 3, 1], frames[a, 3, 2]
            zx = poses[a, 0, 0] * ux + poses[a, 0, 1] * uy + poses[a, 0, 2] * uz
            zy = poses[a, 1, 0] * ux + poses[a, 1, 1] * uy + poses[a, 1, 2] * uz
            zz = poses[a, 2, 0] * ux + poses[a, 2, 1] * uy + poses[a, 2, 2] * uz
            k = int(links[a, 1])
            m = links[a, 2]
            if kind == 2.0:
                J[0, k] += m * zx
                J[1, k] += m * zy
                J[2, k] += m * zz
            else:
                dx, dy, dz = px - poses[a, 0, 3], py - poses[a, 1, 3], pz - poses[a, 2, 3]
                J[0, k] += m * (zy * dz - zz * dy)
                J[1, k] += m * (zz * dx - zx * dz)
                J[2, k] += m * (zx * dy - zy * dx)
                J[3, k] += m * zx
                J[4, k] += m * zy
                J[5, k] += m * zz
        a = int(links[a, 0])


@njit(inline="always", **_OPTIONS)
def _finite(q):
    for i in range(q.shape[0]):
        v = q[i]
        if v - v != 0.0:  # NaN or infinite
            return False
    return True


@njit(**_OPTIONS)
def poses_batch(frames, links, Q, out, plan):
    """World poses out (N, m, 4, 4) of the planned frames for checked configurations Q (N, n)."""
    for i in range(Q.shape[0]):
        _poses(frames, links, Q[i], out[i], plan[2 + plan[1]:])


@njit(**_OPTIONS)
def poses_jacobians_batch(frames, links, Q, plan, out, J):
    """Poses out (N, m, 4, 4) and Jacobians J (N, t, 6, n) of the plan's t targets."""
    for i in range(Q.shape[0]):
        _poses(frames, links, Q[i], out[i], plan[2 + plan[1]:])
        for t in range(plan[1]):
            _jacobian(frames, links, out[i], plan[2 + t], J[i, t])


_MODEL = (types.Array(types.float64, 3, "C"), types.Array(types.float64, 2, "C"))
_PLAN = types.Array(types.intp, 1, "C", readonly=True)
_ARRAY3 = types.Array(types.float64, 3, "C")


def _poses_one(frames, links, q, plan, out):
    """World poses out (m, 4, 4) of the planned frames for one q (n,); False on a bad q (not
    of length n, or not finite)."""
    if q.shape[0] != plan[0] or not _finite(q):
        return False
    _poses(frames, links, q, out, plan[2 + plan[1]:])
    return True


def _jacobians_one(frames, links, q, plan, J):
    """Jacobians J (t, 6, n) of the plan's t target frames for one q; False on a bad q."""
    if q.shape[0] != plan[0] or not _finite(q):
        return False
    scratch = np.empty((frames.shape[0], 4, 4))
    _poses(frames, links, q, scratch, plan[2 + plan[1]:])
    for t in range(plan[1]):
        _jacobian(frames, links, scratch, plan[2 + t], J[t])
    return True


def _poses_jacobians_one(frames, links, q, plan, out, J):
    """Poses out (m, 4, 4) and Jacobians J (t, 6, n) of the plan's targets for one q."""
    if q.shape[0] != plan[0] or not _finite(q):
        return False
    _poses(frames, links, q, out, plan[2 + plan[1]:])
    for t in range(plan[1]):
        _jacobian(frames, links, out, plan[2 + t], J[t])
    return True


@cache
def one_q_kernels() -> tuple[Any, Any, Any]:
    """``(poses_one, jacobians_one, poses_jacobians_one)``, built on first use.

    Each has one signature (frames, links, q, plan, *outputs) taking any 1-D float64 q, as
    :data:`kinverse.model._single.ANY_Q` explains; numba compiles it, or loads it from its
    cache, when decorated, so that is done on first use and not at import.
    """
    def build(function: Any, *outputs: Any) -> Any:
        return njit([types.boolean(*_MODEL, ANY_Q, _PLAN, *outputs)], **_OPTIONS)(function)

    return (build(_poses_one, _ARRAY3), build(_jacobians_one, _ARRAY3),
            build(_poses_jacobians_one, _ARRAY3, _ARRAY3))
