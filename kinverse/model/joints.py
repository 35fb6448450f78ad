"""The one joint form every robot description folds into, and the checks of its parts.

A joint is a fixed ``origin`` (the transform from the previous frame) followed by a motion
about (revolute) or along (prismatic) a unit ``axis`` of the joint frame. This is how URDF
describes joints; MJCF hinge and slide joints and both Denavit-Hartenberg conventions fold
into it exactly.

A joint may *mimic* another one (URDF ``<mimic>``, an MJCF joint equality with a linear
``polycoef``): its value is ``multiplier * q_source + offset``; it is then not a coordinate of
the robot, and its motion enters the Jacobian column of its source.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import real_array, real_scalar
from kinverse.exceptions import ModelError
from kinverse.transforms import transform

__all__ = ["MAX_OFFSET", "Joint", "JointKind", "Mimic", "plain", "rigid"]

FloatArray = NDArray[np.float64]
#: Largest translation [m] accepted in a joint origin, base or tool transform: beyond it a
#: chain of offsets can overflow forward kinematics, and no real link is that long.
MAX_OFFSET = 1e6
JointKind = Literal["revolute", "prismatic"]
KINDS = ("revolute", "prismatic")


def plain(value: float) -> str:
    """A number as a message prints it: ``1.5``, ``-inf``, never ``np.float64(1.5)``."""
    return f"{float(value):.10g}"


def frozen_array(value: ArrayLike, shape: tuple[int, ...], what: str) -> FloatArray:
    """A read-only float64 copy of ``value`` with the given shape, finite, or a ModelError."""
    out = np.array(real_array(value, what, error=ModelError, finite=False))
    if out.shape != shape:
        raise ModelError(f"{what} must have shape {shape}, got {out.shape}")
    if not np.all(np.isfinite(out)):
        raise ModelError(f"{what} contains NaN or infinite values")
    out.setflags(write=False)
    return out


def rigid(value: ArrayLike, what: str) -> FloatArray:
    """A read-only rigid transform (4, 4) with a plausible translation, or a ModelError."""
    T = frozen_array(value, (4, 4), what)
    R = T[:3, :3]
    deviation = float(np.abs(R @ R.T - np.eye(3)).max())
    if deviation > 1e-6 or np.linalg.det(R) < 0 or np.abs(T[3] - (0, 0, 0, 1)).max() > 1e-12:
        raise ModelError(
            f"{what} is not a rigid transform (|R R^T - I| = {deviation:.3g}, last row {T[3].tolist()})"
        )
    if np.abs(T[:3, 3]).max() > MAX_OFFSET:
        raise ModelError(f"{what} has a translation of {np.abs(T[:3, 3]).max():.3g} m, above the "
                         f"{MAX_OFFSET:g} m a robot link can plausibly have (a unit mistake?)")
    return T


@dataclass(frozen=True)
class Mimic:
    """A joint coupling ``q = multiplier * q_source + offset``.

    Attributes:
        joint: Name of the source joint (itself possibly a mimic joint).
        multiplier: Factor m (unitless for joints of the same kind).
        offset: Offset [rad] or [m], in the units of the mimic joint.
    """

    joint: str
    multiplier: float = 1.0
    offset: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.joint, str) or not self.joint:
            raise ModelError(f"a mimic coupling names its source joint, got {self.joint!r}")
        for key in ("multiplier", "offset"):
            value = real_scalar(getattr(self, key), f"mimic {key} of source {self.joint!r}", error=ModelError)
            object.__setattr__(self, key, value)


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
        mimic: The coupling this joint follows, or None for an independent joint.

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
    mimic: Mimic | None = None

    def __post_init__(self) -> None:
        # Normalizing our own fields in __post_init__ is the one place a frozen dataclass sets them.
        if not isinstance(self.kind, str) or self.kind not in KINDS:
            raise ModelError(f"joint {self.name!r}: unknown kind {self.kind!r}; expected one of {KINDS}")
        if self.mimic is not None and not isinstance(self.mimic, Mimic):
            raise ModelError(f"joint {self.name!r}: mimic must be a Mimic or None, got {type(self.mimic).__name__}")
        if self.mimic is not None and self.mimic.joint == self.name:
            raise ModelError(f"joint {self.name!r} mimics itself (a mimic cycle)")
        set_ = object.__setattr__
        set_(self, "origin", rigid(self.origin, f"origin of joint {self.name!r}"))
        axis = frozen_array(self.axis, (3,), f"axis of joint {self.name!r}")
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
            raise ModelError(f"joint {self.name!r}: lower limit {plain(lower)} exceeds upper limit {plain(upper)}")
        if lower == math.inf or upper == -math.inf:
            raise ModelError(f"joint {self.name!r}: limits [{plain(lower)}, {plain(upper)}] leave no finite position")
        if velocity <= 0:
            raise ModelError(f"joint {self.name!r}: velocity limit must be positive, got {plain(velocity)}")
        set_(self, "lower", lower)
        set_(self, "upper", upper)
        set_(self, "velocity", velocity)

    @property
    def locked(self) -> bool:
        """Whether the limits hold the joint at one value (``lower == upper``)."""
        return self.lower == self.upper

    def motion(self, value: float) -> FloatArray:
        """Transform (4, 4) of this joint's own motion by ``value`` [rad] or [m]."""
        if self.kind == "prismatic":
            return transform(position=self.axis * value)
        u = self.axis
        c, s = math.cos(value), math.sin(value)
        K = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
        return transform(rotation=np.eye(3) + s * K + (1 - c) * K @ K)

    def replace(self, **changes: object) -> Joint:
        """A copy with some fields changed (checked again)."""
        fields = {key: getattr(self, key) for key in
                  ("name", "kind", "origin", "axis", "lower", "upper", "velocity", "child", "mimic")}
        fields.update(changes)
        return Joint(**fields)  # type: ignore[arg-type]
