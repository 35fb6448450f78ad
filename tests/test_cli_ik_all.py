"""``kinverse ik --method analytic --all``: every closed-form solution, against the library's
own closed forms and the robot's forward kinematics."""

from __future__ import annotations

import numpy as np
import pytest

from kinverse import analytic, robots
from tests.test_cli import assert_one_line_error, run, run_json


def _matrix(T):
    return [f"{v:.17g}" for v in np.asarray(T).ravel()]


@pytest.mark.parametrize("name, q", [("ur5", [0.3, -1.1, 1.4, -0.6, 1.2, 0.4]),
                                     ("puma560", [0.4, 0.6, -1.2, 0.5, 0.9, -0.4])])
def test_every_solution_one_per_class_nearest_first(capsys, name, q):
    robot = robots.load(name)
    T = robot.fk(np.array(q))
    code, data = run_json(capsys, "ik", name, "--matrix", *_matrix(T), "--method", "analytic", "--all")
    assert code == 0 and data["success"]
    Q = np.array(data["solutions"])
    expected = analytic.all_solutions(robot, T, turns="nearest")
    np.testing.assert_allclose(Q, expected, atol=1e-12)
    assert data["classes"] == len(analytic.all_solutions(robot, T, within_limits=False))
    assert np.abs(robot.fk(Q) - T).max() < 1e-9  # each one puts the tool at the target
    assert np.min(np.abs(Q - q).max(axis=1)) < 1e-8  # the configuration the target came from is among them
    distance = np.linalg.norm(Q - robot.home, axis=1)
    assert np.all(np.diff(distance) >= -1e-12)  # nearest home first
    assert max(data["position_errors"]) < 1e-9 and max(data["orientation_errors"]) < 1e-9


def test_the_table_in_degrees(capsys):
    robot = robots.load("ur5")
    q = np.array([0.3, -1.1, 1.4, -0.6, 1.2, 0.4])
    code, out, _ = run(capsys, "ik", "ur5", "--matrix", *_matrix(robot.fk(q)), "--method", "analytic", "--all", "--deg")
    assert code == 0
    rows = {line.split()[0]: line.split()[1:-1] for line in out.splitlines() if line.strip().startswith(("shoulder",
                                                                                                          "elbow",
                                                                                                          "wrist"))}
    table = np.radians(np.array([rows[n] for n in robot.joint_names], dtype=float).T)
    np.testing.assert_allclose(table, analytic.all_solutions(robot, robot.fk(q), turns="nearest"), atol=1e-6)
    assert out.splitlines()[0].startswith(f"{len(table)} closed-form solution(s)")


def test_out_of_reach_exits_1_with_the_reason(capsys):
    code, out, _ = run(capsys, "ik", "puma560", "--xyz", 4, 0, 0, "--rpy", 0, 0, 0, "--method", "analytic", "--all")
    assert code == 1
    assert "out of reach" in out


@pytest.mark.parametrize("argv, fragment", [
    (["puma560", "--xyz", 0.4, 0.2, 0.3, "--rpy", 0, 1.5, 0, "--all"], "give --method analytic"),
    (["puma560", "--xyz", 0.4, 0.2, 0.3, "--method", "analytic", "--all"], "full poses"),
    (["panda", "--xyz", 0.4, 0.2, 0.3, "--rpy", 0, 1.5, 0, "--method", "analytic", "--all"], "7 joints"),
])
def test_bad_uses_are_one_line_errors(capsys, argv, fragment):
    code, _, err = run(capsys, "ik", *argv)
    assert_one_line_error(code, err, fragment)
