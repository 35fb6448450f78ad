"""The reach package's shape: ReachSettings as the one description of a map (the keyword call
kept), one rule for sampling joints, modules small and without import circles."""

from __future__ import annotations

import ast
import dataclasses
import math
import pathlib

import numpy as np
import pytest

import kinverse
from kinverse import robots
from kinverse._validate import sample_within_limits, sampling_window
from kinverse.exceptions import InputError, SolverError
from kinverse.model.robot import Joint, Robot
from kinverse.reach import ReachSettings, reach_region, reachability

BOX = [[0.2, -0.3, 0.2], [0.7, 0.3, 0.7]]


def test_settings_object_and_keywords_give_the_same_map():
    panda = robots.load("panda")
    by_keywords = reachability(panda, region=BOX, voxel=0.25, orientations=3, scheduler="in-process")
    settings = ReachSettings(region=BOX, voxel=0.25, orientations=3)
    by_settings = reachability(panda, settings, scheduler="in-process")
    overridden = reachability(panda, dataclasses.replace(settings, orientations=5), orientations=3,
                              scheduler="in-process")
    for m in (by_settings, overridden):
        assert np.array_equal(m.count, by_keywords.count)
        assert np.array_equal(m.manipulability, by_keywords.manipulability)
    assert by_settings.settings == by_keywords.settings


def test_settings_are_frozen_and_converted():
    s = ReachSettings(voxel=np.float32(0.25), max_restarts=np.int64(4), seed=np.uint16(3),
                      position_tolerance=np.float64(1e-6))
    assert type(s.voxel) is float and type(s.max_restarts) is int and type(s.seed) is int
    assert type(s.position_tolerance) is float
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.voxel = 0.1  # type: ignore[misc]


@pytest.mark.parametrize("kwargs, error, match", [
    ({"mode": "wrist"}, SolverError, "valid modes"),
    ({"max_restarts": 2.5}, SolverError, "max_restarts"),
    ({"seed": 2**63}, SolverError, "seed"),
    ({"voxel": -1.0}, InputError, "voxel"),
    ({"orientations": True}, InputError, "positive integer"),
])
def test_bad_settings(kwargs, error, match):
    with pytest.raises(error, match=match):
        ReachSettings(**kwargs)


def test_unknown_keywords_and_wrong_settings_are_named():
    panda = robots.load("panda")
    with pytest.raises(InputError, match=r"unknown keyword 'voxels'.*valid ones are \[.*'voxel'"):
        reachability(panda, voxels=0.2)
    with pytest.raises(InputError, match="ReachSettings"):
        reachability(panda, {"voxel": 0.2})


# ---------------------------------------------------------------------- sampling joints
def test_sampling_window_for_every_kind_of_limit():
    inf = math.inf
    lower = np.array([-1.0, -inf, -inf, 0.5, -inf, -inf])
    upper = np.array([2.0, inf, inf, inf, 0.3, inf])
    prismatic = np.array([False, False, True, True, False, False])
    lo, hi = sampling_window(lower, upper, prismatic)
    assert lo.tolist() == [-1.0, -math.pi, -1.0, 0.5, 0.3 - 2 * math.pi, -math.pi]
    assert hi.tolist() == [2.0, math.pi, 1.0, 2.5, 0.3, math.pi]
    q = sample_within_limits(lower, upper, prismatic, np.random.default_rng(1), 5000)
    assert q.shape == (5000, 6) and np.all(q >= lo) and np.all(q <= hi)
    # uniform: the mean of each column is the middle of its window
    np.testing.assert_allclose(q.mean(axis=0), 0.5 * (lo + hi), atol=0.05 * (hi - lo).max())


def test_default_region_samples_with_the_shared_rule():
    """A prismatic joint without limits is sampled over [-1, 1] m, not [-pi, pi]."""
    joints = [Joint("slide", "prismatic", axis=(1, 0, 0)), Joint("turn", "revolute", axis=(0, 0, 1),
                                                                   origin=np.eye(4))]
    robot = Robot(joints, name="rail", tool=np.array([[1, 0, 0, 0.5], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]]))
    box = reach_region(robot, samples=2000, seed=4)
    q = sample_within_limits(robot.lower, robot.upper, robot.prismatic, np.random.default_rng(4), 2000)
    p = robot.fk(q)[:, :3, 3]
    raw = np.stack([p.min(axis=0), p.max(axis=0)])
    expected = raw + np.stack([-0.1 * (raw[1] - raw[0]), 0.1 * (raw[1] - raw[0])])
    np.testing.assert_allclose(box, expected, atol=1e-12)
    assert box[1, 0] < 2.0  # |slide| <= 1 m, the 0.5 m tool, 10 % of the 3 m extent (over pi m: beyond 4 m)


# ---------------------------------------------------------------------- the package's shape
REACH = pathlib.Path(kinverse.__file__).parent / "reach"


def _imports(path: pathlib.Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
    return found


def test_reach_modules_are_small_and_import_one_way():
    modules = {p.stem: p for p in REACH.glob("*.py") if p.stem != "__init__"}
    assert {"grid", "orientations", "settings", "engine", "store", "store_layout", "map"} <= set(modules)
    graph = {}
    for name, path in modules.items():
        assert len(path.read_text().splitlines()) <= 400, name
        imported = _imports(path)
        assert "kinverse.reach" not in imported, f"{name} imports the package it is part of"
        assert not any(m.split(".")[:2] in (["kinverse", "cli"], ["kinverse", "plotting"]) for m in imported), name
        assert "argparse" not in imported, name
        graph[name] = {m.rsplit(".", 1)[1] for m in imported if m.startswith("kinverse.reach.")}
    done: set[str] = set()

    def visit(node: str, path: tuple[str, ...]) -> None:
        assert node not in path, f"import circle {' -> '.join((*path, node))}"
        if node in done:
            return
        for nxt in graph[node]:
            visit(nxt, (*path, node))
        done.add(node)

    for name in graph:
        visit(name, ())
