"""Damped least squares (Nakamura and Hanafusa 1986) in closed loop, with three damping rules.

Compiled form: law code :data:`CODE`; parameter block (offsets ``P_*``)::

    P_RULE         damping rule: index into :data:`RULES`
    P_DAMPING      λ² or its maximum [task units²]
    P_THRESHOLD    w0 (manipulability rule) or the σ_min threshold (singular-value rule)
    P_TASK_GAINS   k_r (6,) per pose row (0 on rows the task does not control)

The rules are derived in ``docs/clik.md`` ("Damping rules").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from kinverse._validate import positive_scalar
from kinverse.clik.laws import _kernels, _params
from kinverse.clik.laws.base import Compiled, Law, overrides
from kinverse.clik.tasks import Task
from kinverse.exceptions import SolverError

__all__ = ["CODE", "RULES", "DampedLeastSquares", "DampingRule"]

FloatArray = NDArray[np.float64]
DampingRule = Literal["constant", "manipulability", "singular_value"]
#: The damping rules, in the order of their compiled index.
RULES = ("constant", "manipulability", "singular_value")

#: Law code of the compiled loop.
CODE = 3
P_RULE, P_DAMPING, P_THRESHOLD, P_TASK_GAINS = 0, 1, 2, 3


@dataclass(frozen=True, eq=False)
class DampedLeastSquares(Law):
    """The singularity-robust inverse of Nakamura and Hanafusa 1986 in closed loop.

    q̇ = J*(ẋ̂ + K e), J* = Jᵀ(J Jᵀ + λ² I)⁻¹, with the damping λ² chosen by ``rule``:

    - ``"constant"``: λ² = damping (Wampler 1986).
    - ``"manipulability"``: λ² = damping (1 - w/w0)² when w < w0, else 0, w = sqrt(det J Jᵀ)
      (Nakamura and Hanafusa 1986; their k0 is ``damping``).
    - ``"singular_value"``: λ² = (1 - (σ_min/threshold)²) damping when σ_min < threshold,
      else 0 (Chiaverini 1997; his λ²_max is ``damping``).

    Args:
        gains: k_i > 0 [1/s], a scalar or one per task row (m,).
        damping: λ² (constant) or its maximum (other rules), >= 0, [task units²].
        rule: One of ``"constant"``, ``"manipulability"``, ``"singular_value"``.
        threshold: w0 (manipulability rule) or the σ_min threshold (singular-value rule), > 0.
            Default 0.01. **Assumed**: the sources give no value.

    Raises:
        SolverError: for non-positive gains or threshold, negative damping, an unknown rule.
    """

    gains: FloatArray | float = 1.0
    damping: float = 1e-4
    rule: DampingRule = "constant"
    threshold: float = 0.01

    def __post_init__(self) -> None:
        object.__setattr__(self, "gains", _params.gains(self.gains, "DampedLeastSquares gains"))
        object.__setattr__(self, "damping", positive_scalar(self.damping, "DampedLeastSquares damping",
                                                            error=SolverError, allow_zero=True))
        object.__setattr__(self, "threshold",
                           positive_scalar(self.threshold, "DampedLeastSquares threshold", error=SolverError))
        if not isinstance(self.rule, str) or self.rule not in RULES:
            raise SolverError(f"unknown damping rule {self.rule!r}; valid rules are {list(RULES)}")

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(gains={_params.fmt(self.gains)}, "  # type: ignore[arg-type]
                f"damping={self.damping}, rule={self.rule!r}, threshold={self.threshold})")

    def task_gains(self, m: int) -> FloatArray:
        """k_r (m,)."""
        return _params.expand(self.gains, m, "DampedLeastSquares gains")  # type: ignore[arg-type]

    def damping_at(self, J: FloatArray) -> float:
        """The damping λ² [task units²] the rule gives at task Jacobian J (m, n)."""
        J = np.asarray(J, dtype=float)
        S = np.linalg.svd(J, compute_uv=False) if self.rule != "constant" else np.zeros(1)
        return float(_kernels.dls_damping(S, J.shape[0], J.shape[1], RULES.index(self.rule), self.damping,
                                          self.threshold))

    def joint_velocity(self, q: FloatArray, J: FloatArray, e: FloatArray, xdot_d: FloatArray) -> FloatArray:
        """q̇ (n,) from the task Jacobian J (m, n), error e (m,), xdot_d (m,)."""
        J = _params.contiguous(J)
        m, n = J.shape
        k = np.ascontiguousarray(self.task_gains(m))
        qdot = np.empty(n)
        _kernels.dls_law(J, _params.contiguous(e), _params.contiguous(xdot_d), k, RULES.index(self.rule),
                         self.damping, self.threshold, m, qdot)
        return qdot

    def applied_gains(self, J: FloatArray) -> FloatArray:
        """Task-row gains (m,)."""
        return self.task_gains(np.asarray(J).shape[0]).copy()

    def loop_matrix(self, J: FloatArray, q: FloatArray | None = None) -> FloatArray:
        """M = J J* K = J Jᵀ (J Jᵀ + λ² I)⁻¹ K (m, m)."""
        J = np.asarray(J, dtype=float)
        A = J @ J.T
        return A @ np.linalg.solve(A + self.damping_at(J) * np.eye(J.shape[0]),
                                   np.diag(self.applied_gains(J)))

    def bound_rate(self, J: FloatArray, q: FloatArray | None = None) -> float:
        """max k_i (the damping only lowers λ_max)."""
        return float(np.max(self.applied_gains(J)))

    def compiled(self, n: int, task: Task) -> Compiled | None:
        """The compiled block; None for a subclass with its own step."""
        if overrides(self, DampedLeastSquares):
            return None
        p = np.zeros(P_TASK_GAINS + 6)
        p[P_RULE] = RULES.index(self.rule)
        p[P_DAMPING] = self.damping
        p[P_THRESHOLD] = self.threshold
        p[P_TASK_GAINS + np.array(task.rows)] = self.task_gains(task.m)
        return Compiled(CODE, p, constant_gains=True)

    def scaled(self, factor: float) -> DampedLeastSquares:
        """The same law with gains ``factor * k_i``."""
        return DampedLeastSquares(float(factor) * np.asarray(self.gains), damping=self.damping, rule=self.rule,
                                  threshold=self.threshold)
