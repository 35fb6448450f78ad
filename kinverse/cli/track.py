"""``kinverse track``: follow a line, circle or timed path in closed loop; write q(t) and plots."""

from __future__ import annotations

import argparse
import csv
import pathlib
from typing import Any

import numpy as np

from kinverse import plotting
from kinverse._outputs import OutputSet
from kinverse.cli._common import (
    add_command,
    add_robot_arguments,
    check_rows,
    finite,
    joint_values,
    load_robot,
    positive,
    print_json,
    to_json,
)
from kinverse.clik import laws, trajectories
from kinverse.clik.loop import track
from kinverse.clik.pathfile import path_poses, read_path_file, resample
from kinverse.clik.tasks import Task
from kinverse.exceptions import InputError, SolverError, require
from kinverse.model.robot import Robot
from kinverse.solve.starts import solve_multistart

__all__ = ["register", "run"]

def register(sub: Any) -> None:
    """Add ``kinverse track`` to the CLI's subcommands."""
    p = add_command(sub, "track", "follow a line, circle or timed path in closed loop; write q(t) and plots "
                    "(exit 1 when it diverged or ended outside tolerance)",
                    "examples:\n"
                    "  kinverse track dexter --line -0.4 0.15 0.2 0.4 0.15 0.2 --controller transpose-robust"
                    " --gain 50 --out run1\n"
                    "  kinverse track panda --circle 0.4 0 0.5 0.1 --controller dls --gif --out circle\n"
                    "  kinverse track ur5 --path path.csv --controller pinv --out run2 --force\n"
                    "path files: CSV with header t,x,y,z[,qw,qx,qy,qz] (seconds, metres, quaternion wxyz),\n"
                    "or a JSON list of objects with those keys; times strictly increasing.\n"
                    "writes FOLDER/q.csv (t, q, qdot, desired and actual xyz, error), summary.json,\n"
                    "error.png, joints.png, conditioning.png, arm.png (and run.gif with --gif);\n"
                    "the files of one run are written together: the folder holds the old run or the new one.",
                    run)
    add_robot_arguments(p, with_q=False)
    shape = p.add_mutually_exclusive_group(required=True)
    shape.add_argument("--line", type=finite, nargs=6, metavar=("X0", "Y0", "Z0", "X1", "Y1", "Z1"),
                       help="straight line from (X0, Y0, Z0) to (X1, Y1, Z1) [m]")
    shape.add_argument("--circle", type=finite, nargs=4, metavar=("CX", "CY", "CZ", "R"),
                       help="one turn of a circle of centre C and radius R [m]")
    shape.add_argument("--path", metavar="FILE", help="timed path, .csv or .json (see below)")
    p.add_argument("--normal", type=finite, nargs=3, metavar=("NX", "NY", "NZ"),
                   help="normal of the circle's plane (default 0 0 1)")
    p.add_argument("--controller", choices=laws.names(), default="transpose-robust",
                   help="closed-loop law (default transpose-robust, the paper's)")
    p.add_argument("--gain", type=positive, default=50.0, help="gain k [1/s] (default 50)")
    p.add_argument("--threshold", type=positive, help="transpose-robust: column-norm threshold epsilon [m]")
    p.add_argument("--damping", type=positive, help="dls: damping factor")
    p.add_argument("--dt", type=positive, default=1e-3, help="sampling time T [s] (default 0.001)")
    p.add_argument("--duration", type=positive, default=5.0,
                   help="duration of the line or circle [s] (default 5)")
    p.add_argument("--task", choices=("position", "pose"), default="position",
                   help="what is tracked (default position, the paper's case)")
    p.add_argument("--rows", type=int, nargs="+", metavar="ROW",
                   help="track these rows of [x y z rx ry rz] instead, e.g. --rows 0 1 for a planar arm")
    p.add_argument("--tolerance", type=positive, default=1e-3,
                   help="final error tolerance [m] (default 0.001)")
    p.add_argument("--q0", type=finite, nargs="+", metavar="Q",
                   help="start configuration (default: the IK solution for the path's first point "
                        "farthest from the joint limits, of 8 starts)")
    p.add_argument("--limits", choices=("clamp", "null_space", "ignore"), default="clamp",
                   help="joint limits: clamp (default), null_space (pinv only), ignore")
    p.add_argument("--out", default="kinverse-track", metavar="FOLDER",
                   help="output folder (default kinverse-track)")
    p.add_argument("--force", action="store_true", help="replace the files of an earlier run in FOLDER")
    p.add_argument("--gif", action="store_true", help="also write an animation run.gif")
    p.add_argument("--no-plots", action="store_true", help="write q.csv and summary.json only")


