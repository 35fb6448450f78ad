"""Multi-start IK: solve from several start configurations and keep the one farthest from the limits.

:func:`solve` stops at its first success, wherever that lies. A closed-loop run that starts
next to a joint limit is soon clamped there, so a start configuration for a path is better
chosen among several solutions of its first pose: :func:`solve_multistart` solves from the
home configuration and from ``starts - 1`` configurations drawn (seeded) within the limits,
and returns the solution with the largest limit margin.
"""

from __future__ import annotations

import inspect
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from kinverse._validate import positive_int, real_array
from kinverse.exceptions import InputError
from kinverse.model.robot import Robot
from kinverse.solve.results import SolveResult
from kinverse.solve.single import solve

__all__ = ["limit_margin", "solve_multistart"]

# The keywords of solve that solve_multistart passes on (robot, target, q0, seed and time_budget are its own).
_SOLVE_OPTIONS = frozenset(inspect.signature(solve).parameters) - {"robot", "target", "q0", "seed", "time_budget"}


def limit_margin(robot: Robot, q: ArrayLike) -> float:
    """Smallest distance of ``q`` to a finite joint limit, as a fraction of that joint's range.

    Args:
        robot: The robot.
        q: A configuration (n,) [rad] or [m].

    Returns:
        min_i min(q_i - lower_i, upper_i - q_i) / (upper_i - lower_i) over the joints with finite
        limits: 0.5 in the middle of every range, 0 on a limit, negative outside; 0 when no
        joint is limited.
    """
    q_arr = real_array(q, "q", (robot.dof,))
    span = robot.upper - robot.lower
    bounded = np.isfinite(span) & (span > 0)
    if not np.any(bounded):
        return 0.0
    margin = np.minimum(q_arr - robot.lower, robot.upper - q_arr)[bounded] / span[bounded]
    return float(margin.min())


def solve_multistart(
    robot: Robot,
    target: ArrayLike,
    *,
    starts: int = 8,
    seed: int = 0,
    time_budget: float | None = 2.0,
    **options: Any,
) -> SolveResult:
    """Solve from ``starts`` configurations; of the solutions, the one farthest from the joint limits.

    The starts are ``robot.home`` and ``starts - 1`` configurations drawn uniformly within the
    limits ([-pi, pi] for an unlimited joint, as the solver's own restarts draw) by a generator
    seeded with ``seed``. Each is solved by :func:`kinverse.solve` with the same
    ``seed`` and ``options``.

    Args:
        robot: The robot.
        target: A tool pose (4, 4) or a tool position (3,) [m], as for :func:`kinverse.solve`.
        starts: Number of start configurations, at least 1.
        seed: Seed of the drawn starts and of each solve's restarts.
        time_budget: Wall-clock budget [s] of each solve (None: no budget).
        **options: Further keywords of :func:`kinverse.solve` (``task``, tolerances, ...).

    Returns:
        The solved result with the largest :func:`limit_margin`; when no start converged, the
        unsolved result with the smallest position error (``success`` is False).

    Raises:
        InputError: if ``starts`` is not a positive integer, ``q0`` is given (the starts are
            chosen here), or ``solve`` refuses an argument.
    """
    count = positive_int(starts, "starts")
    if "q0" in options:
        raise InputError("solve_multistart chooses its own start configurations: do not pass q0")
    unknown = sorted(set(options) - _SOLVE_OPTIONS)
    if unknown:
        raise InputError(f"solve_multistart got unknown keyword {unknown[0]!r}; the options of kinverse.solve "
                         f"are {sorted(_SOLVE_OPTIONS)}")
    seed_value = positive_int(seed, "seed", minimum=0)
    rng = np.random.default_rng(seed_value)
    lower = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    upper = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    configurations = [robot.home] + list(rng.uniform(lower, upper, size=(count - 1, robot.dof)))
    results = [solve(robot, target, q0, seed=seed_value, time_budget=time_budget, **options)
               for q0 in configurations]
    solved = [r for r in results if r.success]
    if not solved:
        return min(results, key=lambda r: r.position_error)
    return max(solved, key=lambda r: limit_margin(robot, r.q))
