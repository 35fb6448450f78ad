"""kinverse.solve_multistart: several starts, the solution farthest from the joint limits."""

from __future__ import annotations

import numpy as np
import pytest

import kinverse
from kinverse import InputError, robots
from kinverse.solve.starts import limit_margin


def _margin_by_hand(robot, q):
    """min over limited joints of min(q - lower, upper - q) / (upper - lower), written out."""
    values = []
    for i in range(robot.dof):
        lo, hi = float(robot.lower[i]), float(robot.upper[i])
        if np.isfinite(lo) and np.isfinite(hi) and hi > lo:
            values.append(min(q[i] - lo, hi - q[i]) / (hi - lo))
    return min(values) if values else 0.0


def test_limit_margin_in_closed_form():
    robot = robots.load("panda")
    middle = 0.5 * (robot.lower + robot.upper)
    assert limit_margin(robot, middle) == pytest.approx(0.5)
    on_limit = middle.copy()
    on_limit[3] = robot.lower[3]
    assert limit_margin(robot, on_limit) == pytest.approx(0.0, abs=1e-15)
    rng = np.random.default_rng(3)
    for q in rng.uniform(robot.lower, robot.upper, (20, robot.dof)):
        assert limit_margin(robot, q) == pytest.approx(_margin_by_hand(robot, q), abs=1e-15)


@pytest.mark.parametrize("name", ["panda", "puma560"])
def test_picks_the_solution_farthest_from_the_limits(name):
    robot = robots.load(name)
    q_true = np.random.default_rng(7).uniform(robot.lower, robot.upper) * 0.8
    target = robot.fk(q_true)[:3, 3]
    best = kinverse.solve_multistart(robot, target, starts=6, seed=2)
    assert best.success
    np.testing.assert_allclose(robot.fk(best.q)[:3, 3], target, atol=1e-5)  # FK is the judge
    assert np.all(best.q >= robot.lower) and np.all(best.q <= robot.upper)
    # The same six starts, solved one by one here: no solution is farther from the limits.
    rng = np.random.default_rng(2)
    lower = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    upper = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    starts = [robot.home, *rng.uniform(lower, upper, (5, robot.dof))]
    margins = [_margin_by_hand(robot, r.q) for r in
               (kinverse.solve(robot, target, q0, seed=2, time_budget=2.0) for q0 in starts) if r.success]
    assert _margin_by_hand(robot, best.q) == pytest.approx(max(margins), abs=1e-12)
    again = kinverse.solve_multistart(robot, target, starts=6, seed=2)
    np.testing.assert_array_equal(again.q, best.q)  # deterministic


def test_one_start_is_a_solve_from_home():
    robot = robots.load("panda")
    target = robot.fk(robot.home + 0.2)
    one = kinverse.solve_multistart(robot, target, starts=1, seed=0)
    plain = kinverse.solve(robot, target, robot.home, seed=0, time_budget=2.0)
    np.testing.assert_array_equal(one.q, plain.q)


def test_unreachable_target_is_an_unsolved_result_not_an_exception():
    robot = robots.load("panda")
    result = kinverse.solve_multistart(robot, [3.0, 0.0, 0.5], starts=3, time_budget=0.05)
    assert not result.success
    assert result.position_error > 1.0


@pytest.mark.parametrize("kwargs, match", [({"starts": 0}, "starts"), ({"starts": 2.5}, "starts"),
                                           ({"starts": True}, "starts"), ({"seed": -1}, "seed"),
                                           ({"q0": np.zeros(7)}, "q0")])
def test_bad_arguments_are_input_errors(kwargs, match):
    robot = robots.load("panda")
    with pytest.raises(InputError, match=match):
        kinverse.solve_multistart(robot, [0.4, 0.0, 0.5], **kwargs)


def test_an_unknown_option_is_named_not_a_raw_type_error():
    robot = robots.load("ur5")
    with pytest.raises(InputError, match=r"unknown keyword 'tolerence'.*position_tolerance"):
        kinverse.solve_multistart(robot, robot.fk(robot.home), tolerence=1e-3)
