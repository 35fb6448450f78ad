"""Closed-form inverse kinematics (kinverse.analytic) against independent judges.

Judges: the robot's own forward kinematics (a chain walk the closed forms never use), the
configuration each target was made from (completeness), a second description of the same
arm (DH against URDF, with base and tool transforms), and the LM solver (seeded near each
closed-form solution it must converge to it; seeded anywhere it must find nothing else).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import kinverse
from kinverse import DHRow, InputError, Robot, SolverError, analytic, robots
from kinverse.transforms import rpy_to_matrix, transform
from tests.helpers import random_q

DATA = Path(__file__).parent / "data"
pi = math.pi
FK_TOL = 1e-9


def ur5_dh(**kwargs):
    """UR5 from the manufacturer's DH table; base Rz(pi) makes it the URDF's base_link -> tool0."""
    d = [0.089159, 0, 0, 0.10915, 0.09465, 0.0823]
    a = [0, -0.425, -0.39225, 0, 0, 0]
    alpha = [pi / 2, 0, 0, pi / 2, -pi / 2, 0]
    urdf = robots.load("ur5")
    rows = [DHRow(a=a[i], d=d[i], alpha=alpha[i], lower=urdf.lower[i], upper=urdf.upper[i]) for i in range(6)]
    kwargs.setdefault("base", transform(rotation=rpy_to_matrix(0, 0, pi)))
    return Robot.from_dh(rows, name="ur5-dh", **kwargs)


def kuka_like():
    """A shoulder offset (axes 1 and 2 skew): the general, quartic case of Pieper's method."""
    rows = [DHRow(a=0.025, alpha=-pi / 2, d=0.4), DHRow(a=0.455), DHRow(a=0.035, alpha=-pi / 2),
            DHRow(d=0.42, alpha=pi / 2), DHRow(alpha=-pi / 2), DHRow(d=0.08)]
    return Robot.from_dh(rows, name="kuka-like")


def parallel_shoulder():
    """Axes 1 and 2 parallel, then a spherical wrist."""
    rows = [DHRow(a=0.3, d=0.2), DHRow(a=0.25, alpha=pi / 2, d=0.1), DHRow(a=0.05, alpha=-pi / 2, d=0.07),
            DHRow(d=0.3, alpha=pi / 2), DHRow(alpha=-pi / 2), DHRow(d=0.1)]
    return Robot.from_dh(rows, name="parallel-shoulder")


def skew_prismatic():
    """Skew axes 1, 2 and a prismatic joint 3: the quartic in the slide."""
    rows = [DHRow(a=0.1, alpha=-pi / 2, d=0.4), DHRow(a=0.2, alpha=pi / 3, d=0.05),
            DHRow(kind="prismatic", a=0.03, alpha=-pi / 2, theta=0.3, lower=0.2, upper=1.0),
            DHRow(d=0.1, alpha=pi / 2), DHRow(alpha=-pi / 2), DHRow(d=0.08)]
    return Robot.from_dh(rows, name="skew-prismatic")


def no_offset_puma():
    """A PUMA without shoulder offset: the wrist centre can lie on axis 1."""
    rows = [DHRow(alpha=pi / 2), DHRow(a=0.4318), DHRow(alpha=-pi / 2),
            DHRow(d=0.4318, alpha=pi / 2), DHRow(alpha=-pi / 2), DHRow()]
    return Robot.from_dh(rows, name="no-offset-puma")


ROBOTS = {
    "puma560": lambda: robots.load("puma560"),
    "puma560-urdf": lambda: Robot.from_urdf(DATA / "puma560.urdf", tip_link="tool"),
    "stanford": lambda: robots.load("stanford"),
    "stanford-urdf": lambda: Robot.from_urdf(DATA / "stanford.urdf"),
    "ur5": lambda: robots.load("ur5"),
    "ur5-dh": ur5_dh,
    "kuka-like": kuka_like,
    "parallel-shoulder": parallel_shoulder,
    "skew-prismatic": skew_prismatic,
}
_CACHE: dict[str, Robot] = {}


def get(name):
    if name not in _CACHE:
        _CACHE[name] = ROBOTS[name]()
    return _CACHE[name]


def mod_distance(robot, Q, q):
    """Largest joint difference of each row of Q from q, revolute joints modulo 2 pi."""
    d = np.abs(np.asarray(Q) - q)
    revolute = ~robot.prismatic
    d[..., revolute] = np.abs((d[..., revolute] + pi) % (2 * pi) - pi)
    return d.max(axis=-1)


