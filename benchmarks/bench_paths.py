"""Joint paths and closest-to-seed solves: solve_path vs solving every sample, and max_jump vs no bound.

Paths: a smooth joint path q(s) (a different sine per joint, 1,000 samples) within the
limits of Panda and UR5 (and the PUMA 560 through its wrist singularity), turned into tool
poses by FK; a continuous joint path therefore exists. ``solve_path(robot, poses, q[0])``
is timed against solving every sample with ``solve`` (a) from the home configuration and
(b) seeded with the previous sample's solution, and the branch flips are counted: a step
between consecutive samples larger than 0.2 rad (the default ``max_step``) or a sample
farther than 1e-3 rad from the source path's branch.

Closest to the seed: targets from configurations uniform within the limits, q0 the source
configuration plus N(0, 0.1 rad) noise (clipped to the limits); ``solve(robot, T, q0,
max_jump=0.3)`` against ``solve(robot, T, q0)``; median and p99 per call.

    PYTHONPATH=. python benchmarks/bench_paths.py            # writes benchmarks/results/paths.md
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _machine import machine_lines

from kinverse import robots, solve, solve_path


def source_path(robot, N, rng):
    lo, hi = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    q0 = 0.5 * (lo + hi) + rng.uniform(-0.3, 0.3, robot.dof)
    s = np.linspace(0.0, 2.0 * np.pi, N)[:, None]
    return np.clip(q0 + 0.5 * np.sin(s * rng.uniform(0.5, 1.5, robot.dof) + rng.uniform(0, 1, robot.dof)),
                   robot.lower, robot.upper)


def flips(Q, source, bound=0.2):
    steps = np.abs(np.diff(Q, axis=0)).max(axis=1)
    return int((steps > bound).sum()), float(np.abs(Q - source).max())


def path_rows(emit, N):
    emit("## solve_path vs solving each sample")
    emit()
    emit(f"{N} samples per path. Times [ms] for the whole path (best of 3). Flips: steps > 0.2 rad between "
         "consecutive samples; deviation: max |q - q_source| [rad] (the branch followed; a redundant arm may "
         "drift along its self-motion without a flip).")
    emit()
    emit("| robot | method | time ms | per sample us | ratio to solve_path | flips | deviation | breaks |")
    emit("|---|---|---|---|---|---|---|---|")
    for name in ("panda", "ur5", "puma560"):
        robot = robots.load(name)
        rng = np.random.default_rng(11)
        if name == "puma560":  # a straight joint line through q5 = 0, the wrist singularity
            qa = np.array([0.3, -0.6, 0.4, 0.5, 0.4, -0.3])
            qb = np.array([0.6, -0.3, 0.2, 0.5, -0.4, -0.3])
            Q = qa + np.linspace(0.0, 1.0, N)[:, None] * (qb - qa)
        else:
            Q = source_path(robot, N, rng)
        T = robot.fk(Q)
        solve_path(robot, T[:20], Q[0])
        best = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            result = solve_path(robot, T, Q[0])
            best = min(best, time.perf_counter() - t0)
        f, dev = flips(result.q, Q)
        rows = [("solve_path (max_step 0.2)", best, f, dev, len(result.breaks))]
        t0 = time.perf_counter()
        home = np.array([solve(robot, T[k], seed=k).q for k in range(N)])
        rows.append(("solve per sample from home", time.perf_counter() - t0, *flips(home, Q), "–"))
        t0 = time.perf_counter()
        warm = np.empty_like(Q)
        q = Q[0]
        for k in range(N):
            q = solve(robot, T[k], q, seed=k).q
            warm[k] = q
        rows.append(("solve per sample from the previous solution", time.perf_counter() - t0, *flips(warm, Q), "–"))
        rand = np.random.default_rng(0).uniform(np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi),
                                                Q.shape)
        t0 = time.perf_counter()
        random_seeded = np.array([solve(robot, T[k], rand[k], seed=k).q for k in range(N)])
        rows.append(("solve per sample from random seeds", time.perf_counter() - t0, *flips(random_seeded, Q), "–"))
        for label, secs, f, dev, nb in rows:
            emit(f"| {name} | {label} | {secs * 1e3:.1f} | {secs / N * 1e6:.1f} | {secs / best:.2f} | {f} | "
                 f"{dev:.2g} | {nb} |")
    emit()


def jump_rows(emit, N):
    emit("## Closest to the seed: solve(..., max_jump=0.3) vs solve(...)")
    emit()
    emit("| robot | call | success | median us | p99 us | ratio of medians | worst |q - q0| |")
    emit("|---|---|---|---|---|---|---|")
    for name in ("panda", "iiwa14", "ur5", "puma560", "stanford"):
        robot = robots.load(name)
        rng = np.random.default_rng(42)
        lo, hi = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
        Q = rng.uniform(lo, hi, (N, robot.dof))
        ref = np.clip(Q + rng.normal(0.0, 0.1, Q.shape), robot.lower, robot.upper)
        T = robot.fk(Q)
        for k in range(5):
            solve(robot, T[k], ref[k], max_jump=0.3)
        out = {}
        for label, kwargs in (("solve(robot, T, q0)", {}), ("solve(robot, T, q0, max_jump=0.3)", {"max_jump": 0.3})):
            times, ok, worst = np.empty(N), 0, 0.0
            for k in range(N):
                t0 = time.perf_counter()
                r = solve(robot, T[k], ref[k], seed=k, **kwargs)
                times[k] = time.perf_counter() - t0
                ok += r.success
                worst = max(worst, float(np.abs(r.q - ref[k]).max()))
            out[label] = (ok, times * 1e6, worst)
        base = np.median(out["solve(robot, T, q0)"][1])
        for label, (ok, times, worst) in out.items():
            emit(f"| {name} | `{label}` | {100 * ok / N:.1f}% | {np.median(times):.1f} | "
                 f"{np.percentile(times, 99):.1f} | {np.median(times) / base:.2f} | {worst:.3f} |")
    emit()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=1000)
    parser.add_argument("--targets", type=int, default=1000)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "paths.md"))
    args = parser.parse_args(argv)
    lines = []

    def emit(text=""):
        print(text, flush=True)
        lines.append(text)

    emit("# Joint paths and closest-to-seed solves")
    emit()
    emit(f"- Command: `PYTHONPATH=. python benchmarks/bench_paths.py --samples {args.samples} "
         f"--targets {args.targets}` (from the repository root)")
    for line in machine_lines([]):
        if line:
            emit(f"- {line}")
    emit()
    path_rows(emit, args.samples)
    jump_rows(emit, args.targets)
    Path(args.out).write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
