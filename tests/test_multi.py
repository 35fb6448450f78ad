"""Several frames at once: the multi-frame solve on whole trees (Baxter's two hands, mimic fingers),
judged by pinocchio's forward kinematics of the same URDF, plus joint subsets and bad target dicts."""

from __future__ import annotations

import numpy as np
import pytest

import kinverse
from kinverse import InputError, SolverError, Task, robots
from kinverse.solve.multi import solve_frames, solve_frames_batch

pin = pytest.importorskip("pinocchio")


HANDS = ("left_gripper", "right_gripper")


def _pinocchio_poses(path, model, q, frames):
    """World poses of frames from pinocchio (mimic joints set from their sources: it reads no mimic tags)."""
    pm = pin.buildModelFromUrdf(path)
    data = pm.createData()
    full = np.zeros(pm.nq)
    values = dict(zip(model.joint_names, q))
    for name, (source, m, o) in model.mimic.items():
        values[name] = m * values[source] + o
    for name, value in model.locked:
        values[name] = value
    for i in range(1, pm.njoints):
        full[pm.idx_qs[i]] = values[pm.names[i]]
    pin.framesForwardKinematics(pm, data, full)
    return [data.oMf[pm.getFrameId(f)].homogeneous for f in frames]


def _random_q(model, rng, size=None):
    return rng.uniform(model.lower, model.upper, size=(size, model.dof) if size else model.dof)


def test_two_hands_reach_fk_targets_as_pinocchio_sees_them(baxter, rng):
    path, model = baxter
    for _ in range(5):
        T = model.fk(_random_q(model, rng), list(HANDS))
        r = solve_frames(model, dict(zip(HANDS, T)), seed=3)
        assert r.success and r.reason == "converged" and r.frame_success.all()
        assert np.all((model.lower <= r.q) & (r.q <= model.upper))
        for T_d, T_pin in zip(T, _pinocchio_poses(path, model, r.q, HANDS)):
            assert np.abs(T_pin[:3, 3] - T_d[:3, 3]).max() < 1e-5
            assert np.abs(T_pin[:3, :3] - T_d[:3, :3]).max() < 1e-4


def test_humanoid_hands_and_feet_share_the_torso(talos_file, talos, rng):
    """talos: four frames, the hands sharing the torso joints; pinocchio judges the result."""
    path, model = talos_file, talos
    frames = ["gripper_left_base_link", "gripper_right_base_link", "left_sole_link", "right_sole_link"]
    for _ in range(3):
        T = model.fk(_random_q(model, rng), frames)
        r = solve_frames(model, dict(zip(frames, T)), seed=0)
        assert r.success and {"torso_1_joint", "torso_2_joint"} <= set(r.free)
        for T_d, T_pin in zip(T, _pinocchio_poses(path, model, r.q, frames)):
            assert np.abs(T_pin[:3, 3] - T_d[:3, 3]).max() < 1e-5
            assert np.abs(T_pin[:3, :3] - T_d[:3, :3]).max() < 1e-4


def test_public_solve_dispatches_a_dict(baxter, rng):
    _, model = baxter
    T = model.fk(_random_q(model, rng), list(HANDS))
    via_solve = kinverse.solve(model, {"left_gripper": T[0], "right_gripper": T[1]}, seed=0)
    direct = solve_frames(model, {"left_gripper": T[0], "right_gripper": T[1]}, seed=0)
    assert via_solve.success and np.array_equal(via_solve.q, direct.q)


def test_batch_rows_equal_single_solves_and_seed_is_deterministic(baxter, rng):
    _, model = baxter
    T = model.fk(_random_q(model, rng, 12), list(HANDS))
    batch = solve_frames_batch(model, {"left_gripper": T[:, 0], "right_gripper": T[:, 1]}, seed=7, workers=2,
                               chunk_size=5)
    assert batch.success_rate == 1.0 and batch.position_errors.shape == (12, 2)
    for i in (0, 5, 11):
        single = solve_frames(model, {"left_gripper": T[i, 0], "right_gripper": T[i, 1]}, seed=7 + i)
        assert np.array_equal(single.q, batch.q[i])
    again = solve_frames_batch(model, {"left_gripper": T[:, 0], "right_gripper": T[:, 1]}, seed=7, workers=1)
    assert np.array_equal(again.q, batch.q)
    public = kinverse.solve_batch(model, {"left_gripper": T[:, 0], "right_gripper": T[:, 1]}, seed=7)
    assert np.array_equal(public.q, batch.q)


