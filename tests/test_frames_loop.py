"""track, converge and ClosedLoop with a target per frame of a Model (Baxter's two hands), with any law
and task priority. Judges: pinocchio's forward kinematics of the same URDF (tracking), finite
differences of the model's FK (the primary's Jacobian in the priority checks), the primary-only run,
and the serial loop on ``model.chain(frame)`` (one frame gives the same run)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import kinverse
from kinverse import (
    ClosedLoop,
    DampedLeastSquares,
    InputError,
    JacobianTranspose,
    Level,
    PseudoInverse,
    SolverError,
    Task,
    TrackResult,
    robots,
    trajectories,
)
from kinverse.clik import laws
from kinverse.transforms import rpy_to_matrix, transform

pin = pytest.importorskip("pinocchio")

HANDS = ("left_gripper", "right_gripper")
ORIENTATION = Task.select(["rx", "ry", "rz"])


def _pinocchio_positions(path, model, Q, frames):
    """Hand positions (N, k, 3) from pinocchio (mimic joints set from their sources)."""
    pm = pin.buildModelFromUrdf(path)
    data = pm.createData()
    ids = [pm.getFrameId(f) for f in frames]
    out = np.empty((len(Q), len(frames), 3))
    for k, q in enumerate(Q):
        values = dict(zip(model.joint_names, q))
        for name, (source, m, o) in model.mimic.items():
            values[name] = m * values[source] + o
        for name, value in model.locked:
            values[name] = value
        full = np.zeros(pm.nq)
        for i in range(1, pm.njoints):
            full[pm.idx_qs[i]] = values[pm.names[i]]
        pin.framesForwardKinematics(pm, data, full)
        out[k] = [data.oMf[i].translation for i in ids]
    return out


def _lines(model, q0, dt=0.01, duration=1.0):
    T0 = model.fk(q0, list(HANDS))
    out = {}
    for i, f in enumerate(HANDS):
        end = T0[i].copy()
        end[:3, 3] += [0.08, 0.06 * (1 - 2 * i), 0.05]
        out[f] = trajectories.line(T0[i], end, duration, dt)
    return out


class ZeroLaw:
    """A user's law (not a kinverse Law): a plain object with joint_velocity and applied_gains."""

    def __init__(self, gain):
        self.gain = gain

    def joint_velocity(self, q, J, e, xdot_d):
        return self.gain * np.linalg.lstsq(J, xdot_d + 20.0 * e, rcond=None)[0]

    def applied_gains(self, J):
        return np.full(J.shape[0], 20.0)


# ------------------------------------------------------------------------- two hands, two lines
@pytest.mark.parametrize("law", [PseudoInverse(40.0), DampedLeastSquares(40.0, damping=1e-4),
                                 JacobianTranspose(20.0, robust=True), ZeroLaw(1.0),
                                 laws.get("pinv").make(40.0)], ids=["pinv", "dls", "transpose", "user", "registry"])
def test_two_hands_track_two_lines(baxter, law):
    path, model = baxter
    q0 = model.home
    lines = _lines(model, q0)
    r = kinverse.track(model, lines, q0, law, task={f: Task.position() for f in HANDS})
    assert r.status == "completed" and r.q.shape == (len(lines[HANDS[0]]), model.dof)
    p = _pinocchio_positions(path, model, r.q, HANDS)
    desired = np.stack([lines[f].positions for f in HANDS], axis=1)
    err = np.linalg.norm(p - desired, axis=2)  # (N, 2), judged by pinocchio
    assert np.allclose(err, r.position_errors[0], atol=1e-9)
    assert err[0].max() < 1e-12
    tolerance = 3e-2 if isinstance(law, JacobianTranspose) else 2e-4  # the transpose lags without feed-forward
    assert err.max() < tolerance
    # the error converges once the line stops (a constant target for the last samples)
    hold = {f: trajectories.sampled(np.arange(150) * 0.01, np.repeat(lines[f].positions[-1:], 150, axis=0))
            for f in HANDS}
    r2 = kinverse.track(model, hold, r.q[-1], law, task={f: Task.position() for f in HANDS})
    e = np.linalg.norm(_pinocchio_positions(path, model, r2.q, HANDS) - desired[-1], axis=2).max(axis=1)
    assert e[-1] < 0.5 * e[0] + 1e-9 and np.all(np.diff(e) <= 1e-12)


