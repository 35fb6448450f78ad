"""The single-target closed form: solve(method="analytic"), its lean path and analytic.solver.

Judges: a brute-force choice over every representative within the limits that
``analytic.analyze`` lists (the nearest-to-q0 rule), the robot's own forward kinematics
(errors of unreachable targets), the generic path of ``solve`` (the same call with an option
that skips the lean path), and the dataclass constructor of SolveResult.
"""

from __future__ import annotations

import dataclasses
import gc
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import kinverse
from kinverse import InputError, Robot, SolverError, analytic, robots
from kinverse.solve.analytic import _algebra, _solver
from kinverse.solve.results import SolveResult, quick_result
from tests.helpers import random_q
from tests.test_analytic import get

STRUCTURES = ["puma560", "ur5", "stanford", "kuka-like", "parallel-shoulder", "skew-prismatic", "ur5-dh"]


def brute_force_nearest(robot, T, q0):
    """The row of every representative within the limits nearest to q0, and its distance."""
    rows = analytic.analyze(robot, T, q0, turns="all").q
    if not len(rows):
        return None, np.inf
    d = np.linalg.norm(rows - q0, axis=1)
    return rows[np.argmin(d)], d.min()


def generic(robot, T, q0=None, **kwargs):
    """solve(method="analytic") through the generic path: the default max_iterations given
    explicitly (a new int object: the lean path takes only the default objects)."""
    return kinverse.solve(robot, T, q0, method="analytic", max_iterations=int("5000"), **kwargs)


@pytest.mark.parametrize("name", STRUCTURES)
def test_nearest_to_q0_against_a_brute_force_choice(name):
    robot = get(name)
    rng = np.random.default_rng(21)
    ik = analytic.solver(robot)
    for q in random_q(robot, rng, 15):
        T = robot.fk(q)
        for q0 in (random_q(robot, rng), np.clip(q + 0.3 * rng.standard_normal(6), robot.lower, robot.upper)):
            r = kinverse.solve(robot, T, q0, method="analytic")
            row, dist = brute_force_nearest(robot, T, q0)
            assert r.success and r.reason == "converged" and row is not None
            assert np.linalg.norm(r.q - q0) <= dist + 1e-9
            assert np.abs(r.q - row).max() < 1e-7 or np.linalg.norm(r.q - q0) - dist < 1e-9  # a tie
            assert np.abs(robot.fk(r.q) - T).max() < 1e-9 and robot.within_limits(r.q)
            assert r.position_error < 1e-9 and r.orientation_error < 1e-9
            again = ik(T, q0)
            assert np.array_equal(again.q, r.q) and again.position_error == r.position_error
            assert np.array_equal(generic(robot, T, q0).q, r.q)


@pytest.mark.parametrize("name", ["puma560", "ur5", "kuka-like", "stanford"])
@pytest.mark.parametrize("joint, value", [(4, 0.0), (4, 1e-7), (2, 0.0), (4, np.pi / 2)])
def test_the_pruned_search_on_special_targets_against_a_brute_force_choice(name, joint, value):
    """The bounded search (which passes over branches before their angles are taken) on wrist
    singular, nearly singular and stretched-elbow targets, from references near and far."""
    robot = get(name)
    rng = np.random.default_rng(8)
    for q in random_q(robot, rng, 6):
        q[joint] = value
        T = robot.fk(q)
        for q0 in (random_q(robot, rng), np.clip(q + 0.05 * rng.standard_normal(6), robot.lower, robot.upper),
                   robot.home):
            r = analytic.solver(robot)(T, q0)
            row, dist = brute_force_nearest(robot, T, q0)
            if row is None:  # every solution outside the limits
                assert not r.success and r.reason == "joint_limits"
                continue
            # At a singularity a joint pair is fixed only to about sqrt(eps): the margin.
            assert r.success and np.linalg.norm(r.q - q0) <= dist + 1e-7
            assert np.abs(robot.fk(r.q) - T).max() < 1e-9 and robot.within_limits(r.q)


