"""The solver's methods and settings: :data:`METHODS`, :class:`SolverSettings` and the kernel's parameter vector."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from types import MappingProxyType
from typing import Literal, get_args

import numpy as np
from numpy.typing import NDArray

from kinverse._validate import ROTATION_TOLERANCE, positive_scalar
from kinverse.clik import laws
from kinverse.exceptions import SolverError

__all__ = ["ATTEMPT_ITERATIONS", "METHODS", "JointLimitMode", "Method", "SolverSettings", "attempt_iterations",
           "settings_for"]

FloatArray = NDArray[np.float64]
Method = Literal["lm", "transpose", "transpose-robust", "pinv", "dls", "analytic"]
JointLimitMode = Literal["reject", "project"]

#: Valid ``method`` names.
METHODS: tuple[str, ...] = get_args(Method)
LIMIT_MODES: tuple[str, ...] = get_args(JointLimitMode)

#: Default steps per attempt of each method (``attempt_iterations=None``).
ATTEMPT_ITERATIONS = MappingProxyType(
    {"lm": 30, "pinv": 100, "dls": 100, "transpose": 2000, "transpose-robust": 2000, "analytic": 0})


def attempt_iterations(method: str) -> int:
    """Default steps per attempt: 30 for ``"lm"``, 0 for ``"analytic"``, else the registered law's own default."""
    if method in ("lm", "analytic"):
        return ATTEMPT_ITERATIONS[method]
    return laws.get(method).attempt_iterations

# Sugihara's bias W_bar: 1e-3 l^2 in the paper, but that much damping turns the final
# Gauss-Newton convergence linear at near-singular targets (sigma_min^2 ~ 1e-4 m^2)
# and they stall short of 1e-6 m; 1e-9 [m^2] keeps A positive definite and barely acts.
DAMPING_BIAS = 1e-9
# W_N = lambda E I + W_bar. Sugihara's lambda = 1 damps large errors so hard that a
# solve from a random seed takes ~1.5x the steps; lambda = 0.1 was the best of
# {1, 0.2, 0.1, 0.05, 0.01} on the benchmark robots (solve rate unchanged).
DAMPING_SCALE = 0.1
# An attempt whose E = 1/2 |e|^2 is below this (|e| ~ 1.4e-2) while outside the limits is
# abandoned: it converges outside them. Saves ~10 % of the steps on the Panda.
ABANDON_E = 1e-4


def count(value: int, name: str) -> int:
    """A non-negative integer (numpy integers accepted, booleans refused), else SolverError."""
    if type(value) is not int and (isinstance(value, bool) or not isinstance(value, np.integer)):
        raise SolverError(f"{name} must be a non-negative integer, got {value!r}")
    if value < 0:
        raise SolverError(f"{name} must be a non-negative integer, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class SolverSettings:
    """The stopping rules of one solve, checked once; shared by every method.

    Attributes:
        position_tolerance: Success threshold on the position error [m].
        orientation_tolerance: Success threshold on the orientation error [rad].
        max_iterations: Budget of steps over all attempts.
        max_restarts: Cap on random restarts after the first attempt.
        attempt_iterations: Steps per attempt before a restart.
        time_budget: Wall-clock budget [s], or None.
        joint_limits: ``"reject"`` or ``"project"`` (see :mod:`kinverse.solve`).
        params: The compiled kernel's parameter vector (the ``P_*`` indices of
            :mod:`kinverse.solve._lm`). Never written, but left writable: numba
            dispatches read-only arrays far more slowly.

    Raises:
        SolverError: for non-positive tolerances or budgets, negative counts or an unknown
            ``joint_limits`` mode.
    """

    position_tolerance: float = 1e-6
    orientation_tolerance: float = 1e-5
    max_iterations: int = 5000
    max_restarts: int = 500
    attempt_iterations: int = 30
    time_budget: float | None = None
    joint_limits: JointLimitMode = "reject"
    params: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.joint_limits, str) or self.joint_limits not in LIMIT_MODES:
            raise SolverError(f"unknown joint_limits mode {self.joint_limits!r}; valid modes are {list(LIMIT_MODES)}")
        # One array from a list: this runs on every uncached solve, and each numpy call costs ~0.5 us.
        params = np.array([
            positive_scalar(self.position_tolerance, "position_tolerance [m]", error=SolverError),
            positive_scalar(self.orientation_tolerance, "orientation_tolerance [rad]", error=SolverError),
            count(self.max_iterations, "max_iterations"),
            count(self.max_restarts, "max_restarts"),
            count(self.attempt_iterations, "attempt_iterations"),
            math.inf if self.time_budget is None
            else positive_scalar(self.time_budget, "time_budget [s]", error=SolverError),
            DAMPING_BIAS,
            1.0 if self.joint_limits == "project" else 0.0,
            DAMPING_SCALE,
            ABANDON_E,
            ROTATION_TOLERANCE,
        ])
        object.__setattr__(self, "params", params)  # a frozen dataclass's own derived field


def settings_for(position_tolerance: float, orientation_tolerance: float, max_iterations: int,
                 max_restarts: int, attempt_iterations: int, time_budget: float | None,
                 joint_limits: str) -> SolverSettings:
    """The checked :class:`SolverSettings`, cached by argument values.

    Checking and packing them costs a few microseconds, a fifth of a whole solve.
    """
    args = (position_tolerance, orientation_tolerance, max_iterations, max_restarts, attempt_iterations,
            time_budget, joint_limits)
    try:
        # Keyed on types too: True == 1 and 1.0 == 1, but only the int passes the checks.
        return _cached_settings(tuple((type(a), a) for a in args))
    except TypeError:  # unhashable arguments: checked (and refused) without the cache
        return SolverSettings(*args)  # type: ignore[arg-type]


@lru_cache(maxsize=64)
def _cached_settings(key: tuple[tuple[type, object], ...]) -> SolverSettings:
    return SolverSettings(*(value for _, value in key))  # type: ignore[arg-type]
