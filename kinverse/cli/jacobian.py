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
    joint_values,
    load_robot,
    positive,
    print_json,
)
from kinverse.kinematics import column_norms, singularity_report

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Add ``kinverse jacobian`` to the CLI's subcommands."""
    p = add_command(sub, "jacobian", "Jacobian, column norms, manipulability and singularity report",
                    "examples:\n  kinverse jacobian dexter 0 0 1.2 0.4 --rows 0 1 2\n"
                    "  kinverse jacobian dexter 0 0 1.5707963 0 --rows 0 1 2 --json   # on the shoulder axis",
                    run)
    add_robot_arguments(p)
    p.add_argument("--rows", type=int, nargs="+", metavar="ROW",
                   help="task rows of [vx vy vz wx wy wz], 0..5 (default all six)")
    p.add_argument("--tolerance", type=positive, default=1e-6,
                   help="relative singularity tolerance (default 1e-6)")


def run(args: argparse.Namespace) -> int:
    """Print the Jacobian and its report; 0."""
    robot = load_robot(args)
    q = joint_values(args.q, robot, args.deg, "q")
    check_rows(args.rows)
    J = robot.jacobian(q)
    report = singularity_report(robot, q, rows=args.rows, tolerance=args.tolerance)
    data = {
        "robot": robot.name,
        "q": q.tolist(),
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
    if args.json:
        print_json(data)
        return 0
    with np.printoptions(precision=6, suppress=True, linewidth=120):
        print(f"Jacobian of {robot.name} (rows vx vy vz wx wy wz, world frame):\n{J}")
        print(f"column norms (rows {list(report.rows)}): {np.array(data['column_norms'])}")
        print(f"singular values: {report.singular_values}")
    print(report.describe(robot.joint_names))
    return 0
