"""``kinverse ik``: joint values that put the tool, or named frames of a whole tree, at targets."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

import numpy as np

from kinverse._validate import as_pose
from kinverse.cli._common import (
    SERIAL_FRAME,
    add_command,
    add_robot_arguments,
    check_rows,
    count,
    finite,
    joint_values,
    load_subject,
    model_joint_values,
    pose_fields,
    positive,
    print_json,
    prismatic,
)
from kinverse.clik.tasks import Task
from kinverse.exceptions import InputError, SolverError
from kinverse.model.robot import Robot
from kinverse.model.tree import Model
from kinverse.solve import solve
from kinverse.solve.analytic import analyze
from kinverse.solve.multi import solve_frames
from kinverse.transforms import quaternion_to_matrix, rpy_to_matrix

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Add ``kinverse ik`` to the CLI's subcommands."""
    p = add_command(sub, "ik", "joint values that put the tool at a target (exit 1 when not solved)",
                    "examples:\n  kinverse ik panda --xyz 0.4 0.1 0.5 --rpy 3.14159 0 0 --seed 1\n"
                    "  kinverse ik puma560 --xyz 0.45 -0.15 0.43              # position only\n"
                    "  kinverse ik dexter --xyz 0 0.5 0.6 --method transpose-robust --json\n"
                    "  kinverse ik ur5 --matrix 1 0 0 0.3  0 -1 0 0.2  0 0 -1 0.3  0 0 0 1\n"
                    "  kinverse ik puma560 --xyz 0.4 0.2 0.3 --rpy 0 1.5 0 --method analytic --all   # every solution\n"
                    "  kinverse ik baxter.urdf --frame left_gripper --xyz 0.6 0.4 0.3     # one frame of a tree\n"
                    "  kinverse ik baxter.urdf --frame left_gripper --frame right_gripper \\\n"
                    "      --target left_gripper=0.6,0.4,0.3 --target right_gripper=0.6,-0.4,0.3,1,0,0,0\n\n"
                    "--target FRAME=X,Y,Z[,R,P,Y | ,QW,QX,QY,QZ]: a target per --frame, a position [m], with rpy\n"
                    "[rad] (or --deg) or a unit quaternion; one --frame may take --xyz/--rpy/--quat/--matrix instead.\n"
                    "the frames of a file's tree are solved together (one configuration of every coordinate,\n"
                    "method lm); q and --q0 are then every coordinate, in the order 'kinverse robots FILE' lists.",
                    run)
    add_robot_arguments(p, with_q=False, frames=True)
    p.add_argument("--target", action="append", metavar="FRAME=X,Y,Z[,...]",
                   help="the target of one --frame (repeatable; see below)")
    p.add_argument("--xyz", type=finite, nargs=3, metavar=("X", "Y", "Z"), help="target position [m]")
    orientation = p.add_mutually_exclusive_group()
    orientation.add_argument("--rpy", type=finite, nargs=3, metavar=("R", "P", "Y"),
                             help="target orientation, R = Rz(yaw) Ry(pitch) Rx(roll), [rad] (or --deg)")
    orientation.add_argument("--quat", type=finite, nargs=4, metavar=("W", "X", "Y", "Z"),
                             help="target orientation as a unit quaternion, order w x y z")
    orientation.add_argument("--matrix", type=finite, nargs=16, metavar="T",
                             help="the target pose as 16 numbers, a 4x4 matrix row by row (instead of --xyz)")
    p.add_argument("--position-only", action="store_true",
                   help="solve for the position only (the default when no orientation is given)")
    p.add_argument("--rows", type=int, nargs="+", metavar="ROW",
                   help="solve for these rows of [x y z rx ry rz] only, e.g. --rows 0 1 for a planar arm")
    p.add_argument("--q0", type=finite, nargs="+", metavar="Q", help="initial guess (default: the solver's)")
    p.add_argument("--method", default="lm",
                   help="solver: lm (default), transpose, transpose-robust, pinv, dls, analytic (closed form, "
                        "for arms with a spherical wrist or three parallel axes)")
    p.add_argument("--all", action="store_true",
                   help="with --method analytic: every closed-form solution within the limits, one per class "
                        "(solutions equal modulo 2 pi: the one nearest --q0, or home), nearest first; exit 1 "
                        "when there is none")
    p.add_argument("--seed", type=count, default=0, help="seed of the random restarts (default 0)")
    p.add_argument("--tolerance", type=positive, nargs="+", metavar="TOL",
                   help="position tolerance [m], and optionally orientation tolerance [rad]")
    p.add_argument("--max-iterations", type=count, help="iterations per attempt")
    p.add_argument("--max-restarts", type=count, help="random restarts after the first attempt")
    p.add_argument("--time-budget", type=positive, help="wall-clock budget [s]")
    p.add_argument("--joint-limits", choices=("reject", "project"),
                   help="reject solutions outside the limits (default) or project every step onto them")


