"""The whole robot: a kinematic tree with every link (and MJCF site) as a frame.

A :class:`Model` holds every joint of a URDF or MJCF file. Its coordinates ``q`` (n,) are the
independent moving joints, in the order of :attr:`Model.joint_names`: mimic joints follow their
sources (:mod:`kinverse.model.joints`) and joints with equal limits are locked, as on a
:class:`~kinverse.Robot`. The base is fixed (the root link's frame is the world frame) unless
``floating=True``: six more coordinates come first, ``floating_x``, ``floating_y``,
``floating_z`` [m] (translation along the world axes) then ``floating_yaw``,
``floating_pitch``, ``floating_roll`` [rad] (the root's orientation ``Rz(yaw) Ry(pitch)
Rx(roll)``, URDF's roll-pitch-yaw). Those are coordinates of the pose, not a twist: their
Jacobian columns are derivatives by them, and the angles have the gimbal singularity at
pitch = +-pi/2. A URDF ``floating`` joint or an MJCF ``free`` joint at the root is that base.

Every other part of kinverse takes a serial chain: :meth:`Model.chain` cuts one out.
"""

from __future__ import annotations

import math
import os
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import real_array
from kinverse.exceptions import InputError, ModelError
from kinverse.model import _tree_kernels
from kinverse.model.description import MOVING, Description, listing, near_matches
from kinverse.model.mjcf import read_mjcf
from kinverse.model.robot import Robot
from kinverse.model.urdf import read_urdf

__all__ = ["FLOATING", "Model"]

FloatArray = NDArray[np.float64]
_F64 = np.dtype(np.float64)
#: The floating base's coordinates: name, kind, axis.
FLOATING = (("floating_x", 2.0, (1, 0, 0)), ("floating_y", 2.0, (0, 1, 0)), ("floating_z", 2.0, (0, 0, 1)),
            ("floating_yaw", 1.0, (0, 0, 1)), ("floating_pitch", 1.0, (0, 1, 0)),
            ("floating_roll", 1.0, (1, 0, 0)))


class _Selection(NamedTuple):
    """Frames named in a call: their indices, the kernels' plan, the Jacobians' shape, and
    whether one name (not a list) was given."""

    targets: NDArray[np.intp]
    plan: NDArray[np.intp]
    jacobian_shape: tuple[int, int, int]
    single: bool


