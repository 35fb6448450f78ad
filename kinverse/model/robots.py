"""Built-in robots, shipped as data files in ``kinverse/model/robot_data``.

Each robot is a JSON file: either a Denavit-Hartenberg table (``rows``, ``convention``,
optional ``base``, ``tool`` and ``home``) or a pointer to a URDF file of the same folder
(``urdf``, ``base_link``, ``tip_link``). Every file says where its numbers come from
(``source``) and, for the DEXTER-like arm, which dimensions are assumed (``assumed``).

Examples:
    >>> from kinverse import robots
    >>> robots.load("puma560").dof
    6
"""

from __future__ import annotations

import difflib
import json
from dataclasses import dataclass
from functools import cache
from importlib import resources
from typing import Any

from kinverse.exceptions import ModelError
from kinverse.model.robot import DHRow, Robot

__all__ = ["RobotInfo", "info", "load", "names"]


@dataclass(frozen=True)
class RobotInfo:
    """What is known about a built-in robot besides its kinematics.

    Attributes:
        name: The name it loads by.
        description: One sentence on the robot.
        source: Where the kinematic parameters come from.
        assumed: Assumed quantities and their values, empty when nothing is assumed.
        format: ``"dh"`` or ``"urdf"``.
    """

    name: str
    description: str
    source: str
    assumed: tuple[tuple[str, str], ...]
    format: str


def _data_dir() -> Any:
    return resources.files("kinverse.model") / "robot_data"


def names() -> list[str]:
    """Names of the built-in robots, sorted."""
    return sorted(p.name[: -len(".json")] for p in _data_dir().iterdir() if p.name.endswith(".json"))


def _entry(name: str) -> dict[str, Any]:
    known = names()
    if not isinstance(name, str) or name not in known:
        close = difflib.get_close_matches(name.strip().lower(), known, n=3) if isinstance(name, str) else []
        hint = f" (did you mean {', '.join(map(repr, close))}?)" if close else ""
        raise ModelError(f"unknown robot {name!r}{hint}; built-in robots are {known}")
    return json.loads((_data_dir() / f"{name}.json").read_text(encoding="utf-8"))  # type: ignore[no-any-return]


def info(name: str) -> RobotInfo:
    """Description, source and assumptions of a built-in robot.

    Raises:
        ModelError: for an unknown name; the message lists the known ones.
    """
    entry = _entry(name)
    return RobotInfo(
        name=name,
        description=entry["description"],
        source=entry["source"],
        assumed=tuple((k, str(v)) for k, v in entry.get("assumed", {}).items()),
        format="urdf" if "urdf" in entry else "dh",
    )


def load(name: str) -> Robot:
    """Load a built-in robot by name (robots are immutable, so each name is built once).

    Args:
        name: One of :func:`names`, e.g. ``"panda"``, ``"puma560"``, ``"dexter"``.

    Raises:
        ModelError: for an unknown name; the message lists the known ones.
    """
    if not isinstance(name, str):
        raise ModelError(f"robot name must be a string, got {type(name).__name__}; built-in robots are {names()}")
    return _load(name)


@cache
def _load(name: str) -> Robot:
    entry = _entry(name)
    if "urdf" in entry:
        text = (_data_dir() / entry["urdf"]).read_text(encoding="utf-8")
        robot = Robot.from_urdf(text, base_link=entry["base_link"], tip_link=entry["tip_link"])
        return Robot(robot.joints, robot.base, robot.tool, name, robot.base_link,
                     robot.tip_link, entry["source"], entry.get("home"))
    return Robot.from_dh(
        [DHRow(**row) for row in entry["rows"]],
        convention=entry["convention"],
        base=entry.get("base"),
        tool=entry.get("tool"),
        name=name,
        source=entry["source"],
        home=entry.get("home"),
    )
