"""``kinverse paper``: reproduce the paper's DEXTER experiments (Figs. 3.2, 3.3) and more."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from kinverse._outputs import OutputSet
from kinverse.cli._common import add_command, positive, to_json
from kinverse.exceptions import require
from kinverse.paper import Settings, describe, output_names, summary, write_outputs
from kinverse.paper import run as run_experiments

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Add ``kinverse paper`` to the CLI's subcommands."""
    d = Settings()
    p = add_command(sub, "paper", "reproduce the paper's DEXTER experiments (Figs. 3.2, 3.3) and more",
                    "examples:\n  kinverse paper\n  kinverse paper --out ./kinverse-paper --force\n"
                    "  kinverse paper --no-sweep --no-context --json\n"
                    "exit 1 when one of the paper's claims does not hold. The files of one run are written\n"
                    "together (manifest.json last): the folder holds the old run or the new one.", run)
    p.add_argument("--out", default="kinverse-paper", help="output folder (default ./kinverse-paper)")
    p.add_argument("--force", action="store_true", help="replace the files of an earlier run")
    p.add_argument("--dt", type=positive, default=d.dt, help=f"sampling time T [s] (default {d.dt})")
    p.add_argument("--gain", type=positive, default=d.gain, help=f"base gain k [1/s] (default {d.gain})")
    p.add_argument("--threshold", type=positive, default=d.threshold, help=f"eps [m] (default {d.threshold})")
    p.add_argument("--speed", type=positive, default=d.speed, help=f"tool speed [m/s] (default {d.speed})")
    p.add_argument("--distance", type=positive, default=d.distance,
                   help=f"set 1: line distance from the q2 axis [m] (default {d.distance})")
    p.add_argument("--no-sweep", action="store_true", help="skip the distance x gain sweep")
    p.add_argument("--no-context", action="store_true",
                   help="skip the context runs (pseudo-inverse, DLS, transpose with feed-forward)")
    p.add_argument("--no-gain-bound", action="store_true", help="skip the gain-bound (design tool) experiment")
    p.add_argument("--rail-range", type=positive, default=d.rail_range,
                   help=f"set 2, second run: the rail travel [-R, R] [m] stated free of the stop (default {d.rail_range})")


def run(args: argparse.Namespace) -> int:
    """Run the experiments and write their files; 0 when every claim holds, 1 otherwise."""
    settings = Settings(dt=args.dt, gain=args.gain, threshold=args.threshold, speed=args.speed,
                        distance=args.distance, sweep=not args.no_sweep, context=not args.no_context,
                        gain_bound=not args.no_gain_bound, rail_range=args.rail_range)
    require("matplotlib.figure", "plot")  # fail before running, not after
    outputs = OutputSet(args.out, output_names(settings), force=args.force)
    report = run_experiments(settings)
    written = write_outputs(report, outputs=outputs)
    if args.json:
        print(to_json(summary(report)))
    else:
        print(describe(report))
        print(f"\nWrote {len(written)} files to {args.out}/: " + ", ".join(p.split("/")[-1] for p in written))
    sys.stdout.flush()
    return 0 if all(c["holds"] for c in report.claims) else 1
