"""Timing helpers shared by the benchmark scripts."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np


def per_call(fn: Callable[[Any], object], inputs: Sequence[Any], repeats: int) -> float:
    """Median over ``repeats`` loops of the time per call [us], one call per input."""
    timings = []
    for _ in range(repeats):
        start = time.perf_counter()
        for x in inputs:
            fn(x)
        timings.append((time.perf_counter() - start) / len(inputs) * 1e6)
    return float(np.median(timings))
