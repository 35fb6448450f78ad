"""The closed forms on other descriptions of the same arms, as real files write them.

Judges: the original description's solutions, mapped joint by joint (axes pointing the other
way negate a joint; the chain read from the tool to the base reverses the joints and inverts
the target), and the robot's own forward kinematics (a chain walk the closed forms never use).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import kinverse
from kinverse import Joint, Robot, analytic
from tests.helpers import random_q
from tests.test_analytic import DATA, get, mod_distance

URDFS = {"ur5": (Path(kinverse.__file__).parent / "model" / "robot_data" / "ur5.urdf", "tool0"),
         "puma560-urdf": (DATA / "puma560.urdf", "tool"), "stanford-urdf": (DATA / "stanford.urdf", None)}


def flipped_urdf(path, flips, out):
    """The URDF at ``path`` with the axes of the moving joints numbered in ``flips`` (1-based,
    document order) reversed and their limits mirrored: the same arm, joint i's value negated."""
    tree = ET.parse(path)
    moving = [j for j in tree.getroot().iter("joint") if j.get("type") in ("revolute", "continuous", "prismatic")]
    for i in flips:
        joint = moving[i - 1]
        axis = joint.find("axis")
        if axis is None:
            axis = ET.SubElement(joint, "axis", xyz="1 0 0")
        axis.set("xyz", " ".join(repr(-float(v)) for v in axis.get("xyz", "1 0 0").split()))
        limit = joint.find("limit")
        if limit is not None and limit.get("lower") is not None:
            lower, upper = float(limit.get("lower")), float(limit.get("upper"))
            limit.set("lower", repr(-upper))
            limit.set("upper", repr(-lower))
    tree.write(out)
    return out


@pytest.mark.parametrize("name", ["ur5", "puma560-urdf", "stanford-urdf"])
@pytest.mark.parametrize("flips", [(3,), (4,), (3, 4), (2, 5), (1, 6), (1, 2, 3, 4, 5, 6)])
def test_axes_pointing_the_other_way_give_the_mirrored_solutions(name, flips, tmp_path, rng):
    """Joint axes reversed in the description (a URDF axis "0 -1 0", common in real files):
    every solution is the original's with those joints negated, and the nearest one too."""
    robot = get(name)
    path, tip = URDFS[name]
    flipped = Robot.from_urdf(flipped_urdf(path, flips, tmp_path / "flipped.urdf"), tip_link=tip)
    sign = np.ones(6)
    sign[[i - 1 for i in flips]] = -1.0
    assert analytic.geometry(flipped).kind == analytic.geometry(robot).kind
    for q in random_q(robot, rng, 8):
        T = robot.fk(q)
        assert np.abs(flipped.fk(sign * q) - T).max() < 1e-12  # the same arm
        A = analytic.all_solutions(robot, T, within_limits=False)
        B = analytic.all_solutions(flipped, T, within_limits=False)
        assert len(A) == len(B) and len(A) > 0
        for row in A:
            assert mod_distance(robot, B * sign, row).min() < 1e-8
        mine = kinverse.solve(flipped, T, sign * robot.home, method="analytic")
        theirs = kinverse.solve(robot, T, robot.home, method="analytic")
        assert mine.success and theirs.success
        np.testing.assert_allclose(mine.q * sign, theirs.q, atol=1e-8)


def _inverse(T):
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def reversed_robot(robot):
    """The chain read from the tool to the base: ``fk(q[::-1]) = robot.fk(q)^-1``.

    T^-1 = tool^-1 M_6(q_6)^-1 O_6^-1 ... M_1(q_1)^-1 O_1^-1 base^-1, with M_i(q)^-1 the motion
    about (or along) the reversed axis by q: joint k of the reversed chain has the origin
    O_(8-k)^-1 (the identity for k = 1) and joint 7-k's axis reversed.
    """
    joints = robot.joints
    new = []
    for k in range(6):
        j = joints[5 - k]
        origin = np.eye(4) if k == 0 else _inverse(joints[6 - k].origin)
        new.append(Joint(name=f"r{k + 1}_{j.name}", kind=j.kind, origin=origin, axis=-np.asarray(j.axis),
                         lower=j.lower, upper=j.upper))
    tool = _inverse(joints[0].origin) @ _inverse(robot.base)
    return Robot(tuple(new), _inverse(robot.tool), tool, name=f"{robot.name}-reversed",
                 home=np.asarray(robot.home)[::-1])