def _unit_quaternion(values: Sequence[float], what: str = "--quat W X Y Z") -> np.ndarray:
    qv = np.array(values, dtype=float)
    norm = float(np.linalg.norm(qv))
    # Quaternions typed at a shell carry 3-4 decimals; accept those, reject the rest.
    if not abs(norm - 1.0) <= 1e-3:
        raise InputError(f"{what} must have unit norm (within 1e-3), got norm {norm:.6g}")
    return qv / norm


def _target(args: argparse.Namespace) -> tuple[np.ndarray, bool]:
    """The target pose (4, 4) and whether an orientation was given."""
    if args.matrix is not None:
        if args.xyz is not None:
            raise InputError("give the target either as --xyz [with --rpy/--quat] or as --matrix, not both")
        return as_pose(np.array(args.matrix, dtype=float).reshape(4, 4), "--matrix"), True
    if args.xyz is None:
        raise InputError("a target is needed: --xyz X Y Z [--rpy R P Y | --quat W X Y Z], or --matrix")
    T = np.eye(4)
    T[:3, 3] = args.xyz
    if args.rpy is not None:
        rpy = np.radians(args.rpy) if args.deg else np.array(args.rpy)
        T[:3, :3] = rpy_to_matrix(*rpy)
        return T, True
    if args.quat is not None:
        T[:3, :3] = quaternion_to_matrix(_unit_quaternion(args.quat))
        return T, True
    return T, False


def _frame_target(text: str, deg: bool) -> tuple[str, np.ndarray, bool]:
    """``FRAME=X,Y,Z[,R,P,Y | ,QW,QX,QY,QZ]``: the frame, its target pose (4, 4), whether oriented."""
    frame, equals, numbers = text.rpartition("=")
    try:
        values = [finite(v) for v in numbers.split(",")] if equals and frame else []
    except argparse.ArgumentTypeError as exc:
        raise InputError(f"--target {text!r}: {exc}") from None
    if len(values) not in (3, 6, 7):
        raise InputError(f"--target takes FRAME=X,Y,Z (a position [m]), FRAME=X,Y,Z,R,P,Y (with rpy) or "
                         f"FRAME=X,Y,Z,QW,QX,QY,QZ (with a unit quaternion), got {text!r}")
    T = np.eye(4)
    T[:3, 3] = values[:3]
    if len(values) == 6:
        T[:3, :3] = rpy_to_matrix(*(np.radians(values[3:]) if deg else values[3:]))
    elif len(values) == 7:
        T[:3, :3] = quaternion_to_matrix(_unit_quaternion(values[3:], f"--target {frame}"))
    return frame, T, len(values) > 3


def _targets(args: argparse.Namespace, frames: list[str]) -> dict[str, tuple[np.ndarray, bool]]:
    """Each --frame's target pose and whether it is oriented."""
    shaped = any(getattr(args, k) is not None for k in ("xyz", "rpy", "quat", "matrix"))
    if not args.target:
        if len(frames) > 1:
            raise InputError(f"several --frame ({', '.join(frames)}) need a --target FRAME=X,Y,Z[,...] each")
        return {frames[0]: _target(args)}
    if shaped:
        raise InputError("give the targets either as --target FRAME=... (one per --frame) or as "
                         "--xyz/--rpy/--quat/--matrix (one frame), not both")
    out: dict[str, tuple[np.ndarray, bool]] = {}
    for text in args.target:
        frame, T, oriented = _frame_target(text, args.deg)
        if frame not in frames:
            raise InputError(f"--target names frame {frame!r}, which is not given with --frame "
                             f"(--frame: {', '.join(frames) or 'none'})")
        if frame in out:
            raise InputError(f"--target names frame {frame!r} twice")
        out[frame] = (T, oriented)
    missing = [f for f in frames if f not in out]
    if missing:
        raise InputError(f"--frame {', '.join(missing)} has no --target FRAME=X,Y,Z[,...]")
    return out


