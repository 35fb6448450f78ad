"""Two-stage CLIK against the one-stage law: cost per step and tracking error (issue 13, item 1).

Run from the repository root:

    PYTHONPATH=. python benchmarks/bench_two_stage.py

The paper (Section 2.1) says the two-stage partition "better accounts for the particular
geometry of the structure, with the inherent advantage of further decreasing the
computational burden". Measured here on the two built-in 6R-type arms with a spherical
wrist (PUMA 560, Stanford), on the same trajectories, with the same law in both schemes
(one-stage: the law on the 6x6 pose Jacobian; two-stage: the law in each 3x3 stage) and
the same gains: the compiled step time (best of repeats, ``ClosedLoop.step``) and the peak
position and orientation errors of ``track``. Writes benchmarks/results/two_stage.md.
"""

from __future__ import annotations

import os
import platform
import timeit
from pathlib import Path

import numba
import numpy as np

import kinverse as kv
from kinverse import robots
from kinverse import trajectories as tr
from kinverse.transforms import so3_log

ROOT = Path(__file__).resolve().parent.parent

LAWS = {
    "transpose": lambda k: kv.JacobianTranspose(k),
    "transpose-robust": lambda k: kv.JacobianTranspose(k, robust=True, threshold=0.02),
    "pinv": lambda k: kv.PseudoInverse(k),
    "dls": lambda k: kv.DampedLeastSquares(k, damping=1e-4),
}
# Gains: the inverse family at T k = 0.05 (a 20-step time constant), the transpose family
# where its one-stage loop is stable on both arms.
GAINS = {"transpose": 200.0, "transpose-robust": 200.0, "pinv": 50.0, "dls": 50.0}
STARTS = {"puma560": np.array([0.2, 0.8, -0.6, 0.3, 0.9, 0.1]),
          "stanford": np.array([0.3, 0.6, 0.4, 0.4, 0.8, -0.3])}


def best_us(fn, number: int = 20000, repeat: int = 5) -> float:
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6


def trajectories(robot, q0):
    T0 = robot.fk(q0)
    yield "line 0.15 m + 0.3 rad in 1.5 s", tr.line(T0, robot.fk(q0 + np.array([0.15, -0.1, 0.1, 0.3, -0.3, 0.3])),
                                                   1.5, 1e-3)
    yield "circle r = 0.05 m in 4 s", tr.circle(T0[:3, 3] - [0.05, 0.0, 0.0], 0.05, [0, 0, 1], 4.0, 1e-3,
                                                orientation=T0[:3, :3])


def errors(robot, run):
    poses = robot.fk(run.q)
    dp = np.linalg.norm(run.desired_poses[:, :3, 3] - poses[:, :3, 3], axis=1)
    do = np.array([np.linalg.norm(so3_log(Rd @ R.T)) for Rd, R in zip(run.desired_poses[:, :3, :3], poses[:, :3, :3])])
    return dp.max() * 1e3, np.rad2deg(do.max())


def main() -> None:
    rows = ["| robot | law | one-stage step [us] | two-stage step [us] | ratio | trajectory | one-stage peak "
            "error [mm, deg] | two-stage peak error [mm, deg] |", "|---|---|---|---|---|---|---|---|"]
    ratios = []
    for name, q0 in STARTS.items():
        robot = robots.load(name)
        task = kv.Task.pose()
        for law_name, make in LAWS.items():
            k = GAINS[law_name]
            one = make(k)
            two = kv.TwoStage(make(k), make(k))
            loops = [kv.ClosedLoop(robot, law, task, dt=1e-3) for law in (one, two)]
            T_d = robot.fk(q0 + 0.01)
            for loop in loops:
                assert loop.compiled
                loop.step(q0, T_d)
            t1, t2 = (best_us(lambda loop=loop, q0=q0, T_d=T_d: loop.step(q0, T_d)) for loop in loops)
            ratios.append(t2 / t1)
            for label, traj in trajectories(robot, q0):
                r1 = kv.track(robot, traj, q0, one, task=task)
                r2 = kv.track(robot, traj, q0, two, task=task)
                e1, e2 = errors(robot, r1), errors(robot, r2)
                tag1 = "" if r1.status == "completed" else f" ({r1.status})"
                tag2 = "" if r2.status == "completed" else f" ({r2.status})"
                rows.append(f"| {name} | {law_name} (k = {k:g}) | {t1:.2f} | {t2:.2f} | {t2 / t1:.2f} | {label} | "
                            f"{e1[0]:.2f}, {e1[1]:.3f}{tag1} | {e2[0]:.2f}, {e2[1]:.3f}{tag2} |")
    machine = (f"{platform.processor() or platform.machine()}, {os.cpu_count()} logical cores; Python "
               f"{platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}; load average "
               f"{os.getloadavg()[0]:.1f}")
    text = "\n".join([
        "# Two-stage against one-stage CLIK", "",
        f"Machine: {machine}. Command: `PYTHONPATH=. python benchmarks/bench_two_stage.py` (compiled steps, best "
        "of 5 x 20,000 calls; T = 1 ms; each row runs the same law and gains in both schemes).", "",
        *rows, "",
        f"Two-stage step time / one-stage step time: median {np.median(ratios):.2f}, range "
        f"{min(ratios):.2f}-{max(ratios):.2f}.", ""])
    (ROOT / "benchmarks" / "results" / "two_stage.md").write_text(text, encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
