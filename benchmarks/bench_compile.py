"""Cold-cache compile time of a few commands: this commit against an earlier one, side by side.

Run from the repository root:

    python benchmarks/bench_compile.py [--before 43fe765] [--only fk solve ...] [--out compile.md]

Each command runs in a child process with an empty kernel cache (a fresh temporary folder:
``KINVERSE_CACHE_DIR`` for this tree, ``NUMBA_CACHE_DIR`` for both, so the earlier tree,
which keeps its caches beside its sources, starts empty too), then once more with that
cache filled. The cold run's wall time minus the warm run's is the compile (and cache
write) time a first run pays. The earlier commit is exported with ``git archive`` as in
``bench_before_after.py``; the two trees alternate per command. Writes
``benchmarks/results/compile.md``.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

_SETUP = ("import numpy as np; import kinverse as kv; from kinverse import robots; "
          "p = robots.load('panda'); q = p.home + 0.1; ")
#: label -> Python code run by ``python -c`` (names both trees share).
COMMANDS = {
    "import": "import kinverse",
    "fk": _SETUP + "p.fk(q)",
    "solve": _SETUP + "kv.solve(p, p.fk(q))",
    "step": _SETUP + "kv.ClosedLoop(p, kv.JacobianTranspose(5.0, robust=True)).step(q, p.fk(q))",
    "track": _SETUP + ("from kinverse import trajectories as tr; T0 = p.fk(p.home); "
                       "traj = tr.circle(T0[:3, 3], 0.05, [0, 0, 1], 1.0, 1e-3); "
                       "kv.track(p, traj, p.home, kv.JacobianTranspose(5.0, robust=True))"),
    "track pinv, pose": _SETUP + ("from kinverse import trajectories as tr; T0 = p.fk(p.home); "
                                  "traj = tr.circle(T0[:3, 3], 0.05, [0, 0, 1], 1.0, 1e-3, orientation=T0[:3, :3]); "
                                  "kv.track(p, traj, p.home, kv.PseudoInverse(5.0), task=kv.Task.pose())"),
    "solve analytic": ("import numpy as np; import kinverse as kv; from kinverse import robots; "
                       "r = robots.load('puma560'); kv.solve(r, r.fk(r.home + 0.1), method='analytic')"),
    "paper": None,  # the CLI, below
}


def _argv(label: str, out: Path) -> list[str]:
    code = COMMANDS[label]
    if code is None:
        return [sys.executable, "-m", "kinverse", "paper", "--out", str(out), "--force"]
    return [sys.executable, "-c", code]


def _time(tree: Path, label: str, cache: Path, work: Path) -> tuple[float, float]:
    """(wall, CPU) seconds of one child run of ``label`` on ``tree`` with kernel cache ``cache``."""
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "KINVERSE_CACHE_DIR")}
    env.update(PYTHONPATH=str(tree), NUMBA_CACHE_DIR=str(cache), KINVERSE_CACHE_DIR=str(cache), MPLBACKEND="Agg")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run(_argv(label, work / "out"), env=env, cwd=work, check=True, capture_output=True)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _export(ref: str, into: Path) -> Path:
    tar = into / "tree.tar"
    subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", "-o", str(tar), ref, "kinverse"], check=True)
    with tarfile.open(tar) as archive:
        archive.extractall(into / "tree", filter="data")
    return into / "tree"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", default="43fe765", help="the earlier commit (default: 43fe765)")
    parser.add_argument("--only", nargs="+", choices=list(COMMANDS), help="measure only these commands")
    parser.add_argument("--out", default="compile.md", help="report file in benchmarks/results (default compile.md)")
    args = parser.parse_args()
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from _machine import machine_lines

    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True, check=True).stdout.strip()
    labels = args.only or list(COMMANDS)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        trees = {"before": _export(args.before, Path(tmp)), "after": ROOT}
        for i, label in enumerate(labels):
            figures = {}
            for side in (("before", "after") if i % 2 == 0 else ("after", "before")):
                with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as work:
                    cold = _time(trees[side], label, Path(cache), Path(work))
                    warm = _time(trees[side], label, Path(cache), Path(work))
                figures[side] = (cold, warm)
                print(f"{label} {side}: cold {cold[0]:.1f} s, warm {warm[0]:.1f} s", file=sys.stderr)
            rows.append((label, figures))
    lines = ["# Cold-cache compile time: this commit against an earlier one", "", *machine_lines(),
             f"Command: `python benchmarks/bench_compile.py --before {args.before}"
             f"{' --only ' + ' '.join(repr(x) for x in labels) if args.only else ''}"
             f"{' --out ' + args.out if args.out != 'compile.md' else ''}`; before = {args.before}, "
             f"after = {head}. Each command runs in a child process with an empty kernel cache (cold), then again "
             "with the cache it wrote (warm); compile = cold - warm wall time. One run each: on a shared machine "
             "compare the ratios.", "",
             "| command | before cold [s] | before compile [s] | after cold [s] | after compile [s] "
             "| after / before (compile) | after cold CPU [s] |", "|---|---|---|---|---|---|---|"]
    for label, f in rows:
        (bc, bw), (ac, aw) = f["before"], f["after"]
        b_comp, a_comp = bc[0] - bw[0], ac[0] - aw[0]
        ratio = f"{a_comp / b_comp:.2f}" if b_comp > 0.05 else "-"
        lines.append(f"| {label} | {bc[0]:.1f} | {b_comp:.1f} | {ac[0]:.1f} | {a_comp:.1f} | {ratio} | {ac[1]:.1f} |")
    text = "\n".join(lines) + "\n"
    (ROOT / "benchmarks" / "results" / args.out).write_text(text, encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
