"""``kinverse path``: a joint path for a timed Cartesian path, without jumps, and where it breaks."""

from __future__ import annotations

import argparse
import csv
import pathlib
from typing import Any

import numpy as np

from kinverse import plotting
from kinverse._outputs import OutputSet
from kinverse.cli import _common as common
from kinverse.clik.pathfile import read_path_file
from kinverse.clik.tasks import Task
from kinverse.exceptions import InputError
from kinverse.model.robot import Robot
from kinverse.solve import solve, solve_path
from kinverse.transforms import quaternion_to_matrix

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Add ``kinverse path`` to the CLI's subcommands."""
    p = common.add_command(sub, "path", "a joint path through a timed tool path, without jumps (exit 1 when it breaks)",
                    "examples:\n  kinverse path ur5 --path path.csv --q0 0 -1.2 1.4 -1.6 -1.5 0 --out run1\n"
                    "  kinverse path panda --path path.json --max-step 0.05 --out run2 --force\n"
                    "  kinverse path puma560 --path line.csv --no-plots --json\n\n"
                    "the path file: a header t,x,y,z[,qw,qx,qy,qz] (CSV) or a list of objects with those keys\n"
                    "(JSON), times [s] strictly increasing, positions [m], quaternions w x y z; without the\n"
                    "quaternion columns only the position is solved for.\n"
                    "writes FOLDER/q.csv (t, q per joint, success, errors), path.json (the same and the breaks),\n"
                    "summary.json, and plots joints.png, error.png, comparison.png (the samples solved one by one\n"
                    "from random seeds, beside the path) unless --no-plots", run)
    common.add_robot_arguments(p, with_q=False)
    p.add_argument("--path", required=True, metavar="FILE", help="timed tool path, .csv or .json")
    p.add_argument("--rows", type=int, nargs="+", metavar="ROW", help="solve these rows of [x y z rx ry rz] only")
    p.add_argument("--max-step", type=common.positive, default=0.2,
                   help="largest joint step between samples [rad] or [m] (default 0.2; degrees with --deg)")
    p.add_argument("--stop", action="store_true", help="stop at the first break instead of continuing on "
                   "another branch")
    common.add_run_arguments(p, "kinverse-path", start="a solution of the first sample, of 8 starts the farthest "
                             "from the limits", plots="q.csv, path.json and summary.json")


def _files(args: argparse.Namespace) -> list[str]:
    names = ["q.csv", "path.json", "summary.json"]
    return names if args.no_plots else [*names, "joints.png", "error.png", "comparison.png"]


def _task(args: argparse.Namespace, has_orientation: bool) -> Task:
    common.check_rows(args.rows)
    if args.rows is not None:
        if not has_orientation and any(r >= 3 for r in args.rows):
            raise InputError("--rows 3, 4, 5 need orientations: the path file has no qw,qx,qy,qz columns")
        return Task.select(args.rows)
    return Task.pose() if has_orientation else Task.position()


def _write_q_csv(path: str, robot: Robot, result: Any) -> None:
    header = (["t"] + [f"q_{n}" for n in robot.joint_names]
              + ["success", "position_error", "orientation_error"])
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        for k in range(len(result)):
            writer.writerow([f"{result.t[k]:.10g}", *(f"{v:.10g}" for v in result.q[k]), int(result.success[k]),
                             f"{result.position_error[k]:.6g}", f"{result.orientation_error[k]:.6g}"])


def _break_fields(robot: Robot, b: Any) -> dict[str, Any]:
    return {"index": b.index, "time": b.time, "reason": b.reason, "jump": None if not np.isfinite(b.jump) else b.jump,
            "sigma_min": b.sigma_min, "resume": b.resume, "q_before": np.asarray(b.q_before).tolist(),
            "q_after": None if b.q_after is None else np.asarray(b.q_after).tolist()}


def run(args: argparse.Namespace) -> int:
    """Solve the path and write its files; 0 when continuous, 1 when it breaks."""
    robot = common.load_robot(args)
    t, xyz, quaternions = read_path_file(args.path)
    poses = np.tile(np.eye(4), (len(t), 1, 1))
    poses[:, :3, 3] = xyz
    if quaternions is not None:
        poses[:, :3, :3] = [quaternion_to_matrix(qv) for qv in quaternions]
    task = _task(args, quaternions is not None)
    common.check_plots(args)
    step = np.where(robot.prismatic, args.max_step, np.radians(args.max_step)) if args.deg else args.max_step
    q0 = common.joint_values(args.q0, robot, args.deg, "--q0") if args.q0 is not None else \
        common.start_configuration(robot, poses[0], task, "the path's first sample")
    common.check_start_limits(robot, q0, None)
    outputs = OutputSet(args.out, _files(args), force=args.force)
    target = poses if task.has_orientation else poses[:, :3, 3]
    result = solve_path(robot, target, q0, t=t, task=task, max_step=step,
                        on_break="stop" if args.stop else "continue")
    summary = {
        "robot": robot.name, "path": str(args.path), "samples": len(result), "task": task.name,
        "rows": list(task.rows), "max_step": np.asarray(result.max_step).tolist(),
        "continuous": result.continuous, "solved": int(result.success.sum()),
        "largest_step": float(result.steps.max(initial=0.0)),
        "max_position_error": float(result.position_error.max()),
        "max_orientation_error": float(result.orientation_error.max()),
        "breaks": [_break_fields(robot, b) for b in result.breaks], "q0": q0.tolist(),
    }
    with outputs:
        outputs.write("q.csv", lambda tmp: _write_q_csv(tmp, robot, result))
        data = dict(summary, t=result.t.tolist(), q=result.q.tolist(), success=result.success.tolist(),
                    position_error=result.position_error.tolist(), orientation_error=result.orientation_error.tolist(),
                    joint_names=list(robot.joint_names))
        outputs.write("path.json", lambda tmp: pathlib.Path(tmp).write_text(common.to_json(data) + "\n"))
        if not args.no_plots:
            rng = np.random.default_rng(0)
            lo, hi = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
            alone = np.array([solve(robot, target[k], rng.uniform(lo, hi), task=task, seed=k).q
                              for k in range(len(result))])
            for key, fig in plotting.path_figures(robot, result, alone).items():
                def save(tmp: str, f: Any = fig) -> None:
                    plotting.save_figure(f, tmp)
                outputs.write(f"{key}.png", save)
        summary["files"] = [str(outputs.folder / name) for name in _files(args)]
        outputs.write("summary.json", lambda tmp: pathlib.Path(tmp).write_text(common.to_json(summary) + "\n"))
    code = 0 if result.continuous else 1
    if args.json:
        common.print_json(summary)
        return code
    verdict = "continuous" if result.continuous else f"{len(result.breaks)} break(s)"
    print(f"{robot.name}: {len(result)} samples, {summary['solved']} solved, {verdict}; largest joint step "
          f"{summary['largest_step']:.4g} (bound {args.max_step:g}{' deg' if args.deg else ''})")
    for b in result.breaks:
        where = f"sample {b.index} (t = {b.time:g} s)"
        after = "no solution" if b.q_after is None else f"continues on another branch, jump {b.jump:.3g}"
        resume = "" if b.resume is None else f", solved again from sample {b.resume}"
        print(f"  break at {where}: {b.reason}; {after}{resume}")
    print(f"  wrote {len(summary['files'])} files to {outputs.folder}/: "
          + ", ".join(pathlib.Path(f).name for f in summary["files"]))
    return code
