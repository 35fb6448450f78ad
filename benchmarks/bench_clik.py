"""Benchmark of the closed loop, and the gain-bound study of docs/clik.md.

Run from the repository root:

    python benchmarks/bench_clik.py [--peers PYTHON_WITH_PEERS]

Prints the figures and writes benchmarks/results/clik.md. Targets (issue 3): one step of
the robust transpose controller for a 7-joint arm from the step API under 5 us; ``track``
over 10,000 steps on the Panda under 0.1 s. Peers (pinocchio, Robotics Toolbox) have no
CLIK controller: the same robust-transpose step is written with their forward kinematics
and Jacobian (benchmarks/_clik_peers.py, run in the peers' venv).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import timeit
from pathlib import Path

import numba
import numpy as np

import kinverse as kv
from kinverse import robots, stability
from kinverse import trajectories as tr
from kinverse.clik.laws import JointLimitAvoidance, ManipulabilityGradient

ROOT = Path(__file__).resolve().parent.parent


def machine() -> str:
    model = "unknown"
    try:
        for line in subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout.splitlines():
            if line.startswith("Model name"):
                model = line.split(":", 1)[1].strip()
    except (OSError, subprocess.CalledProcessError):
        pass
    return (f"{model}, {os.cpu_count()} logical cores; Python {platform.python_version()}, numpy "
            f"{np.__version__}, numba {numba.__version__}")


def best_us(fn, number: int, repeat: int = 5) -> float:
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6


def step_figures() -> dict[str, float]:
    robot = robots.load("panda")
    q = np.array([0.1, -0.3, 0.2, -1.8, 0.1, 1.6, 0.3])
    out = {}
    for label, task in (("position", kv.Task.position()), ("pose", kv.Task.pose())):
        loop = kv.ClosedLoop(robot, kv.JacobianTranspose(5.0, robust=True), task, dt=1e-3)
        T_d = robot.fk(q + 0.01)
        loop.step(q, T_d)
        out[f"step robust transpose, {label} task [us]"] = best_us(lambda loop=loop, T_d=T_d: loop.step(q, T_d), 20000)
    for label, law in (("pseudo-inverse", kv.PseudoInverse(5.0)),
                       ("damped least squares (singular-value rule)",
                        kv.DampedLeastSquares(5.0, damping=1e-3, rule="singular_value", threshold=0.05))):
        loop = kv.ClosedLoop(robot, law, kv.Task.pose(), dt=1e-3)
        loop.step(q, T_d)
        out[f"step {label}, pose task [us]"] = best_us(lambda loop=loop, T_d=T_d: loop.step(q, T_d), 20000)
    for label, term in (("joint-limit", JointLimitAvoidance(robot, 10.0)),
                        ("manipulability-gradient", ManipulabilityGradient(robot, gain=1.0))):
        loop = kv.ClosedLoop(robot, kv.PseudoInverse(5.0, null_space=term), kv.Task.pose(), dt=1e-3)
        loop.step(q, T_d)
        out[f"step pseudo-inverse + {label} null space ({'compiled' if loop.compiled else 'Python'}), "
            "pose task [us]"] = best_us(lambda loop=loop: loop.step(q, T_d), 20000 if loop.compiled else 2000)
    axis = kv.Task.position_and_axis("z")
    loop = kv.ClosedLoop(robot, kv.PseudoInverse(5.0), axis, dt=1e-3)
    loop.step(q, T_d)
    out[f"step pseudo-inverse, position+z-axis task ({'compiled' if loop.compiled else 'Python'}) [us]"] = best_us(
        lambda: loop.step(q, T_d), 20000 if loop.compiled else 2000)
    return out


def track_figures() -> dict[str, float]:
    robot = robots.load("panda")
    T0 = robot.fk(robot.home)
    traj = tr.circle(T0[:3, 3] - [0.1, 0.0, 0.0], 0.1, [0, 0, 1], 9.999, 1e-3, orientation=T0[:3, :3])
    assert len(traj) == 10000
    out = {}
    for label, task in (("position", kv.Task.position()), ("pose", kv.Task.pose())):
        law = kv.JacobianTranspose(50.0, robust=True)
        kv.track(robot, traj, robot.home, law, task=task)
        out[f"track 10,000 steps, robust transpose, {label} task [ms]"] = best_us(
            lambda law=law, task=task: kv.track(robot, traj, robot.home, law, task=task), 3, 3) / 1e3
    law = kv.PseudoInverse(50.0)
    out["track 10,000 steps, pseudo-inverse, pose task [ms]"] = best_us(
        lambda: kv.track(robot, traj, robot.home, law, task=kv.Task.pose()), 3, 3) / 1e3
    law = kv.PseudoInverse(50.0, null_space=JointLimitAvoidance(robot, 10.0))
    out["track 10,000 steps, pseudo-inverse + joint-limit null space, pose task [ms]"] = best_us(
        lambda: kv.track(robot, traj, robot.home, law, task=kv.Task.pose()), 3, 3) / 1e3
    target = robot.fk(robot.home + 0.2)
    law = kv.JacobianTranspose(0.5, robust=True)
    res = kv.converge(robot, target, robot.home, law, tolerance=1e-6, max_iterations=5000)
    out[f"converge, robust transpose, position task, {res.steps} iterations [us]"] = best_us(
        lambda: kv.converge(robot, target, robot.home, law, tolerance=1e-6, max_iterations=5000), 50)
    res = kv.converge(robot, target, robot.home, kv.PseudoInverse(1.0), task=kv.Task.pose(), tolerance=1e-6)
    out[f"converge, pseudo-inverse, pose task, {res.steps} iterations [us]"] = best_us(
        lambda: kv.converge(robot, target, robot.home, kv.PseudoInverse(1.0), task=kv.Task.pose(), tolerance=1e-6),
        20)
    return out


def bound_study() -> list[str]:
    """The design-tool argument of Section 2.2, in numbers."""
    lines = []
    rng = np.random.default_rng(0)
    lines.append("| robot (task) | gains | c* min | c* median | c* max | max / min | p95 / p5 |")
    lines.append("|---|---|---|---|---|---|---|")
    for name in ("dexter", "planar3r", "puma560", "ur5", "panda"):
        robot = robots.load(name)
        task = kv.Task.select(["x", "y"]) if name.startswith("planar") else kv.Task.position()
        lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
        hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
        Q = rng.uniform(lo, hi, (300, robot.dof))
        for robust in (False, True):
            c, _ = stability.bounds_along(robot, Q, 1e-3, kv.JacobianTranspose(1.0, robust=robust), task)
            lines.append(f"| {name} ({task.name}) | {'robust' if robust else 'plain'} | {c.min():.0f} | "
                         f"{np.median(c):.0f} | {c.max():.0f} | {c.max() / c.min():.2f} | "
                         f"{np.percentile(c, 95) / np.percentile(c, 5):.2f} |")
    # Along the DEXTER set-1 line (NOTES section 3).
    robot = robots.load("dexter").lock({0: 0.0})
    traj = tr.line([-0.4, 0.15, 0.2], [0.4, 0.15, 0.2], 8.0, 1e-3, profile="linear")
    q0 = kv.converge(robot, traj.poses[0], np.array([0.3, -0.5, 1.0]), kv.PseudoInverse(1.0), max_iterations=100).q[-1]
    lines.append("")
    lines.append("DEXTER set 1 (q1 locked; line y = 0.15 m, z = 0.2 m, x from -0.4 to 0.4 m at 0.1 m/s; "
                 "T = 1 ms, eps = 0.02 m):")
    lines.append("")
    lines.append("| gains | c* min along the line | c* max | max / min | k = 50: peak error [mm] | k = 200: peak error [mm] "
                 "| peak abs(qdot_2) [rad/s] |")
    lines.append("|---|---|---|---|---|---|---|")
    run = kv.track(robot, traj, q0, kv.PseudoInverse(50.0))
    for robust in (False, True):
        c, _ = stability.bounds_along(robot, run.q[::50], 1e-3, kv.JacobianTranspose(1.0, robust=robust, threshold=0.02))
        peaks = []
        for k in (50.0, 200.0):
            r = kv.track(robot, traj, q0, kv.JacobianTranspose(k, robust=robust, threshold=0.02))
            peaks.append((r.error_norm.max() * 1e3, np.abs(r.qdot[:, 0]).max()))
        lines.append(f"| {'robust' if robust else 'plain'} | {c.min():.0f} | {c.max():.0f} | {c.max() / c.min():.2f} | "
                     f"{peaks[0][0]:.1f} | {peaks[1][0]:.1f} | {peaks[1][1]:.3f} |")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--peers", default=sys.executable, help="python of a venv with the peers (default: this one)")
    args = parser.parse_args()
    figures = {**step_figures(), **track_figures()}
    peers = {}
    try:
        text = subprocess.run([args.peers, str(ROOT / "benchmarks" / "_clik_peers.py"),
                               str(ROOT / "kinverse" / "model" / "robot_data" / "panda.urdf")],
                              capture_output=True, text=True, check=True, timeout=600).stdout
        peers = json.loads(text.strip().splitlines()[-1])
    except (OSError, subprocess.SubprocessError, json.JSONDecodeError, IndexError) as exc:
        print(f"peers skipped: {exc}", file=sys.stderr)
    ours = figures["step robust transpose, position task [us]"]
    q = np.array([0.1, -0.3, 0.2, -1.8, 0.1, 1.6, 0.3])
    robot = robots.load("panda")
    T_d = np.eye(4)
    T_d[:3, 3] = [0.4, 0.1, 0.5]
    _, q_next = kv.ClosedLoop(robot, kv.JacobianTranspose(5.0, robust=True), dt=1e-3).step(q, T_d)
    report = ["# Closed-loop inverse kinematics: benchmark", "",
              f"Machine: {machine()}. Load average at the start: {os.getloadavg()[0]:.1f} (the 2 cores are "
              "shared with other jobs; figures are best-of-repeats and vary about 2x with the load).", "",
              "Command: `python benchmarks/bench_clik.py` (best of 3-5 repeats; "
              "numba caches warm).", "",
              "## kinverse", "", "| measurement | value |", "|---|---|"]
    report += [f"| {k} | {v:.2f} |" for k, v in figures.items()]
    plain = figures["step pseudo-inverse, pose task [us]"]
    ratios = {k: v / plain for k, v in figures.items() if k.startswith("step pseudo-inverse +")}
    report += ["", "Targets: step < 5 us (7-joint arm), track 10,000 steps < 100 ms; a null-space "
               "pseudo-inverse step at most 2x the plain pseudo-inverse step.", ""]
    report += [f"- {k.split(' (')[0]}: {r:.2f}x the plain pseudo-inverse step" for k, r in ratios.items()]
    report += [""]
    if peers:
        agree = np.allclose(peers["pin_q_next"], q_next, atol=1e-12) and np.allclose(peers["rtb_q_next"], q_next,
                                                                                      atol=1e-12)
        report += ["## One robust-transpose step (Panda, position task), side by side", "",
                   "| implementation | us per step | ratio to kinverse | 10,000 steps [ms] |", "|---|---|---|---|",
                   f"| kinverse ClosedLoop.step | {ours:.2f} | 1.0 | {ours * 10:.1f} |",
                   f"| pinocchio {peers['pinocchio_version']} FK + Jacobian + numpy law | {peers['pinocchio']:.2f} | "
                   f"{peers['pinocchio'] / ours:.1f} | {peers['pinocchio'] * 10:.1f} |",
                   f"| Robotics Toolbox {peers['roboticstoolbox_version']} ETS fkine + jacob0 + numpy law | "
                   f"{peers['roboticstoolbox']:.2f} | {peers['roboticstoolbox'] / ours:.1f} | "
                   f"{peers['roboticstoolbox'] * 10:.1f} |", "",
                   f"The three give the same q_next (to 1e-12): {agree}.", ""]
    report += ["## Gain bound c* = 2 / (T lambda_max(J K J^T)) with unit gains, T = 1 ms", "",
               "Over 300 configurations uniform within the limits (unlimited joints in [-pi, pi]):", ""]
    report += bound_study()
    text = "\n".join(report) + "\n"
    (ROOT / "benchmarks" / "results" / "clik.md").write_text(text, encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
