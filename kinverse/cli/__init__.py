"""The ``kinverse`` command line.

``main(argv)`` returns the exit code: 0 on success, 1 when a solve or a run did not reach
its tolerance, 2 for bad usage or bad input (one line on stderr, no traceback unless
``--debug``), 3 for an internal error (a bug: please report it with the ``--debug`` output),
130 when interrupted.

Subcommands: ``robots``, ``fk``, ``jacobian``, ``ik``, ``track``, ``paper``, ``bench``; each
has ``--help`` with a worked example and ``--json`` for machine-readable output.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import pathlib
import re
import subprocess
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from kinverse._io import prepare_folder, write_atomic
from kinverse.clik.pathfile import read_path_file, resample
from kinverse.exceptions import InputError, KinverseError, SolverError
from kinverse.kinematics import column_norms, singularity_report
from kinverse.model import robots
from kinverse.model.robot import Robot
from kinverse.transforms import matrix_to_quaternion, matrix_to_rpy, quaternion_to_matrix, rpy_to_matrix

__all__ = ["build_parser", "main"]

_CONTROLLERS = ("transpose", "transpose-robust", "pinv", "dls")


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        # argparse takes "-1e-3" or "-inf" for an option (its pattern knows only -1 and -1.5):
        # any number with a leading minus is a value here, never an option.
        self._negative_number_matcher = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|nan)$", re.IGNORECASE)

    def error(self, message: str) -> None:  # type: ignore[override]
        raise _UsageError(f"{self.prog}: {message}")


# ---------------------------------------------------------------------------- argument types
def _finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def _positive(text: str) -> float:
    value = _finite(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative whole number, got {text!r}")
    return value


# ---------------------------------------------------------------------------- shared helpers
def _robot(args: argparse.Namespace) -> Robot:
    name = args.robot
    if name.endswith(".urdf") or os.sep in name or "/" in name:
        return Robot.from_urdf(name, base_link=args.base_link, tip_link=args.tip_link)
    if args.base_link or args.tip_link:
        raise InputError(f"--base-link and --tip-link apply to a URDF path, "
                         f"not to the built-in robot {name!r}")
    return robots.load(name)


def _joint_values(values: Sequence[float], robot: Robot, deg: bool, what: str) -> np.ndarray:
    q = np.array(values, dtype=float)
    if q.shape != (robot.dof,):
        raise InputError(f"{what} needs {robot.dof} joint values for {robot.name} "
                         f"({', '.join(robot.joint_names)}), got {q.size}")
    if deg:
        q = np.where(robot.prismatic, q, np.radians(q))
    return robot.check_q(q, what)


def _q(args: argparse.Namespace, robot: Robot) -> np.ndarray:
    return _joint_values(args.q, robot, args.deg, "q")


def _pose_fields(T: np.ndarray) -> dict[str, Any]:
    return {
        "matrix": T.tolist(),
        "xyz": T[:3, 3].tolist(),
        "rpy": matrix_to_rpy(T[:3, :3]).tolist(),
        "quaternion_wxyz": matrix_to_quaternion(T[:3, :3]).tolist(),
    }


def _print_json(data: Any) -> None:
    print(json.dumps(data, indent=2, default=_json_default))


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    if isinstance(value, pathlib.Path):
        return str(value)
    raise TypeError(f"not JSON serializable: {type(value).__name__}")


def _finite_or_none(value: float) -> float | None:
    # JSON has no inf/NaN: an infinite condition number or limit is written as null.
    return float(value) if math.isfinite(value) else None


def _unit_quaternion(values: Sequence[float]) -> np.ndarray:
    qv = np.array(values, dtype=float)
    norm = float(np.linalg.norm(qv))
    # Quaternions typed at a shell carry 3-4 decimals; accept those, reject the rest.
    if not abs(norm - 1.0) <= 1e-3:
        raise InputError(f"--quat W X Y Z must have unit norm (within 1e-3), got norm {norm:.6g}")
    return qv / norm


def _check_rows(rows: Sequence[int] | None) -> None:
    if rows is None:
        return
    if any(not 0 <= r < 6 for r in rows):
        raise InputError(f"--rows are indices of [x y z rx ry rz] (Jacobian rows vx vy vz wx wy wz), 0..5, "
                         f"got {list(rows)}")
    if len(set(rows)) != len(rows):
        raise InputError(f"--rows must not repeat a row, got {list(rows)}")


# ---------------------------------------------------------------------------- robots, fk, jacobian
def _cmd_robots(args: argparse.Namespace) -> int:
    if args.name is None:
        rows = []
        for name in robots.names():
            robot = robots.load(name)
            info = robots.info(name)
            kinds = "".join("P" if k == "prismatic" else "R" for k in robot.joint_kinds)
            rows.append({"name": name, "dof": robot.dof, "joints": kinds, "description": info.description,
                         "source": info.source})
        if args.json:
            _print_json(rows)
        else:
            print(f"{'name':10s} {'dof':>3s}  {'joints':8s} source")
            for row in rows:
                print(f"{row['name']:10s} {row['dof']:3d}  {row['joints']:8s} {row['source'][:70]}")
            print("\nkinverse robots NAME shows a robot's joints, limits and home pose "
                  "(R revolute, P prismatic)")
        return 0
    robot = robots.load(args.name)
    info = robots.info(args.name)
    joints = [
        {"name": j.name, "kind": j.kind, "lower": _finite_or_none(j.lower), "upper": _finite_or_none(j.upper),
         "velocity": _finite_or_none(j.velocity)}
        for j in robot.joints
    ]
    data = {"name": robot.name, "dof": robot.dof, "description": info.description, "source": info.source,
            "assumed": dict(info.assumed), "joints": joints, "home": robot.home.tolist(),
            "home_pose": _pose_fields(robot.fk(robot.home))}
    if args.json:
        _print_json(data)
        return 0
    print(f"{robot.name}: {info.description}\nsource: {info.source}")
    for key, value in info.assumed:
        print(f"  assumed {key}: {value}")
    print(f"{'joint':16s} {'kind':9s} {'lower':>10s} {'upper':>10s} {'velocity':>9s} {'home':>9s}")
    for j, h in zip(robot.joints, robot.home):
        print(f"{j.name:16s} {j.kind:9s} {j.lower:10.4f} {j.upper:10.4f} {j.velocity:9.3f} {h:9.4f}")
    print("units: [rad] and [rad/s] for revolute joints, [m] and [m/s] for prismatic ones")
    home = robot.fk(robot.home)
    print(f"home tool position [m]: {np.array2string(home[:3, 3], precision=4, suppress_small=True)}")
    return 0


def _cmd_fk(args: argparse.Namespace) -> int:
    robot = _robot(args)
    q = _q(args, robot)
    T = robot.fk(q)
    out = {"robot": robot.name, "q": q.tolist(), **_pose_fields(T)}
    if args.json:
        _print_json(out)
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
    _check_rows(args.rows)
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
        "condition_number": _finite_or_none(report.condition_number),
        "rank": report.rank,
        "full_rank": report.full_rank,
        "singular": report.singular,
        "null_columns": [robot.joint_names[i] for i in report.null_columns],
        "collinear_pairs": [[robot.joint_names[i], robot.joint_names[k]] for i, k in report.collinear_pairs],
    }
    if args.json:
        _print_json(data)
        return 0
    np.set_printoptions(precision=6, suppress=True, linewidth=120)
    print(f"Jacobian of {robot.name} (rows vx vy vz wx wy wz, world frame):\n{J}")
    print(f"column norms (rows {list(report.rows)}): {np.array(data['column_norms'])}")
    print(f"singular values: {report.singular_values}")
    print(report.describe(robot.joint_names))
    return 0


# ---------------------------------------------------------------------------- ik
def _target(args: argparse.Namespace) -> tuple[np.ndarray, bool]:
    """The target pose (4, 4) and whether an orientation was given."""
    if args.matrix is not None:
        if args.xyz is not None:
            raise InputError("give the target either as --xyz [with --rpy/--quat] or as --matrix, not both")
        from kinverse._validate import as_pose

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


def _cmd_ik(args: argparse.Namespace) -> int:
    import kinverse
    from kinverse.clik.tasks import Task

    robot = _robot(args)
    T, oriented = _target(args)
    _check_rows(args.rows)
    if args.rows is not None:
        if args.position_only:
            raise InputError("give either --rows or --position-only")
        if any(r >= 3 for r in args.rows) and not oriented:
            raise InputError(f"--rows {args.rows} include orientation rows: give --rpy, --quat or --matrix")
        task = Task.select(args.rows)
        position_only = all(r < 3 for r in args.rows)
    else:
        position_only = args.position_only or not oriented
        task = Task.position() if position_only else Task.pose()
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
    q0 = None if args.q0 is None else _joint_values(args.q0, robot, args.deg, "--q0")
    result = kinverse.solve(robot, T[:3, 3] if position_only else T, q0, **options)
    q = np.asarray(result.q, dtype=float)
    reached = robot.fk(q)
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
        "target": _pose_fields(T) if not position_only else {"xyz": T[:3, 3].tolist()},
        "reached": _pose_fields(reached),
    }
    if args.json:
        _print_json(data)
    else:
        state = "solved" if result.success else "NOT solved"
        print(f"{state} ({result.reason}) with {result.method} for a {data['task']} target on {robot.name}"
              f" (rows {list(task.rows)})")
        scale = np.where(robot.prismatic, 1.0, 180.0 / np.pi) if args.deg else np.ones(robot.dof)
        unit = "deg" if args.deg else "rad"
        width = max(len(name) for name in robot.joint_names)
        for name, value, kind, s in zip(robot.joint_names, q, robot.joint_kinds, scale):
            print(f"  {name:{width}s} {value * s:12.6f} {'m' if kind == 'prismatic' else unit}")
        line = f"position error {data['position_error']:.3e} m"
        if not position_only:
            line += f", orientation error {data['orientation_error']:.3e} rad"
        print(line)
        print(f"{data['iterations']} iterations, {data['restarts']} restarts, {data['time'] * 1e3:.3f} ms, "
              f"seed {args.seed}")
        print("q as a line: " + " ".join(f"{v:.9g}" for v in q * scale))
    return 0 if result.success else 1


# ---------------------------------------------------------------------------- track
def _track_files(args: argparse.Namespace) -> list[str]:
    names = ["q.csv", "summary.json"]
    if not args.no_plots:
        names += ["error.png", "joints.png", "conditioning.png", "arm.png"]
    if args.gif:
        names.append("run.gif")
    return names


def _controller(args: argparse.Namespace) -> Any:
    from kinverse.clik.controllers import DampedLeastSquares, JacobianTranspose, PseudoInverse

    if args.controller in ("transpose", "transpose-robust"):
        extra = {} if args.threshold is None else {"threshold": args.threshold}
        return JacobianTranspose(args.gain, robust=args.controller == "transpose-robust", **extra)
    if args.threshold is not None:
        raise InputError("--threshold applies to --controller transpose or transpose-robust")
    if args.controller == "pinv":
        if args.damping is not None:
            raise InputError("--damping applies to --controller dls")
        return PseudoInverse(args.gain)
    return DampedLeastSquares(args.gain, **({} if args.damping is None else {"damping": args.damping}))


def _trajectory(args: argparse.Namespace, robot: Robot, q0: np.ndarray,
                path: tuple[np.ndarray, np.ndarray, np.ndarray | None] | None) -> Any:
    """The desired trajectory; the tool orientation at ``q0`` is held where none is given."""
    from kinverse.clik import trajectories

    rotation = robot.fk(q0)[:3, :3]
    if path is not None:
        t, xyz, quaternions = path
        poses = np.tile(np.eye(4), (len(t), 1, 1))
        poses[:, :3, 3] = xyz
        if quaternions is not None:
            poses[:, :3, :3] = [quaternion_to_matrix(qv) for qv in quaternions]
        else:
            poses[:, :3, :3] = rotation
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


def _limit_margin(robot: Robot, q: np.ndarray) -> float:
    """Smallest distance to a finite joint limit, as a fraction of that joint's range."""
    span = robot.upper - robot.lower
    bounded = np.isfinite(span)
    if not np.any(bounded):
        return 0.0
    margin = np.minimum(q - robot.lower, robot.upper - q)[bounded] / span[bounded]
    return float(margin.min())


