"""The Jacobian-transpose law of Fig. 2.1, with the robust gains of Eq. (2.3-2.4).

Compiled form: law code :data:`CODE`; parameter block (offsets ``P_*``)::

    P_ROBUST       1.0 robust gains, 0.0 plain
    P_THRESHOLD    eps [task units per joint unit]
    P_FEEDFORWARD  1.0 with the feed-forward term, else 0.0
    P_GAINS        k_i (n,)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from kinverse._validate import positive_scalar
from kinverse.clik.laws import _kernels, _params
from kinverse.clik.laws.base import Compiled, Law, overrides
from kinverse.clik.tasks import Task
from kinverse.exceptions import SolverError
from kinverse.model.robot import Robot

__all__ = ["CODE", "JacobianTranspose", "offline"]

FloatArray = NDArray[np.float64]

#: Law code of the compiled loop.
CODE = 1
P_ROBUST, P_THRESHOLD, P_FEEDFORWARD, P_GAINS = 0, 1, 2, 3


@dataclass(frozen=True, eq=False)
class JacobianTranspose(Law):
    """The Jacobian-transpose scheme of Fig. 2.1, optionally with the robust gains of Eq. (2.3).

    q̇_i = k_i j_iᵀ e, or with ``robust=True`` q̇_i = k_i j_iᵀ e / max(‖j_i(q)‖, eps)
    (Eq. 2.4): the rate depends on the angle between j_i and e, not on ‖j_i‖, so
    |q̇_i| <= k_i ‖e‖, and a null column (‖j_i‖ = 0) gives q̇_i = 0 without dividing by zero.

    With ``feedforward=True`` the term alpha Jᵀ ẋ̂ is added, alpha = <ẋ̂, J Jᵀ ẋ̂> /
    ‖J Jᵀ ẋ̂‖² (Buss 2004's exact line search, applied to the desired velocity: the
    multiple of Jᵀ ẋ̂ whose task velocity is closest to ẋ̂), capped at 1 / eps². It
    keeps the scheme free of matrix inversions; it cancels the tracking lag exactly only
    when ẋ̂ is an eigenvector of J Jᵀ (always for m = 1), and reduces it otherwise.

    A subclass that overrides :meth:`joint_velocity` or :meth:`applied_gains` runs its
    own methods (the Python path of the loop), never the compiled kernel.

    Args:
        gains: k_i > 0, a scalar or one per joint (n,).
        robust: Use the normalized gains of Eq. (2.3).
        threshold: eps > 0, the floor on ‖j_i‖, in task units per joint unit ([m/rad] for
            position rows and a revolute joint, i.e. a distance from the joint axis). Default
            0.01 (1 cm). **Assumed**: the paper asks for a threshold but gives no value.
        feedforward: Add the feed-forward of the desired task velocity.

    Raises:
        SolverError: for non-positive gains or threshold.
    """

    gains: FloatArray | float = 1.0
    robust: bool = False
    threshold: float = 0.01
    feedforward: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "gains", _params.gains(self.gains, "JacobianTranspose gains"))
        object.__setattr__(self, "threshold",
                           positive_scalar(self.threshold, "JacobianTranspose threshold", error=SolverError))
        object.__setattr__(self, "robust", bool(self.robust))
        object.__setattr__(self, "feedforward", bool(self.feedforward))

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(gains={_params.fmt(self.gains)}, robust={self.robust}, "  # type: ignore[arg-type]
                f"threshold={self.threshold}, feedforward={self.feedforward})")

    def joint_gains(self, n: int) -> FloatArray:
        """The constant gains k_i (n,) before normalization."""
        return _params.expand(self.gains, n, "JacobianTranspose gains")  # type: ignore[arg-type]

    def joint_velocity(self, q: FloatArray, J: FloatArray, e: FloatArray, xdot_d: FloatArray) -> FloatArray:
        """q̇ (n,) [joint units/s] from the task Jacobian J (m, n), error e (m,), xdot_d (m,)."""
        J = _params.contiguous(J)
        n = J.shape[1]
        qdot = np.empty(n)
        applied = np.empty(n)
        _kernels.transpose_law(J, _params.contiguous(e), _params.contiguous(xdot_d), self.robust, self.threshold,
                               self.feedforward, np.ascontiguousarray(self.joint_gains(n)), qdot, applied)
        return qdot

    def applied_gains(self, J: FloatArray) -> FloatArray:
        """Per-joint gains (n,): k_i, or k_i / max(‖j_i‖, eps) when robust (Eq. 2.3)."""
        J = np.asarray(J, dtype=float)
        k = self.joint_gains(J.shape[1])
        if not self.robust:
            return k.copy()
        return k / np.maximum(np.linalg.norm(J, axis=0), self.threshold)

    def loop_matrix(self, J: FloatArray, q: FloatArray | None = None) -> FloatArray:
        """M = J K Jᵀ (m, m), K the applied (plain or normalized) gains."""
        J = np.asarray(J, dtype=float)
        return (J * self.applied_gains(J)) @ J.T

    def bound_rate(self, J: FloatArray, q: FloatArray | None = None) -> float:
        """tr(J K Jᵀ) = Σ k_i ‖j_i‖² with the applied k_i."""
        J = np.asarray(J, dtype=float)
        return float(np.sum(self.applied_gains(J) * np.sum(J * J, axis=0)))

    def compiled(self, n: int, task: Task) -> Compiled | None:
        """The compiled block (see the module docstring); None for a subclass with its own step."""
        if overrides(self, JacobianTranspose):
            return None
        p = np.empty(P_GAINS + n)
        p[P_ROBUST] = 1.0 if self.robust else 0.0
        p[P_THRESHOLD] = self.threshold
        p[P_FEEDFORWARD] = 1.0 if self.feedforward else 0.0
        p[P_GAINS:] = self.joint_gains(n)
        return Compiled(CODE, p)

    def scaled(self, factor: float) -> JacobianTranspose:
        """The same law with gains ``factor * k_i``."""
        return JacobianTranspose(float(factor) * np.asarray(self.gains), robust=self.robust,
                                 threshold=self.threshold, feedforward=self.feedforward)


def offline(robust: bool) -> object:
    """The off-line factory of ``solve(method="transpose"|"transpose-robust")``.

    Gains at half the sufficient bound T Σ k_i ‖j_i‖² < 2 (T = 1) at the start of the attempt
    (``docs/clik.md``, "The gain bound"); the loop's divergence check ends an attempt that
    outgrows it.
    """

    def make(robot: Robot, task: Task, q: FloatArray) -> JacobianTranspose:
        unit = JacobianTranspose(1.0, robust=robust)
        T, J = robot.fk_jacobian(q)
        rate = unit.bound_rate(task.linearize(T, T, J)[1])
        gain = 0.5 * 2.0 / rate if rate > 0 and math.isfinite(rate) else 1.0
        return JacobianTranspose(gain, robust=robust)

    return make


def factory(robust: bool) -> object:
    """``factory(gain, threshold=None)`` of the registry."""

    def make(gain: float, threshold: float | None = None) -> JacobianTranspose:
        return JacobianTranspose(gain, robust=robust, threshold=0.01 if threshold is None else threshold)

    return make
