"""Sweep: robot files nobody here wrote, read by kinverse and judged by their own simulators.

Sources (each skipped with a note when its package is absent; nothing is downloaded):

- ``urdf``: every ``*.urdf`` of ``pybullet_data``, ``robosuite``, ``rtbdata`` (robotics-toolbox's
  data) and ``mani_skill``, judged by pinocchio (poses and Jacobians of every link frame) and by
  pybullet (``getLinkState`` with ``computeForwardKinematics``, outputs 4/5: the URDF link frame,
  float32; its ``calculateJacobian`` at the link origin only where pinocchio is absent, since it
  differs from pinocchio, kinverse and differences on some files).
- ``mjcf``: every ``*.xml`` MuJoCo compiles in ``robosuite``, ``gymnasium_robotics``,
  ``dm_control``, ``pybullet_data/mjcf``, ``metaworld``, ``myosuite`` and ``mani_skill``, judged
  by ``mj_kinematics``, ``mj_jacBody`` and ``mj_jacSite``; ``file_root`` is the package's folder
  (their meshes lie beside the models).

For every file kinverse reads: every frame's pose at random q against the judge (1e-9; pybullet
gives float32 poses, 1e-6), every Jacobian against the judge and central differences, up to
four root-to-leaf chains against the tree, an IK round trip per chain, and ``kinverse fk FILE
--frame LEAF``. A file kinverse refuses must raise a KinverseError (the message is printed);
anything else is a finding.

Run:  python benchmarks/sweep_files.py [urdf] [mjcf] [--site DIR] [--no-ik] [--no-random-urdfs]
(pybullet and mujoco may live in different environments: run once in each, and ``--site``
adds a site-packages folder in which to look for the data packages). Writes nothing.
"""

from __future__ import annotations

import argparse
import contextlib
import glob
import importlib.util
import io
import json
import math
import os
import pathlib
import sys
import traceback

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))
from kinverse import KinverseError, Model, solve  # noqa: I001
from kinverse.cli import main as cli

MOVING = ("revolute", "continuous", "prismatic")
#: (package, glob under it) of the files swept; a package that is not installed is skipped.
URDF_SOURCES = (("pybullet_data", "**/*.urdf"), ("robosuite", "**/*.urdf"), ("rtbdata", "**/*.urdf"),
                ("mani_skill", "**/*.urdf"))
MJCF_SOURCES = (("robosuite", "models/assets/**/*.xml"), ("gymnasium_robotics", "envs/assets/**/*.xml"),
                ("dm_control", "**/*.xml"), ("pybullet_data", "mjcf/**/*.xml"), ("metaworld", "**/*.xml"),
                ("myosuite", "**/*.xml"), ("mani_skill", "**/*.xml"))


def package_dir(name: str, sites: list[str]) -> str | None:
    """The folder of an installed package, without importing it (data packages need no deps)."""
    for site in sites:
        if os.path.isdir(os.path.join(site, name)):
            return os.path.join(site, name)
    try:
        spec = importlib.util.find_spec(name)
    except (ImportError, ValueError):
        return None
    return list(spec.submodule_search_locations)[0] if spec and spec.submodule_search_locations else None


def draw(model_or_robot, rng):
    lo = np.where(np.isfinite(model_or_robot.lower), model_or_robot.lower, -math.pi)
    hi = np.where(np.isfinite(model_or_robot.upper), model_or_robot.upper, math.pi)
    return rng.uniform(lo, hi)


def joint_values(model, q):
    """Joint name -> value of every moving joint (coordinates, mimic joints, locked joints)."""
    d, held = model.description, dict(model.locked)
    coordinate = {n: float(q[i]) for i, n in enumerate(model.joint_names)}
    values = {}
    for spec in d.joints:
        if spec.kind in MOVING:
            source, m, o = d.couplings.get(spec.name, (spec.name, 1.0, 0.0))
            values[spec.name] = m * (coordinate[source] if source in coordinate else held[source]) + o
    return values