def _files(args: argparse.Namespace) -> list[str]:
    names = ["q.csv", "summary.json"]
    if not args.no_plots:
        names += ["error.png", "joints.png", "conditioning.png", "arm.png"]
    if args.gif:
        names.append("run.gif")
    return names


def _controller(args: argparse.Namespace) -> Any:
    options = {"threshold": args.threshold, "damping": args.damping}
    entry = laws.get(args.controller)
    for name, value in options.items():
        if value is not None and name not in entry.options:
            takers = [n for n in laws.names() if name in laws.get(n).options]
            raise InputError(f"--{name} applies to --controller {' or '.join(takers)}")
    return entry.make(args.gain, **options)


def _trajectory(args: argparse.Namespace, robot: Robot, q0: np.ndarray,
                path: tuple[np.ndarray, np.ndarray, np.ndarray | None] | None) -> Any:
    """The desired trajectory; the tool orientation at ``q0`` is held where none is given."""
    rotation = robot.fk(q0)[:3, :3]
    if path is not None:
        t, xyz, quaternions = path
        poses = path_poses(xyz, quaternions, rotation)  # every sample at once
        try:
            return trajectories.sampled(*resample(t, poses, args.dt))
        except InputError as exc:
            raise InputError(f"path file {str(args.path)!r} with --dt {args.dt:g} s: {exc}") from None
    if args.line is not None:
        return trajectories.line(args.line[:3], args.line[3:], duration=args.duration, dt=args.dt,
                                 orientation=rotation)
    centre, radius = args.circle[:3], args.circle[3]
    if radius <= 0:
        raise InputError(f"--circle radius must be positive, got {radius}")
    normal = args.normal if args.normal is not None else (0.0, 0.0, 1.0)
    return trajectories.circle(centre, radius, normal, duration=args.duration, dt=args.dt,
                               orientation=rotation)


def _start_configuration(robot: Robot, start: np.ndarray, task: Task) -> np.ndarray:
    """A configuration on the path's first pose (of 8 starts, the farthest from the limits)."""
    target = start[:3, 3] if task.rows == (0, 1, 2) and task.axis is None else start
    result = solve_multistart(robot, target, starts=8, seed=0, time_budget=2.0, task=task)
    if not result.success:
        raise InputError(f"no start configuration found for the path's first point "
                         f"{np.round(start[:3, 3], 4).tolist()} ({result.reason}, position error "
                         f"{result.position_error:.3g} m); is it reachable? give --q0")
    return np.array(result.q)


def _write_q_csv(path: str, robot: Robot, result: Any) -> None:
    """q.csv through the csv module: a joint name with a comma, quote or newline is quoted."""
    desired = np.asarray(result.desired_poses)[:, :3, 3]
    actual = robot.fk(result.q)[:, :3, 3]
    header = (["t"] + [f"q_{n}" for n in robot.joint_names] + [f"qdot_{n}" for n in robot.joint_names]
              + ["x_desired", "y_desired", "z_desired", "x", "y", "z", "error_norm"])
    columns = (result.t[:, None], result.q, result.qdot, desired, actual, result.error_norm[:, None])
    # Numbers need no quoting: one format string per row, written in blocks of rows so the
    # text of a million-step run never sits in memory at once.
    row = ",".join(["%.10g"] * len(header)) + "\r\n"
    with open(path, "w", newline="") as handle:
        csv.writer(handle).writerow(header)
        for start in range(0, len(result.t), 20_000):
            block = np.hstack([c[start:start + 20_000] for c in columns]).tolist()
            handle.write("".join(map(row.__mod__, map(tuple, block))))


def _event_text(event: Any, robot: Robot) -> str:
    joint = "" if event.joint < 0 else f" {robot.joint_names[event.joint]}"
    return f"step {event.step}: {event.kind}{joint}"


def _task(args: argparse.Namespace, robot: Robot) -> Task:
    check_rows(args.rows)
    task = Task.select(args.rows) if args.rows is not None else \
        Task.position() if args.task == "position" else Task.pose()
    try:
        task.check_robot(robot)
    except SolverError as exc:
        raise SolverError(f"{exc} (at the command line: --rows, e.g. --rows 0 1)") from None
    return task


