"""Task priority (Siciliano and Slotine 1991) and the stacked multi-frame task: a lower level never
disturbs a higher one, it is met when compatible, the closed forms agree, and the stacked Jacobian
matches finite differences of the stacked error. Humanoid case: talos, both hands first, torso
upright second."""

from __future__ import annotations

import numpy as np
import pytest

from kinverse import InputError, SolverError, Task, trajectories
from kinverse.clik.multi import frame_targets
from kinverse.clik.priority import Level, converge_frames, prioritized_velocity, priority_step, track_frames

HANDS = ("gripper_left_base_link", "gripper_right_base_link")
TORSO = "torso_2_link"
UPRIGHT = Task.select(["rx", "ry"])  # roll and pitch of the torso; yaw free


# ------------------------------------------------------------------------- the hierarchy itself
@pytest.mark.parametrize("damping", [0.0, 0.05])
def test_lower_levels_never_disturb_higher_ones(rng, damping):
    n = 9
    for _ in range(20):
        J1, J2, J3 = rng.normal(size=(3, n)), rng.normal(size=(4, n)), rng.normal(size=(5, n))
        v1, v2, v3 = rng.normal(size=3), rng.normal(size=4), rng.normal(size=5)
        q1 = prioritized_velocity([(J1, v1)], damping)
        q12 = prioritized_velocity([(J1, v1), (J2, v2)], damping)
        q123 = prioritized_velocity([(J1, v1), (J2, v2), (J3, v3)], damping)
        assert np.abs(J1 @ (q12 - q1)).max() < 1e-10  # J1 qdot_2 = 0 for the secondary's contribution
        assert np.abs(J1 @ (q123 - q12)).max() < 1e-10
        assert np.abs(J2 @ (q123 - q12)).max() < 1e-10
        if damping == 0.0:
            assert np.allclose(J1 @ q123, v1) and np.allclose(J2 @ q123, v2)  # 3 + 4 rows <= 9: both met
            # the third (5 rows, 2 left) gets the least-squares best: its residual is orthogonal to what is left
            N12 = np.eye(n) - np.linalg.pinv(np.vstack([J1, J2])) @ np.vstack([J1, J2])
            assert np.abs((J3 @ N12).T @ (v3 - J3 @ q123)).max() < 1e-8


def test_two_levels_match_the_closed_form(rng):
    n = 7
    for _ in range(20):
        J1, J2 = rng.normal(size=(3, n)), rng.normal(size=(3, n))
        v1, v2 = rng.normal(size=3), rng.normal(size=3)
        P1 = np.linalg.pinv(J1)
        N1 = np.eye(n) - P1 @ J1
        expected = P1 @ v1 + np.linalg.pinv(J2 @ N1) @ (v2 - J2 @ P1 @ v1)
        assert np.allclose(prioritized_velocity([(J1, v1), (J2, v2)]), expected, atol=1e-10)


def test_conflicting_secondary_is_refused_by_the_primary():
    J1 = np.array([[1.0, 0.0]])
    J2 = np.array([[1.0, 0.0]])  # the same row: nothing left for it
    qdot = prioritized_velocity([(J1, [1.0]), (J2, [-5.0])])
    assert np.allclose(qdot, [1.0, 0.0])


def test_bad_levels():
    with pytest.raises(InputError, match="non-empty"):
        prioritized_velocity([])
    with pytest.raises(InputError, match="rows but v has"):
        prioritized_velocity([(np.eye(2), [1.0])])
    with pytest.raises(InputError, match="columns"):
        prioritized_velocity([(np.eye(2), [1.0, 0.0]), (np.eye(3), [1.0, 0.0, 0.0])])
    with pytest.raises(SolverError, match="damping"):
        prioritized_velocity([(np.eye(2), [1.0, 0.0])], damping=-1.0)


# ------------------------------------------------------------------------- the stacked task
def test_stacked_jacobian_matches_finite_differences(talos, rng):
    """e(q) = x_d - x(q) per frame: at the target, de/dq = -J (the pose error's rows pair with
    the Jacobian's exactly at zero error), checked by central differences of the stacked error."""
    for _ in range(3):
        q = rng.uniform(talos.lower, talos.upper)
        T = talos.fk(q, [*HANDS, TORSO])
        goal = frame_targets(talos, {HANDS[0]: T[0], HANDS[1]: T[1][:3, 3], TORSO: T[2]},
                             {TORSO: UPRIGHT, HANDS[0]: Task.pose(2.0, 0.5)})
        e, J, xdot = goal.stacked(talos, q)
        assert e.shape == (6 + 3 + 2,) and J.shape == (11, talos.dof) and np.allclose(e, 0)
        h = 1e-6
        fd = np.empty_like(J)
        for j in range(talos.dof):
            dq = np.zeros(talos.dof)
            dq[j] = h
            fd[:, j] = (goal.stacked(talos, q + dq)[0] - goal.stacked(talos, q - dq)[0]) / (2 * h)
        assert np.abs(fd + J).max() < 1e-6