def differences(model, q, frames, h=1e-6):
    """Central-difference Jacobians (k, 6, n) of frames, angular rows from dR R^T."""
    J = np.zeros((len(frames), 6, model.dof))
    R = model.fk(q, frames)[:, :3, :3]
    for k in range(model.dof):
        step = np.zeros(model.dof)
        step[k] = h
        Tp, Tm = model.fk(q + step, frames), model.fk(q - step, frames)
        J[:, :3, k] = (Tp[:, :3, 3] - Tm[:, :3, 3]) / (2 * h)
        W = (Tp[:, :3, :3] - Tm[:, :3, :3]) / (2 * h) @ R.transpose(0, 2, 1)
        J[:, 3:, k] = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=1)
    return J


class Tally:
    def __init__(self, name: str) -> None:
        self.name, self.files, self.frames, self.refused, self.judge_failed = name, 0, 0, 0, 0
        self.worst = {"fk": 0.0, "pybullet fk": 0.0, "jacobian": 0.0, "differences": 0.0, "chain": 0.0}
        self.ik, self.ik_solved, self.findings = 0, 0, []

    def note(self, key: str, error: float) -> float:
        self.worst[key] = max(self.worst[key], error)
        return error

    def report(self) -> None:
        worst = ", ".join(f"{k} {v:.1e}" for k, v in self.worst.items())
        print(f"== {self.name}: {self.files} files read ({self.frames} frames), {self.refused} refused with a "
              f"KinverseError, {self.judge_failed} the judge cannot load; worst errors: {worst}; IK round trips "
              f"{self.ik_solved}/{self.ik}; findings: {len(self.findings)}")
        for finding in self.findings:
            print("   FINDING", finding)


def check_chains(model, path, rng, tally, ik, file_root=None, problems=None):
    """Leaf chains against the tree, an IK round trip each, and ``kinverse fk FILE --frame``."""
    d = model.description
    q = draw(model, rng)
    leaves = [leaf for leaf in d.leaves(d.root()) if leaf in model.index and np.abs(model.jacobian(q, leaf)).max()]
    for leaf in leaves[:4]:
        robot = model.chain(leaf)
        columns = [model.joint_names.index(n) for n in robot.joint_names]
        q = draw(model, rng)
        T, J = model.fk_jacobian(q, leaf)
        error = max(np.abs(robot.fk(q[columns]) - T).max(), np.abs(robot.jacobian(q[columns]) - J[:, columns]).max(),
                    np.abs(np.delete(J, columns, axis=1)).max(initial=0.0))
        if tally.note("chain", float(error)) > 1e-9:
            problems.append(f"chain {leaf}: {error:.1e} from the tree")
        if ik:
            target = robot.fk(draw(robot, rng))
            result = solve(robot, target, draw(robot, rng), seed=1)
            tally.ik += 1
            residual = float(np.linalg.norm(robot.fk(result.q)[:3, 3] - target[:3, 3]))
            tally.ik_solved += bool(result.success and residual < 1e-5)
            if not result.success or residual > 1e-5:
                problems.append(f"IK to {leaf} ({robot.dof} joints): {result.reason}, residual {residual:.1e}")
    if leaves:
        q = draw(model, rng)
        argv = ["fk", path, "--frame", leaves[0], "--json"] + (["--file-root", file_root] if file_root else [])
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = cli(argv + ["--"] + [repr(float(v)) for v in q])
        if code != 0:
            problems.append(f"kinverse fk exit {code}: {err.getvalue().strip()[-200:]}")
        else:
            printed = np.array(json.loads(out.getvalue())["frames"][leaves[0]]["matrix"])
            if np.abs(printed - model.fk(q, leaves[0])).max() > 1e-9:
                problems.append("kinverse fk prints another pose than Model.fk")


def read(tally, path, build):
    """kinverse's model of a file, or None when refused (a KinverseError) or broken (a finding)."""
    try:
        return build()
    except KinverseError as exc:
        tally.refused += 1
        print(f"   refused {path}: {type(exc).__name__}: {exc}")
    except Exception:  # a raw error is what the sweep looks for
        tally.findings.append(f"{path}: raw error\n{traceback.format_exc(limit=4)}")
    return None