def _start_configuration(robot: Robot, start: np.ndarray, task: Any) -> np.ndarray:
    """A configuration on the path's first pose, so the run starts on the path.

    kinverse.solve from the home pose and from 7 configurations drawn (seeded) within the
    limits; of the solutions, the one farthest from the joint limits (a run that starts next
    to a limit soon gets clamped there).
    """
    from kinverse.solve import solve

    target = start[:3, 3] if task.rows == (0, 1, 2) and task.axis is None else start
    rng = np.random.default_rng(0)
    lower = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    upper = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    starts = [robot.home] + list(rng.uniform(lower, upper, size=(7, robot.dof)))
    results = [solve(robot, target, q0, task=task, seed=0, time_budget=2.0) for q0 in starts]
    solved = [r for r in results if r.success]
    if not solved:
        best = min(results, key=lambda r: r.position_error)
        raise InputError(f"no start configuration found for the path's first point "
                         f"{np.round(start[:3, 3], 4).tolist()} ({best.reason}, position error "
                         f"{best.position_error:.3g} m); is it reachable? give --q0")
    return np.array(max(solved, key=lambda r: _limit_margin(robot, np.asarray(r.q))).q)


def _write_q_csv(path: pathlib.Path, robot: Robot, result: Any) -> None:
    desired = np.asarray(result.desired_poses)[:, :3, 3]
    actual = robot.fk(result.q)[:, :3, 3]
    header = (["t"] + [f"q_{n}" for n in robot.joint_names] + [f"qdot_{n}" for n in robot.joint_names]
              + ["x_desired", "y_desired", "z_desired", "x", "y", "z", "error_norm"])
    table = np.column_stack([result.t, result.q, result.qdot, desired, actual, result.error_norm])

    def write(temporary: str) -> None:
        np.savetxt(temporary, table, delimiter=",", header=",".join(header), comments="", fmt="%.10g")

    write_atomic(path, write)


