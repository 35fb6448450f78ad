"""``kinverse fk``: the tool pose for joint values."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from kinverse.cli._common import (
    add_command,
    add_robot_arguments,
    joint_values,
    load_robot,
    pose_fields,
    print_json,
)

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Add ``kinverse fk`` to the CLI's subcommands."""
    p = add_command(sub, "fk", "tool pose for joint values: matrix, xyz + rpy, quaternion (wxyz)",
                    "examples:\n  kinverse fk puma560 0 0.5 -0.5 0 0.3 0\n"
                    "  kinverse fk panda 0 0 0 -90 0 90 45 --deg"
                    "\n  kinverse fk arm.urdf --tip-link tool0 0 0 0 0 0 0 --json", run)
    add_robot_arguments(p)


def run(args: argparse.Namespace) -> int:
    """Print the tool pose; 0."""
    robot = load_robot(args)
    q = joint_values(args.q, robot, args.deg, "q")
    T = robot.fk(q)
    out = {"robot": robot.name, "q": q.tolist(), **pose_fields(T)}
    if args.json:
        print_json(out)
        return 0
    with np.printoptions(precision=6, suppress=True):
        print(f"tool pose of {robot.name} (4x4, metres):\n{T}")
        print(f"xyz [m]: {np.array(out['xyz'])}")
        print(f"rpy [rad] (R = Rz(yaw) Ry(pitch) Rx(roll)): {np.array(out['rpy'])}")
        print(f"quaternion (w, x, y, z): {np.array(out['quaternion_wxyz'])}")
    return 0