def run(args: argparse.Namespace) -> int:
    """Run the loop and write its files; 0 within tolerance, 1 diverged or outside it."""
    # Every input is checked before anything is written or run.
    robot = load_robot(args)
    path = None if args.path is None else read_path_file(args.path)
    # The path's orientation (for a pose task on a line or circle) is the tool's at q0,
    # so q0 is settled first when given; otherwise the path decides it.
    q0_given = None if args.q0 is None else joint_values(args.q0, robot, args.deg, "--q0")
    if args.normal is not None and args.circle is None:
        raise InputError("--normal applies to --circle only")
    if args.gif and args.no_plots:
        raise InputError("--gif draws with matplotlib; it cannot go with --no-plots")
    if not args.no_plots:
        require("matplotlib.figure", "plot")  # fail before the run, not after it
    task = _task(args, robot)
    controller = _controller(args)
    trajectory = _trajectory(args, robot, q0_given if q0_given is not None else np.asarray(robot.home), path)
    q0 = q0_given if q0_given is not None else _start_configuration(robot, trajectory.poses[0], task)
    # Only now, with every input known good, is the output folder checked.
    outputs = OutputSet(args.out, _files(args), force=args.force)
    result = track(robot, trajectory, q0, controller, dt=args.dt, task=task, limits=args.limits)
    error = np.asarray(result.error_norm, dtype=float)
    if error.size == 0:
        raise InputError("the run diverged at its first step: check --q0 and the path")
    final_error = float(error[-1])
    diverged_at = result.diverged_at
    diverged = diverged_at is not None
    success = not diverged and final_error <= args.tolerance
    with outputs:
        outputs.write("q.csv", lambda tmp: _write_q_csv(tmp, robot, result))
        if not args.no_plots:
            for key, fig in plotting.track_figures(robot, result, tolerance=args.tolerance).items():
                def save(tmp: str, f: Any = fig) -> None:
                    plotting.save_figure(f, tmp)
                outputs.write(f"{key}.png", save)
            if args.gif:
                outputs.write("run.gif", lambda tmp: plotting.save_animation(
                    robot, result.t, result.q, tmp, desired=result.desired_poses, show_progress=None))
        files = [*outputs.names[:-1], "summary.json", outputs.names[-1]]  # summary.json comes next
        summary = {
            "robot": robot.name,
            "controller": args.controller,
            "gain": args.gain,
            "dt": args.dt,
            "task": task.name,
            "rows": list(task.rows),
            "steps": len(result.t),
            "status": str(result.status),
            "diverged_at": None if diverged_at is None else int(diverged_at),
            "final_error": final_error,
            "max_error": float(error.max()),
            "rms_error": float(np.sqrt(np.mean(error**2))),
            "tolerance": args.tolerance,
            "success": success,
            "q0": np.asarray(q0).tolist(),
            "q_final": np.asarray(result.q[-1]).tolist(),
            "events": [{"step": e.step, "kind": e.kind,
                        "joint": None if e.joint < 0 else robot.joint_names[e.joint]} for e in result.events],
            "files": [str(outputs.folder / name) for name in files],
        }
        outputs.write("summary.json", lambda tmp: pathlib.Path(tmp).write_text(to_json(summary) + "\n"))
    if args.json:
        print_json(summary)
        return 0 if success else 1
    verdict = "diverged" if diverged else ("within tolerance" if success else "outside tolerance")
    print(f"{robot.name} tracked with {args.controller} (gain {args.gain:g}, dt {args.dt:g} s): {verdict}")
    print(f"  {summary['steps']} steps, status {summary['status']}"
          + (f", diverged at step {summary['diverged_at']}" if diverged else ""))
    print(f"  error: final {final_error:.3e} m, max {summary['max_error']:.3e} m, "
          f"rms {summary['rms_error']:.3e} m (tolerance {args.tolerance:g} m)")
    for event in result.events[:10]:
        print(f"  event: {_event_text(event, robot)}")
    if len(result.events) > 10:
        print(f"  ... {len(result.events) - 10} more events in summary.json")
    print(f"  wrote {len(summary['files'])} files to {outputs.folder}/: "
          + ", ".join(pathlib.Path(f).name for f in summary["files"]))
    return 0 if success else 1
