"""Shared fixtures: built-in robots, a seeded random generator, and the example-robot-data trees."""

from __future__ import annotations

import importlib.metadata

import numpy as np
import pytest

from kinverse import Model, robots

ROBOT_NAMES = robots.names()
BAXTER = "baxter_description/urdf/baxter.urdf"
TALOS = "talos_data/robots/talos_reduced.urdf"


def example_robot_file(tail: str) -> str:
    """The path of a file of the example-robot-data package ending in ``tail`` (the test is skipped without it)."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed")
    for f in dist.files or ():
        if str(f).endswith(tail):
            return str(dist.locate_file(f))
    pytest.skip(f"{tail} is not in example-robot-data")


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


@pytest.fixture(params=ROBOT_NAMES)
def robot(request):
    return robots.load(request.param)


@pytest.fixture(scope="session")
def baxter():
    """(URDF path, Model) of Baxter (two arms with grippers whose fingers are mimic joints)."""
    path = example_robot_file(BAXTER)
    return path, Model.from_urdf(path)


@pytest.fixture(scope="session")
def talos_file():
    """The URDF path of talos (a humanoid: hands, feet and torso)."""
    return example_robot_file(TALOS)


@pytest.fixture(scope="session")
def talos(talos_file):
    """talos as a Model."""
    return Model.from_urdf(talos_file)
