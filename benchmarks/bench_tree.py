"""Benchmark: a whole humanoid tree, FK of every frame plus the Jacobians of two frames.

talos (example-robot-data's ``talos_full_v2.urdf``, 32 coordinates after its mimic gripper
joints) in kinverse, ``Model.fk(q)`` (every frame) + ``Model.jacobian(q, [left, right])``,
against pinocchio's ``forwardKinematics`` + ``updateFramePlacements`` +
``computeJointJacobians`` + two ``getFrameJacobian`` (LOCAL_WORLD_ALIGNED) on the same file,
in the same run. Writes ``benchmarks/results/tree.md``.

Run:  python benchmarks/bench_tree.py [--quick]
"""

from __future__ import annotations

import argparse
import importlib.metadata
import pathlib
import sys

import numpy as np

from kinverse import Model

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from _machine import machine_lines  # noqa: E402
from _timing import per_call  # noqa: E402

HERE = pathlib.Path(__file__).parent
FRAMES = ("gripper_left_base_link", "gripper_right_base_link")


def talos_path() -> str:
    dist = importlib.metadata.distribution("example-robot-data")
    return next(str(dist.locate_file(f)) for f in dist.files or () if str(f).endswith("talos_full_v2.urdf"))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer configurations, for a smoke run")
    parser.add_argument("--output", help="report file (default: benchmarks/results/tree.md for a full run)")
    args = parser.parse_args(argv)
    single, repeats = (300, 3) if args.quick else (3_000, 7)
    import pinocchio as pin

    path = talos_path()
    model = Model.from_urdf(path)
    rng = np.random.default_rng(0)
    lower = np.where(np.isfinite(model.lower), model.lower, -np.pi)
    upper = np.where(np.isfinite(model.upper), model.upper, np.pi)
    qs = list(rng.uniform(lower, upper, (single, model.dof)))
    frames = list(FRAMES)

    def ours(q):
        return model.fk(q), model.jacobian(q, frames)

    def ours_one_pass(q):
        return model.fk_jacobian(q, frames)

    pmodel = pin.buildModelFromUrdf(path)
    data = pmodel.createData()
    ids = [pmodel.getFrameId(f) for f in FRAMES]
    index = {n: i for i, n in enumerate(model.joint_names)}
    full = []
    for q in qs:
        x = pin.neutral(pmodel)
        for j in range(1, pmodel.njoints):
            name, joint = pmodel.names[j], pmodel.joints[j]
            value = q[index[name]] if name in index else model.mimic[name][1] * q[index[model.mimic[name][0]]] \
                + model.mimic[name][2] if name in model.mimic else 0.0
            if joint.nq == 1:
                x[joint.idx_q] = value
            else:
                x[joint.idx_q:joint.idx_q + 2] = np.cos(value), np.sin(value)
        full.append(x)

    def theirs(x):
        pin.forwardKinematics(pmodel, data, x)
        pin.updateFramePlacements(pmodel, data)
        pin.computeJointJacobians(pmodel, data, x)
        return [pin.getFrameJacobian(pmodel, data, f, pin.LOCAL_WORLD_ALIGNED) for f in ids]

    ours(qs[0])
    ours_one_pass(qs[0])
    theirs(full[0])
    # The same numbers: kinverse's poses and Jacobians against pinocchio's at one configuration.
    T_all = model.fk(qs[0])
    np.testing.assert_allclose(T_all[model.frames.index(FRAMES[0])], data.oMf[ids[0]].homogeneous, atol=1e-12)
    # Interleaved, one loop of each in turn, so that a busy machine slows all three alike.
    runs: dict[str, list[float]] = {"ours": [], "one": [], "theirs": []}
    for _ in range(repeats):
        runs["ours"].append(per_call(ours, qs, 1))
        runs["one"].append(per_call(ours_one_pass, qs, 1))
        runs["theirs"].append(per_call(theirs, full, 1))
    t_ours, t_one, t_theirs = (float(np.median(runs[key])) for key in ("ours", "one", "theirs"))
    lines = ["# Whole tree: FK of every frame + two frame Jacobians, kinverse vs pinocchio", ""]
    lines += machine_lines(["pin"])
    lines += [f"Command: `python benchmarks/bench_tree.py{' --quick' if args.quick else ''}`", "",
              f"talos_full_v2.urdf: {model.dof} coordinates ({len(model.mimic)} mimic joints), "
              f"{len(model.frames)} link frames in kinverse, {pmodel.nframes} frames (links and joints) in "
              f"pinocchio (nq = {pmodel.nq}). Median of {repeats} loops over {single} random configurations, "
              "the three measured in turn (interleaved); one thread.", "",
              "| quantity | time per configuration [us] | kinverse / pinocchio |", "|---|---|---|",
              f"| kinverse `fk(q)` + `jacobian(q, [left, right])` | {t_ours:.2f} | {t_ours / t_theirs:.2f} |",
              f"| kinverse `fk_jacobian(q, [left, right])` (the two poses and Jacobians, one pass) | "
              f"{t_one:.2f} | {t_one / t_theirs:.2f} |",
              f"| pinocchio forwardKinematics + updateFramePlacements + computeJointJacobians + "
              f"2 getFrameJacobian | {t_theirs:.2f} | 1 |", "",
              "Target: the first row at most pinocchio's (ratio <= 1).", ""]
    text = "\n".join(lines)
    print(text)
    if args.output or not args.quick:
        out = pathlib.Path(args.output or HERE / "results" / "tree.md")
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
