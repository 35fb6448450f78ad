"""What the subcommands share: the parser class, argument types, robots, joint values, JSON."""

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

from kinverse.exceptions import InputError
from kinverse.model import robots
from kinverse.model.robot import Robot
from kinverse.transforms import matrix_to_quaternion, matrix_to_rpy

__all__ = [
    "Parser",
    "UsageError",
    "add_command",
    "add_common",
    "add_robot_arguments",
    "check_rows",
    "count",
    "finite",
    "finite_or_none",
    "joint_values",
    "load_robot",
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


def add_robot_arguments(parser: argparse.ArgumentParser, with_q: bool = True) -> None:
    """The robot (a built-in name or a URDF path), URDF links, joint values and ``--deg``."""
    parser.add_argument("robot", help="a built-in robot name (see 'kinverse robots') or a URDF path")
    parser.add_argument("--base-link", help="URDF base link (default: the root)")
    parser.add_argument("--tip-link", help="URDF tip link (default: the single leaf)")
    if with_q:
        parser.add_argument("q", nargs="+", type=finite, help="joint values, [rad] or [m]")
    parser.add_argument("--deg", action="store_true", help="revolute joint values (and rpy) in degrees")


# ---------------------------------------------------------------------------- robots and values
def load_robot(args: argparse.Namespace) -> Robot:
    """The robot named by ``args.robot``: a URDF path, or a built-in robot."""
    name = args.robot
    if name.endswith(".urdf") or os.sep in name or "/" in name:
        return Robot.from_urdf(name, base_link=args.base_link, tip_link=args.tip_link)
    if args.base_link or args.tip_link:
        raise InputError(f"--base-link and --tip-link apply to a URDF path, "
                         f"not to the built-in robot {name!r}")
    return robots.load(name)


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