# ------------------------------------------------------------------ URDF: pybullet and pinocchio
def sweep_urdf(name, root, pattern, rng, ik, random_urdfs):
    import pybullet as pb
    try:
        import pinocchio as pin
    except ImportError:
        pin = None
        print("   (pinocchio is not installed: pybullet judges alone)")
    tally = Tally(f"{name} URDF")
    client = pb.connect(pb.DIRECT)
    files = sorted(glob.glob(os.path.join(root, pattern), recursive=True))
    files = [f for f in files if random_urdfs or "random_urdfs" not in f]

    def pose(position, quaternion):
        T = np.eye(4)
        T[:3, :3] = np.reshape(pb.getMatrixFromQuaternion(quaternion), (3, 3))
        T[:3, 3] = position
        return T

    for path in files:
        model = read(tally, path, lambda p=path: Model.from_urdf(p))
        if model is None:
            continue
        try:
            body = pb.loadURDF(path, useFixedBase=True, physicsClientId=client)
        except pb.error:  # a mesh it cannot find (package:// paths): pinocchio alone judges
            body = None
        try:
            judge = pin.buildModelFromUrdf(path) if pin is not None else None
        except ValueError:
            judge = None
        if body is None and judge is None:
            tally.judge_failed += 1
            continue
        tally.files += 1
        tally.frames += len(model.frames)
        problems = []
        info, link, movable, base = [], {}, [], np.eye(4)
        if body is not None:
            info = [pb.getJointInfo(body, i) for i in range(pb.getNumJoints(body))]
            link = {pb.getBodyInfo(body)[0].decode(): -1} | {row[12].decode(): i for i, row in enumerate(info)}
            dynamics = pb.getDynamicsInfo(body, -1)
            base = pose(*pb.getBasePositionAndOrientation(body)) @ np.linalg.inv(pose(dynamics[3], dynamics[4]))
            movable = [i for i, row in enumerate(info) if row[2] != pb.JOINT_FIXED]
        for trial in range(3):
            q = draw(model, rng)
            values = joint_values(model, q)
            for i in movable:
                pb.resetJointState(body, i, values.get(info[i][1].decode(), 0.0))
            T, J = model.fk_jacobian(q, list(model.frames))
            for f, name in enumerate(model.frames if body is not None else ()):
                i = link.get(name, -1)
                state = pb.getLinkState(body, i, computeForwardKinematics=True) if i >= 0 else None
                Tj = np.linalg.inv(base) @ pose(state[4], state[5]) if state else np.eye(4)
                # pybullet's poses are float32: 1e-6 relative to the distance from the base.
                if tally.note("pybullet fk", float(np.abs(T[f] - Tj).max())) > 1e-6 * max(1.0, np.abs(Tj[:3, 3]).max()):
                    problems.append(f"pose of {name} differs from pybullet's")
                if i < 0 or not movable or judge is not None:
                    continue  # pinocchio, when there, judges the Jacobians (pybullet's differ on some files)
                positions = [values.get(info[k][1].decode(), 0.0) for k in movable]
                try:
                    linear, angular = pb.calculateJacobian(body, i, [0.0] * 3, positions, [0.0] * len(movable),
                                                           [0.0] * len(movable))
                except (pb.error, SystemError):
                    continue  # pybullet's own dimension check fails on some files; differences judge them
                Jb = np.vstack([base[:3, :3].T @ np.array(linear), base[:3, :3].T @ np.array(angular)])
                Jm = np.zeros((6, model.dof))
                for c, k in enumerate(movable):
                    name_k = info[k][1].decode()
                    source, m, _ = model.description.couplings.get(name_k, (name_k, 1.0, 0.0))
                    if source in model.joint_names:
                        Jm[:, model.joint_names.index(source)] += m * Jb[:, c]
                if tally.note("jacobian", float(np.abs(J[f] - Jm).max())) > 1e-6:
                    problems.append(f"Jacobian of {name} differs from pybullet's")
            if trial == 0 and model.dof:
                error = np.abs(J - differences(model, q, list(model.frames))).max()
                if tally.note("differences", float(error)) > 1e-5:
                    problems.append(f"Jacobian vs central differences {error:.1e}")
            if judge is not None:
                data, full = judge.createData(), pin.neutral(judge)
                for name, value in values.items():
                    if not judge.existJointName(name):
                        continue
                    joint = judge.joints[judge.getJointId(name)]
                    full[joint.idx_q:joint.idx_q + joint.nq] = value if joint.nq == 1 else (np.cos(value), np.sin(value))
                pin.computeJointJacobians(judge, data, full)
                pin.updateFramePlacements(judge, data)
                velocity = {name: judge.joints[judge.getJointId(name)].idx_v for name in values
                            if judge.existJointName(name)}
                for f, name in enumerate(model.frames):
                    if not judge.existFrame(name, pin.BODY):
                        problems.append(f"pinocchio has no frame {name}")
                        continue
                    frame = judge.getFrameId(name, pin.BODY)
                    if tally.note("fk", float(np.abs(T[f] - data.oMf[frame].homogeneous).max())) > 1e-9:
                        problems.append(f"pose of {name} differs from pinocchio's")
                    if judge.nv == 0:  # (pinocchio's getFrameJacobian crashes on a model without joints)
                        continue
                    Jp = np.reshape(pin.getFrameJacobian(judge, data, frame, pin.LOCAL_WORLD_ALIGNED), (6, -1))
                    Jm = np.zeros((6, model.dof))
                    for joint, v in velocity.items():  # mimic joints are joints of their own in pinocchio
                        source, m, _ = model.description.couplings.get(joint, (joint, 1.0, 0.0))
                        if source in model.joint_names:
                            Jm[:, model.joint_names.index(source)] += m * Jp[:, v]
                    if tally.note("jacobian", float(np.abs(J[f] - Jm).max())) > 1e-9:
                        problems.append(f"Jacobian of {name} differs from pinocchio's")
        if model.dof:
            check_chains(model, path, rng, tally, ik, problems=problems)
        if body is not None:
            pb.removeBody(body)
        if problems:
            tally.findings.append(f"{os.path.relpath(path, root)}: " + "; ".join(dict.fromkeys(problems)))
    pb.disconnect(client)
    return tally