def test_stacked_velocity_rows_from_twists(talos, rng):
    q = rng.uniform(talos.lower, talos.upper)
    T = talos.fk(q, list(HANDS))
    goal = frame_targets(talos, {HANDS[0]: T[0], HANDS[1]: T[1][:3, 3]})
    twists = rng.normal(size=(2, 6))
    _, _, xdot = goal.stacked(talos, q, twists)
    assert np.allclose(xdot, np.concatenate([twists[0], twists[1][:3]]))


# ------------------------------------------------------------------------- humanoid: hands, then torso
def _hand_targets(talos, q):
    T = talos.fk(q, list(HANDS))
    return {HANDS[0]: T[0][:3, 3], HANDS[1]: T[1][:3, 3]}


def _upright_q(talos, rng):
    q = rng.uniform(talos.lower, talos.upper)
    q = 0.5 * (q + talos.home)
    for j in ("torso_1_joint", "torso_2_joint"):
        q[talos.joint_names.index(j)] = 0.0
    return q


def test_both_hands_first_and_the_torso_upright_when_compatible(talos, rng):
    q_goal = _upright_q(talos, rng)
    levels = [Level(_hand_targets(talos, q_goal), gain=20.0),
              Level({TORSO: np.eye(4)}, gain=20.0, tasks={TORSO: UPRIGHT})]
    r = converge_frames(talos, levels, talos.home, dt=0.01, max_steps=2000)
    assert r.converged
    assert r.position_errors[0][-1].max() < 1e-6
    assert r.orientation_errors[1][0, 0] > 0.2  # the torso starts tilted (its mid-limit pitch)
    assert r.orientation_errors[1][-1, 0] < 1e-4  # and ends upright: compatible with the hands


