"""kinverse.model.checks: every entry point that takes a serial Robot refuses anything else with
one message, and tells a whole-tree Model how to become a chain."""

from __future__ import annotations

import numpy as np
import pytest

import kinverse
from kinverse import InputError, JacobianTranspose, analytic, robots, stability, trajectories
from kinverse.kinematics import singularity_report
from kinverse.model.checks import check_robot
from kinverse.model.tree import Model
from kinverse.reach.grid import reach_region

PUMA = robots.load("puma560")
T = PUMA.fk(PUMA.home)
CALLS = {
    "solve": lambda r: kinverse.solve(r, T),
    "solve analytic": lambda r: kinverse.solve(r, T, method="analytic"),
    "solve_batch": lambda r: kinverse.solve_batch(r, T[None]),
    "solutions": lambda r: kinverse.solutions(r, T),
    "all_solutions": lambda r: analytic.all_solutions(r, T),
    "solve_path": lambda r: kinverse.solve_path(r, T[None], PUMA.home),
    "singularity_report": lambda r: singularity_report(r, PUMA.home),
    "gain_bound": lambda r: stability.gain_bound(r, PUMA.home, 1e-3, JacobianTranspose(10.0)),
    "joint_path": lambda r: trajectories.joint_path(r, [0.0, 1.0], [PUMA.home, PUMA.home]),
    "reach_region": lambda r: reach_region(r),
}


@pytest.fixture(scope="module")
def model():
    return Model.from_urdf(kinverse.__path__[0] + "/model/robot_data/ur5.urdf")


@pytest.mark.parametrize("name", list(CALLS))
def test_a_model_is_told_to_take_a_chain(name, model):
    with pytest.raises(InputError, match=r"kinverse\.Model \(a whole tree\).*model\.chain\(tip_frame\)"):
        CALLS[name](model)


@pytest.mark.parametrize("name", list(CALLS))
@pytest.mark.parametrize("value", ["puma560", None, 3.0, np.eye(4)])
def test_anything_else_gets_the_one_message(name, value):
    with pytest.raises(InputError, match=f"robot must be a kinverse Robot, got {type(value).__name__}"):
        CALLS[name](value)


def test_a_robot_passes_and_the_targets_hint_names_the_dict_form(model):
    check_robot(PUMA)
    with pytest.raises(InputError, match=r"give the targets as a dict \{frame: pose\}, or take one serial chain"):
        check_robot(model, "{frame: pose}")