# ------------------------------------------------------------------ MJCF: MuJoCo
def sweep_mjcf(name, root, pattern, rng, ik):
    import mujoco
    tally = Tally(f"{name} MJCF")
    for path in sorted(glob.glob(os.path.join(root, pattern), recursive=True)):
        try:
            mm = mujoco.MjModel.from_xml_path(path)
        except ValueError:
            tally.judge_failed += 1  # a fragment (a robot without its assets, a gripper to attach)
            continue
        floating = False
        if mujoco.mjtJoint.mjJNT_FREE in set(mm.jnt_type.tolist()):
            try:
                Model.from_mjcf(path, file_root=root)
            except KinverseError as exc:  # one free joint at the root: a floating base
                floating = "floating=True" in str(exc)
        model = read(tally, path, lambda p=path, f=floating: Model.from_mjcf(p, floating=f, file_root=root))
        if model is None:
            continue
        tally.files += 1
        tally.frames += len(model.frames)
        problems: list[str] = []
        data = mujoco.MjData(mm)
        bodies = [mujoco.mj_id2name(mm, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}" for b in range(mm.nbody)]
        sites = [mujoco.mj_id2name(mm, mujoco.mjtObj.mjOBJ_SITE, s) or f"site{s}" for s in range(mm.nsite)]
        frames = bodies + [s if s not in bodies else f"{s}(site)" for s in sites]
        index = {n: i for i, n in enumerate(model.joint_names)}
        for trial in range(3):
            q = draw(model, rng)
            qpos, columns = mm.qpos0.copy(), []
            for j in range(mm.njnt):
                joint = mujoco.mj_id2name(mm, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"
                adr = mm.jnt_qposadr[j]
                if mm.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
                    T = model.fk(q, bodies[mm.jnt_bodyid[j]])
                    quat = np.empty(4)
                    mujoco.mju_mat2Quat(quat, T[:3, :3].reshape(-1))
                    qpos[adr:adr + 7] = np.concatenate([T[:3, 3], quat])
                    continue
                if joint in index:
                    qpos[adr], column, m = q[index[joint]], index[joint], 1.0
                elif joint in model.mimic:
                    source, m, o = model.mimic[joint]
                    qpos[adr], column = m * q[index[source]] + o, index[source]
                else:
                    qpos[adr], column, m = dict(model.locked)[joint], None, 0.0
                if column is not None:
                    columns.append((mm.jnt_dofadr[j], column, m))
            data.qpos[:] = qpos
            mujoco.mj_kinematics(mm, data)
            mujoco.mj_comPos(mm, data)
            T, J = model.fk_jacobian(q, frames)
            for k, frame in enumerate(frames):
                jacp, jacr = np.zeros((3, mm.nv)), np.zeros((3, mm.nv))
                if k < len(bodies):
                    position, matrix = data.xpos[k], data.xmat[k]
                    mujoco.mj_jacBody(mm, data, jacp, jacr, k)
                else:
                    s = k - len(bodies)
                    position, matrix = data.site_xpos[s], data.site_xmat[s]
                    mujoco.mj_jacSite(mm, data, jacp, jacr, s)
                error = max(np.abs(T[k, :3, 3] - position).max(), np.abs(T[k, :3, :3] - matrix.reshape(3, 3)).max())
                if tally.note("fk", float(error)) > 1e-9:
                    problems.append(f"pose of {frame} differs from MuJoCo's")
                reference = np.zeros((6, model.dof))
                for v, column, m in columns:
                    reference[:, column] += m * np.concatenate([jacp[:, v], jacr[:, v]])
                skip = 6 if floating else 0  # the floating base's columns are derivatives by x, y, z, rpy
                if tally.note("jacobian", float(np.abs(J[k][:, skip:] - reference[:, skip:]).max(initial=0))) > 1e-9:
                    problems.append(f"Jacobian of {frame} differs from MuJoCo's")
            if trial == 0 and model.dof:
                Jd = differences(model, q, frames)
                error = float(np.abs(J - Jd).max() / max(1.0, np.abs(Jd).max()))
                if tally.note("differences", error) > 1e-5:
                    problems.append(f"Jacobian vs central differences {error:.1e}")
        if model.dof and not floating:
            check_chains(model, path, rng, tally, ik, file_root=root, problems=problems)
        if problems:
            tally.findings.append(f"{os.path.relpath(path, root)}: " + "; ".join(dict.fromkeys(problems)))
    return tally


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sources", nargs="*", choices=["urdf", "mjcf", []], default=None)
    parser.add_argument("--site", action="append", default=[], help="a site-packages folder with data packages")
    parser.add_argument("--no-ik", action="store_true")
    parser.add_argument("--no-random-urdfs", action="store_true", help="skip pybullet_data's 1000 one-link objects")
    args = parser.parse_args()
    sources = args.sources or ["urdf", "mjcf"]
    rng = np.random.default_rng(0)
    tallies = []
    kinds = {"urdf": ("pybullet", URDF_SOURCES, lambda name, root, pattern: sweep_urdf(
                 name, root, pattern, rng, not args.no_ik, not args.no_random_urdfs)),
             "mjcf": ("mujoco", MJCF_SOURCES,
                      lambda name, root, pattern: sweep_mjcf(name, root, pattern, rng, not args.no_ik))}
    for kind in ("urdf", "mjcf"):
        judge, listed, sweep = kinds[kind]
        if kind not in sources:
            continue
        if importlib.util.find_spec(judge) is None:
            print(f"-- {kind}: {judge} not installed; skipped")
            continue
        for name, pattern in listed:
            root = package_dir(name, args.site)
            if root is None:
                print(f"-- {kind}: {name} not installed; skipped")
                continue
            tallies.append(sweep(name, root, pattern))
    for tally in tallies:
        tally.report()


if __name__ == "__main__":
    main()
