"""Restart draws of the LM kernels follow the one sampling rule (kinverse._validate.sampling_window)."""

from __future__ import annotations

import math

import numpy as np

from kinverse._validate import sampling_window
from kinverse.solve import _restarts

# Columns: two limits, unlimited revolute, unlimited prismatic, lower only (revolute),
# upper only (prismatic), lower only beyond pi (the old rule drew in [4, pi], reversed).
LOWER = np.array([-1.0, -math.inf, -math.inf, 0.5, -math.inf, 4.0])
UPPER = np.array([2.0, math.inf, math.inf, math.inf, 0.25, math.inf])
PRISMATIC = np.array([False, False, True, False, True, False])


def _draws(count: int) -> tuple[np.ndarray, np.ndarray]:
    limits = np.ascontiguousarray(np.stack([LOWER, UPPER]))
    within = np.empty((count, LOWER.size))
    old = np.empty((count, LOWER.size))
    for k in range(count):
        _restarts.draw_within_limits(np.uint64(11), k + 1, limits, PRISMATIC, within[k])
        _restarts.draw_configuration(np.uint64(11), k + 1, limits, old[k])
    return within, old


def test_draws_fill_the_sampling_window_of_every_kind_of_joint():
    within, _ = _draws(4000)
    lo, hi = sampling_window(LOWER, UPPER, PRISMATIC)
    assert np.all(within >= lo) and np.all(within <= hi)
    width = hi - lo
    # Uniform: the extremes of 4000 draws come within 1 % of the window's ends, the mean near its centre.
    assert np.all(within.min(axis=0) - lo < 0.01 * width)
    assert np.all(hi - within.max(axis=0) < 0.01 * width)
    assert np.all(np.abs(within.mean(axis=0) - 0.5 * (lo + hi)) < 0.03 * width)
    assert np.isclose(width[2], 2.0) and np.isclose(width[4], 2.0)  # prismatic: +-1 m, not +-pi
    assert np.isclose(width[5], 2 * math.pi)


def test_joints_with_two_limits_keep_the_bits_of_the_earlier_draw():
    within, old = _draws(200)
    assert np.array_equal(within[:, 0], old[:, 0])
    assert np.array_equal(within[:, 1], old[:, 1])  # unlimited revolute: [-pi, pi] either way
