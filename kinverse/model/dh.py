"""Denavit-Hartenberg tables, folded into the one joint form of :mod:`kinverse.model.joints`.

Standard DH: ``A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``. Since the joint's motion
``Rz(q)`` or ``Tz(q)`` commutes with ``Rz(theta) Tz(d)``, each row becomes a joint with origin
``Tx(a_{i-1}) Rx(alpha_{i-1}) Rz(theta_i) Tz(d_i)`` and axis z; the last row's
``Tx(a_n) Rx(alpha_n)`` goes into the tool.

Modified DH (Craig): ``A_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)``, which is an
origin followed by the motion directly.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from kinverse._validate import real_scalar
from kinverse.exceptions import ModelError
from kinverse.model.joints import KINDS, Joint, JointKind
from kinverse.transforms import rot_x, rot_z, transform

__all__ = ["DHRow", "dh_joints"]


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


def dh_joints(rows: Sequence[DHRow | Mapping[str, object]], convention: str,
              tool: NDArray[np.float64]) -> tuple[tuple[Joint, ...], NDArray[np.float64]]:
    """Joints of a DH table and the tool transform after the last one.

    Args:
        rows: One :class:`DHRow` (or a mapping of its fields) per joint.
        convention: ``"standard"`` or ``"modified"``.
        tool: Last DH frame -> tool transform (4, 4), already checked.

    Returns:
        ``(joints, tool)``: the joints, and the tool transform from the last joint frame.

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
        offset = transform(rotation=rot_z(row.theta)) @ transform(position=(0.0, 0.0, row.d))
        link = transform(position=(row.a, 0.0, 0.0)) @ transform(rotation=rot_x(row.alpha))
        if convention == "standard":
            origin = before @ offset
            before = link
        else:
            origin = transform(rotation=rot_x(row.alpha)) @ transform(position=(row.a, 0.0, 0.0)) @ offset
        joints.append(Joint(name=row.name or f"joint{i + 1}", kind=row.kind, origin=origin,
                            axis=np.array([0.0, 0.0, 1.0]), lower=row.lower, upper=row.upper, velocity=row.velocity))
    return tuple(joints), (before @ tool if convention == "standard" else tool)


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
    if not isinstance(parsed.kind, str) or parsed.kind not in KINDS:
        raise ModelError(f"DH row {index + 1}: unknown joint type {parsed.kind!r}; expected one of {KINDS}")
    for key in ("a", "alpha", "d", "theta"):
        real_scalar(getattr(parsed, key), f"DH row {index + 1}: {key}", error=ModelError)
    return parsed