def fk_error(robot, Q, T):
    F = robot.fk(Q)
    return np.abs(F - T).max(axis=(-2, -1))


# ---------------------------------------------------------------------- detection
@pytest.mark.parametrize("name, kind, case", [
    ("puma560", "spherical-wrist", "intersecting"), ("puma560-urdf", "spherical-wrist", "intersecting"),
    ("stanford", "spherical-wrist", "intersecting"), ("ur5", "parallel-axes", ""), ("ur5-dh", "parallel-axes", ""),
    ("kuka-like", "spherical-wrist", "general"), ("parallel-shoulder", "spherical-wrist", "parallel"),
    ("skew-prismatic", "spherical-wrist", "general")])
def test_structure_is_read_from_the_axes(name, kind, case):
    geo = analytic.geometry(get(name))
    assert (geo.kind, geo.position_case) == (kind, case)
    assert analytic.supports(get(name))


def test_the_name_plays_no_part():
    puma = robots.load("puma560")
    renamed = Robot(puma.joints, puma.base, puma.tool, name="ur5")
    assert analytic.geometry(renamed).kind == "spherical-wrist"


@pytest.mark.parametrize("name", ["panda", "iiwa14", "planar3r", "dexter"])
def test_other_robots_are_refused_with_what_was_checked(name):
    robot = robots.load(name)
    assert not analytic.supports(robot)
    with pytest.raises(SolverError, match="closed forms need 6|no closed form"):
        analytic.all_solutions(robot, robot.fk(robot.home))
    with pytest.raises(SolverError):
        kinverse.solve(robot, robot.fk(robot.home), method="analytic")


def test_a_generic_6r_arm_is_refused_naming_both_checks():
    rng = np.random.default_rng(3)
    rows = [DHRow(a=rng.uniform(0.1, 0.4), d=rng.uniform(0.1, 0.4), alpha=rng.uniform(0.3, 1.2)) for _ in range(6)]
    robot = Robot.from_dh(rows, name="generic")
    with pytest.raises(SolverError) as info:
        analytic.geometry(robot)
    message = str(info.value)
    assert "spherical wrist" in message and "do not meet" in message
    assert "UR-like" in message and "not parallel" in message


def test_not_a_robot_is_an_input_error():
    with pytest.raises(InputError, match="kinverse Robot"):
        analytic.all_solutions("puma560", np.eye(4))


def test_a_model_is_told_to_take_a_chain():
    from kinverse.model.tree import Model

    model = Model.from_urdf(DATA / "puma560.urdf")
    T = get("puma560-urdf").fk(np.zeros(6))
    for call in (lambda: analytic.all_solutions(model, T), lambda: kinverse.solve(model, T, method="analytic"),
                 lambda: analytic.solver(model)):
        with pytest.raises(InputError, match=r"model\.chain\(tip_frame\)"):
            call()


# ---------------------------------------------------------------------- every solution, and only solutions
@pytest.mark.parametrize("name", list(ROBOTS))
def test_every_solution_satisfies_fk_and_the_source_is_among_them(name, rng):
    robot = get(name)
    for q in random_q(robot, rng, 40):
        T = robot.fk(q)
        Q = analytic.all_solutions(robot, T, within_limits=False)
        assert 1 <= len(Q) <= 8
        assert fk_error(robot, Q, T).max() < FK_TOL
        assert mod_distance(robot, Q, q).min() < 1e-7
        # Distinct classes.
        for i in range(len(Q)):
            assert np.all(np.delete(mod_distance(robot, Q, Q[i]), i) > 1e-7)


def test_eight_solutions_for_generic_puma_and_ur5_targets():
    puma, ur5 = robots.load("puma560"), robots.load("ur5")
    T = puma.fk(np.array([0.3, 0.6, -1.2, 0.4, 0.9, -0.5]))
    assert len(analytic.all_solutions(puma, T, within_limits=False)) == 8
    T = ur5.fk(np.array([0.4, -1.1, 1.3, -0.6, 1.0, 0.5]))
    assert len(analytic.all_solutions(ur5, T, within_limits=False)) == 8


