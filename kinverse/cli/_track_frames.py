"""What ``kinverse track`` builds from its arguments (law, trajectory, task), and its run on
several frames of a whole tree: the first ``--frame`` follows the path while the others hold
their poses at q0, one stacked task driven by the chosen law (:func:`kinverse.track` on a
:class:`~kinverse.Model` with a target per frame)."""

from __future__ import annotations

import argparse
import csv
import pathlib
from collections.abc import Sequence
from typing import Any

import numpy as np

from kinverse import plotting
from kinverse._outputs import OutputSet
from kinverse.cli import _common as common
from kinverse.clik import laws, trajectories
from kinverse.clik.closed_loop import ClosedLoop
from kinverse.clik.frames_result import FramesTrackResult
from kinverse.clik.loop import track
from kinverse.clik.pathfile import path_poses, resample
from kinverse.clik.tasks import Task
from kinverse.exceptions import InputError
from kinverse.model.tree import Model
from kinverse.solve.multi import solve_frames

__all__ = ["FRAMES_FILES", "checked_outputs", "controller", "event_rows", "report", "run_frames", "task_of",
           "trajectory_of", "write_plots", "write_summary"]

Path = tuple[np.ndarray, np.ndarray, np.ndarray | None]

#: The files of a run on several frames (with plots).
FRAMES_FILES = ("q.csv", "summary.json", "error.png", "arm.png")


def controller(args: argparse.Namespace) -> Any:
    """The law of ``--controller`` (transpose-robust by default) with ``--gain``, ``--threshold``, ``--damping``."""
    options = {"threshold": args.threshold, "damping": args.damping}
    entry = laws.get(args.controller or "transpose-robust")
    for name, value in options.items():
        if value is not None and name not in entry.options:
            takers = [n for n in laws.names() if name in laws.get(n).options]
            raise InputError(f"--{name} applies to --controller {' or '.join(takers)}")
    return entry.make(args.gain, **options)


def trajectory_of(args: argparse.Namespace, rotation: np.ndarray, path: Path | None) -> Any:
    """The desired trajectory; ``rotation`` (3, 3) is held where the path gives no orientation."""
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


def task_of(args: argparse.Namespace) -> Task:
    """``--rows``, else ``--task`` position or pose."""
    common.check_rows(args.rows)
    if args.rows is not None:
        return Task.select(args.rows)
    return Task.position() if args.task == "position" else Task.pose()


def checked_outputs(args: argparse.Namespace, subject: Any, law: Any, task: Any, plots: Sequence[str]) -> OutputSet:
    """The files of a run, their folder checked before the run starts.

    The files are q.csv, summary.json, ``plots`` (unless ``--no-plots``) and run.gif (with
    ``--gif``). The loop of the run is built first: :class:`~kinverse.ClosedLoop` refuses a law,
    limit policy or task as :func:`kinverse.track` would, so input the run would refuse leaves
    no folder behind. Then the folder is created and checked: writable, and holding no earlier
    run's files unless ``--force``.

    Args:
        args: The parsed arguments (``--out``, ``--force``, ``--no-plots``, ``--gif``, ``--dt``, ``--limits``).
        subject: The robot, or the model of a run on several frames.
        law: The control law.
        task: The task, or ``{frame: Task}`` on a model.
        plots: The plot files this kind of run writes.

    Raises:
        SolverError: for a law, policy or task the loop refuses.
        InputError: for a folder that cannot be created or written, or an earlier run's files without ``--force``.
    """
    ClosedLoop(subject, law, task, args.dt, args.limits)
    names = ["q.csv", "summary.json", *([] if args.no_plots else plots), *(["run.gif"] if args.gif else [])]
    return OutputSet(args.out, names, force=args.force)


def write_plots(outputs: OutputSet, figures: dict[str, Any]) -> None:
    """Each figure as ``KEY.png`` in the run's files."""
    for key, fig in figures.items():
        def save(tmp: str, f: Any = fig) -> None:
            plotting.save_figure(f, tmp)
        outputs.write(f"{key}.png", save)