def _event_text(event: Any, robot: Robot) -> str:
    joint = "" if event.joint < 0 else f" {robot.joint_names[event.joint]}"
    return f"step {event.step}: {event.kind}{joint}"


def _cmd_track(args: argparse.Namespace) -> int:
    import kinverse
    from kinverse.clik.tasks import Task

    # Every input is checked before anything is written or run.
    robot = _robot(args)
    path = None if args.path is None else read_path_file(args.path)
    # The path's orientation (for a pose task on a line or circle) is the tool's at q0,
    # so q0 is settled first when given; otherwise the path decides it.
    q0_given = None if args.q0 is None else _joint_values(args.q0, robot, args.deg, "--q0")
    if args.normal is not None and args.circle is None:
        raise InputError("--normal applies to --circle only")
    if args.gif and args.no_plots:
        raise InputError("--gif draws with matplotlib; it cannot go with --no-plots")
    if not args.no_plots:
        from kinverse.plotting import _matplotlib

        _matplotlib()  # fail before the run, not after it, when matplotlib is missing
    _check_rows(args.rows)
    task = Task.select(args.rows) if args.rows is not None else \
        Task.position() if args.task == "position" else Task.pose()
    try:
        task.check_robot(robot)
    except SolverError as exc:
        raise SolverError(f"{exc} (at the command line: --rows, e.g. --rows 0 1)") from None
    controller = _controller(args)
    trajectory = _trajectory(args, robot, q0_given if q0_given is not None else robot.home, path)
    q0 = q0_given if q0_given is not None else _start_configuration(robot, trajectory.poses[0], task)
    # Only now, with every input known good, is the output folder made.
    folder = prepare_folder(args.out, _track_files(args), args.force)
    result = kinverse.track(robot, trajectory, q0, controller, dt=args.dt, task=task, limits=args.limits)
    error = np.asarray(result.error_norm, dtype=float)
    if error.size == 0:
        raise InputError("the run diverged at its first step: check --q0 and the path")
    final_error = float(error[-1])
    diverged = result.diverged_at is not None
    success = not diverged and final_error <= args.tolerance
    _write_q_csv(folder / "q.csv", robot, result)
    written = [folder / "q.csv"]
    if not args.no_plots:
        from kinverse import plotting

        figures = plotting.track_figures(robot, result, tolerance=args.tolerance)
        for key, fig in figures.items():
            written.append(plotting.save_figure(fig, folder / f"{key}.png"))
        if args.gif:
            plotting.save_animation(robot, result.t, result.q, folder / "run.gif",
                                    desired=result.desired_poses, show_progress=None)
            written.append(folder / "run.gif")
    summary = {
        "robot": robot.name,
        "controller": args.controller,
        "gain": args.gain,
        "dt": args.dt,
        "task": task.name,
        "rows": list(task.rows),
        "steps": len(result.t),
        "status": str(result.status),
        "diverged_at": None if not diverged else int(result.diverged_at),
        "final_error": final_error,
        "max_error": float(error.max()),
        "rms_error": float(np.sqrt(np.mean(error**2))),
        "tolerance": args.tolerance,
        "success": success,
        "q0": np.asarray(q0).tolist(),
        "q_final": np.asarray(result.q[-1]).tolist(),
        "events": [{"step": e.step, "kind": e.kind,
                    "joint": None if e.joint < 0 else robot.joint_names[e.joint]} for e in result.events],
        "files": [str(p) for p in written] + [str(folder / "summary.json")],
    }
    write_atomic(folder / "summary.json",
                 lambda temporary: pathlib.Path(temporary).write_text(json.dumps(summary, indent=2) + "\n"))
    if args.json:
        _print_json(summary)
    else:
        verdict = "diverged" if diverged else ("within tolerance" if success else "outside tolerance")
        print(f"{robot.name} tracked with {args.controller} (gain {args.gain:g}, dt {args.dt:g} s): "
              f"{verdict}")
        print(f"  {summary['steps']} steps, status {summary['status']}"
              + (f", diverged at step {summary['diverged_at']}" if diverged else ""))
        print(f"  error: final {final_error:.3e} m, max {summary['max_error']:.3e} m, "
              f"rms {summary['rms_error']:.3e} m (tolerance {args.tolerance:g} m)")
        for event in result.events[:10]:
            print(f"  event: {_event_text(event, robot)}")
        if len(result.events) > 10:
            print(f"  ... {len(result.events) - 10} more events in summary.json")
        print(f"  wrote {len(summary['files'])} files to {folder}/: "
              + ", ".join(pathlib.Path(f).name for f in summary["files"]))
    return 0 if success else 1