def _read_only(arr: NDArray[np.intp]) -> NDArray[np.intp]:
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Model:
    """A robot's kinematic tree, compiled for forward kinematics and Jacobians of any frame.

    Build one with :meth:`from_urdf` or :meth:`from_mjcf`.

    Attributes:
        description: What the file says (links, joints, couplings).
        floating: Whether the root moves freely (six leading coordinates, see the module).
        frames: Names of every frame: links (MJCF: bodies and sites), root first.
        joint_names: The coordinates, in the order of ``q``.
        lower: Lower limits (n,) [rad] or [m]; ``-inf`` where unlimited.
        upper: Upper limits (n,) [rad] or [m]; ``inf`` where unlimited.
        velocity_limits: Velocity limits (n,) [rad/s] or [m/s]; ``inf`` where unknown.
        home: Mid-limit configuration (n,) (0 where unlimited).
        mimic: Mimic joint -> (source coordinate, multiplier, offset).
        locked: ``(name, value)`` of the joints held by equal limits.
    """

    description: Description
    floating: bool = False
    frames: tuple[str, ...] = field(init=False)
    joint_names: tuple[str, ...] = field(init=False)
    lower: FloatArray = field(init=False, repr=False)
    upper: FloatArray = field(init=False, repr=False)
    velocity_limits: FloatArray = field(init=False, repr=False)
    home: FloatArray = field(init=False, repr=False)
    mimic: dict[str, tuple[str, float, float]] = field(init=False, repr=False)
    locked: tuple[tuple[str, float], ...] = field(init=False, repr=False)
    frame_data: FloatArray = field(init=False, repr=False)
    links: FloatArray = field(init=False, repr=False)
    index: dict[str, int] = field(init=False, repr=False)
    public: NDArray[np.intp] = field(init=False, repr=False)
    _n: int = field(init=False, repr=False)
    _pose_shape: tuple[int, int, int] = field(init=False, repr=False)
    _all_public: bool = field(init=False, repr=False)
    _plan_all: NDArray[np.intp] = field(init=False, repr=False)
    _one_q: tuple[Any, Any, Any] = field(init=False, repr=False)
    _selections: dict[object, _Selection] = field(init=False, repr=False, default_factory=dict)

    def __post_init__(self) -> None:
        d = self.description
        if not isinstance(d, Description):
            raise InputError(f"Model takes a Description, got {type(d).__name__}; use Model.from_urdf or from_mjcf")
        if d.problems:
            raise d.error(next(iter(d.problems.values())))
        root = d.root()
        rows: list[tuple[str, FloatArray, tuple[float, ...], float, int, str]] = []  # name, origin, axis, kind, parent, coord
        coords: list[tuple[str, float, float, float]] = []  # name, lower, upper, velocity
        free_root = [d.by_child[c] for c in d.children[root] if d.by_child[c].kind in ("floating", "free")]
        # A scene's loose objects (MJCF free bodies beside a robot) are free joints at the root too.
        chain_hint = (f"; a chain that does not pass through {'them' if len(free_root) > 1 else 'it'} needs no "
                      f"floating base: Robot.from_{d.source.lower()}(file, tip_link=...)")
        if len(free_root) > 1:
            raise d.error(f"{len(free_root)} {free_root[0].kind} joints at the root "
                          f"{listing(j.name for j in free_root)} (of {listing(j.child for j in free_root)}): a "
                          f"Model has one floating base{chain_hint}")
        if free_root and not self.floating:
            raise d.error(f"joint {free_root[0].name!r} (of {free_root[0].child!r}) is {free_root[0].kind}: a "
                          f"floating base; pass floating=True to model it{chain_hint}")
        rows.append((root, np.eye(4), (0.0, 0.0, 0.0), 0.0, -1, ""))
        position = {root: 0}
        floating_parent = 0
        if self.floating:
            # Before the root's only free joint, or above the root itself.
            start = 0 if free_root else -1
            virtual: list[tuple[str, FloatArray, tuple[float, ...], float, int, str]] = []
            for name, kind, axis in FLOATING:
                virtual.append((f"({name})", np.eye(4), axis, kind, start, name))
                coords.append((name, -math.inf, math.inf, math.inf))
                start = len(virtual) if free_root else len(virtual) - 1
            if free_root:
                rows += virtual
                floating_parent = len(rows) - 1
            else:
                rows = virtual + [(root, np.eye(4), (0.0, 0.0, 0.0), 0.0, len(virtual) - 1, "")]
                position = {root: len(rows) - 1}
        held: dict[str, float] = {}
        order = []
        queue = deque([root])
        while queue:
            link = queue.popleft()
            for child in d.children[link]:
                order.append(d.by_child[child])
                queue.append(child)
        for spec in order:
            if spec.kind in MOVING and spec.mimic is None:
                if spec.lower == spec.upper:
                    held[spec.name] = spec.lower
                else:
                    coords.append((spec.name, spec.lower, spec.upper, spec.velocity))
        coordinate = {name: i for i, (name, _, _, _) in enumerate(coords)}
        links = []
        for row in rows:
            links.append((row[4], coordinate.get(row[5], -1), 1.0, 0.0))
        for spec in order:
            parent = position[spec.parent]
            if spec in free_root:
                rows.append((spec.child, spec.origin, (0, 0, 0), 0.0, floating_parent, ""))
                links.append((floating_parent, -1, 1.0, 0.0))
            elif spec.kind not in MOVING + ("fixed",):
                raise d.error(f"joint {spec.name!r} is {spec.kind}; a Model has revolute, continuous, prismatic "
                              "and fixed joints (and a floating base at the root with floating=True)")
            else:
                source, m, o = d.couplings.get(spec.name, (spec.name, 1.0, 0.0))
                kind = 0.0 if spec.kind == "fixed" else 2.0 if spec.kind == "prismatic" else 1.0
                if kind and source in held:
                    # Locked (or mimicking a locked joint): a fixed frame at its value.
                    motion = spec.joint().motion(m * held[source] + o)
                    rows.append((spec.child, spec.origin @ motion, (0.0, 0.0, 0.0), 0.0, parent, ""))
                    links.append((parent, -1, 1.0, 0.0))
                else:
                    ax = spec.axis
                    rows.append((spec.child, spec.origin, (float(ax[0]), float(ax[1]), float(ax[2])), kind, parent, source))
                    links.append((parent, coordinate[source] if kind else -1, m if kind else 1.0, o if kind else 0.0))
            position[spec.child] = len(rows) - 1
        frame_data = np.zeros((len(rows), 4, 4))
        for k, (_, origin, row_axis, kind, _, _) in enumerate(rows):
            frame_data[k] = origin
            frame_data[k, 3, :3] = row_axis
            frame_data[k, 3, 3] = kind
        names = [row[0] for row in rows]
        public = [k for k, name in enumerate(names) if not name.startswith("(") and name not in d.hidden]
        set_ = object.__setattr__  # normalizing its own fields, as dataclasses do
        set_(self, "frames", tuple(names[k] for k in public))
        set_(self, "public", np.array(public, dtype=np.intp))
        set_(self, "_n", len(coords))
        set_(self, "_one_q", _tree_kernels.one_q_kernels())
        set_(self, "_plan_all", _read_only(np.array([len(coords), 0] + [1] * len(rows), dtype=np.intp)))
        set_(self, "_pose_shape", (len(rows), 4, 4))
        set_(self, "_all_public", len(public) == len(rows))
        set_(self, "index", {names[k]: k for k in public})
        set_(self, "frame_data", frame_data)
        # The fifth column marks origins without rotation, whose product the kernels skip.
        identity = [1.0 if np.array_equal(origin[:3, :3], np.eye(3)) else 0.0 for _, origin, *_ in rows]
        set_(self, "links", np.column_stack([np.array(links, dtype=float).reshape(-1, 4), identity]))
        set_(self, "joint_names", tuple(c[0] for c in coords))
        lower, upper, velocity = (np.array([c[i] for c in coords], dtype=float) for i in (1, 2, 3))
        bounded = np.isfinite(lower) & np.isfinite(upper)
        home = np.where(bounded, 0.5 * (np.where(bounded, lower, 0) + np.where(bounded, upper, 0)), 0.0)
        for key, arr in (("lower", lower), ("upper", upper), ("velocity_limits", velocity),
                         ("home", np.clip(home, lower, upper))):
            arr.setflags(write=False)
            set_(self, key, arr)
        set_(self, "mimic", {k: v for k, v in d.couplings.items() if v[0] not in held})
        set_(self, "locked", tuple(held.items()))

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_urdf(cls, urdf: str | os.PathLike[str], floating: bool = False) -> Model:
        """The whole tree of a URDF (a path, or the text starting with ``<``).

        Raises:
            URDFError: for unsafe or malformed URDF, two roots, cycles, a mimic of a missing
                joint or a mimic cycle, or a floating joint without ``floating=True``.
        """
        return cls(read_urdf(urdf), bool(floating))

    @classmethod
    def from_mjcf(cls, mjcf: str | os.PathLike[str], floating: bool = False,
                  file_root: str | os.PathLike[str] | None = None) -> Model:
        """The whole tree of an MJCF model, through MuJoCo (the ``mjcf`` extra).

        ``file_root`` is the folder every included and asset file must lie inside (the model
        file's folder by default; see :func:`kinverse.model.mjcf.read_mjcf`).

        Raises:
            MJCFError: for unsafe or invalid MJCF, a ball joint, or a free joint without
                ``floating=True`` (or not at the root).
            MissingDependencyError: without the ``mujoco`` package.
        """
        return cls(read_mjcf(mjcf, file_root), bool(floating))

    # ------------------------------------------------------------------ queries
    @property
    def dof(self) -> int:
        """Number of coordinates n."""
        return len(self.joint_names)

    @property
    def name(self) -> str:
        """The robot's name in its file."""
        return self.description.name

    def __repr__(self) -> str:
        return f"Model(name={self.name!r}, dof={self.dof}, frames={len(self.frames)}, mimic={len(self.mimic)})"

    def frame_indices(self, frames: str | Sequence[str]) -> NDArray[np.intp]:
        """Internal indices of frame names; an unknown name lists the nearest ones."""
        return self._select(frames).targets

    def _select(self, frames: str | Sequence[str]) -> _Selection:
        """The named frames' indices and the kernels' plan for them (cached per name or list)."""
        key = tuple(frames) if type(frames) is list else frames
        try:
            cached = self._selections.get(key)
        except TypeError:  # unhashable names
            cached = None
        if cached is not None:
            return cached
        names = [frames] if isinstance(frames, str) else frames
        if isinstance(names, (bytes, dict)) or not isinstance(names, Sequence) or not names:
            raise InputError(f"frames must be a frame name or a non-empty list of names, got {frames!r}")
        out = np.empty(len(names), dtype=np.intp)
        for i, name in enumerate(names):
            k = self.index.get(name) if isinstance(name, str) else None
            if k is None:
                raise ModelError(f"frame {near_matches(name, self.frames, 'frame')}")
            out[i] = k
        needed = np.zeros(len(self.links), dtype=np.bool_)
        for start in out:
            k = int(start)
            while k >= 0 and not needed[k]:
                needed[k] = True
                k = int(self.links[k, 0])
        plan = np.concatenate([[self._n, len(out)], out, needed]).astype(np.intp)
        selection = _Selection(_read_only(out), _read_only(plan), (len(out), 6, self._n), isinstance(frames, str))
        try:
            if len(self._selections) < 256:
                self._selections[key] = selection
        except TypeError:
            pass
        return selection

    def check_q(self, q: ArrayLike, name: str = "q") -> FloatArray:
        """``q`` as a C-contiguous float64 array (..., n), or an InputError."""
        if isinstance(q, np.ma.MaskedArray):
            raise InputError(f"{name} is a masked array; pass plain values (np.ma.filled)")
        arr = real_array(q, name)
        if arr.ndim == 0 or arr.shape[-1] != self.dof:
            raise InputError(f"{name} must have shape (..., {self.dof}) for model {self.name!r}, got {arr.shape}")
        return np.ascontiguousarray(arr)

    # ------------------------------------------------------------------ kinematics
    def fk(self, q: ArrayLike, frame: str | Sequence[str] | None = None) -> FloatArray:
        """World poses of frames.

        Args:
            q: Coordinates (..., n), [rad] or [m].
            frame: A frame name, a list of names, or None for every frame of :attr:`frames`.

        Returns:
            (..., 4, 4) for one name, (..., k, 4, 4) for a list of k names or all frames.

        Raises:
            InputError: for a bad ``q``.
            ModelError: for an unknown frame (the message lists near matches).
        """
        if type(q) is np.ndarray and q.dtype is _F64 and q.ndim == 1:
            # One configuration, the form loops pass: one compiled call (compiled ahead for any
            # 1-D float64 q, and checking its length and values), no reshaping.
            poses = np.empty(self._pose_shape)
            if frame is None:
                if self._one_q[0](self.frame_data, self.links, q, self._plan_all, poses):
                    return poses if self._all_public else poses[self.public]
            else:
                targets, plan, _, single = self._select(frame)
                if self._one_q[0](self.frame_data, self.links, q, plan, poses):
                    return poses[targets[0]] if single else poses[targets]
        arr = self.check_q(q)
        if frame is None:
            select, plan = self.public, self._plan_all
        else:
            chosen = self._select(frame)
            select, plan = chosen.targets, chosen.plan
        flat = arr.reshape(math.prod(arr.shape[:-1]), self.dof)
        out = np.empty((flat.shape[0], self.frame_data.shape[0], 4, 4))
        _tree_kernels.poses_batch(self.frame_data, self.links, flat, out, plan)
        if frame is None and len(self.public) == out.shape[1]:
            result = out
        else:
            result = out[:, select]
        lead = arr.shape[:-1]
        return result.reshape(lead + (4, 4)) if isinstance(frame, str) else result.reshape(lead + result.shape[1:])

    def fk_jacobian(self, q: ArrayLike, frame: str | Sequence[str]) -> tuple[FloatArray, FloatArray]:
        """Poses and Jacobians of frames from one pass over the tree.

        Args:
            q: Coordinates (..., n).
            frame: A frame name or a list of k names.

        Returns:
            ``(T, J)``: (..., 4, 4) and (..., 6, n) for one name; (..., k, 4, 4) and
            (..., k, 6, n) for a list. J is the geometric Jacobian of the frame origin in the
            world frame, rows [linear; angular]; mimic joints add to their source's column.
        """
        targets, plan, shape, single = self._select(frame)
        if type(q) is np.ndarray and q.dtype is _F64 and q.ndim == 1:
            poses = np.empty(self._pose_shape)
            J = np.empty(shape)
            if self._one_q[2](self.frame_data, self.links, q, plan, poses, J):
                if single:
                    return poses[targets[0]], J[0]
                return poses[targets], J
        arr = self.check_q(q)
        flat = arr.reshape(math.prod(arr.shape[:-1]), self.dof)
        poses = np.empty((flat.shape[0], self.frame_data.shape[0], 4, 4))
        J = np.empty((flat.shape[0],) + shape)
        _tree_kernels.poses_jacobians_batch(self.frame_data, self.links, flat, plan, poses, J)
        T = poses[:, targets]
        lead = arr.shape[:-1]
        if single:
            return T.reshape(lead + (4, 4)), J.reshape(lead + (6, self.dof))
        return T.reshape(lead + T.shape[1:]), J.reshape(lead + J.shape[1:])

    def jacobian(self, q: ArrayLike, frame: str | Sequence[str]) -> FloatArray:
        """Geometric Jacobian (..., 6, n) of a frame origin in the world frame, or (..., k, 6, n)
        for a list of k frames (see :meth:`fk_jacobian`)."""
        if type(q) is np.ndarray and q.dtype is _F64 and q.ndim == 1:
            _, plan, shape, single = self._select(frame)
            J = np.empty(shape)
            if self._one_q[1](self.frame_data, self.links, q, plan, J):
                return J[0] if single else J
        return self.fk_jacobian(q, frame)[1]

    def chain(self, tip: str, base: str | None = None) -> Robot:
        """The serial chain from ``base`` (the root by default) to ``tip``, as a :class:`Robot`.

        The chain's coordinates are its own moving joints and the sources of its mimic joints;
        the floating base is not part of it (the chain's base frame is ``base``).
        """
        for value, what in ((tip, "tip"), (base, "base")):
            if value is not None and (not isinstance(value, str) or value not in self.index):
                raise ModelError(f"{what} frame {near_matches(value, self.frames, 'frame')}")
        return Robot.from_description(self.description, base, tip)
