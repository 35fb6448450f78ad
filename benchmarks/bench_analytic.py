"""Benchmark: the closed forms (kinverse.analytic) against the default LM solve, same targets, same run.

Run from the repository root:

    PYTHONPATH=. python benchmarks/bench_analytic.py [--quick] [--targets N]

Per robot (PUMA 560 from its DH table, UR5 from its URDF): N configurations uniform within
the limits (``default_rng(42)``), target = FK, start/reference ``robot.home``. Timed one call
at a time, rounds of LM, ``solve(method="analytic")`` and the prepared ``analytic.solver(robot)``
interleaved so machine load hits all alike; each figure is the median over all calls. Targets:
``solve(method="analytic")`` at most 0.1x the default ``solve`` median; all solutions in a few
microseconds per target, batched.
Writes ``benchmarks/results/analytic.md`` (``--quick``: prints only).
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

import numpy as np
from numba import njit

import kinverse
from kinverse import analytic, robots
from kinverse.solve.analytic import _kernels, _solver
from kinverse.solve.results import quick_result

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from _machine import machine_lines  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent
ROUNDS = 5


def per_call_times(fn, items) -> np.ndarray:
    """Wall-clock time [us] of each call fn(item)."""
    out = np.empty(len(items))
    clock = time.perf_counter
    for i, item in enumerate(items):
        start = clock()
        fn(item)
        out[i] = clock() - start
    return out * 1e6


@njit(nogil=True)
def _noop(plan, T, q0, rows, k):
    """A kernel of the entry's signature that does nothing but return (the floor's kernel)."""
    return 0, 0.0, 0.0


@njit(nogil=True)
def _kernel_loop(plan, targets, q0, rows):
    """The entry kernel over targets inside compiled code (its compute alone, no dispatch)."""
    for k in range(targets.shape[0]):
        _kernels.nearest_into(plan, targets[k], q0, rows, 0)
    return 0


def kernel_compute(prepared, targets, q0, repeats: int = ROUNDS) -> float:
    """Median over repeats of the entry kernel's time per target [us] inside a compiled loop."""
    rows = np.empty((1, 6))
    _kernel_loop(prepared._prep.plan, targets[:2], q0, rows)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        _kernel_loop(prepared._prep.plan, targets, q0, rows)
        times.append((time.perf_counter() - start) / len(targets) * 1e6)
    return float(np.median(times))


def per_target_batch(fn, targets, repeats: int = ROUNDS) -> float:
    """Median over repeats of the CPU time per target [us] of one batched call (one thread).

    CPU time, not wall clock: a call of milliseconds is preempted on a loaded machine, and
    its wall time then grows with the load while a 15 us single call mostly is not.
    """
    times = []
    for _ in range(repeats):
        start = time.process_time()
        fn(targets)
        times.append((time.process_time() - start) / len(targets) * 1e6)
    return float(np.median(times))


