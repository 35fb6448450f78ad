"""The closed forms on every six-joint chain of robot files nobody here wrote.

Run from the repository root (the peers' packages where they are installed):

    PYTHONPATH=. python benchmarks/sweep_analytic.py [--targets 30]

For each URDF of example-robot-data (a test dependency) and, where pybullet is installed,
pybullet_data, every root-to-leaf chain with six moving joints is built with
``Robot.from_urdf(file, tip_link=leaf)``. A chain with a structure (``analytic.geometry``,
from its base or read from its tool) is then checked at ``--targets`` configurations uniform
within its limits (unlimited joints in [-3, 3] rad): every closed-form solution by the
robot's own forward kinematics, the configuration the target came from among them (modulo
2 pi), and ``solve(method="analytic")`` successful. A chain without one must be refused
with ``SolverError``. Writes ``benchmarks/results/sweep_analytic.md``.
"""

from __future__ import annotations

import argparse
import collections
import glob
import importlib.metadata
import pathlib
import sys

import numpy as np

import kinverse
from kinverse import Robot, SolverError, analytic
from kinverse.exceptions import KinverseError
from kinverse.model.urdf import read_urdf

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from _machine import machine_lines  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent


def _sources() -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    try:
        dist = importlib.metadata.distribution("example-robot-data")
        out["example-robot-data"] = sorted(str(dist.locate_file(f)) for f in dist.files or ()
                                           if str(f).endswith(".urdf"))
    except importlib.metadata.PackageNotFoundError:
        print("example-robot-data is not installed: skipped", file=sys.stderr)
    try:
        import pybullet_data
        out["pybullet_data"] = sorted(glob.glob(pybullet_data.getDataPath() + "/**/*.urdf", recursive=True))
    except ImportError:
        print("pybullet is not installed: pybullet_data skipped", file=sys.stderr)
    return out


def _chains(path: str) -> list[tuple[str, Robot]]:
    try:
        description = read_urdf(path)
        leaves = description.leaves(description.root())
    except KinverseError:
        return []
    chains, seen = [], set()
    for leaf in leaves:
        try:
            robot = Robot.from_urdf(path, tip_link=leaf)
        except KinverseError:
            continue
        if robot.dof == 6 and robot.joint_names not in seen:
            seen.add(robot.joint_names)
            chains.append((leaf, robot))
    return chains


def _check(robot: Robot, rng: np.random.Generator, targets: int) -> tuple[int, float]:
    """(failures, largest FK error [m or rad-ish, max abs of the 4x4 difference])."""
    lower, upper = np.maximum(robot.lower, -3.0), np.minimum(robot.upper, 3.0)
    failures, worst = 0, 0.0
    for q in rng.uniform(lower, upper, (targets, 6)):
        T = robot.fk(q)
        found = analytic.all_solutions(robot, T, within_limits=False)
        if not len(found):
            failures += 1
            continue
        worst = max(worst, float(np.abs(robot.fk(found) - T).max()))
        d = np.abs((found - q + np.pi) % (2 * np.pi) - np.pi)
        d[:, robot.prismatic] = np.abs(found - q)[:, robot.prismatic]
        if d.max(axis=1).min() > 1e-8 or not kinverse.solve(robot, T, method="analytic").success:
            failures += 1
    return failures, worst


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=30, help="configurations per chain (default 30)")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(0)
    rows, found = [], collections.Counter()
    for source, files in _sources().items():
        stats = collections.Counter()
        worst = 0.0
        for path in files:
            for leaf, robot in _chains(path):
                stats["chains"] += 1
                try:
                    geo = analytic.geometry(robot)
                except SolverError:
                    stats["refused"] += 1
                    continue
                failures, err = _check(robot, rng, args.targets)
                worst = max(worst, err)
                stats["solved"] += 1
                stats["failures"] += failures
                stats["targets"] += args.targets
                found[f"{geo.kind}{' (read from the tool)' if geo.reversed else ''}"] += 1
                if failures:
                    print(f"FAILED {path} -> {leaf}: {failures} of {args.targets}", file=sys.stderr)
        rows.append((source, len(files), stats, worst))
        print(f"{source}: {dict(stats)}, worst FK error {worst:.1e}", file=sys.stderr)
    lines = ["# The closed forms on robot files nobody here wrote (`benchmarks/sweep_analytic.py`)", "",
             *("- " + line for line in machine_lines() if line),
             f"- Command: `PYTHONPATH=. python benchmarks/sweep_analytic.py --targets {args.targets}`", "",
             "| source | URDF files | six-joint chains | with a closed form | refused (SolverError) | targets "
             "| failures | largest FK error of a solution |", "|---|---|---|---|---|---|---|---|"]
    for source, n_files, s, worst in rows:
        lines.append(f"| {source} | {n_files} | {s['chains']} | {s['solved']} | {s['refused']} | {s['targets']} "
                     f"| {s['failures']} | {worst:.1e} |")
    lines += ["", "Structures found: " + ", ".join(f"{k}: {v}" for k, v in sorted(found.items())) + ".", "",
              "A failure is a target whose solutions miss the configuration it came from, or whose "
              "`solve(method=\"analytic\")` does not succeed."]
    text = "\n".join(lines) + "\n"
    (ROOT / "benchmarks" / "results" / "sweep_analytic.md").write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
