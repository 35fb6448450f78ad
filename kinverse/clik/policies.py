"""The loop's joint-limit and joint-velocity policies, shared by the serial and the multi-frame loops.

The policies themselves are stated in :mod:`kinverse.clik.loop`'s docstring.
"""

from __future__ import annotations

from typing import Literal

from kinverse.exceptions import SolverError

__all__ = ["LIMIT_POLICIES", "VELOCITY_POLICIES", "LimitPolicy", "VelocityPolicy", "check_policies"]

LimitPolicy = Literal["clamp", "null_space", "ignore"]
VelocityPolicy = Literal["scale", "clip"] | None
LIMIT_POLICIES = ("clamp", "null_space", "ignore")
VELOCITY_POLICIES = ("scale", "clip", None)


def check_policies(limits: object, velocity_limits: object) -> None:
    """Refuse an unknown joint-limit or joint-velocity policy.

    Raises:
        SolverError: naming the policy and the valid ones.
    """
    if not isinstance(limits, str) or limits not in LIMIT_POLICIES:
        raise SolverError(f"unknown limits policy {limits!r}; valid policies are {list(LIMIT_POLICIES)}")
    if velocity_limits not in VELOCITY_POLICIES or isinstance(velocity_limits, bool):
        raise SolverError(f"unknown velocity_limits policy {velocity_limits!r}; valid policies are "
                          f"{list(VELOCITY_POLICIES)}")
