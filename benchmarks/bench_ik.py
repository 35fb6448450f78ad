"""Positional IK benchmark: kinverse against the peer libraries, in one run (TRAC-IK protocol).

For each robot, N joint configurations uniform within the limits (numpy
``default_rng(42)``), target = kinverse FK (cross-checked against pinocchio). Full 6-D pose
solved from (a) the mid-limit configuration and (b) a random configuration per target
(the same draws for every library). Success = position error < 1e-5 m AND orientation
error < 1e-4 rad AND within the limits (1e-6 slack for the peers), measured by kinverse's
FK on the returned q, never by the library's own claim. Time = ``perf_counter`` around
the call, single solves one at a time, 5 warm-up solves excluded.

Run it with the peers' interpreter (kinverse on the path)::

    PYTHONPATH=. python benchmarks/bench_ik.py            # full, writes the report
    PYTHONPATH=. python benchmarks/bench_ik.py --quick    # 100 targets, fewer peers

See ``benchmarks/README.md``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _machine import machine_lines
from _pinned import (
    for_peers,
    kinverse_default,
    load_arm,
    pinned_configurations,
    real_arms,
    sampling_box,
    time_solves,
)
from peers import (
    RobotSpec,
    ikpy_peer,
    pinocchio_peer,
    pybullet_peer,
    pytorch_kinematics_batch,
    rtb_peers,
    tracik_peer,
)

import kinverse
from kinverse import robots, solve, solve_batch
from kinverse.clik.tasks import Task
from kinverse.solve import REASONS
from kinverse.transforms import so3_log

DATA = ROOT / "kinverse" / "model" / "robot_data"
TESTS = ROOT / "tests" / "data"
SPECS = {
    "panda": RobotSpec("panda", str(DATA / "panda.urdf"), "panda_link0", "panda_link8"),
    "iiwa14": RobotSpec("iiwa14", str(DATA / "iiwa14.urdf"), "lbr_iiwa_link_0", "lbr_iiwa_link_7"),
    "ur5": RobotSpec("ur5", str(DATA / "ur5.urdf"), "base_link", "tool0"),
    "puma560": RobotSpec("puma560", str(TESTS / "puma560.urdf"), "base_link", "tool"),
    "stanford": RobotSpec("stanford", str(TESTS / "stanford.urdf"), "base_link", "tool"),
}
POSITION_TOL, ORIENTATION_TOL, LIMIT_SLACK = 1e-5, 1e-4, 1e-6
BUDGET = 5e-3  # [s] per target, as TRAC-IK's timeout
SEEDS = ("mid", "random")


# ---------------------------------------------------------------------- common check
def check(robot, T_d, q, position_only=False):
    """Success of a returned q by kinverse's FK: (ok, position error [m], orientation error [rad])."""
    if q is None:
        return False, np.inf, np.inf
    q = np.asarray(q, dtype=float)
    if q.shape != (robot.dof,) or not np.all(np.isfinite(q)):
        return False, np.inf, np.inf
    inside = np.all((q >= robot.lower - LIMIT_SLACK) & (q <= robot.upper + LIMIT_SLACK))
    T = robot.fk(q)
    pe = float(np.linalg.norm(T_d[:3, 3] - T[:3, 3]))
    oe = 0.0 if position_only else float(np.linalg.norm(so3_log(T_d[:3, :3] @ T[:3, :3].T)))
    return bool(inside and pe < POSITION_TOL and oe < ORIENTATION_TOL), pe, oe


def fk_against_pinocchio(robot, spec, rng):
    """Largest position and rotation difference of kinverse FK vs pinocchio FK on 100 random q."""
    try:
        import pinocchio as pin
    except ImportError:
        return None
    model = pin.buildModelFromUrdf(spec.urdf)
    data = model.createData()
    frame = model.getFrameId(spec.tip)
    worst = 0.0
    for q in rng.uniform(robot.lower, robot.upper, (100, robot.dof)):
        pin.framesForwardKinematics(model, data, q)
        M = data.oMf[frame]
        T = robot.fk(q)
        worst = max(worst, float(np.abs(T[:3, 3] - M.translation).max()), float(np.abs(T[:3, :3] - M.rotation).max()))
    return worst