def write_summary(outputs: OutputSet, summary: dict[str, Any]) -> None:
    """summary.json, the last file of the run: its ``files`` are those written, itself and the manifest."""
    summary["files"] = [str(outputs.folder / name) for name in [*outputs.names[:-1], "summary.json", outputs.names[-1]]]
    outputs.write("summary.json", lambda tmp: pathlib.Path(tmp).write_text(common.to_json(summary) + "\n"))


def event_rows(events: Sequence[Any], joint_names: Sequence[str]) -> list[dict[str, Any]]:
    """The run's events for summary.json: step, kind and the joint's name (None for none)."""
    return [{"step": e.step, "kind": e.kind, "joint": None if e.joint < 0 else joint_names[e.joint]} for e in events]


def report(args: argparse.Namespace, outputs: OutputSet, summary: dict[str, Any], ran: str,
           errors: Sequence[str]) -> int:
    """Print a written run (its summary as JSON with ``--json``); 0 within tolerance, 1 diverged or outside it.

    Args:
        args: The parsed arguments.
        outputs: The run's files, written.
        summary: What summary.json holds.
        ran: What ran with which law, e.g. ``"panda tracked with dls"``.
        errors: The lines that give the errors.
    """
    success = bool(summary["success"])
    if args.json:
        common.print_json(summary)
        return 0 if success else 1
    diverged = summary["diverged_at"] is not None
    verdict = "diverged" if diverged else ("within tolerance" if success else "outside tolerance")
    print(f"{ran} (gain {args.gain:g}, dt {args.dt:g} s): {verdict}")
    print(f"  {summary['steps']} steps, status {summary['status']}"
          + (f", diverged at step {summary['diverged_at']}" if diverged else ""))
    for line in errors:
        print(line)
    events = summary["events"]
    for event in events[:10]:
        print(f"  event: step {event['step']}: {event['kind']}"
              + ("" if event["joint"] is None else f" {event['joint']}"))
    if len(events) > 10:
        print(f"  ... {len(events) - 10} more events in summary.json")
    print(f"  wrote {len(summary['files'])} files to {outputs.folder}/: "
          + ", ".join(pathlib.Path(f).name for f in summary["files"]))
    return 0 if success else 1


def _start(model: Model, frame: str, pose: np.ndarray, task: Task) -> np.ndarray:
    """A configuration with ``frame`` at the path's first pose, every joint that does not move it
    at home: the start of one chain (of 8 starts, the solution farthest from the chain's joint
    limits) on the chain to ``frame``. A floating base is not on that chain: its model is solved
    whole from home."""
    what = f"the path's first point of {frame!r}"
    if model.floating:
        target = pose if task.has_orientation else pose[:3, 3]
        result = solve_frames(model, {frame: target}, tasks={frame: task}, max_restarts=50, time_budget=2.0)
        if not result.success:
            raise InputError(f"no start configuration found for {what} {np.round(pose[:3, 3], 4).tolist()} "
                             f"({result.reason}, position error {result.position_error:.3g} m); is it reachable? "
                             "give --q0")
        return np.array(result.q)
    chain = model.chain(frame)
    q = np.array(model.home, dtype=float)
    index = {name: i for i, name in enumerate(model.joint_names)}
    for name, value in zip(chain.joint_names, common.start_configuration(chain, pose, task, what)):
        q[index[name]] = value
    return q


def _errors(result: FramesTrackResult, task: Task) -> np.ndarray:
    """Each frame's error norm (N, k): position [m], with the orientation rows [rad] when tracked."""
    position, orientation = result.position_errors[0], result.orientation_errors[0]
    return np.hypot(position, orientation) if task.has_orientation else np.asarray(position)


def _write_q_csv(path: str, model: Model, result: FramesTrackResult, desired: np.ndarray,
                 error: np.ndarray) -> None:
    frames = result.frames[0]
    actual = model.fk(result.q, list(frames))[..., :3, 3]
    header = (["t"] + [f"q_{n}" for n in model.joint_names] + [f"qdot_{n}" for n in model.joint_names]
              + [f"{axis}_desired_{f}" for f in frames for axis in "xyz"]
              + [f"{axis}_{f}" for f in frames for axis in "xyz"] + [f"error_{f}" for f in frames])
    n = len(result.t)
    table = np.column_stack([result.t, result.q, result.qdot, desired.reshape(n, -1), actual.reshape(n, -1), error])
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows([[f"{v:.10g}" for v in row] for row in table])