def test_a_frames_batch_reads_its_rows_as_every_batch_does(baxter, rng):
    _, model = baxter
    T = model.fk(_random_q(model, rng, 3), list(HANDS))
    T[1, 0, :3, 3] += [5.0, 0.0, 0.0]  # row 1: the left hand out of reach
    batch = solve_frames_batch(model, {"left_gripper": T[:, 0], "right_gripper": T[:, 1]}, seed=3, max_restarts=2)
    assert len(batch) == 3 and batch.success_rate == pytest.approx(batch.success.mean())
    for i in range(3):
        single = solve_frames(model, {"left_gripper": T[i, 0], "right_gripper": T[i, 1]}, seed=3 + i, max_restarts=2)
        assert batch.reason_names[i] == single.reason and np.array_equal(batch.q[i], single.q)
        assert batch.iterations[i] == single.iterations
        np.testing.assert_array_equal(batch.position_errors[i], single.position_errors)
    assert batch.reason_names[1] == "unreachable"


def test_success_rate_from_random_seeds(baxter, rng):
    """The benchmark runs thousands (benchmarks/bench_multi.py); here a small sample, all solved."""
    _, model = baxter
    T = model.fk(_random_q(model, rng, 60), list(HANDS))
    batch = solve_frames_batch(model, {"left_gripper": T[:, 0], "right_gripper": T[:, 1]}, seed=11)
    assert batch.success_rate == 1.0
    reached = model.fk(batch.q, list(HANDS))
    assert np.abs(reached[..., :3, 3] - T[..., :3, 3]).max() < 1e-5


def test_position_and_pose_targets_mix(baxter, rng):
    _, model = baxter
    T = model.fk(_random_q(model, rng), list(HANDS))
    r = solve_frames(model, {"left_gripper": T[0][:3, 3], "right_gripper": T[1]}, seed=1)
    assert r.success and r.orientation_errors[0] == 0.0
    assert [t.name for t in r.tasks] == ["position", "pose"]
    reached = model.fk(r.q, list(HANDS))
    assert np.abs(reached[0][:3, 3] - T[0][:3, 3]).max() < 1e-5
    assert np.abs(reached[1] - T[1]).max() < 1e-4


def test_weights_trade_frames_that_cannot_both_be_met(baxter, rng):
    """left_hand_link and left_gripper are rigidly joined: targets 10 cm apart in the wrong direction
    cannot both be met, and the heavier frame ends closer to its target."""
    _, model = baxter
    q = _random_q(model, rng)
    T_hand, T_grip = model.fk(q, ["left_hand_link", "left_gripper"])
    T_grip = T_grip.copy()
    T_grip[:3, 3] += [0.0, 0.0, 0.1]
    errors = {}
    for heavy in (1.0, 10.0):
        r = solve_frames(model, {"left_hand_link": T_hand[:3, 3], "left_gripper": T_grip[:3, 3]},
                         tasks={"left_gripper": Task.position(heavy)}, max_restarts=5, seed=0)
        assert not r.success and r.reason in ("unreachable", "iteration_budget")
        errors[heavy] = r.position_errors
    assert errors[10.0][1] < 0.2 * errors[10.0][0]  # the gripper (weight 10) nearly met, the hand not
    assert errors[1.0][1] > 0.5 * errors[1.0][0]


def test_mimic_fingers_as_targets(baxter, rng):
    """Finger-tip frames move through a mimic joint (r finger = -1 x l finger): the solve drives the
    source coordinate, and pinocchio (mimic applied by hand) agrees."""
    path, model = baxter
    tips = ["l_gripper_l_finger_tip", "l_gripper_r_finger_tip"]
    q_true = _random_q(model, rng)
    T = model.fk(q_true, tips)
    r = solve_frames(model, dict(zip(tips, T)), seed=2)
    assert r.success and "l_gripper_l_finger_joint" in r.free
    assert abs(r.q[model.joint_names.index("l_gripper_l_finger_joint")]
               - q_true[model.joint_names.index("l_gripper_l_finger_joint")]) < 1e-5
    for T_d, T_pin in zip(T, _pinocchio_poses(path, model, r.q, tips)):
        assert np.abs(T_pin[:3, 3] - T_d[:3, 3]).max() < 1e-5


def test_only_coordinates_that_move_a_target_move(baxter, rng):
    _, model = baxter
    q0 = _random_q(model, rng)
    T = model.fk(_random_q(model, rng), "left_gripper")
    r = solve_frames(model, {"left_gripper": T}, q0, seed=0)
    assert r.success and all(name.startswith("left_") for name in r.free)
    moved = {model.joint_names[j] for j in np.flatnonzero(r.q != q0)}
    assert moved <= set(r.free)


