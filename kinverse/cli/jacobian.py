"""``kinverse jacobian``: the Jacobian, its column norms, manipulability and singularity report."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from kinverse.cli._common import (
    add_command,
    add_robot_arguments,
    check_rows,
    finite_or_none,
    frame_kinematics,
    load_subject,
    positive,
    print_json,
    subject_joint_values,
)
from kinverse.kinematics import column_norms, singular_values, singularity_report

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Add ``kinverse jacobian`` to the CLI's subcommands."""
    p = add_command(sub, "jacobian", "Jacobian, column norms, manipulability and singularity report",
                    "examples:\n  kinverse jacobian dexter 0 0 1.2 0.4 --rows 0 1 2\n"
                    "  kinverse jacobian dexter 0 0 1.5707963 0 --rows 0 1 2 --json   # on the shoulder axis\n"
                    "  kinverse jacobian baxter.urdf --frame left_gripper --frame right_gripper 0 0 ...\n\n"
                    "with --frame: each frame's (6, n) Jacobian over every coordinate of the tree, rows\n"
                    "[vx vy vz wx wy wz] in the world frame, and its report.", run)
    add_robot_arguments(p, frames=True)
    p.add_argument("--rows", type=int, nargs="+", metavar="ROW",
                   help="task rows of [vx vy vz wx wy wz], 0..5 (default all six)")
    p.add_argument("--tolerance", type=positive, default=1e-6,
                   help="relative singularity tolerance (default 1e-6)")


def _serial_report(robot: Any, q: np.ndarray, J: np.ndarray, args: argparse.Namespace) -> tuple[dict[str, Any], str]:
    report = singularity_report(robot, q, rows=args.rows, tolerance=args.tolerance)
    data = {
        "jacobian": J.tolist(),
        "rows": list(report.rows),
        "column_norms": column_norms(J, report.rows).tolist(),
        "singular_values": report.singular_values.tolist(),
        "manipulability": report.manipulability,
        "condition_number": finite_or_none(report.condition_number),
        "rank": report.rank,
        "full_rank": report.full_rank,
        "singular": report.singular,
        "null_columns": [robot.joint_names[i] for i in report.null_columns],
        "collinear_pairs": [[robot.joint_names[i], robot.joint_names[k]] for i, k in report.collinear_pairs],
    }
    return data, report.describe(robot.joint_names)


def _tree_report(model: Any, J: np.ndarray, args: argparse.Namespace) -> tuple[dict[str, Any], str]:
    """A frame of a tree: the report over the coordinates that move it (the others have null columns)."""
    rows = list(range(6)) if args.rows is None else list(args.rows)
    norms = column_norms(J, rows)
    moving = np.flatnonzero(np.linalg.norm(J, axis=0) > 0.0)
    sigma = singular_values(J[:, moving], rows) if moving.size else np.zeros(0)
    rank = int(np.sum(sigma > args.tolerance * sigma[0])) if sigma.size and sigma[0] > 0 else 0
    full = min(len(rows), int(moving.size))
    data = {
        "jacobian": J.tolist(),
        "rows": rows,
        "column_norms": norms.tolist(),
        "moving": [model.joint_names[i] for i in moving],
        "singular_values": sigma.tolist(),
        "manipulability": float(np.prod(sigma)) if moving.size >= len(rows) else 0.0,
        "condition_number": finite_or_none(float(sigma[0] / sigma[-1]) if sigma.size and sigma[-1] > 0 else np.inf),
        "rank": rank,
        "full_rank": full,
        "singular": rank < full,
    }
    text = (f"moved by {moving.size} of {model.dof} coordinates; rank {rank} of {full} "
            f"({'singular' if rank < full else 'regular'}), manipulability {data['manipulability']:.6g}")
    return data, text


def run(args: argparse.Namespace) -> int:
    """Print each frame's Jacobian and its report (the tool's without ``--frame``); 0."""
    subject, frames = load_subject(args)
    q = subject_joint_values(args.q, subject, args.deg, "q")
    check_rows(args.rows)
    names, _, jacobians = frame_kinematics(subject, q, frames)
    reports = {}
    for name, J in zip(names, jacobians):
        reports[name] = _serial_report(subject, q, J, args) if frames is None else _tree_report(subject, J, args)
    head = {"robot": subject.name, "q": q.tolist()}
    if not args.frame:
        data: dict[str, Any] = {**head, **reports[names[0]][0]}
    else:
        data = {**head, "joint_names": list(subject.joint_names), "frames": {n: r[0] for n, r in reports.items()}}
    if args.json:
        print_json(data)
        return 0
    for name, J in zip(names, jacobians):
        fields, text = reports[name]
        what = f"frame {name!r} of {subject.name}" if args.frame else subject.name
        with np.printoptions(precision=6, suppress=True, linewidth=120):
            print(f"Jacobian of {what} (rows vx vy vz wx wy wz, world frame):\n{J}")
            print(f"column norms (rows {fields['rows']}): {np.array(fields['column_norms'])}")
            print(f"singular values: {np.array(fields['singular_values'])}")
        print(text)
    return 0
