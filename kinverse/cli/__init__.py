"""The ``kinverse`` command line.

``main(argv)`` returns the exit code: 0 on success, 1 when a solve or a run did not reach
its tolerance, 2 for bad usage or bad input (one line on stderr, no traceback unless
``--debug``), 3 for an internal error (a bug: please report it with the ``--debug`` output),
130 when interrupted.

Subcommands, one module each in this package (each has ``--help`` with worked examples,
``--json`` for machine-readable output and ``--debug``):

- ``robots``: list the built-in robots, or show one's joints, limits and home pose
- ``fk``: tool pose for joint values
- ``jacobian``: Jacobian, column norms, manipulability and singularity report
- ``ik``: joint values that put the tool at a target
- ``track``: follow a line, circle or timed path in closed loop; write q(t) and plots
- ``path``: a joint path through a timed tool path, without jumps, and where it breaks
- ``paper``: reproduce the paper's DEXTER experiments
- ``reach``: workspace and reachability map, locally or on a Dask cluster
- ``bench``: run a benchmark script from a source checkout
- ``view``: the interactive viewer in the browser, and replays of track and paper runs

**Adding a subcommand** is one new module and one line: write ``kinverse/cli/NAME.py`` with
``register(sub)``, which adds the subcommand with :func:`kinverse.cli._common.add_command`
(its one-line help, its examples and its ``run(args) -> int``) and declares its options; then
add ``"NAME"`` to :data:`COMMANDS` and a line to the list above (``tests/test_cli.py`` checks
that the list, :data:`COMMANDS` and the parser agree). The CLI adds ``--json`` and ``--debug``
to every subcommand; ``run`` raises a :class:`kinverse.KinverseError` for bad input (exit 2)
and returns 0 or 1. Library code never imports this package.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from kinverse.cli._common import Parser, UsageError, add_common
from kinverse.exceptions import KinverseError

__all__ = ["COMMANDS", "build_parser", "main"]

#: The subcommands, in the order ``--help`` lists them; each is the module ``kinverse.cli.NAME``.
COMMANDS = ("robots", "fk", "jacobian", "ik", "track", "path", "paper", "reach", "bench", "view")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = Parser(
        prog="kinverse",
        description="Inverse kinematics of serial robot manipulators. Units: [m], [rad], [s].",
        epilog="exit codes: 0 success, 1 a solve or run did not reach its tolerance, 2 bad usage or input, "
               "3 internal error\nexample: kinverse fk puma560 0 0.5 -0.5 0 0.3 0",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--debug", action="store_true", help="show the traceback of an error")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"kinverse.cli.{name}").register(sub)
        command = sub.choices.get(name)
        if command is None or command.get_default("run") is None:
            raise RuntimeError(f"kinverse.cli.{name}.register did not add the subcommand {name!r} with a run")
        add_common(command)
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
    except UsageError as exc:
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
