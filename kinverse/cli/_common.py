"""What the subcommands share: the parser class, argument types, robots, models and frames, joint
values, the start of a run (``track`` and ``path``), JSON."""

from __future__ import annotations

import argparse
import json
import math
import os
import pathlib
import re
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from kinverse.clik.tasks import Task
from kinverse.exceptions import InputError, MissingDependencyError, ModelError, require
from kinverse.model import robots
from kinverse.model.description import near_matches
from kinverse.model.robot import Robot
from kinverse.model.tree import FLOATING, Model
from kinverse.solve.starts import solve_multistart
from kinverse.transforms import matrix_to_quaternion, matrix_to_rpy

__all__ = [
    "Parser",
    "SERIAL_FRAME",
    "UsageError",
    "add_command",
    "add_common",
    "add_robot_arguments",
    "add_run_arguments",
    "check_plots",
    "check_rows",
    "count",
    "finite",
    "finite_or_none",
    "frame_kinematics",
    "is_file",
    "joint_values",
    "load_robot",
    "load_subject",
    "model_joint_values",
    "prismatic",
    "read_model",
    "start_configuration",
    "subject_joint_values",
    "pose_fields",
    "positive",
    "print_json",
    "to_json",
]

Run = Callable[[argparse.Namespace], int]


class UsageError(Exception):
    """Bad usage found by argparse (exit code 2, one line)."""