def test_secondary_does_not_disturb_the_hands_along_the_run(talos, rng):
    """At each step, the torso level's share of qdot is invisible to the hands: J1 (qdot - qdot_1) = 0.
    The hand targets come from a configuration with the torso bent forward, and the run starts near
    it (the hierarchy is local: asked to straighten a torso bent far forward, the null-space motion
    can stretch an arm into a singularity the hands cannot leave, see docs/priority.md)."""
    q_goal = 0.5 * (rng.uniform(talos.lower, talos.upper) + talos.home)
    q_goal[talos.joint_names.index("torso_2_joint")] = talos.upper[talos.joint_names.index("torso_2_joint")] * 0.4
    hands = _hand_targets(talos, q_goal)
    q0 = np.clip(q_goal + rng.normal(0.0, 0.1, talos.dof), talos.lower, talos.upper)
    levels = [Level(hands, gain=20.0), Level({TORSO: np.eye(4)}, gain=20.0, tasks={TORSO: UPRIGHT})]
    r = converge_frames(talos, levels, q0, dt=0.01, max_steps=2000)
    assert r.converged and r.position_errors[0][-1].max() < 1e-6
    primary = frame_targets(talos, hands)
    secondary = frame_targets(talos, {TORSO: np.eye(4)}, {TORSO: UPRIGHT})
    for k in range(0, len(r.t) - 1, max(1, len(r.t) // 10)):
        e1, J1, _ = primary.stacked(talos, r.q[k])
        e2, J2, _ = secondary.stacked(talos, r.q[k])
        alone = prioritized_velocity([(J1, 20.0 * e1)])
        assert np.allclose(r.qdot[k], prioritized_velocity([(J1, 20.0 * e1), (J2, 20.0 * e2)]), atol=1e-9)
        assert np.abs(J1 @ (r.qdot[k] - alone)).max() < 1e-9
        assert np.abs(r.qdot[k] - alone).max() > 1e-6 or k > 0  # the secondary does act


def test_track_two_hand_lines(talos):
    q0 = talos.home
    T0 = talos.fk(q0, list(HANDS))
    dt = 0.005
    lines = {frame: trajectories.line(T0[i][:3, 3], T0[i][:3, 3] + [0.05, 0.0, 0.05], 1.0, dt)
             for i, frame in enumerate(HANDS)}
    r = track_frames(talos, [Level(lines, gain=50.0, tasks={f: Task.position() for f in HANDS})], q0)
    assert r.q.shape == (len(lines[HANDS[0]].t), talos.dof) and r.converged is None
    assert r.position_errors[0].max() < 1e-3
    reached = talos.fk(r.q[-1], list(HANDS))
    for i, frame in enumerate(HANDS):
        assert np.linalg.norm(reached[i][:3, 3] - lines[frame].poses[-1][:3, 3]) < 1e-3


def test_locked_joints_stay_put_in_the_loop(talos, rng):
    q_goal = _upright_q(talos, rng)
    locked = ["torso_1_joint", "torso_2_joint"]
    r = converge_frames(talos, _hand_targets(talos, q_goal), talos.home, dt=0.01, max_steps=50, locked=locked)
    for j in locked:
        i = talos.joint_names.index(j)
        assert np.all(r.q[:, i] == talos.home[i])


def test_bad_loop_input(talos):
    T0 = talos.fk(talos.home, list(HANDS))
    a = trajectories.line(T0[0][:3, 3], T0[0][:3, 3] + 0.01, 1.0, 0.01)
    b = trajectories.line(T0[1][:3, 3], T0[1][:3, 3] + 0.01, 2.0, 0.01)
    with pytest.raises(InputError, match="same times"):
        track_frames(talos, [{HANDS[0]: a, HANDS[1]: b}], talos.home)
    with pytest.raises(InputError, match="fixed targets"):
        converge_frames(talos, [{HANDS[0]: a}], talos.home)
    with pytest.raises(InputError, match="need dt"):
        track_frames(talos, [{HANDS[0]: T0[0]}], talos.home)
    with pytest.raises(InputError, match="did you mean"):
        converge_frames(talos, [{"gripper_left_base": T0[0]}], talos.home)
    with pytest.raises(InputError, match="non-empty"):
        converge_frames(talos, [], talos.home)
    with pytest.raises(SolverError, match="gain"):
        converge_frames(talos, [Level({HANDS[0]: T0[0]}, gain=-1.0)], talos.home)


def test_priority_step_is_one_period_of_the_loop(talos, rng):
    """A control loop run by the caller with priority_step follows the same path as converge_frames."""
    q_goal = _upright_q(talos, rng)
    levels = [Level(_hand_targets(talos, q_goal), gain=20.0),
              Level({TORSO: np.eye(4)}, gain=20.0, tasks={TORSO: UPRIGHT})]
    run = converge_frames(talos, levels, talos.home, dt=0.01, max_steps=30)
    q = talos.home
    for k in range(len(run.t) - 1):
        q, qdot = priority_step(talos, levels, q, 0.01)
        assert np.allclose(qdot, run.qdot[k], atol=1e-12) and np.allclose(q, run.q[k + 1], atol=1e-12)
    # feed-forward: a twist for one hand enters level 1 as J q_dot = xdot_d at zero error
    T = talos.fk(q_goal, list(HANDS))
    at_goal = [Level({HANDS[0]: T[0], HANDS[1]: T[1]})]
    twist = np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.2])
    _, qdot = priority_step(talos, at_goal, q_goal, 0.01, twists=[{HANDS[0]: twist}])
    J = talos.jacobian(q_goal, list(HANDS))
    assert np.allclose(J[0] @ qdot, twist, atol=1e-9) and np.allclose(J[1] @ qdot, 0.0, atol=1e-9)
    with pytest.raises(InputError, match="no target"):
        priority_step(talos, at_goal, q_goal, 0.01, twists=[{TORSO: twist}])
    line = trajectories.line(T[0][:3, 3], T[0][:3, 3] + 0.01, 1.0, 0.01)
    with pytest.raises(InputError, match="fixed targets"):
        priority_step(talos, [{HANDS[0]: line}], q_goal, 0.01)


def test_one_array_as_the_targets_of_a_model_is_named(baxter):
    _, model = baxter
    pose = model.fk(model.home, "left_gripper")
    with pytest.raises(InputError, match=r"one array of shape \(4, 4\), but a kinverse.Model has many frames"):
        priority_step(model, pose, model.home, 0.01)
    with pytest.raises(InputError, match=r"one array of shape \(4, 4\)"):
        converge_frames(model, pose, model.home)
