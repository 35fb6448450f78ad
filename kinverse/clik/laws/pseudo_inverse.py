"""The closed-loop pseudo-inverse law, Eq. (1.3), with its null-space term.

Compiled form: law code :data:`CODE`; parameter block (offsets ``P_*``)::

    P_RCOND        relative cut-off of small singular values
    P_TASK_GAINS   k_r (6,) per pose row (0 on rows the task does not control)

The null-space velocity q̇0 is the loop's compiled null-space term (joint-limit
avoidance, the manipulability gradient, or their sum) when every criterion has a compiled
form (:meth:`kinverse.clik.laws.null_space.Criterion.compiled`); a user's callable runs the
law's Python step.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from kinverse._validate import positive_scalar
from kinverse.clik.laws import _kernels, _params
from kinverse.clik.laws.base import Compiled, Law, overrides
from kinverse.clik.laws.null_space import Sum, evaluate
from kinverse.clik.tasks import Task
from kinverse.exceptions import SolverError

__all__ = ["CODE", "PseudoInverse"]

FloatArray = NDArray[np.float64]

#: Law code of the compiled loop.
CODE = 2
P_RCOND, P_TASK_GAINS = 0, 1


@dataclass(frozen=True, eq=False)
class PseudoInverse(Law):
    """Closed-loop pseudo-inverse: q̇ = J†(ẋ̂ + K e) + (I - J†J) q̇0 (Eq. 1.3, Whitney 1969).

    J† is the Moore-Penrose pseudo-inverse (from the SVD; singular values below
    ``damping_floor`` times the largest are treated as zero, so an exactly singular J
    gives a finite rate). In discrete time e_{k+1} ≈ (I - T K) e_k: stable for
    0 < T k_i < 2, T k = 1 is a Newton step (``docs/clik.md``, "The gain bound").

    Args:
        gains: k_i > 0 [1/s], a scalar or one per task row (m,).
        null_space: None, or a callable q (n,) -> q̇0 (n,) such as
            :class:`~kinverse.clik.laws.null_space.JointLimitAvoidance` or
            :class:`~kinverse.clik.laws.null_space.ManipulabilityGradient`.
        damping_floor: Relative cut-off of small singular values (rcond), > 0.

    Raises:
        SolverError: for non-positive gains or cut-off, or a null space that is not callable.
    """

    gains: FloatArray | float = 1.0
    null_space: Callable[[FloatArray], FloatArray] | None = None
    damping_floor: float = 1e-10

    def __post_init__(self) -> None:
        object.__setattr__(self, "gains", _params.gains(self.gains, "PseudoInverse gains"))
        object.__setattr__(self, "damping_floor",
                           positive_scalar(self.damping_floor, "PseudoInverse damping_floor", error=SolverError))
        if self.null_space is not None and not callable(self.null_space):
            raise SolverError(f"null_space must be None or a callable q -> qdot0, got {self.null_space!r}")

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(gains={_params.fmt(self.gains)}, "  # type: ignore[arg-type]
                f"null_space={self.null_space!r}, damping_floor={self.damping_floor})")

    def task_gains(self, m: int) -> FloatArray:
        """k_r (m,)."""
        return _params.expand(self.gains, m, "PseudoInverse gains")  # type: ignore[arg-type]

    def joint_velocity(self, q: FloatArray, J: FloatArray, e: FloatArray, xdot_d: FloatArray) -> FloatArray:
        """q̇ (n,) from the task Jacobian J (m, n), error e (m,), xdot_d (m,) (Eq. 1.3)."""
        J = _params.contiguous(J)
        m, n = J.shape
        k = np.ascontiguousarray(self.task_gains(m))
        q0dot = None if self.null_space is None else evaluate(self.null_space, q, n)
        qdot = np.empty(n)
        _kernels.pinv_law(J, _params.contiguous(e), _params.contiguous(xdot_d), k, self.damping_floor,
                          qdot if q0dot is None else q0dot, q0dot is not None, qdot)
        return qdot

    def applied_gains(self, J: FloatArray) -> FloatArray:
        """Task-row gains (m,)."""
        return self.task_gains(np.asarray(J).shape[0]).copy()

    def loop_matrix(self, J: FloatArray, q: FloatArray | None = None) -> FloatArray:
        """M = J J† K (m, m) (= K at full rank)."""
        J = np.asarray(J, dtype=float)
        return J @ np.linalg.pinv(J, rcond=self.damping_floor) @ np.diag(self.applied_gains(J))

    def bound_rate(self, J: FloatArray, q: FloatArray | None = None) -> float:
        """max k_i, exact at full rank."""
        return float(np.max(self.applied_gains(J)))

    def compiled(self, n: int, task: Task) -> Compiled | None:
        """The compiled block; None for a subclass with its own step."""
        if overrides(self, PseudoInverse):
            return None
        p = np.zeros(P_TASK_GAINS + 6)
        p[P_RCOND] = self.damping_floor
        p[P_TASK_GAINS + np.array(task.rows)] = self.task_gains(task.m)
        return Compiled(CODE, p, null_space=True, constant_gains=True)

    def null_space_term(self) -> Callable[[FloatArray], FloatArray] | None:
        """The criterion q -> q̇0 of Eq. (1.3), or None."""
        return self.null_space

    def with_null_space(self, term: Callable[[FloatArray], FloatArray]) -> PseudoInverse:
        """A copy (of the same class, its own ``__init__`` not called) with ``term`` added to q̇0."""
        if not callable(term):
            raise SolverError(f"a null-space term must be a callable q -> qdot0, got {term!r}")
        new = copy.copy(self)
        object.__setattr__(new, "null_space", term if self.null_space is None else Sum((self.null_space, term)))
        return new

    def scaled(self, factor: float) -> PseudoInverse:
        """The same law with gains ``factor * k_i``."""
        return PseudoInverse(float(factor) * np.asarray(self.gains), null_space=self.null_space,
                             damping_floor=self.damping_floor)