# ---------------------------------------------------------------------- runners
def run_single(robot, targets, starts, call, cap=None, position_only=False, warmup=None):
    """Solve targets one at a time: dict of success, times [s], iterations."""
    count = len(targets) if cap is None else min(cap, len(targets))
    for k in range(5):
        call(warmup[k], starts[-1 - k])
    ok = np.zeros(count, dtype=bool)
    times = np.empty(count)
    iters = []
    for k in range(count):
        start = time.perf_counter()
        q, it = call(targets[k], starts[k])
        times[k] = time.perf_counter() - start
        ok[k] = check(robot, targets[k], q, position_only)[0]
        if it is not None:
            iters.append(it)
    return {"n": count, "success": ok, "times": times, "iterations": float(np.mean(iters)) if iters else None}


def kinverse_call(robot, task=None, method="lm", reasons=None, budget=BUDGET):
    """kinverse's single solve; failure reasons are counted into ``reasons`` (a dict)."""
    counter = {"k": 0}

    def call(T, q0):
        counter["k"] += 1
        r = solve(robot, T, q0, task=task, method=method, time_budget=budget, seed=counter["k"])
        if reasons is not None and not r.success:
            reasons[r.reason] = reasons.get(r.reason, 0) + 1
        return r.q, r.iterations

    return call


def summary(res):
    t = res["times"] * 1e3
    return {"n": res["n"], "rate": 100.0 * res["success"].mean(), "median": float(np.median(t)),
            "p90": float(np.percentile(t, 90)), "iterations": res["iterations"]}


def safe(factory):
    try:
        return factory(), None
    except Exception as exc:  # noqa: BLE001  # a peer that will not load drops its rows, with the reason
        return None, f"{type(exc).__name__}: {exc}"


# ---------------------------------------------------------------------- start-up cost
def startup_cost(cold):
    """Seconds for import and for the first solve in a fresh process (cold: empty numba cache)."""
    code = (
        "import time; t0 = time.perf_counter(); import kinverse; from kinverse import robots, solve; "
        "t1 = time.perf_counter(); r = robots.load('panda'); T = r.fk([0.3, -0.5, 0.2, -2.0, 0.1, 1.8, 0.4]); "
        "t2 = time.perf_counter(); s = solve(r, T); t3 = time.perf_counter(); "
        "print(t1 - t0, t3 - t2, s.success)"
    )
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    with tempfile.TemporaryDirectory() as tmp:
        if cold:
            env["NUMBA_CACHE_DIR"] = tmp
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    imp, first, ok = out.stdout.split()
    return float(imp), float(first), ok == "True"



