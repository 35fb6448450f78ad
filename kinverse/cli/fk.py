"""``kinverse fk``: the tool pose for joint values, or the poses of named frames of a whole tree."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from kinverse.cli._common import (
    add_command,
    add_robot_arguments,
    frame_kinematics,
    load_subject,
    pose_fields,
    print_json,
    subject_joint_values,
)

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Add ``kinverse fk`` to the CLI's subcommands."""
    p = add_command(sub, "fk", "tool pose for joint values: matrix, xyz + rpy, quaternion (wxyz)",
                    "examples:\n  kinverse fk puma560 0 0.5 -0.5 0 0.3 0\n"
                    "  kinverse fk panda 0 0 0 -90 0 90 45 --deg"
                    "\n  kinverse fk arm.urdf --tip-link tool0 0 0 0 0 0 0 --json"
                    "\n  kinverse fk baxter.urdf --frame left_gripper --frame right_gripper 0 0 0 ...  # every "
                    "coordinate\n\n"
                    "a file with several leaves needs --frame (or --tip-link for a chain); with --frame the\n"
                    "joint values are every coordinate of the tree, in the order 'kinverse robots FILE' lists.", run)
    add_robot_arguments(p, frames=True)


def run(args: argparse.Namespace) -> int:
    """Print the pose of each frame (the tool without ``--frame``); 0."""
    subject, frames = load_subject(args)
    q = subject_joint_values(args.q, subject, args.deg, "q")
    names, poses, _ = frame_kinematics(subject, q, frames)
    if not args.frame:
        out: dict[str, Any] = {"robot": subject.name, "q": q.tolist(), **pose_fields(poses[0])}
    else:
        out = {"robot": subject.name, "q": q.tolist(), "joint_names": list(subject.joint_names),
               "frames": {name: pose_fields(T) for name, T in zip(names, poses)}}
    if args.json:
        print_json(out)
        return 0
    with np.printoptions(precision=6, suppress=True):
        for name, T in zip(names, poses):
            fields = pose_fields(T)
            what = f"pose of frame {name!r}" if args.frame else "tool pose"
            print(f"{what} of {subject.name} (4x4, metres):\n{T}")
            print(f"xyz [m]: {np.array(fields['xyz'])}")
            print(f"rpy [rad] (R = Rz(yaw) Ry(pitch) Rx(roll)): {np.array(fields['rpy'])}")
            print(f"quaternion (w, x, y, z): {np.array(fields['quaternion_wxyz'])}")
    return 0