@pytest.mark.parametrize("name", ["puma560", "ur5", "kuka-like"])
def test_lm_finds_nothing_else_and_converges_to_each_solution(name):
    robot = get(name)
    rng = np.random.default_rng(11)
    q = random_q(robot, rng)
    T = robot.fk(q)
    Q = analytic.all_solutions(robot, T, within_limits=False)
    wide = Robot([kinverse.Joint(j.name, j.kind, j.origin, j.axis) for j in robot.joints], robot.base, robot.tool)
    for _ in range(40):  # seeded anywhere: every LM solution is one of the closed-form classes
        r = kinverse.solve(wide, T, rng.uniform(-pi, pi, 6), max_restarts=0, position_tolerance=1e-10,
                           orientation_tolerance=1e-10)
        if r.success:
            assert mod_distance(robot, Q, r.q).min() < 1e-6
    for row in Q:  # seeded near a solution: LM converges to that one
        r = kinverse.solve(wide, T, row + 0.02 * rng.standard_normal(6), max_restarts=0,
                           position_tolerance=1e-10, orientation_tolerance=1e-10)
        assert r.success and np.abs(r.q - row).max() < 1e-6


# ---------------------------------------------------------------------- two descriptions of one arm
def _same_sets(robot_a, robot_b, Ta, Tb):
    A = analytic.all_solutions(robot_a, Ta, within_limits=False)
    B = analytic.all_solutions(robot_b, Tb, within_limits=False)
    assert len(A) == len(B)
    for row in A:
        assert mod_distance(robot_a, B, row).min() < 1e-8


@pytest.mark.parametrize("pair", [("puma560", "puma560-urdf"), ("ur5", "ur5-dh"), ("stanford", "stanford-urdf")])
def test_dh_and_urdf_give_the_same_solutions(pair, rng):
    a, b = get(pair[0]), get(pair[1])
    for q in random_q(a, rng, 10):
        Ta, Tb = a.fk(q), b.fk(q)
        assert np.abs(Ta - Tb).max() < 1e-9  # the same arm, same joint values
        _same_sets(a, b, Ta, Tb)


def _random_rigid(draw_rpy, draw_xyz):
    return transform(rotation=rpy_to_matrix(*draw_rpy), position=draw_xyz)


angles = st.tuples(*[st.floats(-pi, pi)] * 3)
offsets = st.tuples(*[st.floats(-1.0, 1.0)] * 3)


@settings(max_examples=25, deadline=None)
@given(name=st.sampled_from(["puma560", "ur5", "stanford", "kuka-like"]), base_rpy=angles, base_xyz=offsets,
       tool_rpy=angles, tool_xyz=offsets, seed=st.integers(0, 2**31))
def test_any_base_and_tool(name, base_rpy, base_xyz, tool_rpy, tool_xyz, seed):
    plain = get(name)
    moved = plain.with_base(_random_rigid(base_rpy, base_xyz)).with_tool(
        plain.tool @ _random_rigid(tool_rpy, tool_xyz))
    assert analytic.geometry(moved).kind == analytic.geometry(plain).kind
    q = random_q(moved, np.random.default_rng(seed))
    T = moved.fk(q)
    Q = analytic.all_solutions(moved, T, within_limits=False)
    assert fk_error(moved, Q, T).max() < FK_TOL
    assert mod_distance(moved, Q, q).min() < 1e-7


def test_a_nearly_special_description_is_polished_to_exact_solutions():
    # pi / 2 rounded to 5 digits, as in many exported URDFs: within the detection tolerance.
    rows = [DHRow(alpha=1.5708), DHRow(a=0.4318), DHRow(a=0.0203, d=0.15005, alpha=-1.5708),
            DHRow(d=0.4318, alpha=1.5708), DHRow(alpha=-1.5708), DHRow()]
    robot = Robot.from_dh(rows, name="rounded-puma")
    rng = np.random.default_rng(5)
    for q in random_q(robot, rng, 20):
        T = robot.fk(q)
        Q = analytic.all_solutions(robot, T, within_limits=False)
        assert fk_error(robot, Q, T).max() < FK_TOL
        assert mod_distance(robot, Q, q).min() < 1e-7


