"""Benchmark: reachability-map throughput on 1 and 2 local Dask workers, and a cluster estimate.

Computes one Panda pose map (default region: the robot's bounding reach; K super-Fibonacci
orientations per voxel) in this process on one thread, then on a
``dask.distributed.LocalCluster`` of 1 and of 2 single-threaded worker processes (started
and warmed up before the clock starts), and checks that the three maps are identical. It
reports (voxel, orientation) problems per second, the speed-up of 2 workers over 1, the
per-chunk cost and Dask's per-chunk overhead, and from them estimates the cost of a
10-million-problem map on clusters of several sizes. Writes ``benchmarks/results/reach.md``
(not with ``--quick``).

Run:  python benchmarks/bench_reach.py [--quick]
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import pathlib
import sys
import time

import numpy as np

from kinverse import robots
from kinverse.reach import reachability

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from _machine import machine_lines

HERE = pathlib.Path(__file__).parent


def _process_cpu():
    import psutil

    t = psutil.Process().cpu_times()
    return t.user + t.system


def _warm() -> None:
    reachability(robots.load("panda"), mode="pose", voxel=0.5, orientations=4, scheduler="in-process", workers=1)


def _spin(n: int) -> int:
    total = 0
    for i in range(n):
        total += i * i % 7
    return total


def free_cores(n: int = 3_000_000) -> float:
    """Speed-up of a pure-Python CPU loop run in 2 processes at once over 1: what the machine
    offers right now (2.0 on two idle cores)."""
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(2) as pool:
        list(pool.map(_spin, [1000, 1000]))
        start = time.perf_counter()
        pool.submit(_spin, n).result()
        one = time.perf_counter() - start
        start = time.perf_counter()
        list(pool.map(_spin, [n, n]))
        two = time.perf_counter() - start
    return 2 * one / two


def run_map(robot, settings, scheduler, client=None, **extra):
    """(map, wall seconds, CPU seconds of the processes doing the work)."""
    # In process with one thread the chunks run in this thread (the clusters' schedulers
    # run on other threads of this process); on a cluster, the workers' whole processes.
    cpu = (lambda: sum(client.run(_process_cpu).values())) if client is not None else time.thread_time
    c0 = cpu()
    start = time.perf_counter()
    m = reachability(robot, **settings, scheduler=scheduler, **extra)
    wall = time.perf_counter() - start
    return m, wall, cpu() - c0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a smaller map (for a smoke run)")
    parser.add_argument("--repeats", type=int, default=2, help="runs per configuration; the best is kept")
    args = parser.parse_args(argv)
    from distributed import Client, LocalCluster

    robot = robots.load("panda")
    voxel = 0.25 if args.quick else 0.125
    settings = {"mode": "pose", "voxel": voxel, "orientations": 16}

    _warm()  # compile / load the kernels
    names = ["in-process, 1 thread", "LocalCluster, 1 worker process", "LocalCluster, 2 worker processes"]
    results: dict = {}
    maps = {}
    load_before = os.getloadavg()
    calibration = []
    with contextlib.ExitStack() as stack:
        clients = {}
        for n in (1, 2):
            cluster = stack.enter_context(LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                                       dashboard_address=None, silence_logs=logging.ERROR))
            start = time.perf_counter()
            clients[n] = stack.enter_context(Client(cluster.scheduler_address))
            connect = time.perf_counter() - start
            clients[n].run(_warm)  # every worker loads the compiled kernels before the clock starts
        # Interleaved repeats, so that the three engines see the same share of the shared machine.
        per_repeat = []
        for _ in range(args.repeats):
            calibration.append(free_cores())
            walls = []
            for name, n in zip(names, (0, 1, 2)):
                if n == 0:
                    m, t, cpu = run_map(robot, settings, "in-process", workers=1)
                else:
                    m, t, cpu = run_map(robot, settings, clients[n], client=clients[n])
                if name not in results or t < results[name][0]:
                    results[name] = (t, cpu, max(n, 1))
                maps[name] = m
                walls.append(t)
            per_repeat.append((calibration[-1], *walls))
        calibration.append(free_cores())
    load_after = os.getloadavg()

    reference = maps["in-process, 1 thread"]
    identical = all(np.array_equal(reference.count, m.count)
                    and np.array_equal(reference.manipulability, m.manipulability)
                    and np.array_equal(reference.joint_margin, m.joint_margin) for m in maps.values())
    problems = reference.grid.size * reference.orientations
    solver = reference.settings["solver"]
    outside = reference.summary()["voxels_outside_sure_reach"]
    chunks = reference.chunks
    t1 = results["LocalCluster, 1 worker process"][0]
    t2 = results["LocalCluster, 2 worker processes"][0]
    speedup = t1 / t2
    cpu0 = results["in-process, 1 thread"][1]
    cpu1 = results["LocalCluster, 1 worker process"][1]
    cpu2 = results["LocalCluster, 2 worker processes"][1]
    # CPU, not wall time, for the cost model: wall time on this shared machine includes
    # waiting for a core, which a cluster's own cores would not.
    per_problem = cpu0 / problems  # core-seconds per problem, solving and reducing
    per_chunk = cpu0 / chunks
    overhead = max(0.0, cpu1 - cpu0) / chunks  # a worker's extra CPU per chunk (Dask, transfers)
    wall_per_chunk = float(np.mean(maps["in-process, 1 thread"].chunk_seconds))

    lines = ["# Reachability maps: throughput on local Dask workers", ""]
    lines += machine_lines(["dask", "distributed", "zarr"])
    lines += [
        f"Command: `python benchmarks/bench_reach.py{' --quick' if args.quick else ''}`",
        "",
        f"Map: Panda, pose mode, default region {np.round(reference.grid.lower, 3).tolist()} .. "
        f"{np.round(reference.grid.upper, 3).tolist()} m, voxel {voxel} m, grid {reference.grid.shape} = "
        f"{reference.grid.size} voxels x {reference.orientations} orientations = {problems} problems in "
        f"{chunks} chunks of {reference.settings['chunk_voxels']} voxels; solver LM, max_restarts "
        f"{solver['max_restarts']}, max_iterations {solver['max_iterations']}. "
        f"Reached: {int(reference.count.sum())} problems "
        f"({reference.count.sum() / problems:.1%}); {outside} voxels ({outside / reference.grid.size:.0%}) lie "
        "beyond the sure-reach sphere and are answered without IK (they count in problems / s); the "
        "other unreachable problems spend their whole budget and dominate the cost.",
        f"Wall-clock time of the reachability() call, best of {args.repeats}; clusters started, a client "
        f"connected (last connect {connect:.2f} s, not counted) and the workers warmed up before timing. "
        "Load average (1, 5, 15 min) before "
        f"{tuple(round(x, 2) for x in load_before)}, after {tuple(round(x, 2) for x in load_after)} "
        "(the machine is shared with other jobs). Cores actually free: a pure-Python loop in 2 processes "
        f"ran {', '.join(f'{c:.2f}x' for c in calibration)} as fast as in 1 (before each repeat and at the "
        "end; 2.00 on two idle cores). Repeats interleave the three engines.",
        "",
        "CPU = user + system time of what ran the chunks: the worker processes (with their event loop "
        "and profiler threads, so a little above the chunks' own), or this thread in process; "
        "occupancy = CPU / (wall x workers), about the share of the time each worker had a core.",
        "",
        "| engine | wall [s] | problems / s | speed-up vs 1 worker | CPU [s] | occupancy |",
        "|---|---|---|---|---|---|",
    ]
    for name, (t, cpu, n) in results.items():
        ratio = f"{t1 / t:.2f}x" if name.startswith("LocalCluster") else "-"
        lines.append(f"| {name} | {t:.2f} | {problems / t:,.0f} | {ratio} | {cpu:.2f} | {cpu / (t * n):.0%} |")
    lines += [
        "",
        f"Maps identical across the three engines: **{identical}**.",
        f"Scaling with 2 workers: **{speedup:.2f}x** (target >= 1.7x; efficiency {speedup / 2:.0%}).",
        f"CPU spent with 2 workers vs 1: {cpu2 / cpu1:.2f}x (1.00 = splitting adds no work; a wall-clock "
        "speed-up short of 2x with this near 1 means the two workers did not get two free cores).",
        "",
        "Each repeat (free cores measured just before it):",
        "",
        "| repeat | free cores | in-process [s] | 1 worker [s] | 2 workers [s] | speed-up |",
        "|---|---|---|---|---|---|",
        *[f"| {i + 1} | {c:.2f}x | {a:.2f} | {b:.2f} | {d:.2f} | {b / d:.2f}x |"
          for i, (c, a, b, d) in enumerate(per_repeat)],
        "",
        "## Cost model and a 10-million-problem estimate",
        "",
        f"Measured: {per_problem * 1e6:.0f} us of CPU per problem for this mix ({per_chunk:.3f} s of CPU per "
        f"chunk of {problems // chunks} problems; {wall_per_chunk:.3f} s of wall time per chunk here, "
        f"including waits for a core), plus o = {overhead * 1e3:.1f} ms of worker CPU per chunk for Dask "
        "(1-worker cluster CPU less in-process CPU, per chunk). A map of P problems on W "
        "single-threaded workers takes about P x (c + o / B) / (W x e) + startup: c the CPU per "
        "problem, o the overhead per chunk of B problems, e the parallel efficiency (measured "
        f"{speedup / 2:.2f} for W = 2 here, limited by the free cores; chunks are independent and small "
        "results go back to the client, so e should stay near 1 until the scheduler's ~1 ms per task "
        f"binds, i.e. for W up to a few hundred at {per_chunk:.2f} s per chunk).",
        "",
        "| cluster | estimated time for 10,000,000 problems | core-hours |",
        "|---|---|---|",
    ]
    P = 10_000_000
    core_hours = P * (per_problem + overhead / (problems / chunks)) / 3600
    for W in (2, 16, 64, 256):
        e = min(1.0, speedup / 2) if W == 2 else 0.95
        seconds = P * (per_problem + overhead / (problems / chunks)) / (W * e)
        lines.append(f"| {W} workers (e = {e:.2f}) | {seconds / 60:,.1f} min ({seconds / 3600:.2f} h) | "
                     f"{core_hours:.1f} |")
    lines += [
        "",
        f"Assumptions: the same per-problem cost as this mix ({reference.count.sum() / problems:.0%} "
        "reachable; a region mostly inside the workspace is cheaper, mostly outside dearer), cores like "
        "this machine's, e = 0.95 beyond 2 workers (an assumption, not measured here), and the "
        f"{P // (problems // chunks):,} chunks' results ({P // reference.orientations * 20 / 1e6:.0f} MB "
        "for K = 16) written by the one client. Chunks of ~1,000 problems keep Dask's overhead at "
        f"{overhead / per_chunk:.1%} of the work.",
    ]
    text = "\n".join(lines) + "\n"
    if not args.quick:  # a smoke run does not replace the recorded report
        (HERE / "results").mkdir(exist_ok=True)
        (HERE / "results" / "reach.md").write_text(text)
    print(text)
    return 0 if identical else 1


if __name__ == "__main__":
    sys.exit(main())