@pytest.mark.parametrize("name", ["puma560", "ur5", "stanford", "kuka-like", "skew-prismatic", "parallel-shoulder"])
def test_a_chain_read_from_the_tool_is_solved_through_its_reversal(name, rng):
    """A robot whose structure appears only when read from the tool to the base (a humanoid
    leg) is solved by reversing it: here the reversal of arms whose closed forms are known."""
    robot = get(name)
    back = reversed_robot(robot)
    geo = analytic.geometry(back)
    assert geo.reversed and geo.kind == analytic.geometry(robot).kind
    assert not analytic.geometry(robot).reversed
    assert "from the tool to the base" in geo.description
    qs = random_q(robot, rng, 8)
    for q in qs:
        T = robot.fk(q)
        Tb = back.fk(q[::-1])
        np.testing.assert_allclose(Tb, _inverse(T), atol=1e-12)  # the helper is right
        A = analytic.all_solutions(robot, T, within_limits=False)
        B = analytic.all_solutions(back, Tb, within_limits=False)
        assert len(A) == len(B) and len(A) > 0
        for row in A:
            assert mod_distance(robot, B[:, ::-1], row).min() < 1e-8
        assert np.abs(back.fk(B) - Tb).max() < 1e-9  # by the robot's own FK
        mine = kinverse.solve(back, Tb, robot.home[::-1], method="analytic")
        theirs = kinverse.solve(robot, T, robot.home, method="analytic")
        assert mine.success == theirs.success
        np.testing.assert_allclose(mine.q[::-1], theirs.q, atol=1e-8)
        assert mine.position_error < 1e-9 and mine.orientation_error < 1e-9
    # The batch: the same rows, errors measured at the tool.
    targets = back.fk(qs[:, ::-1])
    batch = analytic.all_solutions_batch(back, targets, within_limits=False)
    for i in range(len(qs)):
        rows = batch.solutions(i)
        assert np.abs(back.fk(rows) - targets[i]).max() < 1e-9
        assert np.all(batch.position_error[i, : batch.count[i]] < 1e-9)
    nearest = kinverse.solve_batch(back, targets, robot.home[::-1], method="analytic", workers=1)
    for i in range(len(qs)):
        single = kinverse.solve(back, targets[i], robot.home[::-1], method="analytic")
        np.testing.assert_array_equal(nearest.q[i], single.q)


def test_within_the_limits_on_a_reversed_chain():
    """Representatives within the limits use each joint's own limits (the reversed chain's
    joint k is the robot's joint 7-k)."""
    puma = get("puma560")
    joints = list(puma.joints)
    joints[0] = Joint(name=joints[0].name, kind="revolute", origin=joints[0].origin, axis=joints[0].axis,
                      lower=-0.5, upper=0.5)  # a narrow joint 1
    narrow = Robot(tuple(joints), puma.base, puma.tool, name="narrow", home=np.r_[0.0, puma.home[1:]])
    back = reversed_robot(narrow)
    rng = np.random.default_rng(3)
    for q in random_q(narrow, rng, 10):
        Tb = back.fk(q[::-1])
        inside = analytic.all_solutions(back, Tb)
        assert len(inside) >= 1
        assert np.all(inside >= back.lower - 1e-9) and np.all(inside <= back.upper + 1e-9)
        every = analytic.all_solutions(back, Tb, within_limits=False)
        assert len(inside) <= 4 * len(every)
        assert np.abs(back.fk(inside) - Tb).max() < 1e-9
    # Targets whose solutions all lie outside the limits: the least violating one, clipped,
    # with its errors measured at the tool (as the robot's FK gives them).
    limited = 0
    for q in rng.uniform(puma.lower, puma.upper, (60, 6)):
        Tb = back.fk(q[::-1])
        result = kinverse.solve(back, Tb, back.home, method="analytic")
        if result.reason != "joint_limits":
            continue
        limited += 1
        F = back.fk(result.q)
        assert result.position_error == pytest.approx(np.linalg.norm(F[:3, 3] - Tb[:3, 3]), rel=1e-9, abs=1e-12)
        angle = np.arccos(np.clip((np.trace(Tb[:3, :3] @ F[:3, :3].T) - 1) / 2, -1.0, 1.0))
        assert result.orientation_error == pytest.approx(angle, rel=1e-6, abs=1e-9)
        assert max(result.position_error, result.orientation_error) > 1e-3
    assert limited > 0


def test_a_humanoid_leg_has_a_closed_form(talos_file, rng):
    """talos's legs (hip axes meeting in a point, three parallel pitch axes): no structure
    from the base, a spherical wrist from the sole; every solution checked by the robot's FK,
    the configuration each target came from among them, the nearest solve exact."""
    for side in ("left", "right"):
        leg = Robot.from_urdf(talos_file, base_link="base_link", tip_link=f"{side}_sole_link")
        geo = analytic.geometry(leg)
        assert geo.reversed and geo.kind == "spherical-wrist"
        for q in random_q(leg, rng, 25):
            T = leg.fk(q)
            solutions = analytic.all_solutions(leg, T, within_limits=False)
            assert np.abs(leg.fk(solutions) - T).max() < 1e-9
            assert mod_distance(leg, solutions, q).min() < 1e-8
            result = kinverse.solve(leg, T, method="analytic")
            assert result.success and np.abs(leg.fk(result.q) - T).max() < 1e-9
            assert np.all(result.q >= leg.lower) and np.all(result.q <= leg.upper)