# ---------------------------------------------------------------------- degenerate and near-degenerate targets
def test_puma_wrist_singularity_is_reported_with_a_representative_set():
    puma = robots.load("puma560")
    q = np.array([0.3, 0.6, -1.2, 0.4, 0.0, -0.5])
    T = puma.fk(q)
    sol = analytic.analyze(puma, T, within_limits=False)
    assert sol.degenerate and sol.free_joints == ("joint4",) and "wrist singularity" in sol.notes
    assert fk_error(puma, sol.q, T).max() < FK_TOL
    # Only the source arm solution puts axes 4 and 6 in line: its two wrist branches merge
    # into one family; the three other arm solutions keep two wrist solutions each.
    singular = np.abs(np.sin(sol.q[:, 4])) < 1e-9
    assert len(sol.q) == 7 and singular.sum() == 1
    # The free joint takes the reference value, the coupled joint follows: q4 + q6 is kept.
    q0 = puma.home.copy()
    q0[3] = 1.0
    sol = analytic.analyze(puma, T, q0, within_limits=False)
    singular = np.abs(np.sin(sol.q[:, 4])) < 1e-9
    assert np.isclose(sol.q[singular, 3][0], 1.0)
    assert np.isclose(sol.q[singular, 3][0] + sol.q[singular, 5][0], q[3] + q[5])
    assert fk_error(puma, sol.q, T).max() < FK_TOL


def test_ur5_wrist_singularity():
    ur5 = robots.load("ur5")
    T = ur5.fk(np.array([0.4, -1.1, 1.3, -0.6, 0.0, 0.5]))
    sol = analytic.analyze(ur5, T, within_limits=False)
    assert sol.degenerate and sol.free_joints == ("wrist_3_joint",)
    assert len(sol.q) >= 2 and fk_error(ur5, sol.q, T).max() < FK_TOL


def test_shoulder_singularity_of_an_arm_without_offset():
    robot = no_offset_puma()
    # Upper arm straight up (q2 = pi / 2), forearm along it (q3 = -pi / 2): the wrist centre
    # is on axis 1, and any q1 reaches the target.
    q = np.array([0.7, pi / 2, -pi / 2, 0.3, 0.8, -0.2])
    centre = robot.frames(q)[3][:3, 3]
    assert np.hypot(centre[0], centre[1]) < 1e-12 and centre[2] > 0.5
    T = robot.fk(q)
    sol = analytic.analyze(robot, T, within_limits=False)
    assert sol.degenerate and "joint1" in sol.free_joints and "shoulder singularity" in sol.notes
    assert fk_error(robot, sol.q, T).max() < FK_TOL
    assert np.allclose(sol.q[:, 0], robot.home[0])  # the free joint at its reference value


@pytest.mark.parametrize("name", ["puma560", "ur5"])
@pytest.mark.parametrize("q5", [1e-7, -1e-5, pi - 1e-7])
def test_near_wrist_singular_targets_are_exact_and_complete(name, q5):
    robot = get(name)
    q = np.array([0.3, 0.6, -1.2, 0.4, q5, -0.5])
    T = robot.fk(q)
    sol = analytic.analyze(robot, T, within_limits=False)
    assert not sol.degenerate
    assert fk_error(robot, sol.q, T).max() < FK_TOL
    assert mod_distance(robot, sol.q, q).min() < 1e-6  # q4, q6 alone are ill-conditioned here


def test_a_target_on_the_workspace_boundary():
    ur5 = robots.load("ur5")
    q = np.array([0.4, -1.1, 0.0, -0.6, 1.0, 0.5])  # elbow straight: the two elbow branches merge
    T = ur5.fk(q)
    Q = analytic.all_solutions(ur5, T, within_limits=False)
    assert fk_error(ur5, Q, T).max() < FK_TOL
    assert mod_distance(ur5, Q, q).min() < 1e-6


def test_out_of_reach_gives_no_solution():
    puma = robots.load("puma560")
    T = transform(position=(3.0, 0.0, 0.0))
    sol = analytic.analyze(puma, T)
    assert len(sol) == 0 and "out of reach" in sol.notes
    r = kinverse.solve(puma, T, method="analytic")
    assert not r.success and r.reason == "unreachable"
    assert np.array_equal(r.q, puma.home)


