"""The multi-frame step on compiled task rows (kinverse.clik.stacked) against the Python path (every
task's Task.linearize, ``compiled=False``) on Baxter's two grippers and talos's hands, for every
built-in law, with weights, selected rows, locked joints, velocity-limit policies, clamping and task
priority; and a one-frame dict against the serial-chain ClosedLoop (the compiled serial loop)."""

from __future__ import annotations

import numpy as np
import pytest

from kinverse import (
    ClosedLoop,
    DampedLeastSquares,
    InputError,
    JacobianTranspose,
    Level,
    PseudoInverse,
    Task,
    trajectories,
)
from kinverse.clik import frames_loop
from kinverse.clik.frames_loop import FramesLoop
from kinverse.clik.multi import frame_targets
from kinverse.clik.stacked import TaskRows, level_rows

HANDS = ("left_gripper", "right_gripper")
TALOS_HANDS = ("gripper_left_base_link", "gripper_right_base_link")
LAWS = {
    "transpose": lambda: JacobianTranspose(40.0),
    "transpose-robust": lambda: JacobianTranspose(40.0, robust=True, threshold=0.05),
    "pinv": lambda: PseudoInverse(40.0),
    "dls": lambda: DampedLeastSquares(40.0, damping=1e-3),
}
WEIGHTED = Task.select(["x", "y", "z", "rz"], weights=[1.0, 2.0, 0.5, 0.3])


def _circles(model, frames, q0, dt=0.01, duration=0.6):
    T0 = model.fk(q0, list(frames))
    out = {}
    for i, frame in enumerate(frames):
        centre = T0[i][:3, 3] - [0.0, 0.04, 0.0]  # the circle starts at the hand
        out[frame] = trajectories.circle(centre, 0.04, [1.0, 0.0, 0.0], duration, dt, orientation=T0[i][:3, :3])
    return out


def test_compiled_rows_equal_every_tasks_linearize(talos, rng):
    """TaskRows gives FrameTargets.stacked's (e, J, xdot), weights and selected rows included."""
    frames = (*TALOS_HANDS, "torso_2_link")
    for _ in range(4):
        q = rng.uniform(talos.lower, talos.upper)
        T = talos.fk(rng.uniform(talos.lower, talos.upper), list(frames))
        goal = frame_targets(talos, {frames[0]: T[0], frames[1]: T[1][:3, 3], frames[2]: T[2]},
                             {frames[0]: WEIGHTED, frames[2]: Task.select(["rx", "ry"])})
        twists = rng.normal(size=(3, 6))
        rows, compiled = level_rows(talos, goal)
        assert compiled and isinstance(rows, TaskRows)
        for got, want in zip(rows(q, goal.poses, twists), goal.stacked(talos, q, twists)):
            assert got.shape == want.shape and np.allclose(got, want, rtol=0, atol=1e-12)


@pytest.mark.parametrize("law", list(LAWS))
def test_baxter_track_compiled_equals_the_python_path(baxter, law):
    """Two grippers on circles (pose on one, weighted rows on the other): the same run to 1e-12."""
    _, model = baxter
    q0 = np.array(model.home, dtype=float)
    goal = _circles(model, HANDS, q0)
    runs = [frames_loop.track(model, goal, q0, LAWS[law](), task={HANDS[1]: WEIGHTED}, compiled=c)
            for c in (True, False)]
    assert runs[0].status == runs[1].status == "completed"
    assert np.abs(runs[0].q - q0).max() > 1e-2  # it moved
    for name in ("q", "qdot", "error", "gains"):
        assert np.allclose(getattr(runs[0], name), getattr(runs[1], name), rtol=0, atol=1e-12), name


@pytest.mark.parametrize("velocity_limits", ["scale", "clip"])
def test_baxter_policies_and_locked_joints_compiled_equal_python(baxter, velocity_limits):
    """Locked joints, a velocity-limit policy, clamping and null-space limit avoidance: the same run."""
    _, model = baxter
    q0 = np.array(model.home, dtype=float)
    goal = _circles(model, HANDS, q0, duration=0.4)
    locked = {"left_s0": 0.1, "right_e1": float(q0[model.joint_names.index("right_e1")])}
    for limits in ("clamp", "null_space"):
        runs = [frames_loop.track(model, goal, q0, PseudoInverse(200.0), limits=limits,
                                  velocity_limits=velocity_limits, locked=locked, compiled=c) for c in (True, False)]
        kinds = {e.kind for e in runs[0].events}
        assert f"velocity_{'scaled' if velocity_limits == 'scale' else 'clipped'}" in kinds
        assert np.all(runs[0].q[:, model.joint_names.index("left_s0")] == 0.1)
        assert np.allclose(runs[0].q, runs[1].q, rtol=0, atol=1e-12), limits
        assert np.allclose(runs[0].qdot, runs[1].qdot, rtol=0, atol=1e-12), limits