# ---------------------------------------------------------------------------- paper, bench
def _register_paper(sub: Any) -> None:
    """Registration point of the ``paper`` subcommand (written by the lead in ``kinverse/paper.py``).

    ``kinverse.paper`` provides ``add_arguments(parser)`` and ``run_cli(args) -> int``; it is
    imported here, when the parser is built, so its options show in ``--help``.
    """
    import importlib

    try:
        paper = importlib.import_module("kinverse.paper")
    except ModuleNotFoundError as exc:
        if exc.name != "kinverse.paper":
            raise
        p = sub.add_parser("paper", help="the paper's experiments (not in this build)",
                           epilog="example: kinverse paper  (needs kinverse/paper.py, not in this build)")
        _add_common(p)
        p.set_defaults(run=_paper_missing)
        return
    p = sub.add_parser("paper", help="reproduce the paper's DEXTER experiments (Figs. 3.2, 3.3) and more",
                       epilog="example: kinverse paper --out ./kinverse-paper --force")
    paper.add_arguments(p)
    if not any("--debug" in a.option_strings for a in p._actions):
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                       help="show the traceback of an error")
    p.set_defaults(run=paper.run_cli)


def _register_reach(sub: Any) -> None:
    """Registration point of the ``reach`` subcommand (``kinverse/reachability.py``)."""
    from kinverse.reach import register

    register(sub)