def bench(name: str, n_targets: int) -> dict[str, object]:
    robot = robots.load(name)
    rng = np.random.default_rng(42)
    qs = rng.uniform(robot.lower, robot.upper, (n_targets, robot.dof))
    targets = robot.fk(qs)
    q0 = np.array(robot.home)
    lm = lambda T: kinverse.solve(robot, T, q0)  # noqa: E731
    closed = lambda T: kinverse.solve(robot, T, q0, method="analytic")  # noqa: E731
    prepared = analytic.solver(robot)
    ready = lambda T: prepared(T, q0)  # noqa: E731
    for fn in (lm, closed, ready):  # compile / load the kernels
        fn(targets[0])
    # The floor: the prepared call with a kernel that only returns; the kernel alone from
    # Python (its dispatch included); the cheapest result.
    _noop.compile(_solver._SIGNATURE)
    entry, rows, k = _solver._entry, np.empty((64, 6)), 3
    kernel = lambda T: entry(prepared._prep.plan, T, q0, rows, k)  # noqa: E731
    result = lambda T: quick_result(q0, True, 0.0, 0.0, 0.0, "converged", "analytic", None)  # noqa: E731
    floor_times, solve_floor_times, kernel_times, result_times = [], [], [], []
    analytic.all_solutions_batch(robot, targets[:2])
    kinverse.solve_batch(robot, targets[:2], q0, method="analytic", workers=1)
    lm_times, an_times, ready_times = [], [], []
    chunks = np.array_split(np.arange(n_targets), ROUNDS)
    for chunk in chunks:  # interleaved rounds
        lm_times.append(per_call_times(lm, targets[chunk]))
        an_times.append(per_call_times(closed, targets[chunk]))
        ready_times.append(per_call_times(ready, targets[chunk]))
        _solver._entry = _noop
        try:
            floor_times.append(per_call_times(ready, targets[chunk]))
            solve_floor_times.append(per_call_times(closed, targets[chunk]))
        finally:
            _solver._entry = entry
        kernel_times.append(per_call_times(kernel, targets[chunk]))
        result_times.append(per_call_times(result, targets[chunk]))
    lm_t, an_t, ready_t = np.concatenate(lm_times), np.concatenate(an_times), np.concatenate(ready_times)
    agree = all(np.array_equal(prepared(T, q0).q, closed(T).q) for T in targets[: min(200, n_targets)])
    lm_ok = np.mean([kinverse.solve(robot, T, q0).success for T in targets[: min(200, n_targets)]])
    results = [kinverse.solve(robot, T, q0, method="analytic") for T in targets]
    an_ok = np.mean([r.success for r in results])
    worst = max(max(r.position_error for r in results if r.success), 0.0)
    classes = analytic.all_solutions_batch(robot, targets, within_limits=False)
    return {
        "robot": name,
        "source": {"puma560": "DH table", "ur5": "URDF"}[name],
        "dof": robot.dof,
        "N": n_targets,
        "lm median": float(np.median(lm_t)),
        "lm p90": float(np.percentile(lm_t, 90)),
        "analytic median": float(np.median(an_t)),
        "analytic p90": float(np.percentile(an_t, 90)),
        "ratio": float(np.median(an_t) / np.median(lm_t)),
        "solver median": float(np.median(ready_t)),
        "solver p90": float(np.percentile(ready_t, 90)),
        "solver ratio": float(np.median(ready_t) / np.median(lm_t)),
        "solver agrees": agree,
        "floor": float(np.median(np.concatenate(floor_times))),
        "solve floor": float(np.median(np.concatenate(solve_floor_times))),
        "kernel from python": float(np.median(np.concatenate(kernel_times))),
        "kernel compute": kernel_compute(prepared, targets, q0),
        "result": float(np.median(np.concatenate(result_times))),
        "lm success": float(lm_ok),
        "analytic success": float(an_ok),
        "worst position error": float(worst),
        "batch nearest": per_target_batch(
            lambda T: kinverse.solve_batch(robot, T, q0, method="analytic", workers=1), targets),
        "batch lm": per_target_batch(lambda T: kinverse.solve_batch(robot, T, q0, workers=1), targets[:200], 3),
        "all classes": per_target_batch(lambda T: analytic.all_solutions_batch(robot, T, within_limits=False), targets),
        "all within limits": per_target_batch(lambda T: analytic.all_solutions_batch(robot, T), targets),
        "mean classes": float(classes.count.mean()),
        "eight": float(np.mean(classes.count == 8)),
    }