def test_the_batch_gives_the_single_rows():
    for name in ("puma560", "ur5", "kuka-like"):
        robot = get(name)
        rng = np.random.default_rng(5)
        T = robot.fk(random_q(robot, rng, 20))
        q0 = random_q(robot, rng, 20)
        batch = kinverse.solve_batch(robot, T, q0, method="analytic", workers=1)
        for i in range(20):
            one = kinverse.solve(robot, T[i], q0[i], method="analytic")
            assert np.array_equal(batch.q[i], one.q) and batch.position_error[i] == one.position_error


def test_the_lean_path_and_the_generic_path_agree_in_every_field():
    puma = robots.load("puma560")
    rng = np.random.default_rng(3)
    targets = list(puma.fk(random_q(puma, rng, 5)))
    far = np.eye(4)
    far[:3, 3] = (3.0, 0.0, 0.0)
    for T in [*targets, far]:
        for q0 in (None, random_q(puma, rng)):
            a, b = kinverse.solve(puma, T, q0, method="analytic"), generic(puma, T, q0)
            for field in dataclasses.fields(SolveResult):
                x, y = getattr(a, field.name), getattr(b, field.name)
                if field.name == "q":
                    assert np.array_equal(x, y) and not x.flags.writeable
                elif field.name != "time":
                    assert x == y, field.name
            assert a.time > 0


def test_unreachable_keeps_q0_with_its_errors_by_the_robots_fk():
    ur5 = robots.load("ur5")
    T = np.eye(4)
    T[:3, 3] = (2.0, 0.5, 0.3)
    q0 = np.array([0.1, -1.0, 1.2, 0.3, 0.4, 0.5])
    for r in (kinverse.solve(ur5, T, q0, method="analytic"), analytic.solver(ur5)(T, q0)):
        assert not r.success and r.reason == "unreachable" and np.array_equal(r.q, q0)
        F = ur5.fk(q0)
        assert abs(r.position_error - np.linalg.norm(F[:3, 3] - T[:3, 3])) < 1e-12
        cos = (np.trace(T[:3, :3] @ F[:3, :3].T) - 1) / 2
        assert abs(r.orientation_error - np.arccos(np.clip(cos, -1, 1))) < 1e-7


def test_tolerances_decide_success_on_both_paths():
    puma = robots.load("puma560")
    T = puma.fk(np.array([0.3, 0.6, -1.2, 0.4, 0.9, -0.5]))
    loose = kinverse.solve(puma, T, method="analytic")
    assert loose.success and loose.position_error > 1e-300  # rounding: errors of about 1e-16
    tight = kinverse.solve(puma, T, method="analytic", position_tolerance=1e-300)
    assert not tight.success and tight.reason == "unreachable"
    assert not analytic.solver(puma, position_tolerance=1e-300)(T).success
    assert np.array_equal(loose.q, tight.q)


def test_inputs_of_other_types_are_converted():
    puma = robots.load("puma560")
    q = np.array([0.3, 0.6, -1.2, 0.4, 0.9, -0.5])
    T = puma.fk(q)
    q0 = q + 0.01
    expected = kinverse.solve(puma, T, q0, method="analytic").q
    from_home = kinverse.solve(puma, T, method="analytic").q
    frozen = q0.copy()
    frozen.setflags(write=False)
    frozen_T = T.copy()
    frozen_T.setflags(write=False)
    ik = analytic.solver(puma)
    for target, start in ((T.tolist(), q0.tolist()), (T.astype(np.float32).astype(np.float64), frozen),
                          (np.asfortranarray(T), np.repeat(q0, 2)[::2]), (T, np.array(q0, dtype=np.float32)),
                          (frozen_T, q0), (T[np.newaxis][0], None)):
        for call in (lambda a, b: kinverse.solve(puma, a, b, method="analytic"), ik):
            r = call(target, start)
            assert r.success and np.abs(r.q - (from_home if start is None else expected)).max() < 1e-6