# ---------------------------------------------------------------------- limit-pinned targets
def pinned_section(emit, verdicts, names, N):
    """Uniform vs limit-pinned targets on the benchmark arms and the real arms of example-robot-data."""
    specs = {name: SPECS[name] for name in names}
    specs.update(real_arms())
    emit("## Targets on the joint stops (limit-pinned) vs uniform targets")
    emit()
    emit(f"{N} targets per arm and set. Uniform: configurations uniform within the limits; pinned: the same, then "
         "each joint on its lower or upper limit with probability 0.4 (`benchmarks/_pinned.py`); target = FK; one "
         "uniform random start per target, the same for both libraries. kinverse: `solve(robot, T, q0, seed=i)` "
         "with its defaults (`joint_limits=\"reject\"`, no time budget); rtb: ik_LM [C++] as above. Success by the "
         "common FK check. Times [ms] per call. The extra arms are the 7-joint arms of example-robot-data "
         "(talos, tiago, baxter, pr2), never used to tune the solver.")
    emit()
    emit("| arm | DOF | set | kinverse success | median | p99 | rtb ik_LM success | median | p99 | "
         "median ratio kinverse/rtb | p99 ratio |")
    emit("|---|---|---|---|---|---|---|---|---|---|---|")
    tmp = tempfile.mkdtemp(prefix="kinverse-bench-")
    for name, spec in specs.items():
        robot = robots.load(name) if name in SPECS else load_arm(spec)
        rng = np.random.default_rng(42)
        lo, hi = sampling_box(robot)
        sets = {"uniform": rng.uniform(lo, hi, (N, robot.dof)), "pinned": pinned_configurations(robot, rng, N)}
        starts = rng.uniform(lo, hi, (N, robot.dof))
        # rtb's ets(start=L) includes the joint into L: start at the first moving link.
        rtb_spec = spec if name in SPECS else for_peers(RobotSpec(name, spec.urdf, robot.joints[0].child, spec.tip), tmp)
        peer, err = safe(lambda rtb_spec=rtb_spec, n=robot.dof: rtb_peers(rtb_spec, n, 0)[0])
        if peer is not None:
            T_check = robot.fk(starts[0])
            q_rtb = peer.solve(T_check, starts[0])[0]
            if q_rtb is None or not check(robot, T_check, q_rtb)[0]:
                peer, err = None, "its chain does not reproduce kinverse's FK (a target at its own start failed)"
        for kind, Q in sets.items():
            targets = robot.fk(Q)
            qs, t = time_solves(kinverse_default(robot), targets, starts)
            ok = np.array([check(robot, targets[k], qs[k])[0] for k in range(N)])
            t = t * 1e3
            cells = [f"{100 * ok.mean():.1f}%", f"{np.median(t):.3f}", f"{np.percentile(t, 99):.3f}"]
            if peer is not None:
                qp, tp = time_solves(lambda T, q0, peer=peer: peer.solve(T, q0)[0], targets, starts)
                okp = np.array([check(robot, targets[k], qp[k])[0] for k in range(N)])
                tp = tp * 1e3
                cells += [f"{100 * okp.mean():.1f}%", f"{np.median(tp):.3f}", f"{np.percentile(tp, 99):.3f}",
                          f"{np.median(t) / np.median(tp):.2f}", f"{np.percentile(t, 99) / np.percentile(tp, 99):.2f}"]
            else:
                cells += ["n/a"] * 5
            emit(f"| {name} | {robot.dof} | {kind} | " + " | ".join(cells) + " |")
            if kind == "pinned":
                verdicts.append((f"{name} pinned: success >= 99.5 % in the default mode", ok.mean() >= 0.995,
                                 f"{100 * ok.mean():.1f} %"))
        if err:
            emit(f"(rtb not run on {name}: {err})")
    emit()


