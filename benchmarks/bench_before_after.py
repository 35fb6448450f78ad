"""Serial-chain speed against an earlier commit, side by side, on the public API both share.

Run from the repository root:

    python benchmarks/bench_before_after.py [--before 43fe765] [--rounds 6]

The earlier commit is exported with ``git archive`` into a temporary folder (numba caches
there are its own). Each round runs one child process per tree, in the order
before/after/after/before/... so that a drift in the machine's load falls on both sides
alike; each figure is the best over the rounds, and each ratio is after / before of those
bests. The child (this file with ``--child``) touches only names that exist in both trees:
``robots.load``, ``Robot.fk``/``jacobian``, ``ClosedLoop.step``, ``track``, ``converge``,
``solve`` and ``trajectories.circle``. Writes ``benchmarks/results/before_after.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
import timeit
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _best_us(fn, number: int, repeat: int) -> float:
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6


def child() -> dict[str, float]:
    """Figures of the tree on PYTHONPATH (microseconds unless the label says ms)."""
    import numpy as np

    import kinverse as kv
    from kinverse import robots
    from kinverse import trajectories as tr

    out: dict[str, float] = {}
    panda = robots.load("panda")
    q = np.array([0.1, -0.3, 0.2, -1.8, 0.1, 1.6, 0.3])
    for name in ("panda", "puma560"):
        robot = robots.load(name)
        qq = robot.home + 0.1
        robot.fk(qq), robot.jacobian(qq)
        out[f"{name} fk [us]"] = _best_us(lambda r=robot, x=qq: r.fk(x), 20000, 5)
        out[f"{name} jacobian [us]"] = _best_us(lambda r=robot, x=qq: r.jacobian(x), 20000, 5)
    T_d = panda.fk(q + 0.01)
    laws = (("robust transpose, position", kv.JacobianTranspose(5.0, robust=True), kv.Task.position()),
            ("robust transpose, pose", kv.JacobianTranspose(5.0, robust=True), kv.Task.pose()),
            ("transpose, pose", kv.JacobianTranspose(5.0), kv.Task.pose()),
            ("pseudo-inverse, pose", kv.PseudoInverse(5.0), kv.Task.pose()),
            ("damped least squares, pose", kv.DampedLeastSquares(5.0, damping=1e-3), kv.Task.pose()))
    for label, law, task in laws:
        loop = kv.ClosedLoop(panda, law, task, dt=1e-3)
        loop.step(q, T_d)
        out[f"panda ClosedLoop.step {label} [us]"] = _best_us(lambda lp=loop: lp.step(q, T_d), 20000, 5)
    T0 = panda.fk(panda.home)
    traj = tr.circle(T0[:3, 3] - [0.1, 0.0, 0.0], 0.1, [0, 0, 1], 9.999, 1e-3, orientation=T0[:3, :3])
    for label, law, task in laws[:2] + laws[3:4]:
        kv.track(panda, traj, panda.home, law, task=task)
        out[f"panda track 10,000 steps, {label} [ms]"] = _best_us(
            lambda lw=law, tk=task: kv.track(panda, traj, panda.home, lw, task=tk), 3, 3) / 1e3
    target = panda.fk(panda.home + 0.2)
    law = kv.JacobianTranspose(0.5, robust=True)
    kv.converge(panda, target, panda.home, law, tolerance=1e-6, max_iterations=5000)
    out["panda converge robust transpose, position [us]"] = _best_us(
        lambda: kv.converge(panda, target, panda.home, law, tolerance=1e-6, max_iterations=5000), 30, 3)
    for name in ("panda", "puma560", "ur5"):
        robot = robots.load(name)
        rng = np.random.default_rng(1)
        lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
        hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
        targets = robot.fk(rng.uniform(lo, hi, (200, robot.dof)))
        kv.solve(robot, targets[0])
        times = []
        for T in targets:
            times.append(_best_us(lambda r=robot, x=T: kv.solve(r, x), 1, 3))
        out[f"{name} solve (lm) median over 200 FK targets [us]"] = float(np.median(times))
    return out


def _export(ref: str, into: Path) -> Path:
    tar = into / "tree.tar"
    subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", "-o", str(tar), ref, "kinverse"], check=True)
    with tarfile.open(tar) as archive:
        archive.extractall(into / "tree", filter="data")
    return into / "tree"


def _run(tree: Path) -> dict[str, float]:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    out = subprocess.run([sys.executable, __file__, "--child"], env=env, capture_output=True, text=True,
                         check=True, cwd=tree).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", default="43fe765", help="the earlier commit (default: 43fe765)")
    parser.add_argument("--rounds", type=int, default=6, help="rounds, an even number (default 6)")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(child()))
        return
    sys.path.insert(0, str(ROOT / "benchmarks"))
    sys.path.insert(0, str(ROOT))
    from _machine import machine_lines

    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True, check=True).stdout.strip()
    with tempfile.TemporaryDirectory() as tmp:
        before = _export(args.before, Path(tmp))
        trees = {"before": before, "after": ROOT}
        for tree in trees.values():
            _run(tree)  # compile both numba caches before timing
        runs: dict[str, list[dict[str, float]]] = {"before": [], "after": []}
        for r in range(args.rounds):
            order = ("before", "after") if r % 2 == 0 else ("after", "before")
            for side in order:
                runs[side].append(_run(trees[side]))
                print(f"round {r + 1}/{args.rounds} {side} done", file=sys.stderr)
    best = {side: {k: min(run[k] for run in rs) for k in rs[0]} for side, rs in runs.items()}
    lines = ["# Serial chains: this commit against an earlier one", "", *machine_lines(),
             f"Command: `python benchmarks/bench_before_after.py --before {args.before} --rounds {args.rounds}`; "
             f"before = {args.before}, after = {head}. Each figure is the best of {args.rounds} child runs "
             "alternating before/after (each run itself best-of-repeats).", "",
             "| measurement | before | after | after / before |", "|---|---|---|---|"]
    for key, b in best["before"].items():
        a = best["after"][key]
        lines.append(f"| {key} | {b:.2f} | {a:.2f} | {a / b:.2f} |")
    text = "\n".join(lines) + "\n"
    (ROOT / "benchmarks" / "results" / "before_after.md").write_text(text, encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
