"""The one check that a value is a serial robot, with the word for a whole tree given instead.

Every public function that takes a :class:`~kinverse.Robot` calls :func:`check_robot`, so the
message is the same everywhere, and a :class:`~kinverse.Model` (a whole tree, which most of
them do not take) is told how to become one.
"""

from __future__ import annotations

from kinverse.exceptions import InputError
from kinverse.model.robot import Robot
from kinverse.model.tree import Model

__all__ = ["check_robot"]


def check_robot(robot: object, targets: str | None = None) -> None:
    """InputError unless ``robot`` is a Robot; for a Model, the message says how to use it.

    Args:
        robot: What the caller passed.
        targets: For a call that also takes a Model, how its targets are given to it (the
            message then names that form first).

    Raises:
        InputError: for anything but a :class:`~kinverse.Robot`.
    """
    if isinstance(robot, Robot):
        return
    if isinstance(robot, Model):
        how = f"give the targets as a dict {targets}, or " if targets else ""
        raise InputError(f"robot is a kinverse.Model (a whole tree): {how}take one serial chain of it with "
                         "model.chain(tip_frame)")
    raise InputError(f"robot must be a kinverse Robot, got {type(robot).__name__}")