# ---------------------------------------------------------------------- main
def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="100 targets, kinverse + rtb ik_LM + TRAC-IK only")
    parser.add_argument("--targets", type=int, default=None, help="targets per robot (default 1000, quick 100)")
    parser.add_argument("--robots", nargs="*", default=list(SPECS), choices=list(SPECS))
    parser.add_argument("--scale", type=int, default=1_000_000,
                        help="targets of the one large batch (full mode; 0 to skip)")
    parser.add_argument("--pinned-only", action="store_true",
                        help="only the limit-pinned section (uniform vs pinned targets, kinverse vs rtb ik_LM)")
    parser.add_argument("--out", default=None, help="markdown report (default benchmarks/results/ik.md when full)")
    args = parser.parse_args(argv)
    N = args.targets or (100 if args.quick else 1000)
    cap = min(N, 100)  # ikpy: ~10 ms per solve
    cap_slow = min(N, 200)  # ikine_LM, pinocchio loop, pybullet: ~2-10 ms per solve
    out_path = args.out or (None if args.quick else str(ROOT / "benchmarks" / "results" / "ik.md"))
    warnings.filterwarnings("ignore")
    os.environ.setdefault("OMP_NUM_THREADS", "2")
    command = f"PYTHONPATH=. {sys.executable} benchmarks/bench_ik.py" + (" --quick" if args.quick else "")
    if args.pinned_only:
        command += " --pinned-only"
    if args.targets:
        command += f" --targets {args.targets}"

    lines = []

    def emit(text=""):
        print(text, flush=True)
        lines.append(text)

    started = time.perf_counter()
    emit("# Positional IK benchmark: kinverse vs peers (TRAC-IK protocol)")
    emit()
    emit(f"- Command: `{command}` (from the repository root)")
    for line in machine_lines(["roboticstoolbox-python", "pytracik", "ikpy", "pin", "pybullet", "torch",
                               "pytorch-kinematics"]):
        if line:
            emit(f"- {line}")
    emit(f"- Protocol: {N} targets per robot, configurations uniform within the limits (default_rng(42)), "
         "target = kinverse FK; seeds (a) mid-limit, (b) one uniform random configuration per target, the same "
         "for every library. Success = position error < 1e-5 m and orientation error < 1e-4 rad and within "
         "limits, checked with kinverse FK on the returned q. Times: wall clock per call, one call at a time, "
         "5 warm-up calls excluded. kinverse: `solve(robot, T, q0, time_budget=5e-3, seed=i)`, defaults "
         "otherwise (method 'lm', tolerances 1e-6 m / 1e-5 rad), single-threaded.")
    emit(f"- Capped peers (targets actually run, column N): ikpy {cap}, ikine_LM / pinocchio loop / pybullet "
         f"{cap_slow}.")
    emit()

    imp, first_warm, ok_warm = startup_cost(cold=False)
    cold = None if args.quick else startup_cost(cold=True)
    emit("## Start-up cost (fresh process)")
    emit()
    emit(f"- `import kinverse`: {imp * 1e3:.0f} ms; first `solve` with the numba cache warm: {first_warm * 1e3:.0f} ms"
         f" (success {ok_warm})")
    if cold:
        emit(f"- first `solve` with an empty numba cache (compilation, once per install): {cold[1]:.1f} s")
    emit()

    verdicts = []
    batch_rows = []
    if args.pinned_only:
        pinned_section(emit, verdicts, args.robots, N)
        args.robots = []
    for name in args.robots:
        spec = SPECS[name]
        robot = robots.load(name)
        n = robot.dof
        rng = np.random.default_rng(42)
        Q = rng.uniform(robot.lower, robot.upper, (N, n))
        targets = robot.fk(Q)
        mid = 0.5 * (robot.lower + robot.upper)
        starts = {"mid": np.tile(mid, (N, 1)), "random": rng.uniform(robot.lower, robot.upper, (N, n))}
        warmup = robot.fk(np.random.default_rng(7).uniform(robot.lower, robot.upper, (5, n)))
        fk_diff = fk_against_pinocchio(robot, spec, np.random.default_rng(3))

        reasons = {}
        unbudgeted = {}
        peers = [("kinverse", "solve (lm, time_budget 5 ms)", kinverse_call(robot, reasons=reasons), None, True, 1),
                 ("kinverse", "solve (lm, no time budget: deterministic)",
                  kinverse_call(robot, reasons=unbudgeted, budget=None), None, True, 1)]
        notes = []
        factories = [lambda spec=spec, n=n: rtb_peers(spec, n, cap_slow), lambda spec=spec, n=n: [tracik_peer(spec, n)]]
        if not args.quick:
            factories += [lambda spec=spec, n=n: [pinocchio_peer(spec, n, cap_slow)],
                          lambda spec=spec, n=n: [ikpy_peer(spec, n, cap)],
                          lambda spec=spec, n=n: [pybullet_peer(spec, n, cap_slow)]]
        for factory in factories:
            made, err = safe(factory)
            if err:
                notes.append(err)
                continue
            for p in made:
                if args.quick and "ikine_LM" in p.call:
                    continue
                peers.append((p.library, p.call, p.solve, p.cap, p.restarts, p.threads))

        emit(f"## {name} ({n} DOF, {'DH' if robot.source and 'DH' in robot.source else 'URDF'} model; "
             f"kinverse FK vs pinocchio: {fk_diff:.1e})" if fk_diff is not None else f"## {name}")
        emit()
        emit("| library | call | restarts | threads | N | success mid | success random | median ms mid | "
             "p90 ms mid | median ms random | p90 ms random | mean iterations mid / random | "
             "median ratio peer/kinverse (mid / random) |")
        emit("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
        results = {}
        for library, call_name, call, peer_cap, restarts, threads in peers:
            row = {}
            for seed in SEEDS:
                res = run_single(robot, targets, starts[seed], call, peer_cap, warmup=warmup)
                row[seed] = summary(res)
            results[(library, call_name)] = row
            base = results[next(iter(results))]  # kinverse with the 5 ms budget
            ratio = " / ".join(f"{row[s]['median'] / base[s]['median']:.1f}x" for s in SEEDS)
            it = " / ".join("–" if row[s]["iterations"] is None else f"{row[s]['iterations']:.1f}" for s in SEEDS)
            emit(f"| {library} | {call_name} | {'yes' if restarts else 'no'} | {threads} | {row['mid']['n']} | "
                 f"{row['mid']['rate']:.1f}% | {row['random']['rate']:.1f}% | {row['mid']['median']:.3f} | "
                 f"{row['mid']['p90']:.3f} | {row['random']['median']:.3f} | {row['random']['p90']:.3f} | {it} | "
                 f"{'–' if library == 'kinverse' and 'budget 5' in call_name else ratio} |")
        emit()
        if reasons or unbudgeted:
            emit(f"kinverse's failures by reason (both seeds, warm-up included): with the 5 ms budget {reasons}, "
                 f"without {unbudgeted}. A 5 ms budget that binds after a few dozen steps (~50 us of work) "
                 "means the process was descheduled by other load on the machine.")
            emit()
        for note in notes:
            emit(f"(peer not run: {note})")
            emit()

        kv = results[("kinverse", "solve (lm, time_budget 5 ms)")]
        rtb = next((v for (lib, c), v in results.items() if "ik_LM [C++]" in c), None)
        for seed in SEEDS:
            verdicts.append((f"{name} {seed}: solve rate >= 99.9 %", kv[seed]["rate"] >= 99.9,
                             f"{kv[seed]['rate']:.1f} %"))
            if rtb:
                verdicts.append((f"{name} {seed}: median <= 1/2 of rtb ik_LM",
                                 kv[seed]["median"] <= 0.5 * rtb[seed]["median"],
                                 (f"{kv[seed]['median']:.3f} vs {rtb[seed]['median']:.3f} ms "
                                  f"(ratio {kv[seed]['median'] / rtb[seed]['median']:.2f})")))
                verdicts.append((f"{name} {seed}: p90 <= rtb ik_LM p90", kv[seed]["p90"] <= rtb[seed]["p90"],
                                 f"{kv[seed]['p90']:.3f} vs {rtb[seed]['p90']:.3f} ms"))

        # ------------------------------------------------------------ batch throughput
        pk, err = safe(lambda spec=spec, n=n, robot=robot: pytorch_kinematics_batch(spec, n, robot.lower, robot.upper))
        for seed in SEEDS:
            row = {"robot": name, "seed": seed}
            for workers in (1, os.cpu_count() or 1):
                solve_batch(robot, targets[:20], starts[seed][:20], workers=workers)
                b = solve_batch(robot, targets, starts[seed], workers=workers, time_budget=BUDGET)
                ok = np.array([check(robot, targets[k], b.q[k])[0] for k in range(N)])
                row[f"kv{workers}"] = (N / b.elapsed, 100.0 * ok.mean())
                failed = [b.reason_names[k] for k in np.flatnonzero(~ok)]
                if failed:
                    row.setdefault("failures", []).append(
                        f"{workers} thread(s): " + ", ".join(f"{x} x{failed.count(x)}" for x in sorted(set(failed))))
            if pk is not None:
                run, pk_call = pk
                for threads in (1, os.cpu_count() or 1):
                    run(targets[:20], mid if seed == "mid" else None, threads)
                    Qp, secs = run(targets, mid if seed == "mid" else None, threads)
                    ok = np.array([check(robot, targets[k], Qp[k])[0] for k in range(N)])
                    row[f"pk{threads}"] = (N / secs, 100.0 * ok.mean())
                row["pk_call"] = pk_call
            batch_rows.append(row)

    emit("## Batch throughput (solves per second, all N targets in one call)")
    emit()
    workers = os.cpu_count() or 1
    emit(f"kinverse: `solve_batch(robot, targets, q0, workers=w, time_budget=5e-3)` (threads over chunks of a "
         f"nogil kernel). pytorch-kinematics: {next((r['pk_call'] for r in batch_rows if 'pk_call' in r), 'n/a')}, "
         "with torch.set_num_threads(1) and (2); its random row samples its own start configurations (it takes "
         "no per-target seed). Success in parentheses, by the common check.")
    emit()
    emit(f"| robot | seed | kinverse 1 thread | kinverse {workers} threads | pytorch-kinematics 1 thread | "
         f"pytorch-kinematics {workers} threads | ratio best kinverse / best pytorch-kinematics |")
    emit("|---|---|---|---|---|---|---|")
    for r in batch_rows:
        k1, kw = r["kv1"], r[f"kv{workers}"]
        kbest = max((k1, kw), key=lambda x: x[0])
        cells = [f"{k1[0]:,.0f}/s ({k1[1]:.1f}%)", f"{kw[0]:,.0f}/s ({kw[1]:.1f}%)"]
        ratio = "n/a"
        if "pk1" in r:
            p1, pw = r["pk1"], r[f"pk{workers}"]
            pbest = max(p1[0], pw[0])
            cells += [f"{p1[0]:,.0f}/s ({p1[1]:.1f}%)", f"{pw[0]:,.0f}/s ({pw[1]:.1f}%)"]
            ratio = f"{kbest[0] / pbest:.1f}x"
            verdicts.append((f"{r['robot']} {r['seed']}: batch >= 10x pytorch-kinematics at >= 99.9 %",
                             kbest[0] >= 10 * pbest and kbest[1] >= 99.9, f"{ratio}, {kbest[1]:.1f} %"))
        else:
            cells += ["n/a", "n/a"]
        emit(f"| {r['robot']} | {r['seed']} | " + " | ".join(cells) + f" | {ratio} |")
    emit()
    failures = [f"{r['robot']} {r['seed']} ({'; '.join(r['failures'])})" for r in batch_rows if "failures" in r]
    if failures:
        emit("kinverse batch failures by reason: " + "; ".join(failures) + ". (time_budget after a few dozen "
             "steps: the thread was descheduled.)")
        emit()

    if not args.quick and args.scale and not args.pinned_only:
        import tracemalloc

        big = args.scale
        robot = robots.load("panda")
        Qb = np.random.default_rng(5).uniform(robot.lower, robot.upper, (big, robot.dof))
        Tb = robot.fk(Qb)
        del Qb
        tracemalloc.start()
        b = solve_batch(robot, Tb, seed=1, time_budget=BUDGET)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        results_bytes = sum(getattr(b, f).nbytes for f in ("q", "success", "position_error", "orientation_error",
                                                            "iterations", "restarts", "reason", "time", "seeds"))
        codes, counts = np.unique(b.reason[~b.success], return_counts=True)
        why = ", ".join(f"{REASONS[c]} x{k}" for c, k in zip(codes, counts)) or "none"
        emit(f"Scale: panda, {big:,} targets from the home configuration, `solve_batch(..., time_budget=5e-3)`, "
             f"{workers} threads: {big / b.elapsed:,.0f} solves/s, solver-reported success "
             f"{100 * b.success_rate:.3f} % (failures: {why}), {b.elapsed:.1f} s. Peak memory allocated during the call "
             f"{peak / 2**20:.0f} MB, of which the returned arrays are {results_bytes / 2**20:.0f} MB "
             f"(inputs: {Tb.nbytes / 2**20:.0f} MB of targets): the solver's own scratch is per thread.")
        emit()

    if not args.pinned_only:
        pinned_section(emit, verdicts, args.robots, N)

    # ---------------------------------------------------------------- position only
    emit("## Position only (m = 3)")
    emit()
    emit("Same targets, position rows only (success: position error < 1e-5 m and within limits), random seeds. "
         "kinverse methods with `task=Task.position()` and the 5 ms budget (the transpose schemes, capped at 200 "
         "targets, converge linearly: hundreds to thousands of steps, 2000 per attempt); rtb ik_LM with mask "
         "[1, 1, 1, 0, 0, 0].")
    emit()
    emit("| robot | method | N | success | median ms | p90 ms | mean iterations | kinverse failures by reason |")
    emit("|---|---|---|---|---|---|---|---|")
    for name in args.robots:
        robot = robots.load(name)
        rng = np.random.default_rng(42)
        Q = rng.uniform(robot.lower, robot.upper, (N, robot.dof))
        targets = robot.fk(Q)
        starts = rng.uniform(robot.lower, robot.upper, (N, robot.dof))
        warmup = robot.fk(np.random.default_rng(7).uniform(robot.lower, robot.upper, (5, robot.dof)))
        for method in ("lm", "transpose", "transpose-robust"):
            try:
                solve(robot, targets[0][:3, 3], starts[0], method=method, task=Task.position(), max_iterations=5)
            except kinverse.SolverError as exc:
                emit(f"| {name} | kinverse {method} | – | not available: {exc} | | | | |")
                continue
            why = {}
            call = kinverse_call(robot, Task.position(), method, reasons=why)
            cap_m = None if method == "lm" else min(N, 200)
            res = run_single(robot, targets, starts, lambda T, q0, call=call: call(T[:3, 3], q0), cap_m, True, warmup)
            s = summary(res)
            emit(f"| {name} | kinverse {method} | {s['n']} | {s['rate']:.1f}% | {s['median']:.3f} | {s['p90']:.3f} | "
                 f"{s['iterations']:.1f} | {why or '–'} |")
        made, err = safe(lambda spec=SPECS[name]: __import__("roboticstoolbox").Robot.URDF(spec.urdf).ets(
            start=spec.base, end=spec.tip))
        if made is not None:
            mask = np.array([1, 1, 1, 0, 0, 0], dtype=float)

            def rtb_call(T, q0, ets=made, mask=mask):
                s = ets.ik_LM(T, q0=q0, ilimit=30, slimit=100, tol=1e-12, mask=mask, joint_limits=True)
                return (np.asarray(s.q) if s.success else None), s.iterations

            res = run_single(robot, targets, starts, rtb_call, None, True, warmup)
            s = summary(res)
            emit(f"| {name} | rtb ik_LM [C++] masked | {s['n']} | {s['rate']:.1f}% | {s['median']:.3f} | "
                 f"{s['p90']:.3f} | {s['iterations']:.1f} | |")
    emit()

    emit("## Targets (issue 5)")
    emit()
    emit(f"- First solve in a fresh process with the cache warm: {first_warm * 1e3:.0f} ms "
         f"(import {imp * 1e3:.0f} ms)" + (f"; compiling from an empty cache: {cold[1]:.1f} s" if cold else ""))
    for what, met, figure in verdicts:
        emit(f"- {'met' if met else '**NOT met**'}: {what} ({figure})")
    emit()
    emit(f"Total benchmark time: {time.perf_counter() - started:.0f} s.")
    if out_path:
        Path(out_path).parent.mkdir(parents=True, exist_ok=True)
        Path(out_path).write_text("\n".join(lines) + "\n", encoding="utf-8")
        print(f"\nwrote {out_path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