def _paper_missing(args: argparse.Namespace) -> int:
    raise InputError("the paper subcommand is not in this build of kinverse (kinverse/paper.py is missing)")


def _source_root() -> pathlib.Path | None:
    """The source checkout kinverse runs from, if any (benchmarks are not in the wheel)."""
    root = pathlib.Path(__file__).resolve().parents[2]
    if (root / "pyproject.toml").is_file() and (root / "benchmarks").is_dir():
        return root
    return None


def _cmd_bench(args: argparse.Namespace) -> int:
    root = _source_root()
    if root is None:
        raise InputError("the benchmarks are not installed with kinverse (they are not in the wheel); "
                         "clone the source, 'pip install -e .[bench]' there and run 'kinverse bench'")
    scripts = {p.stem[len("bench_"):]: p for p in sorted((root / "benchmarks").glob("bench_*.py"))}
    if args.list:
        if args.json:
            _print_json({name: str(path) for name, path in scripts.items()})
        else:
            for name, path in scripts.items():
                print(f"{name:14s} {path}")
        return 0
    if args.name not in scripts:
        raise InputError(f"unknown benchmark {args.name!r}; available: {sorted(scripts)}")
    script = scripts[args.name]
    command = [sys.executable, str(script), *args.script_args]
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(root)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    if args.json:
        done = subprocess.run(command, cwd=root, env=env, capture_output=True, text=True, check=False)
        _print_json({"benchmark": args.name, "command": command, "returncode": done.returncode,
                     "stdout": done.stdout, "stderr": done.stderr,
                     "results": str(root / "benchmarks" / "results")})
        return 0 if done.returncode == 0 else 1
    print(f"running {' '.join(command)} in {root}", file=sys.stderr)
    done = subprocess.run(command, cwd=root, env=env, check=False)
    return 0 if done.returncode == 0 else 1


