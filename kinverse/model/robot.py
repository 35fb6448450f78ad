"""The serial chain: joints, limits, base and tool, and its kinematics.

One joint form serves every source: a joint is a fixed ``origin`` (the transform from
the previous joint frame, or from the base frame for the first joint) followed by a
motion about (revolute) or along (prismatic) a unit ``axis`` of the joint frame. This is
how URDF describes joints, and both Denavit-Hartenberg conventions fold into it exactly
because a rotation about z and a translation along z commute (see :func:`Robot.from_dh`).

Pose of the tool, for joint values ``q`` (n,):
``T = base @ origin_1 @ M_1(q_1) @ ... @ origin_n @ M_n(q_n) @ tool``.

Conventions: SI units ([m], [rad]); poses are (4, 4) arrays; Jacobian rows are
[linear; angular], the geometric Jacobian of the tool frame origin with both parts
expressed in the base frame (pinocchio's LOCAL_WORLD_ALIGNED, Corke's ``jacob0``).
"""

from __future__ import annotations

import math
import os
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import real_array, real_scalar
from kinverse.exceptions import InputError, ModelError
from kinverse.model import _kernels
from kinverse.transforms import rot_x, rot_z, transform

__all__ = ["DHRow", "Joint", "JointKind", "Robot"]

FloatArray = NDArray[np.float64]
_F64 = np.dtype(np.float64)
#: Largest translation [m] accepted in a joint origin, base or tool transform: beyond it a
#: chain of offsets can overflow forward kinematics, and no real link is that long.
MAX_OFFSET = 1e6
JointKind = Literal["revolute", "prismatic"]
_KINDS = ("revolute", "prismatic")


def _frozen_array(value: ArrayLike, shape: tuple[int, ...], what: str) -> FloatArray:
    out = np.array(real_array(value, what, error=ModelError, finite=False))
    if out.shape != shape:
        raise ModelError(f"{what} must have shape {shape}, got {out.shape}")
    if not np.all(np.isfinite(out)):
        raise ModelError(f"{what} contains NaN or infinite values")
    out.setflags(write=False)
    return out


def _rigid(value: ArrayLike, what: str) -> FloatArray:
    T = _frozen_array(value, (4, 4), what)
    R = T[:3, :3]
    deviation = float(np.abs(R @ R.T - np.eye(3)).max())
    if deviation > 1e-6 or np.linalg.det(R) < 0 or np.abs(T[3] - (0, 0, 0, 1)).max() > 1e-12:
        raise ModelError(
            f"{what} is not a rigid transform (|R R^T - I| = {deviation:.3g}, last row {T[3]})"
        )
    if np.abs(T[:3, 3]).max() > MAX_OFFSET:
        raise ModelError(f"{what} has a translation of {np.abs(T[:3, 3]).max():.3g} m, above the "
                         f"{MAX_OFFSET:g} m a robot link can plausibly have (a unit mistake?)")
    return T