def _task(args: argparse.Namespace, oriented: bool) -> tuple[Task, bool]:
    """The task and whether it is position only."""
    check_rows(args.rows)
    if args.rows is None:
        position_only = args.position_only or not oriented
        return (Task.position() if position_only else Task.pose()), position_only
    if args.position_only:
        raise InputError("give either --rows or --position-only")
    if any(r >= 3 for r in args.rows) and not oriented:
        raise InputError(f"--rows {args.rows} include orientation rows: give --rpy, --quat or --matrix")
    return Task.select(args.rows), all(r < 3 for r in args.rows)


def _options(args: argparse.Namespace, task: Task) -> dict[str, Any]:
    options: dict[str, Any] = {"task": task, "method": args.method, "seed": args.seed}
    if args.tolerance is not None:
        if len(args.tolerance) > 2:
            raise InputError(f"--tolerance takes a position [m] and optionally an orientation [rad] "
                             f"tolerance, got {len(args.tolerance)} numbers")
        options["position_tolerance"] = args.tolerance[0]
        if len(args.tolerance) == 2:
            options["orientation_tolerance"] = args.tolerance[1]
    for key in ("max_iterations", "max_restarts", "time_budget", "joint_limits"):
        if getattr(args, key) is not None:
            options[key] = getattr(args, key)
    return options


def run(args: argparse.Namespace) -> int:
    """Solve and print; 0 when solved, 1 when not."""
    subject, frames = load_subject(args)
    if isinstance(subject, Model) and frames is not None:
        return _run_frames(args, subject, frames)
    robot: Robot = subject  # type: ignore[assignment]
    if args.frame:
        T, oriented = _targets(args, [SERIAL_FRAME])[SERIAL_FRAME]
    else:
        if args.target:
            raise InputError(f"--target FRAME=... goes with --frame (a serial robot's frame is {SERIAL_FRAME!r})")
        T, oriented = _target(args)
    task, position_only = _task(args, oriented)
    options = _options(args, task)
    q0 = None if args.q0 is None else joint_values(args.q0, robot, args.deg, "--q0")
    if args.all:
        return _run_all(args, robot, T, q0, position_only)
    result = solve(robot, T[:3, 3] if position_only else T, q0, **options)
    q = np.asarray(result.q, dtype=float)
    data = {
        "robot": robot.name,
        "success": bool(result.success),
        "reason": result.reason,
        "q": q.tolist(),
        "joint_names": list(robot.joint_names),
        "task": task.name,
        "rows": list(task.rows),
        "position_error": float(result.position_error),
        "orientation_error": None if position_only else float(result.orientation_error),
        "iterations": int(result.iterations),
        "restarts": int(result.restarts),
        "time": float(result.time),
        "method": result.method,
        "seed": args.seed,
        "target": pose_fields(T) if not position_only else {"xyz": T[:3, 3].tolist()},
        "reached": pose_fields(robot.fk(q)),
    }
    if args.json:
        print_json(data)
        return 0 if result.success else 1
    state = "solved" if result.success else "NOT solved"
    print(f"{state} ({result.reason}) with {result.method} for a {data['task']} target on {robot.name}"
          f" (rows {list(task.rows)})")
    _print_joints(args, data, robot.joint_names, np.asarray(robot.prismatic), q, set(robot.joint_names), [
        f"position error {data['position_error']:.3e} m" + (
            "" if position_only else f", orientation error {data['orientation_error']:.3e} rad")])
    return 0 if result.success else 1


def _run_all(args: argparse.Namespace, robot: Robot, T: np.ndarray, q0: np.ndarray | None,
             position_only: bool) -> int:
    """``--all``: every closed-form solution (:func:`kinverse.analytic.analyze`); 0 when there is one."""
    if args.method != "analytic":
        raise InputError(f"--all lists the closed-form solutions: give --method analytic (got --method {args.method})")
    if position_only or args.rows is not None:
        raise InputError("--all solves full poses: give --rpy, --quat or --matrix, without --position-only or --rows")
    found = analyze(robot, T, q0, turns="nearest")
    names, prismatic_ = robot.joint_names, np.asarray(robot.prismatic)
    data = {"robot": robot.name, "success": bool(len(found.q)), "method": "analytic",
            "structure": found.geometry.kind, "joint_names": list(names),
            "solutions": np.asarray(found.q).tolist(), "position_errors": found.position_error.tolist(),
            "orientation_errors": found.orientation_error.tolist(), "classes": int(found.class_count),
            "degenerate": found.degenerate, "free_joints": list(found.free_joints), "notes": found.notes,
            "target": pose_fields(T)}
    if args.json:
        print_json(data)
        return 0 if len(found.q) else 1
    print(f"{len(found.q)} closed-form solution(s) within the limits, of {found.class_count} modulo 2 pi, "
          f"on {robot.name} ({found.geometry.kind}), nearest {'--q0' if q0 is not None else 'home'} first")
    if found.notes:
        print(found.notes)
    if not len(found.q):
        return 1
    scale = np.where(prismatic_, 1.0, 180.0 / np.pi) if args.deg else np.ones(len(names))
    width = max(len(name) for name in names)
    print(f"  {'':{width}s} " + " ".join(f"{f'#{k + 1}':>10s}" for k in range(len(found.q))))
    for i, name in enumerate(names):
        unit = "m" if prismatic_[i] else ("deg" if args.deg else "rad")
        print(f"  {name:{width}s} " + " ".join(f"{row[i] * scale[i]:10.5f}" for row in found.q) + f"  {unit}")
    print(f"largest position error {found.position_error.max():.3e} m, "
          f"orientation error {found.orientation_error.max():.3e} rad")
    return 0