# ---------------------------------------------------------------------------- parser
def _add_common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="machine-readable output (JSON on stdout)")
    # SUPPRESS keeps the top-level value when the flag is not repeated after the subcommand.
    parser.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show the traceback of an error")


def _add_robot_arguments(parser: argparse.ArgumentParser, with_q: bool = True) -> None:
    parser.add_argument("robot", help="a built-in robot name (see 'kinverse robots') or a URDF path")
    parser.add_argument("--base-link", help="URDF base link (default: the root)")
    parser.add_argument("--tip-link", help="URDF tip link (default: the single leaf)")
    if with_q:
        parser.add_argument("q", nargs="+", type=_finite, help="joint values, [rad] or [m]")
    parser.add_argument("--deg", action="store_true", help="revolute joint values (and rpy) in degrees")
    _add_common(parser)


def _subparser(sub: Any, name: str, help: str, example: str) -> argparse.ArgumentParser:
    return sub.add_parser(name, help=help, description=help[0].upper() + help[1:] + ".",
                          epilog=example, formatter_class=argparse.RawDescriptionHelpFormatter)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = _Parser(
        prog="kinverse",
        description="Inverse kinematics of serial robot manipulators. Units: [m], [rad], [s].",
        epilog="exit codes: 0 success, 1 a solve or run did not reach its tolerance, 2 bad usage or input, "
               "3 internal error\nexample: kinverse fk puma560 0 0.5 -0.5 0 0.3 0",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--debug", action="store_true", help="show the traceback of an error")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser, metavar="COMMAND")

    p = _subparser(sub, "robots", "list the built-in robots, or show one's joints, limits and home pose",
                   "examples:\n  kinverse robots\n  kinverse robots puma560 --json")
    p.add_argument("name", nargs="?", help="a built-in robot")
    _add_common(p)
    p.set_defaults(run=_cmd_robots)

    p = _subparser(sub, "fk", "tool pose for joint values: matrix, xyz + rpy, quaternion (wxyz)",
                   "examples:\n  kinverse fk puma560 0 0.5 -0.5 0 0.3 0\n"
                   "  kinverse fk panda 0 0 0 -90 0 90 45 --deg"
                   "\n  kinverse fk arm.urdf --tip-link tool0 0 0 0 0 0 0 --json")
    _add_robot_arguments(p)
    p.set_defaults(run=_cmd_fk)

    p = _subparser(sub, "jacobian", "Jacobian, column norms, manipulability and singularity report",
                   "examples:\n  kinverse jacobian dexter 0 0 1.2 0.4 --rows 0 1 2\n"
                   "  kinverse jacobian dexter 0 0 1.5707963 0 --rows 0 1 2 --json   # on the shoulder axis")
    _add_robot_arguments(p)
    p.add_argument("--rows", type=int, nargs="+", metavar="ROW",
                   help="task rows of [vx vy vz wx wy wz], 0..5 (default all six)")
    p.add_argument("--tolerance", type=_positive, default=1e-6,
                   help="relative singularity tolerance (default 1e-6)")
    p.set_defaults(run=_cmd_jacobian)

    p = _subparser(sub, "ik", "joint values that put the tool at a target (exit 1 when not solved)",
                   "examples:\n  kinverse ik panda --xyz 0.4 0.1 0.5 --rpy 3.14159 0 0 --seed 1\n"
                   "  kinverse ik puma560 --xyz 0.45 -0.15 0.43              # position only\n"
                   "  kinverse ik dexter --xyz 0 0.5 0.6 --method transpose-robust --json\n"
                   "  kinverse ik ur5 --matrix 1 0 0 0.3  0 -1 0 0.2  0 0 -1 0.3  0 0 0 1")
    _add_robot_arguments(p, with_q=False)
    p.add_argument("--xyz", type=_finite, nargs=3, metavar=("X", "Y", "Z"), help="target position [m]")
    orientation = p.add_mutually_exclusive_group()
    orientation.add_argument("--rpy", type=_finite, nargs=3, metavar=("R", "P", "Y"),
                             help="target orientation, R = Rz(yaw) Ry(pitch) Rx(roll), [rad] (or --deg)")
    orientation.add_argument("--quat", type=_finite, nargs=4, metavar=("W", "X", "Y", "Z"),
                             help="target orientation as a unit quaternion, order w x y z")
    orientation.add_argument("--matrix", type=_finite, nargs=16, metavar="T",
                             help="the target pose as 16 numbers, a 4x4 matrix row by row (instead of --xyz)")
    p.add_argument("--position-only", action="store_true",
                   help="solve for the position only (the default when no orientation is given)")
    p.add_argument("--rows", type=int, nargs="+", metavar="ROW",
                   help="solve for these rows of [x y z rx ry rz] only, e.g. --rows 0 1 for a planar arm")
    p.add_argument("--q0", type=_finite, nargs="+", metavar="Q", help="initial guess (default: the solver's)")
    p.add_argument("--method", default="lm",
                   help="solver: lm (default), transpose, transpose-robust, pinv, dls")
    p.add_argument("--seed", type=_count, default=0, help="seed of the random restarts (default 0)")
    p.add_argument("--tolerance", type=_positive, nargs="+", metavar="TOL",
                   help="position tolerance [m], and optionally orientation tolerance [rad]")
    p.add_argument("--max-iterations", type=_count, help="iterations per attempt")
    p.add_argument("--max-restarts", type=_count, help="random restarts after the first attempt")
    p.add_argument("--time-budget", type=_positive, help="wall-clock budget [s]")
    p.add_argument("--joint-limits", choices=("reject", "project"),
                   help="reject solutions outside the limits (default) or project every step onto them")
    p.set_defaults(run=_cmd_ik)

    p = _subparser(sub, "track", "follow a line, circle or timed path in closed loop; write q(t) and plots "
                   "(exit 1 when it diverged or ended outside tolerance)",
                   "examples:\n"
                   "  kinverse track dexter --line -0.4 0.15 0.2 0.4 0.15 0.2 --controller transpose-robust"
                   " --gain 50 --out run1\n"
                   "  kinverse track panda --circle 0.4 0 0.5 0.1 --controller dls --gif --out circle\n"
                   "  kinverse track ur5 --path path.csv --controller pinv --out run2 --force\n"
                   "path files: CSV with header t,x,y,z[,qw,qx,qy,qz] (seconds, metres, quaternion wxyz),\n"
                   "or a JSON list of objects with those keys; times strictly increasing.\n"
                   "writes FOLDER/q.csv (t, q, qdot, desired and actual xyz, error), summary.json,\n"
                   "error.png, joints.png, conditioning.png, arm.png (and run.gif with --gif).")
    _add_robot_arguments(p, with_q=False)
    shape = p.add_mutually_exclusive_group(required=True)
    shape.add_argument("--line", type=_finite, nargs=6, metavar=("X0", "Y0", "Z0", "X1", "Y1", "Z1"),
                       help="straight line from (X0, Y0, Z0) to (X1, Y1, Z1) [m]")
    shape.add_argument("--circle", type=_finite, nargs=4, metavar=("CX", "CY", "CZ", "R"),
                       help="one turn of a circle of centre C and radius R [m]")
    shape.add_argument("--path", metavar="FILE", help="timed path, .csv or .json (see below)")
    p.add_argument("--normal", type=_finite, nargs=3, metavar=("NX", "NY", "NZ"),
                   help="normal of the circle's plane (default 0 0 1)")
    p.add_argument("--controller", choices=_CONTROLLERS, default="transpose-robust",
                   help="closed-loop law (default transpose-robust, the paper's)")
    p.add_argument("--gain", type=_positive, default=50.0, help="gain k [1/s] (default 50)")
    p.add_argument("--threshold", type=_positive, help="transpose-robust: column-norm threshold epsilon [m]")
    p.add_argument("--damping", type=_positive, help="dls: damping factor")
    p.add_argument("--dt", type=_positive, default=1e-3, help="sampling time T [s] (default 0.001)")
    p.add_argument("--duration", type=_positive, default=5.0,
                   help="duration of the line or circle [s] (default 5)")
    p.add_argument("--task", choices=("position", "pose"), default="position",
                   help="what is tracked (default position, the paper's case)")
    p.add_argument("--rows", type=int, nargs="+", metavar="ROW",
                   help="track these rows of [x y z rx ry rz] instead, e.g. --rows 0 1 for a planar arm")
    p.add_argument("--tolerance", type=_positive, default=1e-3,
                   help="final error tolerance [m] (default 0.001)")
    p.add_argument("--q0", type=_finite, nargs="+", metavar="Q",
                   help="start configuration (default: the IK solution for the path's first point "
                        "farthest from the joint limits, of 8 starts)")
    p.add_argument("--limits", choices=("clamp", "null_space", "ignore"), default="clamp",
                   help="joint limits: clamp (default), null_space (pinv only), ignore")
    p.add_argument("--out", default="kinverse-track", metavar="FOLDER",
                   help="output folder (default kinverse-track)")
    p.add_argument("--force", action="store_true", help="replace existing output files")
    p.add_argument("--gif", action="store_true", help="also write an animation run.gif")
    p.add_argument("--no-plots", action="store_true", help="write q.csv and summary.json only")
    p.set_defaults(run=_cmd_track)

    _register_paper(sub)
    _register_reach(sub)

    p = _subparser(sub, "bench", "run a benchmark script from a source checkout (exit 1 when it fails)",
                   "examples:\n  kinverse bench --list\n  kinverse bench ik\n  kinverse bench kinematics")
    p.add_argument("name", nargs="?", default="ik", help="benchmark name, bench_NAME.py (default ik)")
    p.add_argument("script_args", nargs=argparse.REMAINDER, help="arguments passed to the script")
    p.add_argument("--list", action="store_true", help="list the benchmarks")
    _add_common(p)
    p.set_defaults(run=_cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    try:
        args = build_parser().parse_args(argv)
        return int(args.run(args))
    except SystemExit as exc:  # --help
        return int(exc.code or 0) if not isinstance(exc.code, str) else 2
    except _UsageError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader of our output went away (e.g. '| head'): nothing left to say.
        sys.stderr.close()
        return 0
    except (KinverseError, OSError) as exc:
        if debug:
            raise
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # a bug: keep it to one line unless asked
        if debug:
            raise
        print(f"internal error: {type(exc).__name__}: {exc} (rerun with --debug for the traceback)",
              file=sys.stderr)
        return 3
