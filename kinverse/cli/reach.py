"""``kinverse reach``: a workspace and reachability map, locally or on a Dask cluster.

The work is :func:`kinverse.reachability`, the figures :mod:`kinverse.plotting.reach`;
the figures are written as a set (:class:`kinverse._outputs.OutputSet`), never over an
earlier run's without ``--force``.
"""

from __future__ import annotations

import argparse
import logging
import warnings
from typing import Any

import numpy as np

from kinverse._outputs import OutputSet
from kinverse.cli._common import add_command, load_robot, print_json
from kinverse.exceptions import require
from kinverse.plotting.reach import plot_points, plot_slice
from kinverse.reach import MAX_PROBLEMS, MODES, SCHEDULERS, reachability

__all__ = ["register", "run"]

PLOTS = ("reach_slice.png", "reach_points.png")


def register(sub: Any) -> None:
    """Add ``kinverse reach`` to the CLI's subcommands."""
    p = add_command(sub, "reach", "workspace and reachability map, locally or on a Dask cluster",
                    "examples:\n  kinverse reach panda --voxel 0.1 --store panda.zarr --plot pictures\n"
                    "  kinverse reach panda --mode axis --approach 0 0 -1 --scheduler tcp://head:8786\n"
                    "  kinverse reach planar2r --mode position --voxel 0.05 --json\n\n"
                    "A store is resumed by the same command: chunks missing or damaged in it are computed "
                    "again.\n--overwrite replaces a store kinverse made for other settings; a folder it did not "
                    "make is never deleted.\nCtrl-C stops the run (exit 130); the chunks already stored are kept.",
                    run)
    p.add_argument("robot", help="a built-in robot name (see 'kinverse robots') or a URDF path")
    p.add_argument("--base-link", help="URDF base link (default: the root)")
    p.add_argument("--tip-link", help="URDF tip link (default: the single leaf)")
    p.add_argument("--mode", default="pose", help=f"one of {list(MODES)} (default pose)")
    p.add_argument("--orientations", type=int, help="orientations per voxel (pose: default 32; axis: "
                                                    "directions over the sphere)")
    p.add_argument("--approach", type=float, nargs=3, metavar=("X", "Y", "Z"),
                   help="axis mode: one approach direction (default 0 0 -1)")
    p.add_argument("--axis", default="z", help="axis mode: the tool axis (x, y or z; default z)")
    p.add_argument("--voxel", type=float, help="voxel edge [m] (default: longest side / 12)")
    p.add_argument("--region", type=float, nargs=6, metavar=("XMIN", "YMIN", "ZMIN", "XMAX", "YMAX", "ZMAX"),
                   help="box to map [m] (default: the robot's bounding reach)")
    p.add_argument("--scheduler", help=f"one of {list(SCHEDULERS)} or a dask.distributed address "
                                       "(default: Dask threads, or in-process without Dask)")
    p.add_argument("--workers", type=int, help="local threads or processes (default: all cores)")
    p.add_argument("--chunk-voxels", type=int, help="voxels per chunk (default ~1024 problems per chunk)")
    p.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for a cluster (default 10)")
    p.add_argument("--store", help="Zarr store to write as chunks complete and to resume from")
    p.add_argument("--overwrite", action="store_true",
                   help="replace a store kinverse made for other settings (never a folder it did not make)")
    p.add_argument("--allow-large", action="store_true",
                   help=f"allow more than {MAX_PROBLEMS:,} IK problems (this was --force before)")
    p.add_argument("--force", action="store_true",
                   help="replace existing figures in the --plot folder (as paper and track do)")
    p.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    p.add_argument("--max-restarts", type=int, default=30, help="IK restarts per problem (default 30)")
    p.add_argument("--max-iterations", type=int, default=5000, help="IK iterations per problem (default 5000)")
    p.add_argument("--plot", metavar="FOLDER",
                   help=f"write {' and '.join(PLOTS)} there (refused if they exist, unless --force)")


def run(args: argparse.Namespace) -> int:
    """Run ``kinverse reach``; 0 on success."""
    robot = load_robot(args)
    outputs = None
    if args.plot is not None:
        require("matplotlib", "plot")  # fail before the run, not after
        outputs = OutputSet(args.plot, PLOTS, force=args.force)
    region = None if args.region is None else np.reshape(args.region, (2, 3))
    try:
        rmap = reachability(robot, region=region, voxel=args.voxel, mode=args.mode, orientations=args.orientations,
                            approach=args.approach, axis=args.axis, seed=args.seed, max_restarts=args.max_restarts,
                            max_iterations=args.max_iterations, chunk_voxels=args.chunk_voxels,
                            force=args.allow_large, scheduler=args.scheduler, workers=args.workers,
                            connect_timeout=args.timeout, store=args.store, overwrite=args.overwrite)
    except KeyboardInterrupt:
        # Zarr's I/O runs on an asyncio loop in a thread of its own: a store operation cut
        # short leaves tasks and coroutines that asyncio and the warnings module report, one
        # line each, when the interpreter exits. The store needs none of them (a chunk counts
        # only once its digest and flag are written), so the program ends with the CLI's one
        # line, not thousands.
        logging.getLogger("asyncio").setLevel(logging.CRITICAL)
        warnings.filterwarnings("ignore", message="coroutine .* was never awaited", category=RuntimeWarning)
        raise
    summary = rmap.summary()
    if outputs is not None:
        with outputs:
            for file, figure in zip(PLOTS, (plot_slice(rmap).figure, plot_points(rmap).figure)):
                def save(tmp: str, f: Any = figure) -> None:
                    f.savefig(tmp, format="png", dpi=120)
                outputs.write(file, save)
        summary["plots"] = [str(outputs.folder / f) for f in PLOTS]
    if args.json:
        print_json(summary)
        return 0
    s = summary
    print(f"{s['robot']} {s['mode']} map: {s['shape'][0]}x{s['shape'][1]}x{s['shape'][2]} voxels of "
          f"{s['voxel']:.4g} m x {s['orientations']} orientations = {s['problems']} problems")
    print(f"region [m]: {np.round(s['lower'], 4).tolist()} .. {np.round(s['upper'], 4).tolist()}")
    print(f"reached: {s['reached_problems']} problems; {s['voxels_reached']} voxels at least once, "
          f"{s['voxels_fully_reached']} with every orientation; mean fraction {s['mean_reached_fraction']:.3f}")
    print(f"chunks: {s['chunks_computed']} computed of {s['chunks']} on {s['scheduler']} in {s['elapsed']:.2f} s"
          + (f"; store {s['store']}" if s["store"] else ""))
    for path in s.get("plots", []):
        print(f"wrote {path}")
    return 0