# ---------------------------------------------------------------------- limits and turns
def test_every_representative_within_the_limits():
    ur5 = robots.load("ur5")
    T = ur5.fk(np.array([0.4, -1.1, 1.3, -0.6, 1.0, 0.5]))
    classes = analytic.all_solutions(ur5, T, within_limits=False)
    everything = analytic.analyze(ur5, T, turns="all")
    assert np.all(ur5.within_limits(everything.q))
    assert fk_error(ur5, everything.q, T).max() < FK_TOL
    expected = 0
    for row in classes:  # count the representatives independently: k with lower <= q + 2 pi k <= upper
        per_joint = [sum(1 for k in range(-3, 4) if ur5.lower[i] <= row[i] + 2 * pi * k <= ur5.upper[i])
                     for i in range(6)]
        expected += math.prod(per_joint)
    assert len(everything.q) == expected > 8
    assert len({tuple(np.round(r, 9)) for r in everything.q}) == expected
    nearest = analytic.all_solutions(ur5, T, turns="nearest")
    assert len(nearest) == 8
    assert set(everything.classes) == set(range(8))


def test_puma_limits_drop_classes():
    puma = robots.load("puma560")
    rng = np.random.default_rng(2)
    for q in random_q(puma, rng, 20):
        T = puma.fk(q)
        inside = analytic.all_solutions(puma, T)
        assert np.all(puma.within_limits(inside))
        assert mod_distance(puma, inside, q).min() < 1e-7
        classes = analytic.all_solutions(puma, T, within_limits=False)
        for row in classes:  # a class is dropped only if no 2 pi shift of it fits the limits
            if mod_distance(puma, inside, row).min() > 1e-7:
                shifts = [[row[i] + 2 * pi * k for k in range(-2, 3)] for i in range(6)]
                assert not all(any(puma.lower[i] - 1e-9 <= v <= puma.upper[i] + 1e-9 for v in shifts[i])
                               for i in range(6))


def test_solve_returns_the_nearest_solution_within_the_limits():
    rng = np.random.default_rng(8)
    for name in ("puma560", "ur5", "stanford"):
        robot = get(name)
        for q in random_q(robot, rng, 10):
            T = robot.fk(q)
            q0 = random_q(robot, rng)
            r = kinverse.solve(robot, T, q0, method="analytic")
            assert r.success and r.reason == "converged" and r.method == "analytic"
            assert r.position_error < 1e-9 and r.orientation_error < 1e-9
            assert robot.within_limits(r.q)
            everything = analytic.all_solutions(robot, T, q0)  # sorted by distance to q0
            assert np.linalg.norm(r.q - q0) <= np.linalg.norm(everything[0] - q0) + 1e-9


def test_solve_reports_joint_limits():
    puma = robots.load("puma560")
    joints = list(puma.joints)
    joints[0] = kinverse.Joint("joint1", "revolute", joints[0].origin, joints[0].axis, -0.1, 0.1)
    narrow = Robot(tuple(joints), puma.base, puma.tool, name="narrow", home=np.r_[0.0, puma.home[1:]])
    T = puma.fk(np.array([2.0, 0.6, -1.2, 0.4, 0.9, -0.5]))
    r = kinverse.solve(narrow, T, method="analytic")
    assert not r.success and r.reason == "joint_limits" and narrow.within_limits(r.q)
    assert len(analytic.all_solutions(narrow, T)) == 0


def test_solve_batch_matches_solve():
    ur5 = robots.load("ur5")
    rng = np.random.default_rng(4)
    T = ur5.fk(random_q(ur5, rng, 12))
    T[3, :3, 3] = (5.0, 0.0, 0.0)  # out of reach
    q0 = random_q(ur5, rng, 12)
    batch = kinverse.solve_batch(ur5, T, q0, method="analytic", workers=2, chunk_size=5)
    for i in range(12):
        one = kinverse.solve(ur5, T[i], q0[i], method="analytic")
        assert np.array_equal(batch.q[i], one.q) and batch.success[i] == one.success
        assert batch.reason_names[i] == one.reason
    assert batch.success.sum() == 11


def test_batched_all_solutions_match_the_single_calls(rng):
    for name in ("puma560", "ur5"):
        robot = get(name)
        T = robot.fk(random_q(robot, rng, 30))
        batch = analytic.all_solutions_batch(robot, T)
        assert len(batch) == 30
        for i in range(30):
            single = analytic.all_solutions(robot, T[i], turns="nearest")
            got = batch.solutions(i)
            assert len(got) == len(single) == batch.count[i]
            for row in single:
                assert np.abs(got - row).max(axis=1).min() < 1e-12
            assert np.all(np.isnan(batch.q[i, batch.count[i]:]))
        classes = analytic.all_solutions_batch(robot, T, within_limits=False)
        assert np.all(classes.count >= batch.count)