def report(rows: list[dict[str, object]], command: str) -> str:
    lines = ["# Closed-form IK benchmark: kinverse.analytic against the default LM solve", "",
             f"- Command: `{command}` (from the repository root)"]
    lines += ["- " + line for line in machine_lines() if line]
    lines += [
        "- Protocol: N configurations uniform within the limits (`default_rng(42)`), target = FK, "
        "q0 = `robot.home`; `kinverse.solve(robot, T, q0)` (LM, defaults) and "
        "`kinverse.solve(robot, T, q0, method=\"analytic\")` and the prepared `analytic.solver(robot)(T, q0)` "
        "timed one call at a time (wall clock, "
        f"{ROUNDS} interleaved rounds, median over all calls); batched figures are the median of "
        f"{ROUNDS} calls on all N targets, CPU time (`time.process_time`) per target, one thread "
        "(LM batch on the first 200 targets). LM success measured on the first 200 targets.",
        "",
        "## Single solve (the target: analytic <= 0.1x LM)",
        "",
        "| robot | model | N | LM median us | LM p90 us | analytic median us | analytic p90 us | "
        "ratio analytic/LM | solver() median us | solver() p90 us | ratio solver()/LM | "
        "LM success | analytic success | worst analytic position error m | solver() = solve() |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['robot']} | {r['source']} | {r['N']} | {r['lm median']:.2f} | {r['lm p90']:.2f} | "
                     f"{r['analytic median']:.2f} | {r['analytic p90']:.2f} | {r['ratio']:.3f}x | "
                     f"{r['solver median']:.2f} | {r['solver p90']:.2f} | {r['solver ratio']:.3f}x | "
                     f"{100 * r['lm success']:.1f}% | {100 * r['analytic success']:.1f}% | "
                     f"{r['worst position error']:.1e} | {'yes' if r['solver agrees'] else 'NO'} |")
    lines += [
        "",
        "## Where the single call's time goes (medians, us)",
        "",
        "The floor is the prepared `solver(robot)(T, q0)` with its kernel replaced by one of the same "
        "signature that only returns: numba's dispatch of the five arguments and the Python around it "
        "(the row of q, the result). The solve() floor is `kinverse.solve(robot, T, q0, method=\"analytic\")` "
        "with the same kernel: the call the target names, before any compute. The kernel from Python adds "
        "its compute to the dispatch; in a compiled loop it is the compute alone. `quick_result` is the "
        "cheapest result object.",
        "",
        "| robot | solver() | floor: solver() with a kernel that only returns | floor / LM | "
        "solve() floor | solve() floor / LM | kernel from Python | kernel compute (compiled loop) | quick_result |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['robot']} | {r['solver median']:.2f} | {r['floor']:.2f} | "
                     f"{r['floor'] / r['lm median']:.3f}x | {r['solve floor']:.2f} | "
                     f"{r['solve floor'] / r['lm median']:.3f}x | {r['kernel from python']:.2f} | "
                     f"{r['kernel compute']:.2f} | {r['result']:.2f} |")
    lines += [
        "",
        "## Batched, per target (the target: all solutions in a few microseconds)",
        "",
        "| robot | solve_batch analytic us | solve_batch LM us | ratio | all classes us (within_limits=False) | "
        "all classes within limits us | mean classes | targets with 8 classes |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['robot']} | {r['batch nearest']:.2f} | {r['batch lm']:.2f} | "
                     f"{r['batch nearest'] / r['batch lm']:.3f}x | {r['all classes']:.2f} | "
                     f"{r['all within limits']:.2f} | {r['mean classes']:.2f} | {100 * r['eight']:.1f}% |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="200 targets; print, do not write the report")
    parser.add_argument("--targets", type=int, default=None, help="targets per robot (default 2000)")
    args = parser.parse_args(argv)
    n = args.targets or (200 if args.quick else 2000)
    rows = [bench(name, n) for name in ("puma560", "ur5")]
    command = ("PYTHONPATH=. python benchmarks/bench_analytic.py" + (" --quick" if args.quick else "")
               + (f" --targets {args.targets}" if args.targets else ""))
    text = report(rows, command)
    print(text)
    if not args.quick:
        (ROOT / "benchmarks" / "results" / "analytic.md").write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