class Parser(argparse.ArgumentParser):
    """An argument parser that raises :class:`UsageError` instead of exiting."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        # argparse takes "-1e-3" or "-inf" for an option (its pattern knows only -1 and -1.5):
        # any number with a leading minus is a value here, never an option.
        self._negative_number_matcher = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|nan)$", re.IGNORECASE)

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{self.prog}: {message}")


# ---------------------------------------------------------------------------- argument types
def finite(text: str) -> float:
    """A finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def positive(text: str) -> float:
    """A positive finite number."""
    value = finite(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def count(text: str) -> int:
    """A non-negative whole number."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative whole number, got {text!r}")
    return value


# ---------------------------------------------------------------------------- parsers
def add_common(parser: argparse.ArgumentParser) -> None:
    """``--json`` and ``--debug``, which every subcommand has (the CLI adds them to each one)."""
    options = (("--json", {"action": "store_true", "help": "machine-readable output (JSON on stdout)"}),
               # SUPPRESS keeps the top-level value when the flag is not repeated after the subcommand.
               ("--debug", {"action": "store_true", "default": argparse.SUPPRESS,
                            "help": "show the traceback of an error"}))
    for option, settings in options:
        try:
            parser.add_argument(option, **settings)  # type: ignore[arg-type]
        except argparse.ArgumentError:  # the subcommand declared it itself
            pass


def add_command(sub: Any, name: str, help: str, examples: str, run: Run) -> argparse.ArgumentParser:
    """Add a subcommand: its one-line help, its examples (shown by ``--help``) and its run.

    Args:
        sub: The CLI's subparsers.
        name: The subcommand.
        help: One line, lower case, no final full stop.
        examples: The epilog, ``"examples:\\n  kinverse NAME ..."``.
        run: Called with the parsed arguments; returns the exit code.

    Returns:
        The subcommand's parser, for its own options.
    """
    parser: argparse.ArgumentParser = sub.add_parser(
        name, help=help, description=help[0].upper() + help[1:] + ".", epilog=examples,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.set_defaults(run=run)
    return parser


def add_robot_arguments(parser: argparse.ArgumentParser, with_q: bool = True, frames: bool = False) -> None:
    """The robot (a built-in name, a URDF or MJCF path), its links, joint values, ``--deg``, ``--frame``."""
    parser.add_argument("robot", help="a built-in robot name (see 'kinverse robots'), a URDF (.urdf) or an "
                                      "MJCF (.xml, needs the mjcf extra) path")
    parser.add_argument("--base-link", help="base link of a file's serial chain (default: the root)")
    parser.add_argument("--tip-link", help="tip link of a file's serial chain (default: the single leaf)")
    parser.add_argument("--file-root", metavar="FOLDER", help="MJCF: the folder its included, mesh and texture "
                        "files must lie inside (default: the model file's folder), e.g. a package's assets folder")
    if frames:
        parser.add_argument("--frame", action="append", metavar="NAME",
                            help="a frame of the whole tree of a URDF/MJCF file (repeatable; 'kinverse robots "
                                 "FILE' lists them); joint values are then every coordinate of the tree. A "
                                 f"built-in robot has one frame, {SERIAL_FRAME!r}")
        parser.add_argument("--floating", action="store_true",
                            help="with --frame: the tree's root moves freely, six leading coordinates floating_x, "
                                 "_y, _z [m], floating_yaw, _pitch, _roll [rad] (a URDF floating joint or an MJCF "
                                 "free joint at the root needs it)")
    if with_q:
        parser.add_argument("q", nargs="+", type=finite, help="joint values, [rad] or [m]")
    parser.add_argument("--deg", action="store_true", help="revolute joint values (and rpy) in degrees")


def add_run_arguments(parser: argparse.ArgumentParser, folder: str, start: str, plots: str) -> None:
    """What ``track`` and ``path`` share: ``--q0``, ``--out``, ``--force`` and ``--no-plots``.

    Args:
        parser: The subcommand's parser.
        folder: The default output folder.
        start: How the start configuration is found without ``--q0`` (help text).
        plots: What ``--no-plots`` leaves (help text).
    """
    parser.add_argument("--q0", type=finite, nargs="+", metavar="Q", help=f"start configuration (default: {start})")
    parser.add_argument("--out", default=folder, metavar="FOLDER", help=f"output folder (default ./{folder})")
    parser.add_argument("--force", action="store_true", help="replace the files of an earlier run in FOLDER")
    parser.add_argument("--no-plots", action="store_true", help=f"write {plots} only")


# ---------------------------------------------------------------------------- robots, models and frames
#: The one frame of a serial robot (built-in or a chain of a file): its tool.
SERIAL_FRAME = "tool"


def is_file(name: str) -> bool:
    """Whether a robot argument names a file (a .urdf or .xml name, or a path) rather than a built-in."""
    return name.lower().endswith((".urdf", ".xml")) or os.sep in name or "/" in name


def read_model(path: str, floating: bool = False, file_root: str | None = None) -> Model:
    """The whole tree of a file: MJCF (through MuJoCo, the mjcf extra) for ``.xml``, URDF otherwise."""
    if path.lower().endswith(".xml"):
        return Model.from_mjcf(path, floating, file_root)
    return Model.from_urdf(path, floating)


def load_robot(args: argparse.Namespace) -> Robot:
    """The serial robot named by ``args.robot``: a chain of a URDF or MJCF file, or a built-in robot."""
    name = args.robot
    if is_file(name):
        try:
            if name.lower().endswith(".xml"):
                return Robot.from_mjcf(name, args.base_link, args.tip_link, getattr(args, "file_root", None))
            return Robot.from_urdf(name, base_link=args.base_link, tip_link=args.tip_link)
        except ModelError as exc:
            if args.tip_link is None and "several leaf links" in str(exc) and hasattr(args, "frame"):
                raise type(exc)(f"{exc} (at the command line: --tip-link NAME for a serial chain, or --frame "
                                "NAME for frames of the whole tree)") from None
            raise
    if args.base_link or args.tip_link:
        raise InputError(f"--base-link and --tip-link apply to a URDF or MJCF path, "
                         f"not to the built-in robot {name!r}")
    return robots.load(name)


def load_subject(args: argparse.Namespace) -> tuple[Robot | Model, list[str] | None]:
    """What the ``--frame`` commands run on.

    Returns:
        ``(robot, None)`` without ``--frame`` or when it names a serial robot's own frame
        :data:`SERIAL_FRAME`; ``(model, frames)`` for frames of a file's whole tree.

    Raises:
        InputError: for ``--frame`` with ``--base-link``/``--tip-link``, a frame given twice, or a
            frame of a built-in robot other than :data:`SERIAL_FRAME` (with near matches).
        ModelError: for an unknown frame of a file (the model's message, with near matches).
        MissingDependencyError: for an MJCF file without mujoco.
    """
    frames = list(getattr(args, "frame", None) or [])
    floating = bool(getattr(args, "floating", False))
    if len(set(frames)) != len(frames):
        raise InputError(f"--frame names a frame twice: {frames}")
    if floating and not (frames and is_file(args.robot)):
        raise InputError("--floating models the whole tree of a URDF or MJCF file: it goes with --frame")
    if not frames:
        return load_robot(args), None
    if args.base_link or args.tip_link:
        raise InputError("--frame picks frames of the whole tree; it does not go with --base-link or --tip-link")
    if not is_file(args.robot):
        robot = robots.load(args.robot)
        for name in frames:
            if name != SERIAL_FRAME:
                raise InputError(f"{robot.name} is a serial robot: --frame " +
                                 near_matches(name, [SERIAL_FRAME], "frame"))
        return robot, None
    try:
        model = read_model(args.robot, floating, getattr(args, "file_root", None))
    except ModelError as exc:
        if "floating=True" not in str(exc):
            raise
        raise type(exc)(f"{exc} (at the command line: --floating)") from None
    model.frame_indices(frames)  # an unknown name: the model's own error, with near matches
    return model, frames


def prismatic(model: Model) -> np.ndarray:
    """Which coordinates of a model are prismatic, (n,) bool (the floating base's x, y, z are)."""
    kinds = {spec.name: spec.kind for spec in model.description.by_child.values()}
    kinds.update({name: "prismatic" if kind == 2.0 else "revolute" for name, kind, _ in FLOATING})
    return np.array([kinds.get(name) == "prismatic" for name in model.joint_names], dtype=bool)


def model_joint_values(values: Sequence[float], model: Model, deg: bool, what: str) -> np.ndarray:
    """Coordinates (n,) of a whole model typed at the command line, in [rad] and [m]."""
    q = np.array(values, dtype=float)
    if q.shape != (model.dof,):
        shown = ", ".join(model.joint_names[:12]) + (", ..." if model.dof > 12 else "")
        raise InputError(f"{what} needs {model.dof} values for the whole tree of {model.name}, one per "
                         f"coordinate in this order ({shown}; 'kinverse robots FILE' lists them), got {q.size}")
    if deg:
        q = np.where(prismatic(model), q, np.radians(q))
    return model.check_q(q, what)


def subject_joint_values(values: Sequence[float], subject: Robot | Model, deg: bool, what: str) -> np.ndarray:
    """Joint values of a serial robot or coordinates of a whole model (see :func:`load_subject`)."""
    if isinstance(subject, Model):
        return model_joint_values(values, subject, deg, what)
    return joint_values(values, subject, deg, what)


def frame_kinematics(subject: Robot | Model, q: np.ndarray, frames: list[str] | None
                     ) -> tuple[list[str], np.ndarray, np.ndarray]:
    """The frames' names, poses (k, 4, 4) and Jacobians (k, 6, n) at ``q`` (the tool's without frames)."""
    if isinstance(subject, Model) and frames is not None:
        T, J = subject.fk_jacobian(q, frames)
        return list(frames), T, J
    T, J = subject.fk_jacobian(q)  # type: ignore[call-arg]
    return [SERIAL_FRAME], T[np.newaxis], J[np.newaxis]


def joint_values(values: Sequence[float], robot: Robot, deg: bool, what: str) -> np.ndarray:
    """Joint values (n,) typed at the command line, in [rad] and [m], checked against the limits."""
    q = np.array(values, dtype=float)
    if q.shape != (robot.dof,):
        raise InputError(f"{what} needs {robot.dof} joint values for {robot.name} "
                         f"({', '.join(robot.joint_names)}), got {q.size}")
    if deg:
        q = np.where(robot.prismatic, q, np.radians(q))
    return robot.check_q(q, what)


def check_rows(rows: Sequence[int] | None) -> None:
    """``--rows``: distinct indices of [x y z rx ry rz]."""
    if rows is None:
        return
    if any(not 0 <= r < 6 for r in rows):
        raise InputError(f"--rows are indices of [x y z rx ry rz] (Jacobian rows vx vy vz wx wy wz), 0..5, "
                         f"got {list(rows)}")
    if len(set(rows)) != len(rows):
        raise InputError(f"--rows must not repeat a row, got {list(rows)}")


# ---------------------------------------------------------------------------- the start of a run
def check_plots(args: argparse.Namespace) -> None:
    """matplotlib must be there unless ``--no-plots``: a run fails before it starts, not after it."""
    if not args.no_plots:
        try:
            require("matplotlib.figure", "plot")
        except MissingDependencyError as exc:
            raise MissingDependencyError(f"{exc}, or add --no-plots for the data files alone") from None


def check_start_limits(subject: Robot | Model, q0: np.ndarray, limits: str | None) -> None:
    """InputError (before any folder is made) for a start outside the joint limits.

    Args:
        subject: The robot or model.
        q0: The start (n,).
        limits: The ``--limits`` policy (``"ignore"`` lets any start run), or None for a
            subcommand without one (the start must lie within the limits).
    """
    if limits == "ignore":
        return
    outside = [name for name, v, lo, hi in zip(subject.joint_names, q0, subject.lower, subject.upper)
               if not lo <= v <= hi]
    if outside:
        hint = "; add --limits ignore to run anyway" if limits is not None else ""
        raise InputError(f"--q0 is outside the joint limits at joints {outside}{hint}")


def start_configuration(robot: Robot, pose: np.ndarray, task: Task, what: str) -> np.ndarray:
    """The start of ``track`` and ``path`` without ``--q0``: a solution at ``pose`` (4, 4).

    Of 8 starts, the solution farthest from the joint limits; the position alone is solved for
    when ``task`` has no orientation rows.

    Raises:
        InputError: when no start solves it, naming ``what`` and the position and asking for ``--q0``.
    """
    target = pose if task.has_orientation else pose[:3, 3]
    result = solve_multistart(robot, target, starts=8, seed=0, time_budget=2.0, task=task)
    if not result.success:
        raise InputError(f"no start configuration found for {what} {np.round(pose[:3, 3], 4).tolist()} "
                         f"({result.reason}, position error {result.position_error:.3g} m); is it reachable? "
                         "give --q0")
    return np.array(result.q)


# ---------------------------------------------------------------------------- output
def pose_fields(T: np.ndarray) -> dict[str, Any]:
    """A pose (4, 4) as JSON fields: matrix, xyz [m], rpy [rad], quaternion (w, x, y, z)."""
    return {
        "matrix": T.tolist(),
        "xyz": T[:3, 3].tolist(),
        "rpy": matrix_to_rpy(T[:3, :3]).tolist(),
        "quaternion_wxyz": matrix_to_quaternion(T[:3, :3]).tolist(),
    }


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    if isinstance(value, pathlib.Path):
        return str(value)
    raise TypeError(f"not JSON serializable: {type(value).__name__}")


def to_json(data: Any) -> str:
    """JSON text of ``data`` (numpy arrays and scalars, paths included), indented."""
    return json.dumps(data, indent=2, default=_json_default)


def print_json(data: Any) -> None:
    """Print ``data`` as JSON on stdout."""
    print(to_json(data))


def finite_or_none(value: float) -> float | None:
    """JSON has no inf/NaN: an infinite condition number or limit is written as null."""
    return float(value) if math.isfinite(value) else None