def _print_joints(args: argparse.Namespace, data: dict[str, Any], names: Sequence[str], prismatic_: np.ndarray,
                  q: np.ndarray, shown: set[str], errors: list[str]) -> None:
    """The joint values (those in ``shown``), the error lines, the solver's counts and q on one line."""
    scale = np.where(prismatic_, 1.0, 180.0 / np.pi) if args.deg else np.ones(len(names))
    unit = "deg" if args.deg else "rad"
    width = max(len(name) for name in names)
    for name, value, s, p in zip(names, q, scale, prismatic_):
        if name in shown:
            print(f"  {name:{width}s} {value * s:12.6f} {'m' if p else unit}")
    for line in errors:
        print(line)
    print(f"{data['iterations']} iterations, {data['restarts']} restarts, {data['time'] * 1e3:.3f} ms, "
          f"seed {args.seed}")
    print("q as a line: " + " ".join(f"{v:.9g}" for v in q * scale))


def _run_frames(args: argparse.Namespace, model: Model, frames: list[str]) -> int:
    """Every --frame of a tree at its target at once (:func:`kinverse.solve.multi.solve_frames`)."""
    if args.method != "lm" or args.joint_limits == "project":
        raise SolverError(f"the frames of a tree are solved together with --method lm and --joint-limits reject; "
                          f"--method {args.method} and --joint-limits project apply to a serial chain "
                          "(--tip-link)")
    targets = _targets(args, frames)
    tasks, goals, position_only = {}, {}, {}
    for frame, (T, oriented) in targets.items():
        tasks[frame], position_only[frame] = _task(args, oriented)
        goals[frame] = T[:3, 3] if position_only[frame] else T
    options = _options(args, Task.pose())
    for key in ("task", "method", "joint_limits"):
        options.pop(key, None)
    q0 = None if args.q0 is None else model_joint_values(args.q0, model, args.deg, "--q0")
    result = solve_frames(model, goals, q0, tasks=tasks, **options)
    q = np.asarray(result.q, dtype=float)
    reached = model.fk(q, frames)
    per_frame = {
        frame: {"task": tasks[frame].name, "rows": list(tasks[frame].rows), "success": bool(result.frame_success[i]),
                "position_error": float(result.position_errors[i]),
                "orientation_error": None if position_only[frame] else float(result.orientation_errors[i]),
                "target": {"xyz": targets[frame][0][:3, 3].tolist()} if position_only[frame]
                else pose_fields(targets[frame][0]),
                "reached": pose_fields(reached[i])}
        for i, frame in enumerate(result.frames)}
    data = {"robot": model.name, "success": bool(result.success), "reason": result.reason, "q": q.tolist(),
            "joint_names": list(model.joint_names), "free": list(result.free), "frames": per_frame,
            "iterations": int(result.iterations), "restarts": int(result.restarts), "time": float(result.time),
            "method": "lm", "seed": args.seed}
    if args.json:
        print_json(data)
        return 0 if result.success else 1
    state = "solved" if result.success else "NOT solved"
    print(f"{state} ({result.reason}) for {len(frames)} frame(s) of {model.name}, moving {len(result.free)} of "
          f"{model.dof} coordinates")
    lines = []
    for frame, row in per_frame.items():
        line = f"  {frame}: {row['task']} target, position error {row['position_error']:.3e} m"
        if row["orientation_error"] is not None:
            line += f", orientation error {row['orientation_error']:.3e} rad"
        lines.append(line)
    _print_joints(args, data, model.joint_names, prismatic(model), q, set(result.free), lines)
    return 0 if result.success else 1
