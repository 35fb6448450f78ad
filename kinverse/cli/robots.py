"""``kinverse robots``: the built-in robots, one robot's joints, limits and home pose, or the frames,
joints and mimic couplings of a URDF or MJCF file."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from kinverse.cli._common import add_command, finite_or_none, is_file, pose_fields, print_json, read_model
from kinverse.exceptions import ModelError
from kinverse.model import robots
from kinverse.model.tree import Model

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Add ``kinverse robots`` to the CLI's subcommands."""
    p = add_command(sub, "robots", "list the built-in robots, or show one's joints, limits and home pose",
                    "examples:\n  kinverse robots\n  kinverse robots puma560 --json\n"
                    "  kinverse robots my_robot.urdf      # frames, joints, mimic couplings\n"
                    "  kinverse robots scene.xml --json   # MJCF (needs the mjcf extra)", run)
    p.add_argument("name", nargs="?", help="a built-in robot, or a URDF (.urdf) or MJCF (.xml) file")
    p.add_argument("--floating", action="store_true", help="a file's root moves freely (six leading coordinates; "
                   "a URDF floating joint or an MJCF free joint at the root needs it)")
    p.add_argument("--file-root", metavar="FOLDER", help="MJCF: the folder its included, mesh and texture files "
                   "must lie inside (default: the model file's folder)")


def _table() -> list[dict[str, Any]]:
    rows = []
    for name in robots.names():
        robot = robots.load(name)
        info = robots.info(name)
        kinds = "".join("P" if k == "prismatic" else "R" for k in robot.joint_kinds)
        rows.append({"name": name, "dof": robot.dof, "joints": kinds, "description": info.description,
                     "source": info.source})
    return rows


def run(args: argparse.Namespace) -> int:
    """Print the list, or one robot; 0."""
    if args.name is None:
        rows = _table()
        if args.json:
            print_json(rows)
            return 0
        print(f"{'name':10s} {'dof':>3s}  {'joints':8s} source")
        for row in rows:
            print(f"{row['name']:10s} {row['dof']:3d}  {row['joints']:8s} {row['source'][:70]}")
        print("\nkinverse robots NAME shows a robot's joints, limits and home pose "
              "(R revolute, P prismatic)")
        return 0
    if is_file(args.name):
        try:
            model = read_model(args.name, args.floating, args.file_root)
        except ModelError as exc:
            if "floating=True" not in str(exc):
                raise
            raise type(exc)(f"{exc} (at the command line: --floating)") from None
        return _file(model, args.json)
    robot = robots.load(args.name)
    info = robots.info(args.name)
    home = np.asarray(robot.home, dtype=float)
    joints = [
        {"name": j.name, "kind": j.kind, "lower": finite_or_none(j.lower), "upper": finite_or_none(j.upper),
         "velocity": finite_or_none(j.velocity)}
        for j in robot.coordinates
    ]
    data = {"name": robot.name, "dof": robot.dof, "description": info.description, "source": info.source,
            "assumed": dict(info.assumed), "joints": joints, "home": home.tolist(),
            "home_pose": pose_fields(robot.fk(home))}
    if args.json:
        print_json(data)
        return 0
    print(f"{robot.name}: {info.description}\nsource: {info.source}")
    for key, value in info.assumed:
        print(f"  assumed {key}: {value}")
    print(f"{'joint':16s} {'kind':9s} {'lower':>10s} {'upper':>10s} {'velocity':>9s} {'home':>9s}")
    for j, h in zip(robot.coordinates, home):
        print(f"{j.name:16s} {j.kind:9s} {j.lower:10.4f} {j.upper:10.4f} {j.velocity:9.3f} {h:9.4f}")
    print("units: [rad] and [rad/s] for revolute joints, [m] and [m/s] for prismatic ones")
    tool = robot.fk(home)
    print(f"home tool position [m]: {np.array2string(tool[:3, 3], precision=4, suppress_small=True)}")
    return 0


def _file(model: Model, as_json: bool) -> int:
    """The whole tree of a URDF or MJCF file: coordinates, mimic couplings, locked joints, frames."""
    joints = [{"name": name, "lower": finite_or_none(lo), "upper": finite_or_none(hi),
               "velocity": finite_or_none(v)}
              for name, lo, hi, v in zip(model.joint_names, model.lower, model.upper, model.velocity_limits)]
    mimic = [{"joint": name, "source": source, "multiplier": m, "offset": o}
             for name, (source, m, o) in model.mimic.items()]
    data: dict[str, Any] = {"name": model.name, "source": model.description.source, "dof": model.dof, "joints": joints,
            "mimic": mimic, "locked": [{"joint": n, "value": v} for n, v in model.locked],
            "frames": list(model.frames)}
    if as_json:
        print_json(data)
        return 0
    print(f"{model.name} ({data['source']}): {model.dof} coordinates, {len(mimic)} mimic joints, "
          f"{len(model.locked)} locked, {len(model.frames)} frames")
    print(f"{'joint':28s} {'lower':>10s} {'upper':>10s} {'velocity':>9s}")
    for row in joints:
        cells = [f"{row[k]:10.4f}" if row[k] is not None else f"{'-':>10s}" for k in ("lower", "upper")]
        vel = f"{row['velocity']:9.3f}" if row["velocity"] is not None else f"{'-':>9s}"
        print(f"{row['name']:28s} {cells[0]} {cells[1]} {vel}")
    for coupling in mimic:
        print(f"mimic: {coupling['joint']} = {coupling['multiplier']:g} * {coupling['source']} + {coupling['offset']:g}")
    for row in data["locked"]:
        print(f"locked: {row['joint']} = {row['value']:g} (equal limits)")
    print("frames: " + ", ".join(model.frames))
    return 0
