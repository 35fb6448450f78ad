"""``kinverse view``: the interactive viewer in the browser (needs the ``viewer`` extra).

Examples::

    kinverse view panda                      # drag the target, watch the loop follow
    kinverse view baxter.urdf --frame left_gripper --frame right_gripper   # the whole robot, two targets
    kinverse view arm.urdf --tip-link tool0 --port 8080 --no-browser
    kinverse view --run kinverse-track       # replay a kinverse track folder
    kinverse view --run kinverse-paper       # the paper's two sets, plain and robust side by side
    kinverse view ur5 --reach ur5-map.zarr   # a reachability map over the arm

The URL is printed; the browser opens unless ``--no-browser``; Ctrl-C stops the server
(the port is free when the command returns, with exit code 0).
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
import webbrowser
from typing import Any

from kinverse.cli._common import add_command
from kinverse.exceptions import InputError

__all__ = ["register", "run"]

_HELP = "the interactive viewer in the browser: drag a target, watch the loop follow; replays (viewer extra)"
_EXAMPLES = ("examples:\n"
          "  kinverse view panda\n"
          "  kinverse view baxter.urdf --frame left_gripper --frame right_gripper   # whole robot, two targets\n"
          "  kinverse view robot.xml                   # an MJCF robot with its geoms, targets at its branch ends\n"
          "  kinverse view arm.urdf --tip-link tool0 --port 8080 --no-browser\n"
          "  kinverse view --run kinverse-track        # a kinverse track --out folder\n"
          "  kinverse view baxter.urdf --run two       # a kinverse track run of several --frame\n"
          "  kinverse view --run kinverse-paper        # the paper's sets, plain and robust side by side\n"
          "  kinverse view ur5 --reach ur5-map.zarr    # a reachability map (kinverse reach --store)\n"
          "needs: pip install 'kinverse[viewer]'; Ctrl-C stops the server.")


def register(sub: Any) -> None:
    """Add ``kinverse view`` to the CLI's subcommands."""
    p = add_command(sub, "view", _HELP, _EXAMPLES, run)
    p.add_argument("robot", nargs="?", metavar="ROBOT|FILE",
                   help="a built-in robot, or a URDF or MJCF file (the whole robot unless --tip-link; "
                        "optional with --run of a built-in robot's run)")
    p.add_argument("--frame", action="append", dest="frames", metavar="FRAME",
                   help="a frame of the whole robot that gets a target gizmo (repeat for several; default: "
                        "the ends of its branches)")
    p.add_argument("--base-link", help="URDF/MJCF: view one serial chain from this link (default: the root)")
    p.add_argument("--tip-link", help="URDF/MJCF: view one serial chain to this tool link")
    p.add_argument("--file-root", metavar="FOLDER", help="MJCF: the folder its included, mesh and texture files "
                   "must lie inside (default: the model file's folder)")
    p.add_argument("--port", type=int, help="TCP port (default: a free one)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1; any other lets other machines steer it)")
    p.add_argument("--no-browser", action="store_true", help="do not open a browser, only print the URL")
    p.add_argument("--run", dest="run_dir", metavar="DIR", help="replay a kinverse track or kinverse paper output folder")
    p.add_argument("--reach", metavar="STORE", help="overlay a reachability map (a kinverse reach store)")


def run(args: argparse.Namespace) -> int:
    """Serve until Ctrl-C; 0 when stopped that way."""
    from kinverse import viewer

    if args.run_dir is None and args.robot is None:
        raise InputError("kinverse view needs a robot (a built-in name or a URDF file), or --run DIR")
    if args.run_dir is not None and (args.base_link or args.tip_link) and args.robot is None:
        raise InputError("--base-link and --tip-link apply to a URDF file given as ROBOT")
    if args.frames and args.run_dir is not None:
        raise InputError("--frame applies to the live viewer of a whole robot, not to --run replays")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        session: Any
        if args.run_dir is not None:
            robot = args.robot
            if robot is not None and (args.base_link or args.tip_link):
                robot, _, _ = viewer.server.load_robot(robot, args.base_link, args.tip_link, args.file_root)
            session = viewer.replay(args.run_dir, robot, port=args.port, block=False, host=args.host, reach=args.reach)
            what = f"the replay of {args.run_dir}"
        else:
            session = viewer.serve(args.robot, port=args.port, block=False, host=args.host, frames=args.frames,
                                   base_link=args.base_link, tip_link=args.tip_link, reach=args.reach,
                                   file_root=args.file_root)
            what = session.robot.name
    warned = [str(w.message) for w in caught]
    for message in warned:
        print(f"warning: {message}", file=sys.stderr)
    if args.json:
        # One line, printed while the server runs: a script reads it to find the URL.
        print(json.dumps({"url": session.url, "host": session.host, "port": session.port, "notes": session.notes,
                          "frames": list(getattr(session, "frames", ()))}), flush=True)
    else:
        print(f"kinverse view: {what} at {session.url} (Ctrl-C to stop)", flush=True)
        for note in session.notes:
            if note not in warned:
                print(f"  {note}", flush=True)
    if not args.no_browser:
        try:
            webbrowser.open(session.url)
        except webbrowser.Error:
            print("  (no browser found: open the URL yourself)", flush=True)
    session.wait()
    session.close()
    if not args.json:
        print("kinverse view: stopped", flush=True)
    return 0