def test_each_result_keeps_its_own_q():
    """A result's q is a read-only row the kernel wrote once: later calls (more blocks of rows,
    other robots, other threads at the same time) never write it, and no two results share one."""
    puma, ur5 = robots.load("puma560"), robots.load("ur5")
    rng = np.random.default_rng(9)
    cases = [(robot, robot.fk(q)) for robot in (puma, ur5) for q in random_q(robot, rng, 150)]
    ik = {id(robot): analytic.solver(robot) for robot in (puma, ur5)}
    results = []
    for robot, T in cases:
        results += [kinverse.solve(robot, T, method="analytic"), ik[id(robot)](T)]
    kept = [r.q.copy() for r in results]
    for robot, T in cases:
        kinverse.solve(robot, T, rng.uniform(robot.lower, robot.upper) * 0.5, method="analytic")
    for r, q in zip(results, kept):
        assert np.array_equal(r.q, q) and not r.q.flags.writeable
    with pytest.raises(ValueError):
        results[0].q[0] = 1.0

    def work(i):
        robot, T = cases[i % len(cases)]
        return ik[id(robot)](T).q

    with ThreadPoolExecutor(4) as pool:
        qs = list(pool.map(work, range(3000)))
    for i, q in enumerate(qs):
        robot, T = cases[i % len(cases)]
        assert np.abs(robot.fk(q) - T).max() < 1e-9
    every = qs + [r.q for r in results]
    assert len({q.__array_interface__["data"][0] for q in every}) == len(every)


@pytest.mark.parametrize("statement", ["import kinverse.solve.analytic._kernels",
                                       "from kinverse.solve.analytic import _kernels",
                                       "import kinverse.solve.analytic._solver"])
def test_the_kernels_import_first_in_a_fresh_process(statement):
    done = subprocess.run([sys.executable, "-c", statement], capture_output=True, text=True, timeout=600,
                          cwd=Path(__file__).resolve().parent.parent)
    assert done.returncode == 0, done.stderr


def _bad_targets():
    bent = np.eye(4)
    bent[0, 1] = 0.3
    scaled = np.diag([2.0, 1.0, 1.0, 1.0])
    row = np.eye(4)
    row[3, 0] = 0.5
    mirror = np.diag([-1.0, 1.0, 1.0, 1.0])
    nan = np.eye(4)
    nan[1, 3] = np.nan
    return [(np.eye(3), "shape"), (np.zeros((4, 4, 1)), "shape"), (np.zeros(16), "shape"),
            (bent, "rotation|rigid"), (scaled, "rotation|rigid"), (row, "last row|rigid"),
            (mirror, "rotation|rigid"), (nan, "NaN"), ("eye", "real numbers")]


@pytest.mark.parametrize("target, message", _bad_targets())
def test_bad_targets_are_input_errors_on_the_lean_path_and_the_solver(target, message):
    puma = robots.load("puma560")
    with pytest.raises(InputError, match=message):
        kinverse.solve(puma, target, method="analytic")
    with pytest.raises(InputError, match=message):
        analytic.solver(puma)(target)


@pytest.mark.parametrize("q0, message", [
    (np.zeros(5), "shape"), (np.zeros((6, 1)), "shape"), (np.full(6, np.nan), "NaN"),
    (np.r_[np.inf, np.zeros(5)], "NaN or infinite|outside"), (np.full(6, 10.0), "outside the joint limits"),
    (np.r_[0.0, 0.0, 0.0, 0.0, 0.0, 5.0], "outside the joint limits"), ([0, 0, "x", 0, 0, 0], "real numbers")])