# ---------------------------------------------------------------------- bad input
def test_bad_targets_and_options():
    puma = robots.load("puma560")
    bent = np.eye(4)
    bent[0, 1] = 0.3
    with pytest.raises(InputError, match="rotation"):
        analytic.all_solutions(puma, bent)
    with pytest.raises(InputError, match="NaN"):
        analytic.all_solutions(puma, np.full((4, 4), np.nan))
    with pytest.raises(InputError, match="all_solutions_batch"):
        analytic.all_solutions(puma, np.stack([np.eye(4)] * 2))
    with pytest.raises(SolverError, match="turns"):
        analytic.all_solutions(puma, np.eye(4), turns="some")
    with pytest.raises(SolverError, match="within_limits"):
        analytic.all_solutions(puma, np.eye(4), within_limits="yes")
    with pytest.raises(InputError, match="q0"):
        analytic.all_solutions(puma, np.eye(4), q0=np.zeros(5))
    with pytest.raises(InputError, match="targets"):
        analytic.all_solutions_batch(puma, np.eye(4))
    with pytest.raises(InputError, match="q0"):
        analytic.all_solutions_batch(puma, np.stack([np.eye(4)] * 3), q0=np.zeros((2, 6)))
    with pytest.raises(InputError, match=r"targets\[1\]"):
        analytic.all_solutions_batch(puma, np.stack([np.eye(4), bent]))


def test_solve_analytic_needs_a_full_pose():
    puma = robots.load("puma560")
    with pytest.raises(SolverError, match="full"):
        kinverse.solve(puma, np.array([0.3, 0.1, 0.2]), method="analytic")
    with pytest.raises(SolverError, match="full"):
        kinverse.solve(puma, np.eye(4), method="analytic", task=kinverse.Task.position())
    with pytest.raises(InputError, match="outside the joint limits"):
        kinverse.solve(puma, np.eye(4), np.full(6, 10.0), method="analytic")


def test_max_jump_with_the_closed_form():
    ur5 = robots.load("ur5")
    q = np.array([0.4, -1.1, 1.3, -0.6, 1.0, 0.5])
    T = ur5.fk(q)
    q0 = q + 0.05
    r = kinverse.solve(ur5, T, q0, method="analytic", max_jump=0.1)
    assert r.success and np.abs(r.q - q0).max() <= 0.1 and np.abs(r.q - q).max() < 1e-9
    far = q0.copy()
    far[0] += 1.0
    r = kinverse.solve(ur5, T, far, method="analytic", max_jump=0.2)
    assert not r.success and r.reason == "max_jump" and np.array_equal(r.q, far)
    batch = kinverse.solve_batch(ur5, np.stack([T, T]), np.stack([q0, far]), method="analytic", max_jump=0.2)
    assert batch.reason_names == ("converged", "max_jump")


def test_kinverse_solutions_uses_the_closed_form():
    puma = robots.load("puma560")
    q = np.array([0.3, 0.6, -1.2, 0.4, 0.9, -0.5])
    T = puma.fk(q)
    Q = kinverse.solutions(puma, T, q0=q)
    assert np.abs(Q[0] - q).max() < 1e-9
    inside = analytic.all_solutions(puma, T, turns="nearest")
    assert len(Q) == len(inside)


def test_mjcf_description_of_the_puma_gives_the_dh_solutions(rng):
    pytest.importorskip("mujoco", reason="MJCF is read through MuJoCo (the mjcf extra)")
    mjcf = Robot.from_mjcf(Path(__file__).parents[1] / "examples" / "data" / "puma560_position.xml", tip_link="tool")
    dh = robots.load("puma560")
    q = random_q(dh, rng)
    dh = dh.with_tool(dh.tool @ np.linalg.inv(dh.fk(q)) @ mjcf.fk(q))  # the MJCF's tool, whatever it is
    assert analytic.geometry(mjcf).kind == "spherical-wrist"
    for q in random_q(dh, rng, 10):
        T = mjcf.fk(q)
        assert np.abs(dh.fk(q) - T).max() < 1e-9
        _same_sets(mjcf, dh, T, T)
        assert mod_distance(mjcf, analytic.all_solutions(mjcf, T, within_limits=False), q).min() < 1e-7