@dataclass(frozen=True, eq=False)
class Joint:
    """One joint: a fixed origin, then a motion about or along a unit axis.

    Attributes:
        name: Joint name, unique within a robot.
        kind: ``"revolute"`` (q in [rad]) or ``"prismatic"`` (q in [m]).
        origin: Transform (4, 4) from the previous joint frame (or the base frame) to
            this joint's frame before its motion.
        axis: Unit vector (3,) of the motion, in this joint's frame.
        lower: Lower position limit [rad] or [m]; ``-inf`` when unlimited.
        upper: Upper position limit [rad] or [m]; ``inf`` when unlimited.
        velocity: Velocity limit [rad/s] or [m/s]; ``inf`` when unknown.
        child: Name of the link this joint moves (empty when unknown).

    Raises:
        ModelError: for an unknown kind, a non-rigid origin, a zero or non-unit axis,
            NaN limits, ``lower > upper`` or a non-positive velocity limit.
    """

    name: str
    kind: JointKind
    origin: FloatArray = field(default_factory=lambda: np.eye(4))
    axis: FloatArray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    lower: float = -math.inf
    upper: float = math.inf
    velocity: float = math.inf
    child: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.kind, str) or self.kind not in _KINDS:
            raise ModelError(f"joint {self.name!r}: unknown kind {self.kind!r}; expected one of {_KINDS}")
        set_ = object.__setattr__
        set_(self, "origin", _rigid(self.origin, f"origin of joint {self.name!r}"))
        axis = _frozen_array(self.axis, (3,), f"axis of joint {self.name!r}")
        norm = float(np.linalg.norm(axis))
        if abs(norm - 1.0) > 1e-6:
            raise ModelError(f"axis of joint {self.name!r} must be a unit vector, got norm {norm:.6g}")
        axis = axis / norm
        axis.setflags(write=False)
        set_(self, "axis", axis)
        lower, upper, velocity = (
            real_scalar(getattr(self, key), f"{key} limit of joint {self.name!r}", error=ModelError,
                        finite=False)
            for key in ("lower", "upper", "velocity")
        )
        if math.isnan(lower) or math.isnan(upper) or math.isnan(velocity):
            raise ModelError(f"joint {self.name!r}: limits must not be NaN")
        if lower > upper:
            raise ModelError(f"joint {self.name!r}: lower limit {lower} exceeds upper limit {upper}")
        if lower == math.inf or upper == -math.inf:
            raise ModelError(f"joint {self.name!r}: limits [{lower}, {upper}] leave no finite position")
        if velocity <= 0:
            raise ModelError(f"joint {self.name!r}: velocity limit must be positive, got {velocity}")
        set_(self, "lower", lower)
        set_(self, "upper", upper)
        set_(self, "velocity", velocity)

    def motion(self, value: float) -> FloatArray:
        """Transform (4, 4) of this joint's own motion by ``value`` [rad] or [m]."""
        if self.kind == "prismatic":
            return transform(position=self.axis * value)
        u = self.axis
        c, s = math.cos(value), math.sin(value)
        K = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
        return transform(rotation=np.eye(3) + s * K + (1 - c) * K @ K)


@dataclass(frozen=True)
class DHRow:
    """One row of a Denavit-Hartenberg table.

    For a revolute row ``theta`` is the constant offset added to q and ``d`` is
    constant; for a prismatic row ``d`` is the offset added to q and ``theta`` is
    constant. In the modified (Craig) convention ``a`` and ``alpha`` are a_{i-1} and
    alpha_{i-1}, the link before the joint.

    Attributes:
        a: Link length [m].
        alpha: Link twist [rad].
        d: Link offset [m].
        theta: Joint angle offset [rad].
        kind: ``"revolute"`` or ``"prismatic"``.
        lower: Lower limit of q [rad] or [m].
        upper: Upper limit of q [rad] or [m].
        velocity: Velocity limit [rad/s] or [m/s].
        name: Joint name; ``joint{i}`` (from 1) when empty.
    """

    a: float = 0.0
    alpha: float = 0.0
    d: float = 0.0
    theta: float = 0.0
    kind: JointKind = "revolute"
    lower: float = -math.inf
    upper: float = math.inf
    velocity: float = math.inf
    name: str = ""


def _translation_z(d: float) -> FloatArray:
    return transform(position=(0.0, 0.0, d))


def _translation_x(a: float) -> FloatArray:
    return transform(position=(a, 0.0, 0.0))