def _figures(model: Model, result: FramesTrackResult, desired: np.ndarray, error: np.ndarray,
             tolerance: float) -> dict[str, Any]:
    frames = list(result.frames[0])
    ax: Any = None
    for k, frame in enumerate(frames):
        ax = plotting.plot_tracking_error(result.t, error[:, k], ax, label=frame,
                                          tolerance=tolerance if k == 0 else None)
    ax.set_title(f"{model.name}: tracking error of each frame")
    actual = model.fk(result.q, frames)[..., :3, 3]
    arm = plotting.plot_model(model, result.q[-1], frames, desired=[desired[:, 0]],
                              actual=[actual[:, k] for k in range(len(frames))],
                              title=f"{model.name} at t = {float(result.t[-1]):.3g} s")
    return {"error": ax.figure, "arm": arm.figure}


def run_frames(args: argparse.Namespace, model: Model, frames: list[str], path: Path | None) -> int:
    """Track the first frame along the path, holding the others; 0 within tolerance, 1 outside it."""
    law = controller(args)
    q0_given = None if args.q0 is None else common.model_joint_values(args.q0, model, args.deg, "--q0")
    common.check_plots(args)
    task = task_of(args)
    start = q0_given if q0_given is not None else np.asarray(model.home)
    trajectory = trajectory_of(args, model.fk(start, frames[0])[:3, :3], path)
    q0 = q0_given if q0_given is not None else _start(model, frames[0], trajectory.poses[0], task)
    others: Any = model.fk(q0, frames[1:]) if len(frames) > 1 else []
    held = {f: (T if task.has_orientation else T[:3, 3]) for f, T in zip(frames[1:], others)}
    tasks = {f: task for f in frames}
    common.check_start_limits(model, q0, args.limits)
    # Only now, with every input known good, is the output folder checked: before the run.
    outputs = checked_outputs(args, model, law, tasks, FRAMES_FILES[2:])
    result = track(model, {frames[0]: trajectory, **held}, q0, law, dt=args.dt, task=tasks, limits=args.limits)
    if result.steps == 0:
        raise InputError("the run diverged at its first step: check --q0 and the path")
    error = _errors(result, task)
    desired = np.asarray(result.desired_poses[0])[..., :3, 3]
    final = error[-1]
    diverged = result.diverged_at is not None
    success = bool(not diverged and np.all(final <= args.tolerance))
    summary = {
        "robot": model.name, "frames": frames, "controller": args.controller or "transpose-robust",
        "gain": args.gain, "dt": args.dt, "task": task.name, "rows": list(task.rows), "steps": result.steps,
        "status": result.status, "diverged_at": result.diverged_at,
        "final_error": float(final.max()), "max_error": float(error.max()),
        "rms_error": float(np.sqrt(np.mean(error**2))), "tolerance": args.tolerance, "success": success,
        "frame_errors": {f: {"final": float(final[k]), "max": float(error[:, k].max())} for k, f in enumerate(frames)},
        "joint_names": list(model.joint_names), "q0": q0.tolist(), "q_final": np.asarray(result.q[-1]).tolist(),
        "events": event_rows(result.events, model.joint_names),
    }
    with outputs:
        outputs.write("q.csv", lambda tmp: _write_q_csv(tmp, model, result, desired, error))
        if not args.no_plots:
            write_plots(outputs, _figures(model, result, desired, error, args.tolerance))
            if args.gif:
                outputs.write("run.gif", lambda tmp: plotting.save_animation(
                    model, result.t, result.q, tmp, desired=desired[:, 0], frame=frames[0], show_progress=None))
        write_summary(outputs, summary)
    held_text = f", {', '.join(frames[1:])} held" if len(frames) > 1 else ""
    return report(args, outputs, summary, f"{model.name}: {frames[0]} tracked{held_text}, with {summary['controller']}",
                  [f"  {f}: error final {final[k]:.3e}, max {error[:, k].max():.3e} (tolerance {args.tolerance:g})"
                   for k, f in enumerate(frames)])
