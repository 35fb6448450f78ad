"""Benchmark: forward kinematics and FK + Jacobian, one call and per configuration in a batch.

Measures kinverse on Panda and PUMA 560 and, in the same run where installed, pinocchio
(``forwardKinematics`` + ``updateFramePlacement`` for FK, plus ``computeFrameJacobian``
in LOCAL_WORLD_ALIGNED for the Jacobian) on the same robot description, and prints the
ratios. Writes ``benchmarks/results/kinematics.md``.

Run:  python benchmarks/bench_kinematics.py [--quick]
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

import numpy as np

from kinverse import robots

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from _machine import machine_lines  # noqa: E402
from _timing import per_call  # noqa: E402

HERE = pathlib.Path(__file__).parent
URDF = {"panda": HERE.parent / "kinverse" / "model" / "robot_data" / "panda.urdf",
        "puma560": HERE.parent / "tests" / "data" / "puma560.urdf"}
TIP = {"panda": "panda_link8", "puma560": "tool"}


def bench_kinverse(robot, qs, batch, repeats):
    robot.fk_jacobian(qs[0])
    robot.fk_jacobian(batch[:2])
    robot.fk(batch[:2])
    out = {
        "fk": per_call(robot.fk, qs, repeats),
        "fk+jac": per_call(robot.fk_jacobian, qs, repeats),
    }
    for key, fn in (("batch fk", robot.fk), ("batch fk+jac", robot.fk_jacobian)):
        timings = []
        for _ in range(repeats):
            start = time.perf_counter()
            fn(batch)
            timings.append((time.perf_counter() - start) / len(batch) * 1e6)
        out[key] = float(np.median(timings))
    return out


def bench_pinocchio(name, qs, repeats):
    try:
        import pinocchio as pin
    except ImportError:
        return None
    model = pin.buildModelFromUrdf(str(URDF[name]))
    data = model.createData()
    frame = model.getFrameId(TIP[name])

    def fk(q):
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacement(model, data, frame)
        return data.oMf[frame]

    def fk_jac(q):
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacement(model, data, frame)
        return pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)

    fk_jac(qs[0])
    return {"fk": per_call(fk, qs, repeats), "fk+jac": per_call(fk_jac, qs, repeats),
            "version": pin.__version__}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer configurations, for a smoke run")
    parser.add_argument("--output", help="report file (default: benchmarks/results/kinematics.md for a full "
                        "run; a --quick run only prints unless this is given)")
    args = parser.parse_args(argv)
    single, batch_size, repeats = (500, 10_000, 3) if args.quick else (5_000, 100_000, 7)
    rng = np.random.default_rng(0)
    lines = ["# Forward kinematics and Jacobian: kinverse vs pinocchio", ""]
    lines += machine_lines(["pin"])
    lines += [f"Command: `python benchmarks/bench_kinematics.py{' --quick' if args.quick else ''}`", "",
              f"Single calls: median of {repeats} loops over {single} random configurations within limits; "
              f"batch: {batch_size} configurations in one call, time per configuration (outputs allocated "
              "by the call). One thread.", "",
              "| robot | quantity | kinverse [us] | pinocchio [us] | kinverse / pinocchio |",
              "|---|---|---|---|---|"]
    for name in ("panda", "puma560"):
        robot = robots.load(name)
        low, high = robot.lower, robot.upper
        qs = list(rng.uniform(low, high, (single, robot.dof)))
        batch = rng.uniform(low, high, (batch_size, robot.dof))
        ours = bench_kinverse(robot, qs, batch, repeats)
        peer = bench_pinocchio(name, qs, repeats)
        for key in ("fk", "fk+jac", "batch fk", "batch fk+jac"):
            theirs = peer.get(key) if peer else None
            ratio = f"{ours[key] / theirs:.2f}" if theirs else "-"
            lines.append(f"| {name} | {key} | {ours[key]:.3f} | {theirs:.3f} | {ratio} |" if theirs
                         else f"| {name} | {key} | {ours[key]:.3f} | - | - |")
        if name == "panda":
            lines.append(f"| {name} | batch fk+jac throughput | {1e6 / ours['batch fk+jac']:,.0f} /s | | |")
    lines += ["", "Targets: one FK+Jacobian call on Panda no slower than pinocchio's "
              "forwardKinematics + updateFramePlacement + computeFrameJacobian (ratio <= 1); batched, "
              ">= 1,000,000 FK+Jacobian evaluations per second on one core for a 7-joint arm.", ""]
    text = "\n".join(lines)
    print(text)
    if args.output or not args.quick:
        out = pathlib.Path(args.output or HERE / "results" / "kinematics.md")
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
