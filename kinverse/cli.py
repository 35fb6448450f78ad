"""The ``kinverse`` command line.

``main(argv)`` returns the exit code: 0 on success, 1 when a solve or a run did not reach
its tolerance, 2 for bad usage or bad input (one line on stderr, no traceback unless
``--debug``).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

import numpy as np

from . import robots
from .exceptions import KinverseError
from .kinematics import column_norms, singularity_report
from .model import Robot
from .transforms import matrix_to_quaternion, matrix_to_rpy

__all__ = ["main"]


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise _UsageError(f"{self.prog}: {message}")


def _robot(args: argparse.Namespace) -> Robot:
    name = args.robot
    if name.endswith(".urdf") or "/" in name:
        return Robot.from_urdf(name, base_link=args.base_link, tip_link=args.tip_link)
    return robots.load(name)


def _q(args: argparse.Namespace, robot: Robot) -> np.ndarray:
    q = np.array(args.q, dtype=float)
    if args.deg:
        q = np.where(robot.prismatic, q, np.radians(q))
    return robot.check_q(q)


def _print_pose(T: np.ndarray, out: dict) -> None:
    out["matrix"] = T.tolist()
    out["xyz"] = T[:3, 3].tolist()
    out["rpy"] = matrix_to_rpy(T[:3, :3]).tolist()
    out["quaternion_wxyz"] = matrix_to_quaternion(T[:3, :3]).tolist()


def _cmd_robots(args: argparse.Namespace) -> int:
    if args.name is None:
        rows = []
        for name in robots.names():
            robot = robots.load(name)
            info = robots.info(name)
            kinds = "".join("P" if k == "prismatic" else "R" for k in robot.joint_kinds)
            rows.append({"name": name, "dof": robot.dof, "joints": kinds, "source": info.source})
        if args.json:
            print(json.dumps(rows, indent=2))
        else:
            for row in rows:
                print(f"{row['name']:10s} {row['dof']} dof  {row['joints']:8s} {row['source'][:70]}")
        return 0
    robot = robots.load(args.name)
    info = robots.info(args.name)
    joints = [
        {"name": j.name, "kind": j.kind, "lower": j.lower, "upper": j.upper, "velocity": j.velocity}
        for j in robot.joints
    ]
    data = {"name": robot.name, "dof": robot.dof, "description": info.description, "source": info.source,
            "assumed": dict(info.assumed), "joints": joints, "home": robot.home.tolist()}
    if args.json:
        print(json.dumps(data, indent=2, default=float))
        return 0
    print(f"{robot.name}: {info.description}\nsource: {info.source}")
    for key, value in info.assumed:
        print(f"  assumed {key}: {value}")
    print(f"{'joint':16s} {'kind':9s} {'lower':>10s} {'upper':>10s} {'velocity':>9s} {'home':>9s}")
    for j, h in zip(joints, robot.home):
        print(f"{j['name']:16s} {j['kind']:9s} {j['lower']:10.4f} {j['upper']:10.4f} {j['velocity']:9.3f} {h:9.4f}")
    return 0


def _cmd_fk(args: argparse.Namespace) -> int:
    robot = _robot(args)
    T = robot.fk(_q(args, robot))
    out: dict = {}
    _print_pose(T, out)
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    np.set_printoptions(precision=6, suppress=True)
    print(f"tool pose of {robot.name} (4x4, metres):\n{T}")
    print(f"xyz [m]: {np.array(out['xyz'])}")
    print(f"rpy [rad] (R = Rz(yaw) Ry(pitch) Rx(roll)): {np.array(out['rpy'])}")
    print(f"quaternion (w, x, y, z): {np.array(out['quaternion_wxyz'])}")
    return 0


def _cmd_jacobian(args: argparse.Namespace) -> int:
    robot = _robot(args)
    q = _q(args, robot)
    J = robot.jacobian(q)
    report = singularity_report(robot, q, rows=args.rows, tolerance=args.tolerance)
    data = {
        "jacobian": J.tolist(),
        "rows": list(report.rows),
        "column_norms": column_norms(J, report.rows).tolist(),
        "manipulability": report.manipulability,
        "condition_number": report.condition_number,
        "rank": report.rank,
        "full_rank": report.full_rank,
        "singular": report.singular,
        "null_columns": [robot.joint_names[i] for i in report.null_columns],
        "collinear_pairs": [[robot.joint_names[i], robot.joint_names[k]] for i, k in report.collinear_pairs],
    }
    if args.json:
        print(json.dumps(data, indent=2, default=float))
        return 0
    np.set_printoptions(precision=6, suppress=True, linewidth=120)
    print(f"Jacobian of {robot.name} (rows vx vy vz wx wy wz, world frame):\n{J}")
    print(f"column norms (rows {list(report.rows)}): {np.array(data['column_norms'])}")
    print(report.describe(robot.joint_names))
    return 0


def _add_robot_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("robot", help="a built-in robot name (see 'kinverse robots') or a URDF path")
    parser.add_argument("--base-link", help="URDF base link (default: the root)")
    parser.add_argument("--tip-link", help="URDF tip link (default: the single leaf)")
    parser.add_argument("q", nargs="+", type=float, help="joint values, [rad] or [m]")
    parser.add_argument("--deg", action="store_true", help="revolute joint values in degrees")
    parser.add_argument("--json", action="store_true", help="machine-readable output")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = _Parser(prog="kinverse", description="Inverse kinematics of serial robot manipulators.")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("robots", help="list the built-in robots, or show one",
                       epilog="example: kinverse robots puma560")
    p.add_argument("name", nargs="?")
    p.add_argument("--json", action="store_true")
    p.set_defaults(run=_cmd_robots)

    p = sub.add_parser("fk", help="tool pose for joint values", epilog="example: kinverse fk puma560 0 0.5 -0.5 0 0.3 0")
    _add_robot_arguments(p)
    p.set_defaults(run=_cmd_fk)

    p = sub.add_parser("jacobian", help="Jacobian, column norms and singularity report",
                       epilog="example: kinverse jacobian dexter 0 0 1.2 0.4 --rows 0 1 2")
    _add_robot_arguments(p)
    p.add_argument("--rows", type=int, nargs="+", help="task rows (default all six)")
    p.add_argument("--tolerance", type=float, default=1e-6, help="relative singularity tolerance")
    p.set_defaults(run=_cmd_jacobian)
    _register_paper(sub)
    return parser


def _register_paper(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from . import paper

    p = sub.add_parser("paper", help="reproduce the paper's DEXTER experiments (Figs. 3.2, 3.3) and more",
                       epilog="example: kinverse paper --out ./kinverse-paper --force")
    paper.add_arguments(p)
    p.set_defaults(run=paper.run_cli)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    try:
        args = build_parser().parse_args(argv)
        return int(args.run(args))
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    except _UsageError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (KinverseError, OSError) as exc:
        if debug:
            raise
        print(f"error: {exc}", file=sys.stderr)
        return 2