def test_a_trajectory_without_a_task_tracks_its_position(baxter):
    """As on one chain: a line built without an orientation (whose poses hold the identity) must
    not be tracked as a pose by default."""
    _, model = baxter
    q0 = model.home
    start = model.fk(q0, HANDS[0])[:3, 3]
    line = trajectories.line(start, start + [0.0, 0.05, 0.02], duration=0.3, dt=1e-3)
    r = kinverse.track(model, {HANDS[0]: line}, q0, PseudoInverse(40.0))
    explicit = kinverse.track(model, {HANDS[0]: line}, q0, PseudoInverse(40.0), task={HANDS[0]: Task.position()})
    np.testing.assert_array_equal(r.q, explicit.q)
    assert r.status == "completed" and r.position_errors[0].max() < 1e-3
    assert r.tasks[0][0].rows == Task.position().rows


def test_per_frame_records_are_track_results(baxter):
    _, model = baxter
    q0 = model.home
    lines = _lines(model, q0)
    r = kinverse.track(model, lines, q0, PseudoInverse(40.0), task={f: Task.pose() for f in HANDS})
    assert r.frames == (HANDS,) and r.error.shape == (len(r.t), 12)
    for i, f in enumerate(HANDS):
        rec = r[f]
        assert isinstance(rec, TrackResult) and rec.robot.joint_names == model.chain(f).joint_names
        cols = [model.joint_names.index(j) for j in rec.robot.joint_names]
        assert np.array_equal(rec.q, r.q[:, cols]) and np.array_equal(rec.error, r.error[:, 6 * i:6 * i + 6])
        # the record's own FK (the chain) against the model's
        assert np.allclose(rec.actual[:, :3], model.fk(r.q, f)[:, :3, 3], atol=1e-12)
        assert np.allclose(rec.desired[:, :3], lines[f].positions)
        assert isinstance(rec.events, tuple)
    with pytest.raises(InputError, match="no frame 'head'"):
        r["head"]
    assert not r.q.flags.writeable and not r.error.flags.writeable


# ------------------------------------------------------------------------- priority
def _two_level_goal(model, rng):
    q_goal = np.clip(model.home + rng.normal(0.0, 0.3, model.dof), model.lower, model.upper)
    T = model.fk(q_goal, list(HANDS))
    hands = {f: T[i][:3, 3] for i, f in enumerate(HANDS)}
    turned = T[0] @ np.array([[0.0, -1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0, 0, 0, 1.0]])
    return hands, {HANDS[0]: turned}


def _fd_position_jacobian(model, q, h=1e-6):
    """The hands' position rows (6, n) by central differences of the model's FK."""
    J = np.empty((6, model.dof))
    for j in range(model.dof):
        dq = np.zeros(model.dof)
        dq[j] = h
        plus, minus = model.fk(q + dq, list(HANDS)), model.fk(q - dq, list(HANDS))
        J[:, j] = (plus[:, :3, 3] - minus[:, :3, 3]).ravel() / (2 * h)
    return J


@pytest.mark.parametrize(("law", "iterations"), [(PseudoInverse(20.0), 600), (JacobianTranspose(20.0, robust=True), 4000)],
                         ids=["pinv", "transpose"])
