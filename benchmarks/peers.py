"""Adapters that give every IK library of the benchmark one call: ``solve(T, q0) -> (q, iterations)``.

Each adapter is built for one robot from the same kinematics-only URDF kinverse's model is
checked against, calls the library the way its documentation recommends (options noted
in ``call``), and returns the joint vector in kinverse's joint order, or None when the
library reports no solution. Success is never taken from the library: the benchmark
checks every returned q with one common forward kinematics.

Every library is imported inside its adapter, so a missing one only drops its rows.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class Peer:
    """One library's solver for one robot.

    Attributes:
        library: Distribution name (for the versions table).
        call: The call and its options, as printed in the report.
        solve: ``solve(T (4, 4), q0 (n,)) -> (q (n,) or None, iterations or None)``.
        restarts: Whether the call itself restarts from random configurations.
        threads: Threads the call uses.
        cap: Largest number of targets run (slow libraries), or None.
    """

    library: str
    call: str
    solve: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray | None, float | None]]
    restarts: bool = False
    threads: int = 1
    cap: int | None = None
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class RobotSpec:
    """A benchmark robot: kinverse name, URDF file, base and tip links."""

    name: str
    urdf: str
    base: str
    tip: str


# ---------------------------------------------------------------------- roboticstoolbox
def rtb_peers(spec: RobotSpec, n: int, python_cap: int) -> list[Peer]:
    import roboticstoolbox as rtb

    ets = rtb.Robot.URDF(spec.urdf).ets(start=spec.base, end=spec.tip)
    if ets.n != n:
        raise RuntimeError(f"rtb chain of {spec.name} has {ets.n} joints, expected {n}")

    def ik_lm(T, q0):
        s = ets.ik_LM(T, q0=q0, ilimit=30, slimit=100, tol=1e-12, joint_limits=True)
        return (np.asarray(s.q, dtype=float) if s.success else None), s.iterations

    def ikine_lm(T, q0):
        s = ets.ikine_LM(T, q0=q0, ilimit=30, slimit=100, tol=1e-12, joint_limits=True, seed=0)
        return (np.asarray(s.q, dtype=float) if s.success else None), s.iterations

    return [
        Peer("roboticstoolbox-python", "ets.ik_LM [C++] (ilimit=30, slimit=100, tol=1e-12, joint_limits=True)",
             ik_lm, restarts=True),
        Peer("roboticstoolbox-python", "ets.ikine_LM [Python] (ilimit=30, slimit=100, tol=1e-12, joint_limits=True)",
             ikine_lm, restarts=True, cap=python_cap),
    ]


# ---------------------------------------------------------------------- TRAC-IK
def _quaternion_xyzw(R: np.ndarray) -> tuple[float, float, float, float]:
    from kinverse.transforms import matrix_to_quaternion

    w, x, y, z = matrix_to_quaternion(R)
    return float(x), float(y), float(z), float(w)


def tracik_peer(spec: RobotSpec, n: int) -> Peer:
    import pytracik

    with open(spec.urdf, encoding="utf-8") as f:
        text = f.read()
    solver = pytracik.TRAC_IK(spec.base, spec.tip, text, 0.005, 5e-6, pytracik.SolveType.Speed)
    if pytracik.get_num_joints(solver) != n:
        raise RuntimeError(f"TRAC-IK chain of {spec.name} has the wrong number of joints")

    def call(T, q0):
        qx, qy, qz, qw = _quaternion_xyzw(T[:3, :3])
        r = pytracik.ik(solver, np.asarray(q0, dtype=float), T[0, 3], T[1, 3], T[2, 3], qx, qy, qz, qw)
        return (np.asarray(r[1:], dtype=float) if r[0] >= 0 else None), None

    return Peer("pytracik", "TRAC_IK Speed (timeout 5 ms, eps 5e-6); two threads (KDL + SQP)", call,
                restarts=True, threads=2)


# ---------------------------------------------------------------------- ikpy
def ikpy_peer(spec: RobotSpec, n: int, cap: int) -> Peer:
    import logging

    import ikpy.chain

    logging.getLogger("ikpy").setLevel(logging.ERROR)
    chain = ikpy.chain.Chain.from_urdf_file(spec.urdf, base_elements=[spec.base], symbolic=False)
    active = [i for i, link in enumerate(chain.links) if getattr(link, "joint_type", "fixed") != "fixed"]
    chain.active_links_mask = np.array([i in active for i in range(len(chain.links))])
    if len(active) != n:
        raise RuntimeError(f"ikpy chain of {spec.name} has {len(active)} active joints, expected {n}")

    def call(T, q0):
        full = np.zeros(len(chain.links))
        full[active] = q0
        out = chain.inverse_kinematics_frame(T, initial_position=full, orientation_mode="all")
        return np.asarray(out, dtype=float)[active], None

    return Peer("ikpy", "Chain.inverse_kinematics_frame(orientation_mode='all'), defaults", call, cap=cap)


# ---------------------------------------------------------------------- pinocchio
def pinocchio_peer(spec: RobotSpec, n: int, cap: int) -> Peer:
    import pinocchio as pin

    model = pin.buildModelFromUrdf(spec.urdf)
    data = model.createData()
    frame = model.getFrameId(spec.tip)
    if model.nq != n:
        raise RuntimeError(f"pinocchio model of {spec.name} has nq = {model.nq}, expected {n}")
    eps, it_max, dt, damp = 5e-6, 1000, 1e-1, 1e-12

    def call(T, q0):
        # The damped pseudo-inverse CLIK loop of pinocchio's documentation
        # (examples/inverse-kinematics.py), on the tip frame; it ignores joint limits.
        oMdes = pin.SE3(T[:3, :3].copy(), T[:3, 3].copy())
        q = np.array(q0, dtype=float)
        for i in range(it_max):
            pin.framesForwardKinematics(model, data, q)
            iMd = data.oMf[frame].actInv(oMdes)
            err = pin.log(iMd).vector
            if np.linalg.norm(err) < eps:
                return q, i
            J = pin.computeFrameJacobian(model, data, q, frame)
            J = -np.dot(pin.Jlog6(iMd.inverse()), J)
            v = -J.T.dot(np.linalg.solve(J.dot(J.T) + damp * np.eye(6), err))
            q = pin.integrate(model, q, v * dt)
        return None, it_max

    return Peer("pin", f"documented CLIK loop (DT={dt}, damp={damp}, IT_MAX={it_max}, eps={eps})", call, cap=cap)


# ---------------------------------------------------------------------- PyBullet
def pybullet_peer(spec: RobotSpec, n: int, cap: int) -> Peer:
    import pybullet as p

    client = p.connect(p.DIRECT)
    body = p.loadURDF(spec.urdf, useFixedBase=True, physicsClientId=client)
    movable, tip = [], None
    for j in range(p.getNumJoints(body, physicsClientId=client)):
        info = p.getJointInfo(body, j, physicsClientId=client)
        if info[2] != p.JOINT_FIXED:
            movable.append(j)
        if info[12].decode() == spec.tip:
            tip = j
    if len(movable) != n or tip is None:
        raise RuntimeError(f"pybullet model of {spec.name}: {len(movable)} movable joints, tip {tip}")

    def call(T, q0):
        for j, v in zip(movable, q0):
            p.resetJointState(body, j, float(v), physicsClientId=client)
        out = p.calculateInverseKinematics(body, tip, T[:3, 3].tolist(), list(_quaternion_xyzw(T[:3, :3])),
                                           maxNumIterations=1000, residualThreshold=1e-9,
                                           physicsClientId=client)
        return np.asarray(out, dtype=float)[:n], None

    return Peer("pybullet", "calculateInverseKinematics(maxNumIterations=1000, residualThreshold=1e-9)", call,
                cap=cap)


# ---------------------------------------------------------------------- pytorch-kinematics
def pytorch_kinematics_batch(spec: RobotSpec, n: int, lower: np.ndarray, upper: np.ndarray):
    """A batched solver ``run(T (N, 4, 4), q0 (n,) or None, threads) -> (Q (N, n), seconds)``.

    ``q0=None`` lets it sample its start configurations (it takes no per-target seed).
    """
    import pytorch_kinematics as pk
    import torch

    with open(spec.urdf, "rb") as f:
        chain = pk.build_serial_chain_from_urdf(f.read(), end_link_name=spec.tip, root_link_name=spec.base)
    chain = chain.to(dtype=torch.float64)
    limits = torch.tensor(np.stack([lower, upper], axis=1), dtype=torch.float64)

    def run(T, q0, threads=1):
        torch.set_num_threads(threads)
        torch.manual_seed(0)
        ik = pk.PseudoInverseIK(
            chain, max_iterations=50, num_retries=1, joint_limits=limits,
            retry_configs=None if q0 is None else torch.tensor(q0[None], dtype=torch.float64),
            early_stopping_any_converged=True, pos_tolerance=5e-6, rot_tolerance=5e-5,
        )
        goal = pk.Transform3d(matrix=torch.tensor(T, dtype=torch.float64))
        start = time.perf_counter()
        sol = ik.solve(goal)
        elapsed = time.perf_counter() - start
        return sol.solutions[:, 0, :].detach().numpy().astype(float), elapsed

    return run, ("PseudoInverseIK batched (float64, max_iterations=50, num_retries=1, "
                 "early_stopping_any_converged, pos/rot tolerance 5e-6 m / 5e-5 rad)")
