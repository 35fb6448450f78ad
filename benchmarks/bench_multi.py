"""Two-hand solve on Baxter: kinverse's multi-frame solve against TRAC-IK solving each arm separately.

Protocol (the TRAC-IK protocol of ``bench_ik.py``, for two frames): N configurations of the whole
Baxter (example-robot-data's URDF) uniform within the limits (numpy ``default_rng(42)``), targets =
the full poses of ``left_gripper`` and ``right_gripper`` by kinverse FK (cross-checked against
pinocchio). Each target pair is solved from (a) the mid-limit configuration and (b) one random
configuration per target, the same for both libraries. kinverse: one call
``solve(model, {"left_gripper": T1, "right_gripper": T2}, q0, seed=i)`` (both arms at once);
TRAC-IK: one call per arm (chains base -> left_gripper and base -> right_gripper, Speed mode,
timeout 5 ms, eps 5e-6), its time the sum of the two. Success = both frames within 1e-5 m and
1e-4 rad and within the limits, checked with one FK on the returned q (never the library's claim).
Times: wall clock per call, one call at a time, 5 warm-up calls excluded. A second kinverse figure
is the throughput path, ``solve_frames_batch`` on one thread, over a larger sample.

Run with an interpreter that has pytracik and pinocchio, kinverse on the path::

    PYTHONPATH=. /work/venv-bench/bin/python benchmarks/bench_multi.py            # full, writes the report
    PYTHONPATH=. /work/venv-bench/bin/python benchmarks/bench_multi.py --quick    # 200 targets, prints only
"""

from __future__ import annotations

import argparse
import importlib.metadata
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _machine import machine_lines
from peers import RobotSpec, tracik_peer

import kinverse
from kinverse import Model, solve_frames_batch
from kinverse.solve import REASONS
from kinverse.transforms import so3_log

HANDS = ("left_gripper", "right_gripper")
POSITION_TOL, ORIENTATION_TOL, LIMIT_SLACK = 1e-5, 1e-4, 1e-6
SEEDS = ("mid", "random")


def baxter_file() -> str:
    dist = importlib.metadata.distribution("example-robot-data")
    for f in dist.files or ():
        if str(f).endswith("baxter_description/urdf/baxter.urdf"):
            return str(dist.locate_file(f))
    raise SystemExit("example-robot-data has no baxter.urdf")


def check(model, T_d, q):
    """(both frames met within the limits, worst position error [m], worst orientation error [rad])."""
    if q is None or not np.all(np.isfinite(q)):
        return False, np.inf, np.inf
    inside = np.all((q >= model.lower - LIMIT_SLACK) & (q <= model.upper + LIMIT_SLACK))
    T = model.fk(q, list(HANDS))
    pe = max(float(np.linalg.norm(T_d[i][:3, 3] - T[i][:3, 3])) for i in range(2))
    oe = max(float(np.linalg.norm(so3_log(T_d[i][:3, :3] @ T[i][:3, :3].T))) for i in range(2))
    return bool(inside and pe < POSITION_TOL and oe < ORIENTATION_TOL), pe, oe


def pinocchio_gap(path, model, Q) -> float:
    """Largest difference between kinverse's and pinocchio's gripper poses over configurations Q."""
    try:
        import pinocchio as pin
    except ImportError:
        return float("nan")
    pm = pin.buildModelFromUrdf(path)
    data = pm.createData()
    worst = 0.0
    for q in Q:
        values = dict(zip(model.joint_names, q))
        for name, (source, m, o) in model.mimic.items():
            values[name] = m * values[source] + o
        full = np.zeros(pm.nq)
        for i in range(1, pm.njoints):
            full[pm.idx_qs[i]] = values[pm.names[i]]
        pin.framesForwardKinematics(pm, data, full)
        T = model.fk(q, list(HANDS))
        for k, f in enumerate(HANDS):
            worst = max(worst, float(np.abs(data.oMf[pm.getFrameId(f)].homogeneous - T[k]).max()))
    return worst


