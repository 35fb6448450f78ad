"""The pieces a :class:`~kinverse.Robot` is assembled from: joint lists, folding of held joints,
the home configuration (private to the model package)."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import real_array, real_scalar
from kinverse.exceptions import ModelError
from kinverse.model.joints import Joint, frozen_array, plain

FloatArray = NDArray[np.float64]


def lock_values(coordinates: tuple[Joint, ...], values: Mapping[str | int, float]) -> dict[str, float]:
    """Joint name -> value of a :meth:`Robot.lock` request, checked against the limits."""
    if not isinstance(values, Mapping):
        raise ModelError("lock takes a mapping {joint name or index: value}, got "
                         f"{type(values).__name__}")
    names = tuple(j.name for j in coordinates)
    held: dict[str, float] = {}
    for key, value in values.items():
        if isinstance(key, (int, np.integer)) and not isinstance(key, bool):
            if not 0 <= key < len(coordinates):
                raise ModelError(f"joint index {key} out of range 0..{len(coordinates) - 1}")
            joint = coordinates[int(key)]
        elif isinstance(key, str):
            if key not in names:
                raise ModelError(f"unknown joint {key!r}; joints are {list(names)}")
            joint = coordinates[names.index(key)]
        else:
            raise ModelError(f"lock keys are joint names or indices, got {key!r}")
        # NaN and infinity are refused below as outside the limits.
        v = value if isinstance(value, float) and math.isnan(value) else real_scalar(
            value, f"lock value of joint {joint.name!r}", error=ModelError, finite=False)
        if not math.isfinite(v) or v < joint.lower or v > joint.upper:
            raise ModelError(f"lock value {plain(v)} of joint {joint.name!r} outside its limits "
                             f"[{plain(joint.lower)}, {plain(joint.upper)}]")
        held[joint.name] = v
    return held


def read_only(arr: np.ndarray) -> np.ndarray:
    out = np.array(arr)
    out.setflags(write=False)
    return out


def joint_tuple(joints: object, robot: str, what: str, allow_empty: bool = False) -> tuple[Joint, ...]:
    if isinstance(joints, Joint) or not isinstance(joints, (tuple, list)):
        raise ModelError(f"robot {robot!r}: {what} must be a tuple or list of Joint objects, "
                         f"got {type(joints).__name__}")
    for j in joints:
        if not isinstance(j, Joint):
            raise ModelError(f"robot {robot!r}: {what} must be Joint objects, got {type(j).__name__}")
    return tuple(joints)


def fold(joints: tuple[Joint, ...], tool: FloatArray, held: Mapping[str, float],
          couplings: Mapping[str, tuple[str, float, float]]) -> tuple[tuple[Joint, ...], FloatArray]:
    """Fold the joints held at fixed values (and the mimic joints of those) into the next origin."""
    if not held:
        return joints, tool
    free: list[Joint] = []
    carried = np.eye(4)
    for joint in joints:
        source, multiplier, offset = couplings.get(joint.name, (joint.name, 1.0, 0.0))
        if source in held:
            carried = carried @ joint.origin @ joint.motion(multiplier * held[source] + offset)
        else:
            moved = not np.array_equal(carried, np.eye(4))
            free.append(joint.replace(origin=carried @ joint.origin) if moved else joint)
            carried = np.eye(4)
    return tuple(free), carried @ tool


def home_configuration(home: ArrayLike | None, coordinates: list[Joint], held: Mapping[str, float], name: str) -> FloatArray:
    lower = np.array([j.lower for j in coordinates])
    upper = np.array([j.upper for j in coordinates])
    n = len(coordinates)
    if home is None:
        bounded = np.isfinite(lower) & np.isfinite(upper)
        mid = np.where(bounded, 0.5 * (np.where(bounded, lower, 0.0) + np.where(bounded, upper, 0.0)), 0.0)
        mid = np.clip(mid, lower, upper)
    else:
        given = real_array(home, f"home configuration of robot {name!r}", error=ModelError, finite=False)
        if held and given.shape == (n + len(held),):
            raise ModelError(f"home configuration of robot {name!r} has {n + len(held)} values, but joints "
                             f"{sorted(held)} are locked by equal limits: give the {n} others")
        mid = frozen_array(given, (n,), f"home configuration of robot {name!r}")
        outside = [coordinates[i].name for i in np.flatnonzero((mid < lower) | (mid > upper))]
        if outside:
            raise ModelError(f"home configuration of robot {name!r} is outside the limits of joints {outside}")
    return read_only(np.array(mid, dtype=float))  # type: ignore[no-any-return]