@dataclass(frozen=True, eq=False)
class Robot:
    """A serial chain of revolute and prismatic joints with a base and a tool transform.

    Build one with :meth:`from_dh`, :meth:`from_urdf` or :func:`kinverse.robots.load`;
    the constructor takes the joints directly. A robot is immutable; :meth:`lock` and
    :meth:`with_tool` return new robots.

    Attributes:
        joints: The moving joints, from the base to the tool.
        base: Transform (4, 4) from the world frame to the frame of the first joint's origin.
        tool: Transform (4, 4) from the last joint frame (after its motion) to the tool.
        name: A short name.
        base_link: Name of the base link (URDF), or empty.
        tip_link: Name of the tool link (URDF), or empty.
        source: Where the kinematic parameters come from.
        home: A default configuration (n,), inside the limits; the mid-limit point (0 for
            unlimited joints) when not given.
    """

    joints: tuple[Joint, ...]
    base: FloatArray = field(default_factory=lambda: np.eye(4))
    tool: FloatArray = field(default_factory=lambda: np.eye(4))
    name: str = "robot"
    base_link: str = ""
    tip_link: str = ""
    source: str = ""
    home: FloatArray | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if isinstance(self.joints, Joint) or not isinstance(self.joints, (tuple, list)):
            raise ModelError(f"robot {self.name!r}: joints must be a tuple or list of Joint objects, "
                             f"got {type(self.joints).__name__}")
        joints = tuple(self.joints)
        if not joints:
            raise ModelError(f"robot {self.name!r} has no moving joints")
        for j in joints:
            if not isinstance(j, Joint):
                raise ModelError(f"robot {self.name!r}: joints must be Joint objects, got {type(j).__name__}")
        names = [j.name for j in joints]
        counts = Counter(names)  # names.count per joint would be quadratic in long chains
        duplicates = sorted(n for n, c in counts.items() if c > 1)
        if duplicates:
            raise ModelError(f"robot {self.name!r}: duplicate joint names {duplicates}")
        set_(self, "joints", joints)
        set_(self, "base", _rigid(self.base, f"base transform of robot {self.name!r}"))
        set_(self, "tool", _rigid(self.tool, f"tool transform of robot {self.name!r}"))
        n = len(joints)
        origins = np.ascontiguousarray(np.stack([j.origin for j in joints]))
        axes = np.ascontiguousarray(np.stack([j.axis for j in joints]))
        prismatic = np.array([j.kind == "prismatic" for j in joints], dtype=np.bool_)
        lower = np.array([j.lower for j in joints])
        upper = np.array([j.upper for j in joints])
        velocity = np.array([j.velocity for j in joints])
        for arr in (origins, axes, prismatic, lower, upper, velocity):
            arr.setflags(write=False)
        # Left writable: numba dispatches read-only arrays more slowly; never exposed.
        packed = np.empty((n + 2, 4, 4))
        packed[:n] = origins
        packed[:n, 3, :3] = axes
        packed[:n, 3, 3] = prismatic
        packed[n] = self.base
        packed[n + 1] = self.tool
        set_(self, "_packed", packed)
        limit_pairs = np.stack([lower, upper])  # (2, n), for the solver kernels; writable, never written
        set_(self, "_limit_pairs", limit_pairs)
        set_(self, "_q_shape", (n,))
        set_(self, "_j_shape", (6, n))
        set_(self, "_origins", origins)
        set_(self, "_axes", axes)
        set_(self, "_prismatic", prismatic)
        set_(self, "_lower", lower)
        set_(self, "_upper", upper)
        set_(self, "_velocity", velocity)
        if self.home is None:
            bounded = np.isfinite(lower) & np.isfinite(upper)
            mid = np.where(bounded, 0.5 * (np.where(bounded, lower, 0.0) + np.where(bounded, upper, 0.0)), 0.0)
            mid = np.clip(mid, lower, upper)
        else:
            mid = _frozen_array(self.home, (n,), f"home configuration of robot {self.name!r}")
            outside = [names[i] for i in np.flatnonzero((mid < lower) | (mid > upper))]
            if outside:
                raise ModelError(f"home configuration of robot {self.name!r} is outside the limits of joints {outside}")
        mid = np.array(mid, dtype=float)
        mid.setflags(write=False)
        set_(self, "home", mid)

    # ------------------------------------------------------------------ description
    @property
    def dof(self) -> int:
        """Number of moving joints n."""
        return len(self.joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names, base to tool."""
        return tuple(j.name for j in self.joints)

    @property
    def joint_kinds(self) -> tuple[str, ...]:
        """``"revolute"`` or ``"prismatic"`` per joint."""
        return tuple(j.kind for j in self.joints)

    @property
    def lower(self) -> FloatArray:
        """Lower position limits (n,) [rad] or [m], read-only; ``-inf`` where unlimited."""
        return self._lower  # type: ignore[attr-defined,no-any-return]

    @property
    def upper(self) -> FloatArray:
        """Upper position limits (n,) [rad] or [m], read-only; ``inf`` where unlimited."""
        return self._upper  # type: ignore[attr-defined,no-any-return]

    @property
    def velocity_limits(self) -> FloatArray:
        """Velocity limits (n,) [rad/s] or [m/s], read-only; ``inf`` where unknown."""
        return self._velocity  # type: ignore[attr-defined,no-any-return]

    @property
    def prismatic(self) -> NDArray[np.bool_]:
        """Mask (n,) of the prismatic joints, read-only."""
        return self._prismatic  # type: ignore[attr-defined,no-any-return]

    @cached_property
    def moving_rows(self) -> NDArray[np.bool_]:
        """Which of the six pose rows [x, y, z, rx, ry, rz] the joints can move at all.

        A row that is zero in the Jacobian at 16 configurations spread over the limits
        (seeded, so the answer is fixed) is taken as never moving, such as z and the tilts
        of a planar arm. Computed once per robot (robots are immutable). Read-only (6,).
        """
        rng = np.random.default_rng(0)
        lower = np.where(np.isfinite(self._lower), self._lower, -np.pi)  # type: ignore[attr-defined]
        upper = np.where(np.isfinite(self._upper), self._upper, np.pi)  # type: ignore[attr-defined]
        J = self.jacobian(rng.uniform(lower, upper, (16, self.dof)))
        moving = np.abs(J).max(axis=(0, 2)) > 1e-12
        moving.setflags(write=False)
        return moving

    def __repr__(self) -> str:
        kinds = "".join("P" if j.kind == "prismatic" else "R" for j in self.joints)
        return f"Robot(name={self.name!r}, dof={self.dof}, joints={kinds})"

    def within_limits(self, q: ArrayLike, tolerance: float = 0.0) -> bool | NDArray[np.bool_]:
        """Whether ``q`` (..., n) lies within the position limits, widened by ``tolerance``."""
        q = self.check_q(q)
        tolerance = real_scalar(tolerance, "tolerance")
        inside = (q >= self._lower - tolerance) & (q <= self._upper + tolerance)  # type: ignore[attr-defined]
        result = np.all(inside, axis=-1)
        return bool(result) if result.ndim == 0 else result

    def check_q(self, q: ArrayLike, name: str = "q") -> FloatArray:
        """Return ``q`` as a float array of shape (..., n), or raise.

        Raises:
            InputError: if the last axis is not of length n or a value is NaN or infinite.
        """
        arr = real_array(q, name, finite=False)
        if arr.ndim == 0 or arr.shape[-1] != len(self.joints):
            raise InputError(
                f"{name} must have shape (..., {self.dof}) for robot {self.name!r}, got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{name} contains NaN or infinite values")
        return arr

    def _q_array(self, q: ArrayLike) -> FloatArray:
        """``q`` as floats, checked for shape only: the kernels report non-finite values."""
        if not (isinstance(q, np.ndarray) and q.dtype == np.float64):
            return self.check_q(q)  # lists, ints, and what must be refused (complex, text, ...)
        if q.ndim == 0 or q.shape[-1] != len(self.joints):
            self.check_q(q)
        return q

    # ------------------------------------------------------------------ kinematics
    def fk(self, q: ArrayLike) -> FloatArray:
        """Forward kinematics x = f(q) (Eq. 1.1): the tool pose in the world frame.

        Args:
            q: Joint values, shape (..., n), [rad] for revolute and [m] for prismatic joints.

        Returns:
            Homogeneous transforms, shape (..., 4, 4).

        Raises:
            InputError: on a wrong shape or NaN / infinite values.
        """
        if type(q) is np.ndarray and q.dtype is _F64 and q.ndim == 1:
            T = np.empty((4, 4))
            if _kernels.fk(self._packed, q, T):  # type: ignore[attr-defined]
                return T
        arr = self._q_array(q)
        if arr.ndim == 1:
            self.check_q(arr)
        flat = np.ascontiguousarray(arr.reshape(-1, self.dof))
        out = np.empty((flat.shape[0], 4, 4))
        if _kernels.fk_batch(self._packed, flat, out) >= 0:  # type: ignore[attr-defined]
            self.check_q(arr)
        return out.reshape(arr.shape[:-1] + (4, 4))

    def jacobian(self, q: ArrayLike) -> FloatArray:
        """Geometric Jacobian J(q) (Eq. 1.2) of the tool frame origin, in the world frame.

        Rows are [linear; angular]: ``J @ qdot`` is (v, w), the velocity [m/s] of the tool
        origin and the angular velocity [rad/s] of the tool, both in world coordinates.
        A revolute column is ``(z_i x (p - o_i), z_i)``, a prismatic one ``(z_i, 0)``.

        Args:
            q: Joint values, shape (..., n).

        Returns:
            Jacobians, shape (..., 6, n).
        """
        return self.fk_jacobian(q)[1]

    def fk_jacobian(self, q: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Tool pose and Jacobian from one walk along the chain (what solvers call).

        Args:
            q: Joint values, shape (..., n).

        Returns:
            ``(T, J)`` of shapes (..., 4, 4) and (..., 6, n), as :meth:`fk` and :meth:`jacobian`.
        """
        # The single-configuration path is what solver loops call: one type test, two
        # allocations and one compiled call, which also checks the length and finiteness.
        if type(q) is np.ndarray and q.dtype is _F64 and q.ndim == 1:
            T = np.empty((4, 4))
            J = np.empty(self._j_shape)  # type: ignore[attr-defined]
            if _kernels.fk_jacobian(self._packed, q, T, J):  # type: ignore[attr-defined]
                return T, J
        arr = self._q_array(q)
        if arr.ndim == 1:
            arr = self.check_q(arr)
            return self.fk_jacobian(np.ascontiguousarray(arr))
        n = self.dof
        flat = np.ascontiguousarray(arr.reshape(-1, n))
        T = np.empty((flat.shape[0], 4, 4))
        J = np.empty((flat.shape[0], 6, n))
        if _kernels.fk_jacobian_batch(self._packed, flat, T, J) >= 0:  # type: ignore[attr-defined]
            self.check_q(arr)
        lead = arr.shape[:-1]
        return T.reshape(lead + (4, 4)), J.reshape(lead + (6, n))

    def frames(self, q: ArrayLike) -> FloatArray:
        """Poses of every joint frame after its motion, and of the tool.

        Args:
            q: Joint values, shape (n,).

        Returns:
            Array (n + 1, 4, 4): row i < n is joint i's frame in the world frame (its axis
            passes through the frame origin), row n is the tool pose.
        """
        arr = self.check_q(q)
        if arr.ndim != 1:
            return np.stack([self.frames(row) for row in arr.reshape(-1, self.dof)]).reshape(
                arr.shape[:-1] + (self.dof + 1, 4, 4)
            )
        out = np.empty((self.dof + 1, 4, 4))
        _kernels.frames(self._packed, arr, out[self.dof], out[: self.dof])
        return out

    # ------------------------------------------------------------------ derived robots
    def lock(self, values: Mapping[str | int, float]) -> Robot:
        """A robot of the remaining joints, with the given joints held at fixed values.

        The new robot's forward kinematics equal this robot's with the locked joints at
        their values (the paper blocks the sliding joint q1 this way in its first set
        of simulations). A locked joint's motion is folded into the next free joint's
        origin, or into the tool when no free joint follows.

        Args:
            values: Joint name or index (from 0) -> value [rad] or [m].

        Returns:
            A new :class:`Robot` with ``dof - len(values)`` joints.

        Raises:
            ModelError: for an unknown joint, a value outside its limits, or locking
                every joint.
        """
        if not isinstance(values, Mapping):
            raise ModelError("lock takes a mapping {joint name or index: value}, got "
                             f"{type(values).__name__}")
        by_index: dict[int, float] = {}
        for key, value in values.items():
            if isinstance(key, (int, np.integer)) and not isinstance(key, bool):
                if not 0 <= key < self.dof:
                    raise ModelError(f"joint index {key} out of range 0..{self.dof - 1}")
                index = int(key)
            elif isinstance(key, str):
                if key not in self.joint_names:
                    raise ModelError(f"unknown joint {key!r}; joints are {list(self.joint_names)}")
                index = self.joint_names.index(key)
            else:
                raise ModelError(f"lock keys are joint names or indices, got {key!r}")
            # NaN and infinity are refused below as outside the limits.
            v = value if isinstance(value, float) and math.isnan(value) else real_scalar(
                value, f"lock value of joint {self.joints[index].name!r}", error=ModelError, finite=False)
            joint = self.joints[index]
            if not math.isfinite(v) or v < joint.lower or v > joint.upper:
                raise ModelError(
                    f"lock value {v} of joint {joint.name!r} outside its limits [{joint.lower}, {joint.upper}]"
                )
            by_index[index] = v
        if len(by_index) == self.dof:
            raise ModelError("cannot lock every joint: no moving joint would remain")
        free: list[Joint] = []
        carried = np.eye(4)
        for i, joint in enumerate(self.joints):
            if i in by_index:
                carried = carried @ joint.origin @ joint.motion(by_index[i])
            else:
                free.append(_replace_origin(joint, carried @ joint.origin))
                carried = np.eye(4)
        home = np.array([self.home[i] for i in range(self.dof) if i not in by_index])  # type: ignore[index]
        locked = ", ".join(f"{self.joints[i].name}={v:g}" for i, v in sorted(by_index.items()))
        return Robot(
            joints=tuple(free),
            base=self.base,
            tool=carried @ self.tool,
            name=f"{self.name}[{locked} locked]",
            base_link=self.base_link,
            tip_link=self.tip_link,
            source=self.source,
            home=home,
        )

    def with_tool(self, tool: ArrayLike) -> Robot:
        """The same robot with another tool transform (4, 4)."""
        return Robot(self.joints, self.base, tool, self.name,
                     self.base_link, self.tip_link, self.source, self.home)

    def with_base(self, base: ArrayLike) -> Robot:
        """The same robot standing on another base transform (4, 4)."""
        return Robot(self.joints, base, self.tool, self.name,
                     self.base_link, self.tip_link, self.source, self.home)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_dh(
        cls,
        rows: Sequence[DHRow | Mapping[str, object]],
        *,
        convention: Literal["standard", "modified"] = "standard",
        base: ArrayLike | None = None,
        tool: ArrayLike | None = None,
        name: str = "robot",
        source: str = "",
        home: ArrayLike | None = None,
    ) -> Robot:
        """Build a robot from a Denavit-Hartenberg table.

        Standard DH: ``A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``. Since the joint's
        motion ``Rz(q)`` or ``Tz(q)`` commutes with ``Rz(theta) Tz(d)``, each row becomes
        a joint with origin ``Tx(a_{i-1}) Rx(alpha_{i-1}) Rz(theta_i) Tz(d_i)`` and axis z;
        the last row's ``Tx(a_n) Rx(alpha_n)`` goes into the tool.

        Modified DH (Craig): ``A_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)``,
        which is an origin followed by the motion directly.

        Args:
            rows: One :class:`DHRow` (or a mapping of its fields) per joint.
            convention: ``"standard"`` or ``"modified"``.
            base: World -> frame 0 transform (4, 4); identity by default.
            tool: Last DH frame -> tool transform (4, 4); identity by default.
            name: Robot name.
            source: Where the parameters come from.
            home: Default configuration (n,).

        Raises:
            ModelError: on an unknown convention or joint type, or bad values.
        """
        if not isinstance(convention, str) or convention not in ("standard", "modified"):
            raise ModelError(f"unknown DH convention {convention!r}; expected 'standard' or 'modified'")
        if isinstance(rows, (str, bytes, Mapping, DHRow)) or not isinstance(rows, Sequence):
            raise ModelError(f"DH rows must be a sequence of DHRow or mappings, got {type(rows).__name__}")
        parsed = [_as_dh_row(row, i) for i, row in enumerate(rows)]
        if not parsed:
            raise ModelError("a DH table needs at least one row")
        joints = []
        before = np.eye(4)  # standard DH: the previous row's Tx(a) Rx(alpha)
        for i, row in enumerate(parsed):
            # theta (revolute) or d (prismatic) is the offset added to q; both commute
            # with the motion, so Rz(theta) Tz(d) precedes it for either kind.
            offset = transform(rotation=rot_z(row.theta)) @ _translation_z(row.d)
            link = _translation_x(row.a) @ transform(rotation=rot_x(row.alpha))
            if convention == "standard":
                origin = before @ offset
                before = link
            else:
                origin = transform(rotation=rot_x(row.alpha)) @ _translation_x(row.a) @ offset
            joints.append(
                Joint(
                    name=row.name or f"joint{i + 1}",
                    kind=row.kind,
                    origin=origin,
                    axis=(0.0, 0.0, 1.0),
                    lower=row.lower,
                    upper=row.upper,
                    velocity=row.velocity,
                )
            )
        tool_T = np.eye(4) if tool is None else _rigid(tool, f"tool transform of robot {name!r}")
        if convention == "standard":
            tool_T = before @ tool_T
        return cls(
            joints=tuple(joints),
            base=np.eye(4) if base is None else base,
            tool=tool_T,
            name=name,
            source=source,
            home=home,
        )

    @classmethod
    def from_urdf(
        cls,
        urdf: str | os.PathLike[str],
        base_link: str | None = None,
        tip_link: str | None = None,
    ) -> Robot:
        """Build a robot from the chain of a URDF between ``base_link`` and ``tip_link``.

        Args:
            urdf: A path to a URDF file, or the URDF text itself (a string starting
                with ``<``).
            base_link: The base link; the tree's root by default.
            tip_link: The tool link; by default the only leaf below ``base_link``.

        Raises:
            URDFError: for unsafe, malformed or unsupported URDF, with the element at
                fault; an ambiguous tip lists the candidate links.
        """
        from kinverse.model.urdf import parse_urdf

        return parse_urdf(urdf, base_link=base_link, tip_link=tip_link)


def _replace_origin(joint: Joint, origin: FloatArray) -> Joint:
    return Joint(joint.name, joint.kind, origin, joint.axis, joint.lower, joint.upper,
                 joint.velocity, joint.child)


def _as_dh_row(row: DHRow | Mapping[str, object], index: int) -> DHRow:
    if isinstance(row, DHRow):
        parsed = row
    elif isinstance(row, Mapping):
        unknown = set(row) - set(DHRow.__dataclass_fields__)
        if unknown:
            raise ModelError(
                f"DH row {index + 1}: unknown fields {sorted(unknown)}; "
                f"expected some of {list(DHRow.__dataclass_fields__)}"
            )
        try:
            parsed = DHRow(**row)  # type: ignore[arg-type]
        except TypeError as exc:
            raise ModelError(f"DH row {index + 1}: {exc}") from None
    else:
        raise ModelError(f"DH row {index + 1} must be a DHRow or a mapping, got {type(row).__name__}")
    if not isinstance(parsed.kind, str) or parsed.kind not in _KINDS:
        raise ModelError(f"DH row {index + 1}: unknown joint type {parsed.kind!r}; expected one of {_KINDS}")
    for key in ("a", "alpha", "d", "theta"):
        value = getattr(parsed, key)
        real_scalar(value, f"DH row {index + 1}: {key}", error=ModelError)
    return parsed
