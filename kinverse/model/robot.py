"""The serial chain: joints, limits, base and tool, and its kinematics.

Pose of the tool, for joint values ``q``:
``T = base @ origin_1 @ M_1(v_1) @ ... @ origin_m @ M_m(v_m) @ tool``, where ``v_i`` is
``q_i`` for an independent joint and ``multiplier * q_source + offset`` for a mimic joint
(:mod:`kinverse.model.joints`). The coordinates ``q`` (n,) are the independent joints: those of
the chain, then the sources off the chain that mimic joints on it follow.

A joint whose limits are equal (``lower == upper``) is treated as locked at that value, as
:meth:`Robot.lock` does: it is no coordinate, and :attr:`Robot.locked` names it.

Conventions: SI units ([m], [rad]); (4, 4) poses; Jacobian rows [linear; angular] of the tool
origin, both parts in the world frame (pinocchio's LOCAL_WORLD_ALIGNED, Corke's ``jacob0``).
"""

from __future__ import annotations

import dataclasses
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
from kinverse.model import _kernels, _single
from kinverse.model._chain import fold, home_configuration, joint_tuple, lock_values, read_only
from kinverse.model.compiled import CompiledChain, PackedChain, compile_chain
from kinverse.model.description import Description, resolve_couplings
from kinverse.model.dh import DHRow, dh_joints
from kinverse.model.joints import MAX_OFFSET, Joint, JointKind, Mimic, rigid
from kinverse.model.mjcf import read_mjcf
from kinverse.model.urdf import read_urdf

