"""Shared fixtures: built-in robots and a seeded random generator."""

from __future__ import annotations

import numpy as np
import pytest

from kinverse import robots

ROBOT_NAMES = robots.names()


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


@pytest.fixture(params=ROBOT_NAMES)
def robot(request):
    return robots.load(request.param)
