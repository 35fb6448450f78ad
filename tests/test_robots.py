import numpy as np
import pytest

from kinverse import ModelError, robots

EXPECTED = {"planar2r": "RR", "planar3r": "RRR", "puma560": "RRRRRR", "stanford": "RRPRRR",
            "dexter": "PRRR", "ur5": "RRRRRR", "panda": "RRRRRRR", "iiwa14": "RRRRRRR"}


def test_names():
    assert robots.names() == sorted(EXPECTED)


def test_each_robot_loads_with_its_joint_types(robot):
    kinds = "".join("P" if k == "prismatic" else "R" for k in robot.joint_kinds)
    assert kinds == EXPECTED[robot.name]
    assert robot.within_limits(robot.home)
    assert np.all(np.isfinite(robot.fk(robot.home)))


def test_each_robot_cites_a_source(robot):
    info = robots.info(robot.name)
    assert len(info.source) > 20 and info.description
    assert robot.source == info.source


def test_dexter_labels_its_assumptions():
    info = robots.info("dexter")
    assert "ASSUMED" in info.source
    assert {k for k, _ in info.assumed} >= {"h", "L2", "L3"}


def test_unknown_robot_lists_the_known_ones():
    with pytest.raises(ModelError, match="puma560"):
        robots.load("puma561")
    with pytest.raises(ModelError, match="unknown robot"):
        robots.info("nope")


def test_an_unknown_name_gets_the_near_matches():
    with pytest.raises(ModelError, match=r"unknown robot 'pnda' \(did you mean 'panda'\?\); built-in robots are"):
        robots.load("pnda")
    with pytest.raises(ModelError, match=r"did you mean 'ur5'"):
        robots.load("UR5")
    with pytest.raises(ModelError, match=r"unknown robot 'zzzzzz'; built-in"):
        robots.load("zzzzzz")
