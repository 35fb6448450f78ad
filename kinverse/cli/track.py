"""``kinverse track``: follow a line, circle or timed path in closed loop; write q(t) and plots.

With ``--frame`` on a URDF or MJCF file, one frame is tracked on the chain from the root to it
(:meth:`kinverse.Model.chain`, with every law; ``--q0`` is every coordinate of the tree), and
several frames as one stacked task under the same laws (:mod:`kinverse.cli._track_frames`: the
first frame follows the path, the others hold their poses at q0).
"""

from __future__ import annotations

import argparse
import csv
from typing import Any

import numpy as np

from kinverse import plotting
from kinverse.cli import _common as common
from kinverse.cli._track_frames import (
    FRAMES_FILES,
    checked_outputs,
    controller,
    event_rows,
    report,
    run_frames,
    task_of,
    trajectory_of,
    write_plots,
    write_summary,
)
from kinverse.clik import laws
from kinverse.clik.loop import track
from kinverse.clik.pathfile import read_path_file
from kinverse.exceptions import InputError, SolverError
from kinverse.model.robot import Robot
from kinverse.model.tree import Model

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Add ``kinverse track`` to the CLI's subcommands."""
    p = common.add_command(sub, "track", "follow a line, circle or timed path in closed loop; write q(t) and plots "
                    "(exit 1 when it diverged or ended outside tolerance)",
                    "examples:\n"
                    "  kinverse track dexter --line -0.4 0.15 0.2 0.4 0.15 0.2 --controller transpose-robust"
                    " --gain 50 --out run1\n"
                    "  kinverse track panda --circle 0.4 0 0.5 0.1 --controller dls --gif --out circle\n"
                    "  kinverse track ur5 --path path.csv --controller pinv --out run2 --force\n"
                    "  kinverse track baxter.urdf --frame left_gripper --line 0.6 0.3 0.3 0.6 0.5 0.3 --out left\n"
                    "  kinverse track baxter.urdf --frame left_gripper --frame right_gripper --circle 0.7 0.3 0.3 0.05 "
                    "--out two\n"
                    "path files: CSV with header t,x,y,z[,qw,qx,qy,qz] (seconds, metres, quaternion wxyz),\n"
                    "or a JSON list of objects with those keys; times strictly increasing.\n"
                    "writes FOLDER/q.csv (t, q, qdot, desired and actual xyz, error), summary.json,\n"
                    "error.png, joints.png, conditioning.png, arm.png (and run.gif with --gif);\n"
                    "the files of one run are written together: the folder holds the old run or the new one.\n"
                    "--frame (a URDF/MJCF file): one frame runs on the chain from the root to it, with any law;\n"
                    "several frames: the first follows the path, the others hold their poses at q0, one stacked\n"
                    f"task under the same laws, writing {', '.join(FRAMES_FILES)} (and run.gif with --gif).\n"
                    "--q0 and q.csv are then every coordinate of the tree.",
                    run)
    common.add_robot_arguments(p, with_q=False, frames=True)
    shape = p.add_mutually_exclusive_group(required=True)
    shape.add_argument("--line", type=common.finite, nargs=6, metavar=("X0", "Y0", "Z0", "X1", "Y1", "Z1"),
                       help="straight line from (X0, Y0, Z0) to (X1, Y1, Z1) [m]")
    shape.add_argument("--circle", type=common.finite, nargs=4, metavar=("CX", "CY", "CZ", "R"),
                       help="one turn of a circle of centre C and radius R [m]")
    shape.add_argument("--path", metavar="FILE", help="timed path, .csv or .json (see below)")
    p.add_argument("--normal", type=common.finite, nargs=3, metavar=("NX", "NY", "NZ"),
                   help="normal of the circle's plane (default 0 0 1)")
    p.add_argument("--controller", choices=laws.names(),
                   help="closed-loop law (default transpose-robust, the paper's)")
    p.add_argument("--gain", type=common.positive, default=50.0, help="gain k [1/s] (default 50)")
    p.add_argument("--threshold", type=common.positive, help="transpose-robust: column-norm threshold epsilon [m]")
    p.add_argument("--damping", type=common.positive, help="dls: damping factor")
    p.add_argument("--dt", type=common.positive, default=1e-3, help="sampling time T [s] (default 0.001)")
    p.add_argument("--duration", type=common.positive, default=5.0,
                   help="duration of the line or circle [s] (default 5)")
    p.add_argument("--task", choices=("position", "pose"), default="position",
                   help="what is tracked (default position, the paper's case)")
    p.add_argument("--rows", type=int, nargs="+", metavar="ROW",
                   help="track these rows of [x y z rx ry rz] instead, e.g. --rows 0 1 for a planar arm")
    p.add_argument("--tolerance", type=common.positive, default=1e-3,
                   help="final error tolerance [m] (default 0.001)")
    p.add_argument("--limits", choices=("clamp", "null_space", "ignore"), default="clamp",
                   help="joint limits: clamp (default), null_space (pinv only), ignore")
    common.add_run_arguments(p, "kinverse-track", start="the IK solution for the path's first point farthest "
                             "from the joint limits, of 8 starts (with several frames: on the first frame's chain, the other "
                             "joints at home)", plots="q.csv and summary.json")
    p.add_argument("--gif", action="store_true", help="also write an animation run.gif")