def test_the_secondary_does_not_disturb_the_primary(baxter, rng, law, iterations):
    """Hands' positions first, the left hand's orientation second: at every step the secondary's share
    of qdot (the two-level rate less the primary-only rate at the same q) is invisible to the hands'
    Jacobian (finite differences), and the hands converge as in the primary-only run."""
    _, model = baxter
    hands, turn = _two_level_goal(model, rng)
    levels = [hands, Level(turn, gain=20.0, tasks={HANDS[0]: ORIENTATION})]
    r = kinverse.converge(model, levels, model.home, law, dt=0.01, max_iterations=iterations, limits="ignore")
    alone = kinverse.converge(model, hands, model.home, law, dt=0.01, max_iterations=iterations, limits="ignore")
    assert r.converged and alone.converged
    assert r.position_errors[0][-1].max() < 1e-5 and alone.position_errors[0][-1].max() < 1e-5
    assert r.orientation_errors[1][-1, 0] < 0.5 * r.orientation_errors[1][0, 0]  # the secondary acts
    primary_only = ClosedLoop(model, law, dt=0.01, limits="ignore")
    acted = 0.0
    for k in range(0, len(r.t), max(1, len(r.t) // 8)):
        dq2 = r.qdot[k] - primary_only.step(r.q[k], hands)[0]
        J1 = _fd_position_jacobian(model, r.q[k])
        assert np.abs(J1 @ dq2).max() < 1e-6 * max(1.0, np.abs(dq2).max())
        acted = max(acted, np.abs(dq2).max())
    assert acted > 1e-3


def test_priority_while_tracking(baxter):
    """The primary's tracking error with a secondary (the left hand turned 0.5 rad) equals the primary-only
    run's up to second-order terms of the step (dt^2 qdot^2, a few 1e-4 m here)."""
    _, model = baxter
    q0 = model.home
    lines = _lines(model, q0, duration=0.5)
    turned = model.fk(q0, HANDS[0]) @ transform(rpy_to_matrix(0.3, -0.2, 0.4), np.zeros(3))
    task = {f: Task.position() for f in HANDS}
    r = kinverse.track(model, [lines, Level({HANDS[0]: turned}, gain=2.0, tasks={HANDS[0]: ORIENTATION})], q0,
                       PseudoInverse(40.0), task=task)
    alone = kinverse.track(model, lines, q0, PseudoInverse(40.0), task=task)
    assert r.position_errors[0].max() < 1e-3 and alone.position_errors[0].max() < 1e-3
    assert np.abs(r.position_errors[0] - alone.position_errors[0]).max() < 3e-4
    assert r.orientation_errors[1][-1, 0] < 0.5 * r.orientation_errors[1][0, 0]  # the secondary acts
    assert np.abs(r.q - alone.q).max() > 0.1


# ------------------------------------------------------------------------- one frame = the chain
def _chain_case(model, frame, q0, offset):
    chain = model.chain(frame)
    cols = [model.joint_names.index(j) for j in chain.joint_names]
    T = model.fk(q0, frame).copy()
    T[:3, 3] += offset
    return chain, cols, T


@pytest.mark.parametrize("law", [PseudoInverse(1.0), DampedLeastSquares(1.0, damping=1e-3),
                                 JacobianTranspose(2.0, robust=True)], ids=["pinv", "dls", "transpose"])
@pytest.mark.parametrize("task", [Task.position(), Task.pose()], ids=["position", "pose"])
def test_one_frame_converge_equals_the_chain(baxter, law, task):
    _, model = baxter
    chain, cols, T = _chain_case(model, HANDS[1], model.home, [0.05, -0.03, 0.04])
    multi = kinverse.converge(model, {HANDS[1]: T}, model.home, law, task={HANDS[1]: task}, max_iterations=150)
    serial = kinverse.converge(chain, T, model.home[cols], law, task=task, max_iterations=150)
    assert multi.status == serial.status and multi.steps == serial.steps
    assert np.allclose(multi.q[:, cols], serial.q, atol=1e-9)
    assert np.allclose(multi.error, serial.error, atol=1e-9)
    others = np.setdiff1d(np.arange(model.dof), cols)
    assert np.all(multi.q[:, others] == model.home[others])


def test_one_frame_track_and_step_equal_the_chain(baxter):
    _, model = baxter
    frame = HANDS[0]
    chain, cols, _ = _chain_case(model, frame, model.home, 0.0)
    line = _lines(model, model.home)[frame]
    law = DampedLeastSquares(30.0, damping=1e-4)
    multi = kinverse.track(model, {frame: line}, model.home, law, task={frame: Task.position()},
                           velocity_limits="scale")
    serial = kinverse.track(chain, line, model.home[cols], law, velocity_limits="scale")
    assert np.allclose(multi.q[:, cols], serial.q, atol=1e-9) and np.allclose(multi.qdot[:, cols], serial.qdot, atol=1e-9)
    loop, one = ClosedLoop(model, law, {frame: Task.pose()}, 0.01), ClosedLoop(chain, law, Task.pose(), 0.01)
    q = multi.q[10]
    twist = np.array([0.1, 0.0, -0.1, 0.2, 0.0, 0.0])
    a = loop.step(q, {frame: line.poses[20]}, {frame: twist})
    b = one.step(q[cols], line.poses[20], twist)
    assert np.allclose(a[0][cols], b[0], atol=1e-10) and np.allclose(a[1][cols], b[1], atol=1e-10)


@settings(max_examples=8, deadline=None)
@given(frame=st.sampled_from(HANDS), seed=st.integers(0, 2**32 - 1))
def test_one_frame_equals_the_chain_anywhere(baxter, frame, seed):
    _, model = baxter
    r = np.random.default_rng(seed)
    q0 = 0.6 * model.home + 0.4 * r.uniform(model.lower, model.upper)
    chain, cols, T = _chain_case(model, frame, q0, r.normal(0.0, 0.03, 3))
    multi = kinverse.converge(model, {frame: T[:3, 3]}, q0, PseudoInverse(1.0), max_iterations=60)
    serial = kinverse.converge(chain, T, q0[cols], PseudoInverse(1.0), max_iterations=60)
    # The compiled serial step and the Python multi-frame step differ by rounding; a run that hits the
    # limits without converging can amplify that, so the runs are compared step by step for the first
    # steps, and in full when the serial run converges.
    k = min(multi.steps, serial.steps, 10)
    assert np.allclose(multi.q[:k, cols], serial.q[:k], atol=1e-8)
    if serial.status == "converged":
        assert multi.status == "converged" and np.allclose(multi.q[:, cols], serial.q, atol=1e-8)


# ------------------------------------------------------------------------- policies and subsets
def test_null_space_limits_velocity_limits_and_locked_joints(baxter):
    _, model = baxter
    lines = _lines(model, model.home)
    task = {f: Task.position() for f in HANDS}
    locked = ["left_s0", "right_s0"]
    r = kinverse.track(model, lines, model.home, PseudoInverse(40.0), task=task, limits="null_space",
                       velocity_limits="scale", locked=locked)
    assert r.position_errors[0].max() < 1e-3
    assert np.all(np.abs(r.qdot) <= model.velocity_limits * (1 + 1e-9))
    for j in locked:
        assert np.all(r.q[:, model.joint_names.index(j)] == model.home[model.joint_names.index(j)])
    assert np.all(r.q[:, model.joint_names.index("head_pan")] == model.home[0])  # moves no target frame
    fast = kinverse.track(model, _lines(model, model.home, duration=0.1), model.home, PseudoInverse(40.0), task=task,
                          velocity_limits="clip")
    assert any(e.kind == "velocity_clipped" for e in fast.events)


# ------------------------------------------------------------------------- bad input
def test_bad_multi_frame_input(baxter):
    _, model = baxter
    lines = _lines(model, model.home)
    T = model.fk(model.home, HANDS[0])
    law = PseudoInverse(1.0)
    with pytest.raises(InputError, match="did you mean 'left_gripper'"):
        kinverse.converge(model, {"left_griper": T}, model.home, law)
    with pytest.raises(InputError, match="samples"):
        kinverse.track(model, {HANDS[0]: lines[HANDS[0]], HANDS[1]: _lines(model, model.home, duration=0.5)[HANDS[1]]},
                       model.home, law)
    other_dt = trajectories.line(T[:3, 3], T[:3, 3] + 0.05, 2.0, 0.02)
    with pytest.raises(InputError, match="other times"):
        kinverse.track(model, {HANDS[0]: lines[HANDS[0]], HANDS[1]: other_dt}, model.home, law)
    with pytest.raises(SolverError, match="differs from the step"):
        kinverse.track(model, lines, model.home, law, dt=0.02)
    with pytest.raises(InputError, match=r"must be a pose \(4, 4\) or a position \(3,\)"):
        kinverse.converge(model, {HANDS[0]: np.eye(3)}, model.home, law)
    with pytest.raises(InputError, match="one trajectory"):
        kinverse.track(model, lines[HANDS[0]], model.home, law)
    with pytest.raises(InputError, match="fixed targets"):
        kinverse.converge(model, lines, model.home, law)
    with pytest.raises(InputError, match="follows trajectories"):
        kinverse.track(model, {HANDS[0]: T}, model.home, law)
    with pytest.raises(InputError, match=r"q0 must have shape \(\.\.\., 17\)"):
        kinverse.converge(model, {HANDS[0]: T}, model.home[:7], law)
    with pytest.raises(SolverError, match="dict {frame name: Task}"):
        kinverse.converge(model, {HANDS[0]: T}, model.home, law, task=Task.pose())
    with pytest.raises(SolverError, match="without a target"):
        kinverse.converge(model, {HANDS[0]: T}, model.home, law, task={HANDS[1]: Task.pose()})
    sheared = T.copy()
    sheared[0, 1] += 0.1
    with pytest.raises(InputError, match=r"targets\[.left_gripper.\] is not a rotation matrix"):
        kinverse.converge(model, {HANDS[0]: sheared}, model.home, law)
    with pytest.raises(InputError, match="outside the joint limits"):
        kinverse.converge(model, {HANDS[0]: T}, model.upper + 0.1, law)
    loop = ClosedLoop(model, law, dt=0.01)
    with pytest.raises(InputError, match="no target"):
        loop.step(model.home, {HANDS[0]: T}, {HANDS[1]: np.zeros(6)})
    with pytest.raises(InputError, match=r"twist_d\['left_gripper'\]"):
        loop.step(model.home, {HANDS[0]: T}, {HANDS[0]: np.zeros(5)})
    with pytest.raises(SolverError, match="TwoStage needs a kinverse Robot"):
        ClosedLoop(model, kinverse.TwoStage(PseudoInverse(1.0), PseudoInverse(1.0)))


def test_a_dict_on_a_serial_robot_is_refused(baxter):
    robot = robots.load("panda")
    T = robot.fk(robot.home)
    line = trajectories.line(T[:3, 3], T[:3, 3] + 0.01, 0.1, 0.01)
    law = PseudoInverse(1.0)
    with pytest.raises(InputError, match="one serial chain with one tool"):
        kinverse.converge(robot, {"panda_hand": T}, robot.home, law)
    with pytest.raises(InputError, match="one serial chain with one tool"):
        kinverse.track(robot, {"panda_hand": line}, robot.home, law)
    with pytest.raises(InputError, match="one serial chain with one tool"):
        ClosedLoop(robot, law).step(robot.home, {"panda_hand": T})
    with pytest.raises(SolverError, match="free and locked"):
        kinverse.converge(robot, T, robot.home, law, locked=["panda_joint1"])
    # a nested-list pose is still one pose
    assert kinverse.converge(robot, T.tolist(), robot.home, law).status == "converged"


def test_repeated_steps_reuse_their_checks_correctly(baxter, rng):
    """A loop's later steps (same frames and shapes: the checks are reused) equal a fresh loop's first step;
    a change of frames, target shape or task is checked anew."""
    _, model = baxter
    law = PseudoInverse(5.0)
    loops = {None: ClosedLoop(model, law, dt=0.01, locked=["left_e1"]),
             "turned": ClosedLoop(model, law, {HANDS[0]: ORIENTATION}, dt=0.01, locked=["left_e1"])}
    for _ in range(4):
        q = np.clip(model.home + rng.normal(0.0, 0.2, model.dof), model.lower, model.upper)
        T = model.fk(np.clip(q + rng.normal(0.0, 0.05, model.dof), model.lower, model.upper), list(HANDS))
        for targets, task in (({HANDS[0]: T[0], HANDS[1]: T[1]}, None), ({HANDS[0]: T[0][:3, 3], HANDS[1]: T[1]}, None),
                              ({HANDS[1]: T[1]}, None), ([{HANDS[0]: T[0]}, Level({HANDS[1]: T[1]}, gain=3.0)], None),
                              ({HANDS[0]: T[0], HANDS[1]: T[1]}, {HANDS[0]: ORIENTATION})):
            a = loops[None if task is None else "turned"].step(q, targets)
            b = ClosedLoop(model, law, task, dt=0.01, locked=["left_e1"]).step(q, targets)
            assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
            assert a[0][model.joint_names.index("left_e1")] == 0.0
    bad = model.fk(model.home, HANDS[0]).copy()
    bad[0, 3] = np.nan
    loops[None].step(model.home, {HANDS[0]: T[0], HANDS[1]: T[1]})
    with pytest.raises(InputError, match="NaN"):  # on the reused checks
        loops[None].step(model.home, {HANDS[0]: bad, HANDS[1]: T[1]})


def test_a_misspelt_frame_of_a_run_gets_the_near_matches(baxter):
    _, model = baxter
    run = kinverse.track(model, _lines(model, model.home, duration=0.05), model.home, PseudoInverse(10.0))
    with pytest.raises(InputError, match=r"no frame 'left_grippr' in this run \(did you mean 'left_gripper'"):
        run["left_grippr"]
    with pytest.raises(InputError, match=r"no frame 'zzz' in this run; its frames are"):
        run["zzz"]
    assert run["left_gripper"].error_norm.shape == run.t.shape