def test_locked_and_free_joints(baxter, rng):
    _, model = baxter
    names = model.joint_names
    q_true = _random_q(model, rng)
    T = model.fk(q_true, list(HANDS))
    # Lock the left elbow at its true value: still solvable, and held exactly.
    locked = {"left_e1": float(q_true[names.index("left_e1")])}
    r = solve_frames(model, dict(zip(HANDS, T)), locked=locked, seed=0)
    assert r.success and "left_e1" not in r.free
    assert r.q[names.index("left_e1")] == locked["left_e1"]
    # Locked by name: held at q0 (the wrist as in q_true, so the position stays reachable); free:
    # only the named ones move.
    wrist = [names.index(j) for j in ("left_w0", "left_w1", "left_w2")]
    q0 = model.home.copy()
    q0[wrist] = q_true[wrist]
    r = solve_frames(model, {"left_gripper": T[0][:3, 3]}, q0, locked=["left_w0", "left_w1", "left_w2"], seed=0)
    assert r.success and all(r.q[names.index(j)] == q0[names.index(j)] for j in ("left_w0", "left_w1", "left_w2"))
    free = ["left_s0", "left_s1", "left_e0", "left_e1"]
    r = solve_frames(model, {"left_gripper": T[0][:3, 3]}, q0, free=free, seed=0)
    assert r.free == tuple(j for j in names if j in free)
    assert np.array_equal(np.delete(r.q, [names.index(j) for j in free]), np.delete(q0, [names.index(j) for j in free]))


# ---------------------------------------------------------------------------------------- bad input
def _target(model):
    return model.fk(model.home, "left_gripper")


def test_unknown_frames_are_all_named_with_near_matches(baxter):
    _, model = baxter
    with pytest.raises(InputError) as info:
        solve_frames(model, {"left_griper": _target(model), "rigth_gripper": _target(model), "left_gripper": _target(model)})
    text = str(info.value)
    assert "'left_griper'" in text and "'rigth_gripper'" in text and "did you mean 'left_gripper'" in text
    assert "'right_gripper'" in text


@pytest.mark.parametrize("bad, words", [
    ({}, "empty dict"),
    ({"left_gripper": np.eye(3)}, "pose (4, 4) or a position (3,)"),
    ({"left_gripper": np.zeros((4, 4))}, "last row"),
    ({"left_gripper": np.diag([2.0, 1.0, 1.0, 1.0])}, "not a rotation"),
    ({"left_gripper": [np.nan, 0.0, 0.0]}, "NaN"),
    ({"left_gripper": "here"}, "real numbers"),
    ({1: np.eye(4)}, "frame names"),
])
def test_bad_target_dicts(baxter, bad, words):
    _, model = baxter
    with pytest.raises(InputError, match=words.replace("(", r"\(").replace(")", r"\)")) as info:
        solve_frames(model, bad)
    if bad and isinstance(next(iter(bad)), str):
        assert "left_gripper" in str(info.value)  # the frame is named


def test_non_rigid_pose_gets_the_same_error_in_a_batch(baxter):
    _, model = baxter
    T = np.repeat(_target(model)[np.newaxis], 3, axis=0)
    T[2, :3, :3] *= 1.1
    with pytest.raises(InputError, match=r"left_gripper.*\[2\]"):
        solve_frames_batch(model, {"left_gripper": T})
    with pytest.raises(InputError, match="same number N"):
        solve_frames_batch(model, {"left_gripper": T[:2], "right_gripper": T[:1]})
    with pytest.raises(InputError, match=r"\(N, 4, 4\) or positions \(N, 3\)"):
        solve_frames_batch(model, {"left_gripper": T[0]})


def test_bad_tasks_joints_and_models(baxter):
    _, model = baxter
    T = _target(model)
    with pytest.raises(SolverError, match="max_jump"):
        kinverse.solve(model, {"left_gripper": T}, max_jump=0.1)
    with pytest.raises(SolverError, match="method 'lm'"):
        kinverse.solve_batch(model, {"left_gripper": T[np.newaxis]}, method="pinv")
    with pytest.raises(SolverError, match="without a target"):
        solve_frames(model, {"left_gripper": T}, tasks={"right_gripper": Task.pose()})
    with pytest.raises(SolverError, match="controls orientation"):
        solve_frames(model, {"left_gripper": T[:3, 3]}, tasks={"left_gripper": Task.pose()})
    with pytest.raises(InputError, match="'left_e2' \\(did you mean .*'left_e1'"):
        solve_frames(model, {"left_gripper": T}, locked=["left_e2"])
    with pytest.raises(InputError, match="outside the joint's limits"):
        solve_frames(model, {"left_gripper": T}, locked={"left_e1": 9.0})
    with pytest.raises(InputError, match="no free joint"):
        solve_frames(model, {"left_gripper": T}, free=["right_s0"])
    with pytest.raises(InputError, match="outside its limits"):
        solve_frames(model, {"left_gripper": T}, np.full(model.dof, 5.0))
    with pytest.raises(InputError, match="targets as a dict .* need a kinverse.Model"):
        solve_frames(robots.load("panda"), {"tool": np.eye(4)})
    with pytest.raises(InputError, match="targets as a dict .* need a kinverse.Model"):
        kinverse.solve(robots.load("panda"), {"tool": np.eye(4)})