def test_bad_q0_is_an_input_error_on_the_lean_path_and_the_solver(q0, message):
    puma = robots.load("puma560")
    T = puma.fk(puma.home)
    with pytest.raises(InputError, match=message):
        kinverse.solve(puma, T, q0, method="analytic")
    with pytest.raises(InputError, match=message):
        analytic.solver(puma)(T, q0)


def test_options_the_lean_path_skips_are_still_checked():
    puma = robots.load("puma560")
    T = puma.fk(puma.home)
    for options in ({"seed": -1}, {"seed": False}, {"max_iterations": -1}, {"joint_limits": "bend"},
                    {"position_tolerance": -1.0}, {"orientation_tolerance": float("nan")},
                    {"time_budget": -1.0}):
        with pytest.raises(SolverError):
            kinverse.solve(puma, T, method="analytic", **options)
    with pytest.raises(SolverError, match="full"):
        analytic.solver(puma)(np.array([0.3, 0.1, 0.2]))
    with pytest.raises(SolverError, match="tolerance"):
        analytic.solver(puma, position_tolerance=0.0)
    with pytest.raises(SolverError, match="closed form"):
        analytic.solver(robots.load("panda"))
    with pytest.raises(SolverError, match="closed form"):
        kinverse.solve(robots.load("panda"), np.eye(4), method="analytic")
    with pytest.raises(InputError, match="kinverse Robot"):
        kinverse.solve("puma560", T, method="analytic")


def test_a_dropped_robot_leaves_the_cache():
    puma = robots.load("puma560")
    copy = Robot(puma.joints, puma.base, puma.tool, name="copy")
    key = id(copy)
    assert kinverse.solve(copy, puma.fk(puma.home), method="analytic").success
    assert key in _solver._PREPARED
    del copy
    gc.collect()
    assert key not in _solver._PREPARED


def test_quick_result_is_the_dataclass_result():
    task = kinverse.Task.pose()
    q = np.arange(6.0)
    a = quick_result(q, True, 1e-9, 2e-9, 3e-6, "converged", "analytic", task)
    b = SolveResult(q, True, 1e-9, 2e-9, 0, 0, 3e-6, "converged", "analytic", task)
    assert type(a) is SolveResult and repr(a) == repr(b)
    assert dataclasses.asdict(a).keys() == dataclasses.asdict(b).keys()
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.success = False  # type: ignore[misc]
    assert dataclasses.replace(a, success=False).success is False


def test_the_turn_bound_is_below_every_squared_distance():
    """The pruning bound of the nearest search, against the wrapped difference of the angles."""
    rng = np.random.default_rng(4)
    v, r = rng.uniform(-20.0, 20.0, (2, 50000))
    v[:100] = r[:100] + rng.choice([-2, 0, 1, 3], 100) * 2 * np.pi  # the same angle, other turns
    v[100:200] = r[100:200] + np.pi  # opposite
    bound = _algebra.turn_bound.py_func(np.cos(v), np.sin(v), np.cos(r), np.sin(r))
    wrapped = np.abs((v - r + np.pi) % (2 * np.pi) - np.pi)
    assert np.all(bound <= wrapped ** 2)
    assert np.all(bound >= 0.5 * wrapped ** 2 - 1e-9)  # and not much weaker (0.54 of it at pi)


def test_a_prepared_solver_pickles_by_its_arguments():
    """A pickled solver is rebuilt from (robot, tolerances), not from its per-process rows and
    counter, and answers as the original does."""
    import pickle
    puma = robots.load("puma560")
    ik = analytic.solver(puma, position_tolerance=2e-6)
    ik(puma.fk(random_q(puma, np.random.default_rng(0))))  # rows handed out before pickling
    again = pickle.loads(pickle.dumps(ik))
    assert type(again) is analytic.ClosedFormSolver and again.position_tolerance == 2e-6
    assert again._prep is not ik._prep
    for q in random_q(puma, np.random.default_rng(1), 5):
        T = puma.fk(q)
        np.testing.assert_array_equal(again(T).q, ik(T).q)
