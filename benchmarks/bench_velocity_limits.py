"""Joint velocity limits in the loop on the DEXTER set-2 line (issue 13, item 3).

Run from the repository root:

    PYTHONPATH=. python benchmarks/bench_velocity_limits.py

The paper's set 2 lets the rail q1 move; along the line the robust scheme (k = 50, the
same gain on every joint) drives it at up to about 0.08 m/s. The built-in DEXTER's rail
limit (1 m/s, assumed) never binds, so the rail's limit is lowered here to 0.1 m/s and
0.05 m/s to show what the paper's scheme does
when the rail saturates, with each policy: ``None`` (the limit ignored), ``"scale"`` (all
rates scaled so the direction is kept), ``"clip"`` (the rail's rate clipped alone).
Writes benchmarks/results/velocity_limits.md.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

import kinverse as kv
from kinverse import robots
from kinverse.paper.settings import Settings, arm_configuration, line, set2_points

ROOT = Path(__file__).resolve().parent.parent


def with_rail_limit(robot: kv.Robot, limit: float) -> kv.Robot:
    joints = (dataclasses.replace(robot.joints[0], velocity=limit),) + tuple(robot.joints[1:])
    return dataclasses.replace(robot, joints=joints)


def main() -> None:
    settings = Settings()
    start, end = set2_points(settings.height)
    traj = line(start, end, settings)
    base = robots.load("dexter")
    q0 = np.concatenate([[0.0], arm_configuration(start)])
    law = kv.JacobianTranspose(settings.gain, robust=True, threshold=settings.threshold)
    rows = ["| rail limit [m/s] | policy | peak error [mm] | final error [mm] | peak abs(qdot_1) [m/s] | "
            "max over joints of peak abs(qdot_i) / limit | velocity events |", "|---|---|---|---|---|---|---|"]
    for limit in (1.0, 0.1, 0.05):
        robot = with_rail_limit(base, limit)
        for policy in (None, "scale", "clip"):
            run = kv.track(robot, traj, q0, law, velocity_limits=policy)
            ratio = float(np.max(np.abs(run.qdot).max(axis=0) / robot.velocity_limits))
            events = [e for e in run.events if e.kind.startswith("velocity")]
            first = f"{len(events)} (first at t = {run.t[events[0].step]:.2f} s)" if events else "0"
            rows.append(f"| {limit:g} | {policy} | {run.error_norm.max() * 1e3:.1f} | {run.error_norm[-1] * 1e3:.2f} | "
                        f"{np.abs(run.qdot[:, 0]).max():.3f} | {ratio:.2f} | {first} |")
    text = "\n".join(["# Joint velocity limits on the DEXTER set-2 line", "",
                      "Command: `PYTHONPATH=. python benchmarks/bench_velocity_limits.py`. Robust transpose, "
                      f"k = {settings.gain:g}, eps = {settings.threshold:g} m, T = {settings.dt:g} s; the line from "
                      f"{start.tolist()} to {end.tolist()} m at {settings.speed:g} m/s; limits clamped.", "",
                      *rows, ""])
    (ROOT / "benchmarks" / "results" / "velocity_limits.md").write_text(text, encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