@pytest.mark.parametrize("law", list(LAWS))
def test_talos_hands_with_the_torso_second_compiled_equals_python(talos, rng, law):
    """talos: both hands first, the torso upright below them (task priority): step and converge agree."""
    q0 = np.clip(np.array(talos.home, dtype=float), talos.lower, talos.upper)
    T = talos.fk(q0, [*TALOS_HANDS, "torso_2_link"])
    T[:2, :3, 3] += [[0.03, 0.02, 0.02], [0.02, -0.03, 0.01]]
    levels = [Level({TALOS_HANDS[0]: T[0], TALOS_HANDS[1]: T[1][:3, 3]}),
              Level({"torso_2_link": np.eye(4)}, gain=5.0, tasks={"torso_2_link": Task.select(["rx", "ry"])})]
    loops = [FramesLoop(talos, LAWS[law](), dt=0.01, compiled=c) for c in (True, False)]
    q = [q0, q0]
    for _ in range(5):
        q = [loop.step(qi, levels)[1] for loop, qi in zip(loops, q)]
    assert loops[0].compiled and not loops[1].compiled
    assert np.abs(q[0] - q0).max() > 1e-3 and np.allclose(q[0], q[1], rtol=0, atol=1e-12)
    runs = [frames_loop.converge(talos, levels, q0, LAWS[law](), dt=0.01, max_iterations=40, compiled=c)
            for c in (True, False)]
    for a, b in zip(runs[0].level_errors, runs[1].level_errors):
        assert np.allclose(a, b, rtol=0, atol=1e-12)
    assert np.allclose(runs[0].q, runs[1].q, rtol=0, atol=1e-12)


def test_an_axis_task_runs_the_python_rows(baxter):
    """An axis task has no fixed rows: the loop says it runs the Python path, and moves as it."""
    _, model = baxter
    q0 = np.array(model.home, dtype=float)
    T = model.fk(q0, list(HANDS))
    T[:, :3, 3] += 0.02
    loop = ClosedLoop(model, PseudoInverse(10.0), {HANDS[0]: Task.position_and_axis("z")}, dt=0.01)
    ref = FramesLoop(model, PseudoInverse(10.0), {HANDS[0]: Task.position_and_axis("z")}, dt=0.01, compiled=False)
    goal = dict(zip(HANDS, T))
    assert np.array_equal(loop.step(q0, goal)[1], ref.step(q0, goal)[1])
    assert not loop.compiled and np.abs(ref.step(q0, goal)[1] - q0).max() > 1e-4


@pytest.mark.parametrize("law", list(LAWS))
def test_one_frame_dict_steps_as_the_serial_chain(baxter, rng, law):
    """One frame: the compiled multi-frame step equals the compiled serial ClosedLoop on model.chain(frame)."""
    _, model = baxter
    chain = model.chain(HANDS[0])
    cols = [model.joint_names.index(j) for j in chain.joint_names]
    loop = ClosedLoop(model, LAWS[law](), {HANDS[0]: WEIGHTED}, dt=0.01)
    serial = ClosedLoop(chain, LAWS[law](), WEIGHTED, dt=0.01)
    assert serial.compiled
    q = np.array(model.home, dtype=float)
    q_chain = q[cols]
    T_d = model.fk(rng.uniform(model.lower, model.upper), HANDS[0])
    for _ in range(20):
        q = loop.step(q, {HANDS[0]: T_d})[1]
        q_chain = serial.step(q_chain, T_d)[1]
    assert loop.compiled
    assert np.abs(q_chain - np.array(model.home)[cols]).max() > 1e-3
    assert np.allclose(q[cols], q_chain, rtol=0, atol=1e-12)


def test_step_of_is_the_checked_step(baxter, rng):
    """step_of(targets)(q, poses) is step(q, targets) without the checks; several levels are refused."""
    _, model = baxter
    loop = FramesLoop(model, PseudoInverse(20.0), dt=0.01)
    T = model.fk(rng.uniform(model.lower, model.upper), list(HANDS))
    goal = {HANDS[0]: T[0], HANDS[1]: T[1][:3, 3]}
    step = loop.step_of(goal)
    q = np.array(model.home, dtype=float)
    for a, b in zip(step(q, T), loop.step(q, goal)):
        assert np.array_equal(a, b)
    with pytest.raises(InputError, match="one level"):
        loop.step_of([goal, {"head": T[0][:3, 3]}])


def test_repeated_plain_dict_steps_recheck_a_changed_shape(baxter):
    """The fast repeat of a plain dict falls back to the full checks when a target's shape changes."""
    _, model = baxter
    q = np.array(model.home, dtype=float)
    T = model.fk(q, list(HANDS))
    loop = ClosedLoop(model, PseudoInverse(20.0), dt=0.01)
    ref = FramesLoop(model, PseudoInverse(20.0), dt=0.01, compiled=False)
    for goal in ({HANDS[0]: T[0], HANDS[1]: T[1]}, {HANDS[0]: T[0][:3, 3] + 0.01, HANDS[1]: T[1]},
                 {HANDS[0]: T[0], HANDS[1]: T[1][:3, 3] - 0.01}):
        assert np.allclose(loop.step(q, goal)[1], ref.step(q, goal)[1], rtol=0, atol=1e-12)
    bad = {HANDS[0]: T[0], HANDS[1]: np.full((4, 4), np.nan)}
    with pytest.raises(InputError, match="NaN"):
        loop.step(q, bad)


def test_a_ragged_or_text_target_is_named_on_a_repeated_step(baxter):
    _, model = baxter
    loop = ClosedLoop(model, PseudoInverse(1.0), dt=0.01)
    pose = model.fk(model.home, "left_gripper")
    loop.step(model.home, {"left_gripper": pose})  # the fast path is set up for a (4, 4) target
    for bad in ([[0.0], [0.0, 1.0]], [["a"] * 4] * 4, None):
        with pytest.raises(InputError, match="left_gripper"):
            loop.step(model.home, {"left_gripper": bad})
    qdot, _ = loop.step(model.home, {"left_gripper": pose.tolist()})  # a list of the same shape is fine
    assert np.allclose(qdot, 0.0, atol=1e-9)