__all__ = ["MAX_OFFSET", "DHRow", "Joint", "JointKind", "Mimic", "Robot"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Robot:
    """A serial chain of revolute and prismatic joints with a base and a tool transform.

    Build one with :meth:`from_dh`, :meth:`from_urdf`, :meth:`from_mjcf`,
    :meth:`kinverse.Model.chain` or :func:`kinverse.robots.load`; the constructor takes the
    joints directly. A robot is immutable; :meth:`lock` and :meth:`with_tool` return new robots.

    Attributes:
        joints: The moving joints, from the base to the tool (mimic joints included).
        base: Transform (4, 4) from the world frame to the frame of the first joint's origin.
        tool: Transform (4, 4) from the last joint frame (after its motion) to the tool.
        name: A short name.
        base_link: Name of the base link (URDF/MJCF), or empty.
        tip_link: Name of the tool link (URDF/MJCF), or empty.
        source: Where the kinematic parameters come from.
        home: A default configuration (n,), inside the limits; the mid-limit point (0 for
            unlimited joints) when not given.
        sources: Joints off the chain that mimic joints on it follow (their origin and axis
            are not used); each independent one is a coordinate.
        coordinates: The independent joints whose values ``q`` (n,) are (read-only).
        locked: ``(name, value)`` of the joints held by equal limits (folded away).
        compiled: The flat arrays the compiled kernels read (:class:`CompiledChain`).
        packed: ``compiled.packed``, the chain array every compiled kernel takes.
    """

    joints: tuple[Joint, ...]
    base: FloatArray = field(default_factory=lambda: np.eye(4))
    tool: FloatArray = field(default_factory=lambda: np.eye(4))
    name: str = "robot"
    base_link: str = ""
    tip_link: str = ""
    source: str = ""
    home: FloatArray | None = None
    sources: tuple[Joint, ...] = ()
    coordinates: tuple[Joint, ...] = field(init=False, repr=False)
    locked: tuple[tuple[str, float], ...] = field(init=False, repr=False)
    compiled: CompiledChain = field(init=False, repr=False)
    packed: PackedChain = field(init=False, repr=False)
    _j_shape: tuple[int, int] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        # Normalizing its own fields here is the one place a frozen dataclass sets them.
        set_ = object.__setattr__
        joints = joint_tuple(self.joints, self.name, "joints")
        sources = joint_tuple(self.sources, self.name, "sources", allow_empty=True)
        if not joints:
            raise ModelError(f"robot {self.name!r} has no moving joints")
        duplicates = sorted(n for n, c in Counter(j.name for j in joints + sources).items() if c > 1)
        if duplicates:
            raise ModelError(f"robot {self.name!r}: duplicate joint names {duplicates}")
        base = rigid(self.base, f"base transform of robot {self.name!r}")
        tool = rigid(self.tool, f"tool transform of robot {self.name!r}")
        by_name = {j.name: j for j in joints + sources}
        couplings = resolve_couplings(by_name, ModelError)
        held = {j.name: j.lower for j in joints + sources if j.mimic is None and j.locked}
        joints, tool = fold(joints, tool, held, couplings)
        if not joints:
            raise ModelError(f"robot {self.name!r}: every joint is locked by equal limits; no moving joint")
        coordinates = [j for j in joints if j.mimic is None]
        used = {couplings[j.name][0] for j in joints if j.mimic is not None}
        on_chain = {j.name for j in coordinates}
        coordinates += [by_name[s.name] for s in sources if s.name in used and s.name not in on_chain]
        index = {j.name: i for i, j in enumerate(coordinates)}
        walk = [couplings.get(j.name, (j.name, 1.0, 0.0)) for j in joints]
        lower, upper = np.array([j.lower for j in coordinates]), np.array([j.upper for j in coordinates])
        compiled = compile_chain(joints, [index[s] for s, _, _ in walk], [m for _, m, _ in walk],
                                 [o for _, _, o in walk], len(coordinates), base, tool, lower, upper,
                                 [j.kind == "prismatic" for j in coordinates])
        set_(self, "joints", joints)
        set_(self, "sources", tuple(s for s in sources if s.name in used or s.name in held))
        set_(self, "base", base)
        set_(self, "tool", tool)
        set_(self, "coordinates", tuple(coordinates))
        set_(self, "locked", tuple(held.items()))
        set_(self, "compiled", compiled)
        set_(self, "packed", compiled.packed)
        set_(self, "_j_shape", (6, len(coordinates)))
        set_(self, "home", home_configuration(self.home, coordinates, held, self.name))

    # ------------------------------------------------------------------ description
    @property
    def dof(self) -> int:
        """Number of coordinates n (independent joints)."""
        return len(self.coordinates)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the coordinates, in the order of ``q``."""
        return tuple(j.name for j in self.coordinates)

    @property
    def joint_kinds(self) -> tuple[str, ...]:
        """``"revolute"`` or ``"prismatic"`` per coordinate."""
        return tuple(j.kind for j in self.coordinates)

    # The kernels for one q of this chain's layout, compiled (or loaded) on first use (not
    # annotated: an annotation would make them dataclass fields).
    _fk_one = cached_property(lambda self: _single.fk_kernel(self.compiled.coupled))
    _fk_jacobian_one = cached_property(lambda self: _single.fk_jacobian_kernel(self.compiled.coupled))

    @cached_property
    def lower(self) -> FloatArray:
        """Lower position limits (n,) [rad] or [m], read-only; ``-inf`` where unlimited."""
        return read_only(self.compiled.limits[0])

    @cached_property
    def upper(self) -> FloatArray:
        """Upper position limits (n,) [rad] or [m], read-only; ``inf`` where unlimited."""
        return read_only(self.compiled.limits[1])

    @cached_property
    def velocity_limits(self) -> FloatArray:
        """Velocity limits (n,) [rad/s] or [m/s], read-only; ``inf`` where unknown."""
        return read_only(np.array([j.velocity for j in self.coordinates]))

    @cached_property
    def prismatic(self) -> NDArray[np.bool_]:
        """Mask (n,) of the prismatic coordinates, read-only."""
        return read_only(np.array([j.kind == "prismatic" for j in self.coordinates], dtype=np.bool_))

    @cached_property
    def moving_rows(self) -> NDArray[np.bool_]:
        """Which of the six pose rows [x, y, z, rx, ry, rz] the joints can move at all.

        A row zero in the Jacobian at 16 seeded configurations spread over the limits is taken
        as never moving (z and the tilts of a planar arm). Computed once; read-only (6,).
        """
        rng = np.random.default_rng(0)
        lower = np.where(np.isfinite(self.lower), self.lower, -np.pi)
        upper = np.where(np.isfinite(self.upper), self.upper, np.pi)
        J = self.jacobian(rng.uniform(lower, upper, (16, self.dof)))
        return read_only(np.abs(J).max(axis=(0, 2)) > 1e-12)

    def __repr__(self) -> str:
        kinds = "".join(("p" if j.kind == "prismatic" else "r") if j.mimic else
                        ("P" if j.kind == "prismatic" else "R") for j in getattr(self, "joints", ()))
        locked = getattr(self, "locked", ())
        held = f", locked={[name for name, _ in locked]}" if locked else ""
        return f"Robot(name={self.name!r}, dof={self.dof}, joints={kinds}{held})"

    def within_limits(self, q: ArrayLike, tolerance: float = 0.0) -> bool | NDArray[np.bool_]:
        """Whether ``q`` (..., n) lies within the position limits, widened by ``tolerance``."""
        q, tolerance = self.check_q(q), real_scalar(tolerance, "tolerance")
        result = np.all((q >= self.lower - tolerance) & (q <= self.upper + tolerance), axis=-1)
        return bool(result) if result.ndim == 0 else result

    def check_q(self, q: ArrayLike, name: str = "q") -> FloatArray:
        """Return ``q`` as a C-contiguous float64 array of shape (..., n), or raise.

        Raises:
            InputError: for a masked array, a last axis not of length n, or NaN or infinity.
        """
        if isinstance(q, np.ma.MaskedArray):
            raise InputError(f"{name} is a masked array; kinverse would ignore the mask: pass plain "
                             "values (np.ma.filled, or drop the masked rows)")
        arr = real_array(q, name, finite=False)
        if arr.ndim == 0 or arr.shape[-1] != self.dof:
            raise InputError(f"{name} must have shape (..., {self.dof}) for robot {self.name!r}, "
                             f"got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{name} contains NaN or infinite values")
        return np.ascontiguousarray(arr)

    # ------------------------------------------------------------------ kinematics
    def fk(self, q: ArrayLike) -> FloatArray:
        """Forward kinematics x = f(q) (Eq. 1.1): the tool pose in the world frame.

        Args:
            q: Joint values, shape (..., n), [rad] for revolute and [m] for prismatic joints.

        Returns:
            Homogeneous transforms, shape (..., 4, 4).

        Raises:
            InputError: on a wrong shape, NaN / infinite values or a masked array.
        """
        # Any 1-D float64 q (_single.ANY_Q: numba's dispatch tests dtype and shape), not a subclass.
        if type(q) is np.ndarray:
            T = np.empty((4, 4))
            try:
                if self._fk_one(self.packed, q, T):
                    return T
            except TypeError:  # another dtype or shape: the checks below convert or refuse it
                pass
        arr = self.check_q(q)
        flat = np.array(arr.reshape(-1, self.dof))
        out = np.empty((flat.shape[0], 4, 4))
        _kernels.fk_batch(self.compiled.packed, flat, out)
        return out.reshape(arr.shape[:-1] + (4, 4))

    def jacobian(self, q: ArrayLike) -> FloatArray:
        """Geometric Jacobian J(q) (Eq. 1.2) of the tool frame origin, in the world frame.

        Rows [linear; angular]: ``J @ qdot`` is (v, w), the tool origin's velocity [m/s] and the
        tool's angular velocity [rad/s], in world coordinates. A revolute column is
        ``(z_i x (p - o_i), z_i)``, a prismatic one ``(z_i, 0)``; a mimic joint's column, times
        its multiplier, is added to its source's.

        Args:
            q: Joint values, shape (..., n).

        Returns:
            Jacobians, shape (..., 6, n).
        """
        if type(q) is np.ndarray:  # as in fk
            J = np.empty(self._j_shape)
            try:
                if self._fk_jacobian_one(self.packed, q, np.empty((4, 4)), J):
                    return J
            except TypeError:
                pass
        return self.fk_jacobian(q)[1]

    def fk_jacobian(self, q: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Tool pose and Jacobian from one walk along the chain (what solvers call).

        Args:
            q: Joint values, shape (..., n).

        Returns:
            ``(T, J)`` of shapes (..., 4, 4) and (..., 6, n), as :meth:`fk` and :meth:`jacobian`.
        """
        # What solver loops call: one type test, two allocations, one compiled call (as in fk).
        if type(q) is np.ndarray:
            T, J = np.empty((4, 4)), np.empty(self._j_shape)
            try:
                if self._fk_jacobian_one(self.packed, q, T, J):
                    return T, J
            except TypeError:
                pass
        n, arr = self.dof, self.check_q(q)
        flat = np.array(arr.reshape(-1, n))
        T, J = np.empty((flat.shape[0], 4, 4)), np.empty((flat.shape[0], 6, n))
        _kernels.fk_jacobian_batch(self.compiled.packed, flat, T, J)
        lead = arr.shape[:-1]
        return T.reshape(lead + (4, 4)), J.reshape(lead + (6, n))

    def frames(self, q: ArrayLike) -> FloatArray:
        """Poses of every moving joint's frame after its motion, and of the tool.

        Args:
            q: Joint values, shape (..., n).

        Returns:
            Array (..., m + 1, 4, 4) for the m moving joints (``len(joints)``, mimic joints
            included): row i < m is joint i's frame in the world frame (its axis passes through
            the frame origin), row m is the tool pose.
        """
        arr = self.check_q(q)
        flat, m = arr.reshape(-1, self.dof), len(self.joints)
        out = np.empty((flat.shape[0], m + 1, 4, 4))
        for row, dest in zip(flat, out):
            _kernels.frames(self.compiled.packed, np.array(row), dest[m], dest[:m])
        return out.reshape(arr.shape[:-1] + (m + 1, 4, 4))

    # ------------------------------------------------------------------ derived robots
    def lock(self, values: Mapping[str | int, float]) -> Robot:
        """A robot of the remaining coordinates, with the given ones held at fixed values.

        The new robot's forward kinematics equal this robot's with the locked joints at their
        values (the paper blocks the sliding joint q1 this way in its first simulations). A
        locked joint's motion is folded into the next free joint's origin, or into the tool
        when no free joint follows; its mimic joints are folded at their coupled values.

        Args:
            values: Coordinate name or index (from 0) -> value [rad] or [m].

        Returns:
            A new :class:`Robot` with ``dof - len(values)`` coordinates.

        Raises:
            ModelError: for an unknown joint, a value outside its limits, or locking every joint.
        """
        held = lock_values(self.coordinates, values)
        if len(held) == self.dof:
            raise ModelError("cannot lock every joint: no moving joint would remain")
        couplings = resolve_couplings({j.name: j for j in self.joints + self.sources}, ModelError)
        joints, tool = fold(self.joints, self.tool, held, couplings)
        home = np.array([h for j, h in zip(self.coordinates, self.home) if j.name not in held])  # type: ignore[arg-type]
        text = ", ".join(f"{name}={v:g}" for name, v in held.items())
        return Robot(joints, self.base, tool, f"{self.name}[{text} locked]", self.base_link,
                     self.tip_link, self.source, home, self.sources)

    def with_tool(self, tool: ArrayLike) -> Robot:
        """The same robot with another tool transform (4, 4)."""
        return dataclasses.replace(self, tool=rigid(tool, f"tool transform of robot {self.name!r}"))

    def with_base(self, base: ArrayLike) -> Robot:
        """The same robot standing on another base transform (4, 4)."""
        return dataclasses.replace(self, base=rigid(base, f"base transform of robot {self.name!r}"))

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_dh(cls, rows: Sequence[DHRow | Mapping[str, object]], *,
                convention: Literal["standard", "modified"] = "standard", base: ArrayLike | None = None,
                tool: ArrayLike | None = None, name: str = "robot", source: str = "",
                home: ArrayLike | None = None) -> Robot:
        """Build a robot from a Denavit-Hartenberg table (conventions in :mod:`kinverse.model.dh`).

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
        tool_T = np.eye(4) if tool is None else rigid(tool, f"tool transform of robot {name!r}")
        joints, tool_T = dh_joints(rows, convention, tool_T)
        base_T = np.eye(4) if base is None else rigid(base, f"base transform of robot {name!r}")
        return cls(joints=joints, base=base_T, tool=tool_T, name=name, source=source, home=home)  # type: ignore[arg-type]

    @classmethod
    def from_description(cls, description: Description, base_link: str | None = None,
                         tip_link: str | None = None) -> Robot:
        """The chain of a read description between two links (see :meth:`Description.chain`)."""
        parts = description.chain(base_link, tip_link)
        return cls(joints=parts.joints, tool=parts.tool, name=description.name, base_link=parts.base_link,
                   tip_link=parts.tip_link, source=description.source, sources=parts.sources)

    @classmethod
    def from_urdf(cls, urdf: str | os.PathLike[str], base_link: str | None = None,
                  tip_link: str | None = None) -> Robot:
        """Build a robot from the chain of a URDF between ``base_link`` and ``tip_link``.

        Args:
            urdf: A path to a URDF file, or the URDF text (a string starting with ``<``).
            base_link: The base link; the tree's root by default.
            tip_link: The tool link; by default the only leaf below ``base_link``.

        Raises:
            URDFError: for unsafe, malformed or unsupported URDF, with the element at fault; an
                ambiguous tip lists the first candidate links and their count.
        """
        return cls.from_description(read_urdf(urdf), base_link, tip_link)

    @classmethod
    def from_mjcf(cls, mjcf: str | os.PathLike[str], base_link: str | None = None,
                  tip_link: str | None = None, file_root: str | os.PathLike[str] | None = None) -> Robot:
        """Build a robot from the chain of an MJCF model (through MuJoCo, the ``mjcf`` extra).

        Args:
            mjcf: A path to an MJCF file, or the MJCF text (a string starting with ``<``).
            base_link: The base body; the world body by default.
            tip_link: The tool body or site; by default the only leaf below ``base_link``.
            file_root: The folder included and asset files must lie inside (see ``read_mjcf``).

        Raises:
            MJCFError, MissingDependencyError: unsafe or invalid MJCF, a ball or free joint on the chain; no mujoco.
        """
        return cls.from_description(read_mjcf(mjcf, file_root), base_link, tip_link)