#: The plots of a run on one chain.
PLOTS = ("error.png", "joints.png", "conditioning.png", "arm.png")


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


def _task(args: argparse.Namespace, robot: Robot) -> Any:
    task = task_of(args)
    try:
        task.check_robot(robot)
    except SolverError as exc:
        raise SolverError(f"{exc} (at the command line: --rows, e.g. --rows 0 1)") from None
    return task


def _chain_values(model: Model, robot: Robot, q_model: np.ndarray) -> np.ndarray:
    """The chain's joint values (m,) out of the tree's coordinates (n,)."""
    index = {name: i for i, name in enumerate(model.joint_names)}
    return robot.check_q(np.array([q_model[index[name]] for name in robot.joint_names]), "--q0")


def _model_values(model: Model, robot: Robot, q_model: np.ndarray | None, q_chain: np.ndarray) -> np.ndarray:
    """The tree's coordinates (n,): ``q_model`` (or home) with the chain's joints set to ``q_chain``."""
    q = np.array(model.home if q_model is None else q_model, dtype=float)
    index = {name: i for i, name in enumerate(model.joint_names)}
    q[[index[name] for name in robot.joint_names]] = q_chain
    return q


def run(args: argparse.Namespace) -> int:
    """Run the loop and write its files; 0 within tolerance, 1 diverged or outside it."""
    # Every input is checked before anything is written or run.
    subject, frames = common.load_subject(args)
    path = None if args.path is None else read_path_file(args.path)
    if args.normal is not None and args.circle is None:
        raise InputError("--normal applies to --circle only")
    if args.gif and args.no_plots:
        raise InputError("--gif draws with matplotlib; it cannot go with --no-plots")
    if isinstance(subject, Model) and frames is not None and (len(frames) > 1 or subject.floating):
        # A chain does not carry the floating base: such a model runs whole, even for one frame.
        return run_frames(args, subject, frames, path)
    model = subject if isinstance(subject, Model) else None
    robot: Robot = model.chain(frames[0]) if model is not None and frames else subject  # type: ignore[assignment]
    # The path's orientation (for a pose task on a line or circle) is the tool's at q0,
    # so q0 is settled first when given; otherwise the path decides it.
    q_model = q0_given = None
    if model is not None and args.q0 is not None:
        q_model = common.model_joint_values(args.q0, model, args.deg, "--q0")
        q0_given = _chain_values(model, robot, q_model)
    elif args.q0 is not None:
        q0_given = common.joint_values(args.q0, robot, args.deg, "--q0")
    common.check_plots(args)
    task = _task(args, robot)
    law = controller(args)
    start = np.asarray(robot.home) if q0_given is None else q0_given
    trajectory = trajectory_of(args, robot.fk(start)[:3, :3], path)
    q0 = q0_given if q0_given is not None else \
        common.start_configuration(robot, trajectory.poses[0], task, "the path's first point")
    common.check_start_limits(robot, q0, args.limits)
    # Only now, with every input known good, is the output folder checked: before the run.
    outputs = checked_outputs(args, robot, law, task, PLOTS)
    result = track(robot, trajectory, q0, law, dt=args.dt, task=task, limits=args.limits)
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
            figures = plotting.track_figures(robot, result, tolerance=args.tolerance)
            if model is not None and frames:
                # The whole tree, the chain's joints at the run's last values.
                q_last = _model_values(model, robot, q_model, np.asarray(result.q[-1]))
                figures["arm"] = plotting.plot_model(
                    model, q_last, frames, desired=result.desired_poses, actual=robot.fk(result.q),
                    title=f"{model.name} at t = {float(result.t[-1]):.3g} s").figure
            write_plots(outputs, figures)
            if args.gif:
                outputs.write("run.gif", lambda tmp: plotting.save_animation(
                    robot, result.t, result.q, tmp, desired=result.desired_poses, show_progress=None))
        summary = {
            "robot": robot.name,
            **({"frame": frames[0], "joint_names": list(robot.joint_names)} if frames else {}),
            "controller": args.controller or "transpose-robust",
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
            "events": event_rows(result.events, robot.joint_names),
        }
        write_summary(outputs, summary)
    return report(args, outputs, summary, f"{robot.name}{f' {frames[0]!r}' if frames else ''} tracked with "
                  f"{summary['controller']}", [f"  error: final {final_error:.3e} m, max {summary['max_error']:.3e} m, "
                                               f"rms {summary['rms_error']:.3e} m (tolerance {args.tolerance:g} m)"])