def run_kinverse(model, targets, starts):
    times, ok, restarts = [], [], []
    for i in range(5):
        kinverse.solve(model, dict(zip(HANDS, targets[i])), starts[i], seed=i)
    for i, T in enumerate(targets):
        t0 = time.perf_counter()
        r = kinverse.solve(model, dict(zip(HANDS, T)), starts[i], seed=i)
        times.append(time.perf_counter() - t0)
        ok.append(check(model, T, r.q)[0] and r.success)
        restarts.append(r.restarts)
    return np.array(times), np.array(ok), np.array(restarts)


def run_tracik(model, path, targets, starts):
    arms = []
    for frame in HANDS:
        chain = model.chain(frame)
        peer = tracik_peer(RobotSpec(frame, path, "base", frame), chain.dof)
        arms.append((peer, [model.joint_names.index(j) for j in chain.joint_names]))
    times, ok = [], []
    for i in range(5):
        for k, (peer, cols) in enumerate(arms):
            peer.solve(targets[i][k], starts[i][cols])
    for i, T in enumerate(targets):
        q = np.array(starts[i])
        total, solved = 0.0, True
        for k, (peer, cols) in enumerate(arms):
            t0 = time.perf_counter()
            q_arm, _ = peer.solve(T[k], starts[i][cols])
            total += time.perf_counter() - t0
            if q_arm is None:
                solved = False
            else:
                q[cols] = q_arm
        times.append(total)
        ok.append(solved and check(model, T, q)[0])
    return np.array(times), np.array(ok)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=2000)
    parser.add_argument("--batch", type=int, default=20000, help="targets of the batch (throughput) run")
    parser.add_argument("--quick", action="store_true", help="200 targets, 2000 in the batch, print only")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.quick:
        args.targets, args.batch = 200, 2000
    out = args.out if args.out or args.quick else ROOT / "benchmarks" / "results" / "multi.md"
    header = machine_lines(["pytracik", "pin", "example-robot-data"])
    path = baxter_file()
    model = Model.from_urdf(path)
    rng = np.random.default_rng(42)
    Q = rng.uniform(model.lower, model.upper, (args.targets, model.dof))
    targets = model.fk(Q, list(HANDS))
    random_starts = rng.uniform(model.lower, model.upper, (args.targets, model.dof))
    gap = pinocchio_gap(path, model, Q[:50])
    rows = []
    for name in SEEDS:
        starts = np.repeat(model.home[np.newaxis], args.targets, axis=0) if name == "mid" else random_starts
        kt, kok, kr = run_kinverse(model, targets, starts)
        try:
            tt, tok = run_tracik(model, path, targets, starts)
        except ImportError as exc:
            tt, tok = None, None
            print(f"TRAC-IK not run: {exc}")
        rows.append((name, kt, kok, kr, tt, tok))
        print(f"{name}: kinverse {kok.mean():.4%} median {np.median(kt) * 1e3:.3f} ms"
              + ("" if tt is None else f"; TRAC-IK {tok.mean():.4%} median {np.median(tt) * 1e3:.3f} ms"))
    Qb = rng.uniform(model.lower, model.upper, (args.batch, model.dof))
    Tb = model.fk(Qb, list(HANDS))
    solve_frames_batch(model, {f: Tb[:10, k] for k, f in enumerate(HANDS)}, workers=1)
    b = solve_frames_batch(model, {f: Tb[:, k] for k, f in enumerate(HANDS)}, workers=1, seed=0)
    reached = model.fk(b.q, list(HANDS))
    batch_ok = b.success & (np.abs(reached[..., :3, 3] - Tb[..., :3, 3]).max(axis=(1, 2)) < POSITION_TOL)
    print(f"batch: {batch_ok.mean():.4%} of {args.batch}, {b.elapsed / args.batch * 1e3:.3f} ms per target")
    reasons = {REASONS[int(c)]: int(k) for c, k in zip(*np.unique(b.reason, return_counts=True))}

    lines = ["# Two-hand solve on Baxter: kinverse (both arms at once) vs TRAC-IK (each arm separately)", "",
             f"- Command: `PYTHONPATH=. /work/venv-bench/bin/python benchmarks/bench_multi.py"
             f"{''.join(' ' + a for a in (sys.argv[1:] if argv is None else argv))}` (from the repository root)"]
    lines += [f"- {line}" for line in header if line]
    lines += [f"- Protocol: {args.targets} target pairs (left_gripper, right_gripper full poses) from configurations "
              "uniform within the limits (default_rng(42)), target = kinverse FK (vs pinocchio: "
              f"{gap:.1e}); seeds (a) mid-limit, (b) one uniform random configuration per target, the same for "
              "both. Success = both frames within 1e-5 m and 1e-4 rad and within limits, by FK on the returned q. "
              "kinverse: `kinverse.solve(model, {'left_gripper': T1, 'right_gripper': T2}, q0, seed=i)`, defaults "
              "(tolerances 1e-6 m / 1e-5 rad, no time budget), one thread. TRAC-IK: one call per arm (Speed, "
              "timeout 5 ms per arm, eps 5e-6; it runs two threads), time = left + right.", "",
              "| library | call | success mid | success random | median ms mid | p90 ms mid | p99 ms mid | "
              "median ms random | p90 ms random | p99 ms random | median ratio TRAC-IK/kinverse (mid / random) |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]

    def stats(t):
        return [f"{np.median(t) * 1e3:.3f}", f"{np.percentile(t, 90) * 1e3:.3f}", f"{np.percentile(t, 99) * 1e3:.3f}"]

    (_, kt_m, kok_m, kr_m, tt_m, tok_m), (_, kt_r, kok_r, kr_r, tt_r, tok_r) = rows
    lines.append("| kinverse | solve(model, {2 frames}) | " + f"{kok_m.mean():.2%} | {kok_r.mean():.2%} | "
                 + " | ".join(stats(kt_m) + stats(kt_r)) + " | – |")
    if tt_m is not None:
        lines.append("| pytracik | 2 x TRAC_IK Speed (5 ms, 5e-6), one per arm | " + f"{tok_m.mean():.2%} | "
                     f"{tok_r.mean():.2%} | " + " | ".join(stats(tt_m) + stats(tt_r))
                     + f" | {np.median(tt_m) / np.median(kt_m):.1f}x / {np.median(tt_r) / np.median(kt_r):.1f}x |")
    lines += ["", f"kinverse restarts per solve: mean {kr_m.mean():.2f} / {kr_r.mean():.2f} (mid / random), "
              f"max {kr_m.max()} / {kr_r.max()}.", "",
              "## Throughput and success rate over a larger sample", "",
              f"`solve_frames_batch(model, targets, workers=1)`, {args.batch} target pairs (same protocol, seeds "
              f"from the mid-limit configuration): success {batch_ok.mean():.3%} "
              f"({int((~batch_ok).sum())} failed; reasons {reasons}), {b.elapsed / args.batch * 1e3:.3f} ms per target, "
              f"median solver time {np.median(b.time) * 1e3:.3f} ms.", "",
              "## Targets", "",
              f"- Success >= 99.9 % from random seeds: {kok_r.mean():.2%} (random starts), "
              f"{batch_ok.mean():.3%} (batch). {'Met' if min(kok_r.mean(), batch_ok.mean()) >= 0.999 else 'NOT met'}.",
              "- Median time against TRAC-IK solving each arm separately: " +
              ("not measured (pytracik missing)" if tt_m is None else
               f"{np.median(kt_m) * 1e3:.3f} ms vs {np.median(tt_m) * 1e3:.3f} ms (mid), "
               f"{np.median(kt_r) * 1e3:.3f} ms vs {np.median(tt_r) * 1e3:.3f} ms (random)."), ""]
    text = "\n".join(lines)
    print(text)
    if out is not None:
        out.write_text(text)
        print(f"written to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
