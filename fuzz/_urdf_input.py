"""How one fuzzing input becomes calls of Robot.from_urdf, shared by the fuzzer and the corpus tools."""

from __future__ import annotations

from kinverse.exceptions import KinverseError
from kinverse.model.robot import Robot

_LINK_CHOICES = (None, "base_link", "world", "l0", "l1", "tool0", "link1", "")


def run_input(data: bytes) -> None:
    """Parse ``data`` as bytes and, when it decodes, as text; a leading byte picks the links.

    Raises:
        AssertionError: when an accepted URDF gives NaN forward kinematics at home.
        Anything but a KinverseError from Robot.from_urdf: that is a finding.
    """
    if not data:
        return
    selector, body = data[0], data[1:]
    base_link = _LINK_CHOICES[selector % len(_LINK_CHOICES)] if selector & 0x80 else None
    tip_link = _LINK_CHOICES[(selector >> 3) % len(_LINK_CHOICES)] if selector & 0x40 else None
    inputs: list[str | bytes] = [body]
    try:
        text = body.decode("utf-8")
    except UnicodeDecodeError:
        pass
    else:
        if text.lstrip("\ufeff \t\r\n").startswith("<"):
            inputs.append(text)  # a string not starting with "<" would be read as a path
    for urdf in inputs:
        try:
            robot = Robot.from_urdf(urdf, base_link=base_link, tip_link=tip_link)
        except KinverseError:
            continue
        # An accepted robot must be usable: finite home and forward kinematics.
        T = robot.fk(robot.home)
        if not (T == T).all():
            raise AssertionError(f"accepted URDF gives NaN forward kinematics at home: {T}")
