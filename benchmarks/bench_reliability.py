"""Reliability figures: time-budget overrun of every solver and loop, and the memory of a
1,000,000-target ``solve_batch`` (issue 7, part 4).

1. Overrun: ``solve(..., time_budget=1e-3)`` on unreachable targets (the budget always
   binds), for each method, and ``converge(..., time_budget=1e-3)`` for each controller;
   overrun = wall time of the call - budget, from ``perf_counter`` around the call. A failed
   solve's ``directions`` report is worked out on its first read: the rows "then reading
   ``.directions``" time the call and that read together, what the call itself took when it
   worked the report out before returning.
2. Memory: in a fresh subprocess per size, Panda pose targets f(q) for q uniform within
   the limits (``default_rng(5)``), ``solve_batch(robot, targets, seed=1, time_budget=5e-3)``;
   peak traced allocations during the call (``tracemalloc``) and the process's peak RSS
   (``resource.getrusage(RUSAGE_SELF).ru_maxrss``) before and after the call.

Run::

    python benchmarks/bench_reliability.py           # writes the report
    python benchmarks/bench_reliability.py --quick   # 20 calls, 100,000 targets

Writes ``benchmarks/results/reliability.md`` (not with ``--quick``).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

_MEMORY = """
import json, resource, sys, time, tracemalloc
import numpy as np
from kinverse import robots, solve_batch
N = int(sys.argv[1])
robot = robots.load("panda")
solve_batch(robot, robot.fk(robot.home)[None], seed=1)  # load the compiled kernels first
targets = robot.fk(np.random.default_rng(5).uniform(robot.lower, robot.upper, (N, robot.dof)))
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
tracemalloc.start()
start = time.perf_counter()
b = solve_batch(robot, targets, seed=1, time_budget=5e-3)
elapsed = time.perf_counter() - start
peak = tracemalloc.get_traced_memory()[1]
tracemalloc.stop()
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
out = sum(getattr(b, f).nbytes for f in ("q", "success", "position_error", "orientation_error", "iterations",
                                          "restarts", "reason", "time", "seeds"))
print(json.dumps({"N": N, "elapsed": elapsed, "traced_peak": peak, "outputs": out, "inputs": targets.nbytes,
                  "rss_before_kib": before, "rss_after_kib": after, "success": float(b.success_rate)}))
"""


def overruns(calls: int) -> list[dict]:
    from kinverse import DampedLeastSquares, JacobianTranspose, PseudoInverse, converge, robots, solve
    from kinverse.solve import METHODS

    robot = robots.load("panda")
    far = np.eye(4)
    far[:3, 3] = [3.0, 0.0, 0.5]
    rows = []
    # The closed forms run no iteration a budget could bind (and the Panda has none).
    for method in (m for m in METHODS if m != "analytic"):
        assert solve(robot, far, method=method, time_budget=1e-3).directions is not None  # warm-up (compilation)
        over, read = [], []
        for i in range(calls):
            target = far.copy()
            target[2, 3] = 0.5 + i / calls
            start = time.perf_counter()
            r = solve(robot, target, method=method, time_budget=1e-3, max_iterations=10**9,
                      max_restarts=10**6, seed=i)
            returned = time.perf_counter()
            assert r.directions is not None  # worked out on this first read
            over.append(returned - start - 1e-3)
            read.append(time.perf_counter() - start - 1e-3)
            assert r.reason == "time_budget", r.reason
        rows.append({"call": f"solve method={method}", **_stats(over)})
        rows.append({"call": f"solve method={method}, then reading `.directions`", **_stats(read)})
    for name, law in (("JacobianTranspose(0.1)", JacobianTranspose(0.1)), ("PseudoInverse(0.5)", PseudoInverse(0.5)),
                      ("DampedLeastSquares(0.5)", DampedLeastSquares(0.5))):
        converge(robot, far, robot.home, law, time_budget=1e-3, max_iterations=10**7, divergence=1e6)
        over = []
        for _ in range(calls):
            start = time.perf_counter()
            run = converge(robot, far, robot.home, law, time_budget=1e-3, max_iterations=10**7, divergence=1e6)
            over.append(time.perf_counter() - start - 1e-3)
            assert run.status == "time_budget", run.status
        rows.append({"call": f"converge {name}", **_stats(over)})
    return rows


def _stats(over: list[float]) -> dict:
    a = np.array(over) * 1e3
    return {"calls": a.size, "median_ms": float(np.median(a)), "p99_ms": float(np.percentile(a, 99)),
            "max_ms": float(a.max())}


def memory(N: int) -> dict:
    out = subprocess.run([sys.executable, "-c", _MEMORY, str(N)], capture_output=True, text=True, check=True,
                         cwd=HERE.parent)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="20 calls, 100,000 targets, no report")
    args = parser.parse_args()
    calls = 20 if args.quick else 200
    sizes = [100_000] if args.quick else [100_000, 1_000_000]
    lines: list[str] = []

    def emit(text: str = "") -> None:
        print(text, flush=True)
        lines.append(text)

    from _machine import machine_lines

    emit("# Reliability: time-budget overrun and batch memory")
    emit()
    lines.extend(machine_lines())
    print("\n".join(machine_lines()))
    emit()
    emit("Command: `python benchmarks/bench_reliability.py`")
    emit()
    emit(f"## Time-budget overrun (budget 1 ms, unreachable Panda target, {calls} calls each)")
    emit()
    emit("| call | calls | median overrun ms | p99 overrun ms | max overrun ms |")
    emit("|---|---|---|---|---|")
    for r in overruns(calls):
        emit(f"| {r['call']} | {r['calls']} | {r['median_ms']:.3f} | {r['p99_ms']:.3f} | {r['max_ms']:.3f} |")
    emit()
    emit("A failed solve works its `directions` report out on the first read of it: each row \"then reading "
         "`.directions`\" is the same calls timed up to the end of that read, which is what the call itself "
         "took when it worked the report out before returning.")
    emit()
    emit("## Memory of solve_batch (Panda, pose targets, time_budget 5 ms per target)")
    emit()
    emit("| targets | time s | success | traced peak MB | returned arrays MB | targets MB | "
         "peak RSS before MB | peak RSS after MB |")
    emit("|---|---|---|---|---|---|---|---|")
    results = [memory(N) for N in sizes]
    for m in results:
        emit(f"| {m['N']:,} | {m['elapsed']:.1f} | {100 * m['success']:.3f} % | {m['traced_peak'] / 2**20:.1f} | "
             f"{m['outputs'] / 2**20:.1f} | {m['inputs'] / 2**20:.1f} | {m['rss_before_kib'] / 1024:.0f} | "
             f"{m['rss_after_kib'] / 1024:.0f} |")
    emit()
    for m in results:
        extra = m["traced_peak"] - m["outputs"]
        emit(f"- {m['N']:,} targets: allocations beyond the returned arrays {extra / 2**20:.1f} MB "
             f"({extra / m['N']:.0f} bytes per target: the (N, 6) stats rows the result columns are cut from, "
             "and per-chunk scratch); the RSS peak rose by "
             f"{(m['rss_after_kib'] - m['rss_before_kib']) / 1024:.0f} MB during the call.")
    if not args.quick:
        (HERE / "results" / "reliability.md").write_text("\n".join(lines) + "\n")
        print(f"wrote {HERE / 'results' / 'reliability.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
