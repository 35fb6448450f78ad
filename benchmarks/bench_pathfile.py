"""Path files of 10^6 samples: the time and memory of reading, resampling and tracking them.

Case: a Panda tool path sampled every 1 ms for 1,000 s (10^6 rows t,x,y,z written with
``%.6f``, a slow circle inside the workspace), tracked at ``--dt 1e-3`` with the position
task. Measured:

1. each stage in this process, best of ``--repeats``: ``read_path_file``, ``path_poses``,
   ``resample``, ``trajectories.sampled``; and the same stages as kinverse did them before
   they were vectorized (per-sample loops, the references in ``tests/pathfile_reference.py``
   that the tests hold the vectorized code to) on a 10^5-row
   prefix (the loops are linear in N: the 10^6 figure is 10x that);
2. the whole command, ``kinverse track panda --path FILE --dt 1e-3 --no-plots``, in a fresh
   process after one warm-up run on a 2,000-row prefix (numba's on-disk cache filled): wall
   time and peak RSS (``ru_maxrss`` of the child).

Run::

    PYTHONPATH=. python benchmarks/bench_pathfile.py            # writes benchmarks/results/pathfile.md
    PYTHONPATH=. python benchmarks/bench_pathfile.py --quick    # 10^5 rows, prints only
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))  # the per-sample reference loops the tests also use

from _machine import machine_lines  # noqa: E402
from pathfile_reference import resample_per_sample, rotation_rates_per_sample  # noqa: E402


def _write_path(path: Path, rows: int) -> None:
    t = np.arange(rows) * 1e-3
    a = 2 * np.pi * t / t[-1]
    xyz = np.column_stack([0.45 + 0.1 * np.cos(a), 0.1 * np.sin(a), 0.45 + 0.0 * a])
    np.savetxt(path, np.column_stack([t, xyz]), fmt="%.6f", delimiter=",", header="t,x,y,z", comments="")


def _best(call, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        out = call()
        times.append(time.perf_counter() - start)
    return min(times), out


def stages(path: Path, repeats: int) -> list[tuple[str, float]]:
    from kinverse.clik import pathfile, trajectories

    rotation = np.eye(3)
    rows = []
    seconds, (t, xyz, quaternions) = _best(lambda: pathfile.read_path_file(path), repeats)
    rows.append(("read_path_file", seconds))
    seconds, poses = _best(lambda: pathfile.path_poses(xyz, quaternions, rotation), repeats)
    rows.append(("path_poses", seconds))
    seconds, (times, resampled) = _best(lambda: pathfile.resample(t, poses, 1e-3), repeats)
    rows.append(("resample", seconds))
    seconds, _ = _best(lambda: trajectories.sampled(times, resampled), repeats)
    rows.append(("trajectories.sampled", seconds))
    return rows


def old_stages(path: Path, prefix: int) -> list[tuple[str, float]]:
    from kinverse.clik import pathfile

    t, xyz, _ = pathfile.read_path_file(path)
    t, xyz = t[:prefix], xyz[:prefix]
    poses = np.tile(np.eye(4), (t.size, 1, 1))
    poses[:, :3, 3] = xyz
    start = time.perf_counter()
    times, out = resample_per_sample(t, poses, 1e-3)
    resample_s = time.perf_counter() - start
    start = time.perf_counter()
    rotation_rates_per_sample(times, out[:, :3, :3])
    rates_s = time.perf_counter() - start
    return [("resample (per-sample loop)", resample_s), ("sampled rates (per-sample loop)", rates_s)]


def whole_command(path: Path, out: Path) -> tuple[float, float, int]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE.parent), os.environ.get("PYTHONPATH", "")])}
    argv = [sys.executable, "-m", "kinverse", "track", "panda", "--path", str(path), "--dt", "1e-3",
            "--no-plots", "--out", str(out), "--force"]
    # A first run on a short prefix fills numba's on-disk cache: the figure is the steady cost.
    short = path.with_name("short.csv")
    short.write_text("".join(path.read_text().splitlines(keepends=True)[:2001]))
    subprocess.run(argv[:5] + [str(short)] + argv[6:], env=env, capture_output=True, check=False)
    start = time.perf_counter()
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    proc = subprocess.run(argv, env=env, capture_output=True, text=True, check=False)
    elapsed = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    if proc.returncode not in (0, 1):
        raise SystemExit(f"kinverse track failed ({proc.returncode}): {proc.stderr[-500:]}")
    return elapsed, max(peak, before) / 1024, proc.returncode


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="10^5 rows; print, do not write the report")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    rows = 100_000 if args.quick else 1_000_000
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "path.csv"
        _write_path(path, rows)
        size = path.stat().st_size
        stage_rows = stages(path, args.repeats)
        old_rows = old_stages(path, min(rows, 100_000))
        elapsed, rss, code = whole_command(path, Path(folder) / "out")
    lines = ["# Path files of 10^6 samples: read, resample, track", ""]
    lines += machine_lines()
    lines += [f"Command: `PYTHONPATH=. python benchmarks/bench_pathfile.py{' --quick' if args.quick else ''}`", "",
              f"File: {rows:,} rows t,x,y,z (`%.6f`), {size / 2**20:.1f} MiB; resampled at dt = 1 ms.", "",
              f"## Stages (this process, best of {args.repeats})", "", "| stage | seconds |", "|---|---|"]
    lines += [f"| {name} | {seconds:.3f} |" for name, seconds in stage_rows]
    lines += [f"| **sum of the stages** | **{sum(s for _, s in stage_rows):.3f}** |", "",
              f"## Before vectorization (the old per-sample loops, on the first {min(rows, 100_000):,} rows)", "",
              "| stage | seconds | x10 for 10^6 rows |", "|---|---|---|"]
    lines += [f"| {name} | {seconds:.3f} | {10 * seconds:.1f} |" for name, seconds in old_rows]
    lines += ["", "## The whole command (fresh process)", "",
              "`kinverse track panda --path FILE --dt 1e-3 --no-plots`", "",
              f"- wall time {elapsed:.2f} s (exit {code}), peak RSS {rss:.0f} MB.",
              "- Target: under 5 s for 10^6 rows (it was 48 s and 1.3 GB, almost all in the per-sample loops).", ""]
    text = "\n".join(lines)
    print(text)
    if not args.quick:
        (HERE / "results" / "pathfile.md").write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
