"""Controllers of the closed-loop inverse kinematics scheme: task error -> joint velocity.

Each controller is a small frozen dataclass with one law, ``joint_velocity(q, J, e,
xdot_d) -> qdot``, where J (m, n) is the task Jacobian, e (m,) the task error and
xdot_d (m,) the desired task velocity at configuration q (n,). The loop around them
(Fig. 2.1 of the paper, in discrete time) is :func:`kinverse.track`.

======================  ==================================================  ==========
controller              law                                                  source
======================  ==================================================  ==========
JacobianTranspose       q̇ = K Jᵀ e                                           Fig. 2.1
  robust=True           k_i -> k_i / max(‖j_i(q)‖, eps)                     Eq. (2.3-2.4)
PseudoInverse           q̇ = J†(ẋ̂ + K e) + (I - J†J) q̇0                      Eq. (1.3)
DampedLeastSquares      q̇ = J*(ẋ̂ + K e),  J* = Jᵀ(J Jᵀ + λ² I)⁻¹            Nakamura and Hanafusa 1986
======================  ==================================================  ==========

Gains: the transpose family has one gain per joint (K is n x n, units [1/s] divided by
the squared task units per joint unit); the inverse family has one gain per task row
(K is m x m, [1/s]). ``applied_gains`` returns what was used: (n,) joint gains for the
transpose family (the normalized ones when robust), (m,) task gains for the inverse
family.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import positive_scalar, real_array
from kinverse.clik import _laws
from kinverse.clik.tasks import Task
from kinverse.exceptions import InputError, SolverError
from kinverse.model.robot import Robot

__all__ = [
    "Controller",
    "DampedLeastSquares",
    "JacobianTranspose",
    "JointLimitAvoidance",
    "ManipulabilityGradient",
    "PseudoInverse",
    "jacobian_derivative",
]

FloatArray = NDArray[np.float64]
DampingRule = Literal["constant", "manipulability", "singular_value"]
_RULES = ("constant", "manipulability", "singular_value")


class Controller(Protocol):
    """What :func:`kinverse.track` needs from a controller."""

    def joint_velocity(self, q: FloatArray, J: FloatArray, e: FloatArray, xdot_d: FloatArray) -> FloatArray:
        """Joint velocity q̇ (n,) from q (n,), task Jacobian J (m, n), error e (m,), xdot_d (m,)."""

    def applied_gains(self, J: FloatArray) -> FloatArray:
        """Gains actually applied at Jacobian J."""


def _gains(value: ArrayLike, what: str) -> FloatArray:
    g = np.array(real_array(value, what, error=SolverError, finite=False))
    if g.ndim > 1 or g.size == 0 or not np.all(np.isfinite(g)) or np.any(g <= 0):
        raise SolverError(f"{what} must be a positive number or a 1-D array of positive numbers, got {value!r}")
    g.setflags(write=False)
    return g


def _expand(g: FloatArray, size: int, what: str) -> FloatArray:
    if g.ndim == 0:
        return np.full(size, float(g))
    if g.shape != (size,):
        raise SolverError(f"{what} has {g.size} entries but {size} are needed")
    return g


def _fmt(g: FloatArray) -> str:
    # Cheaper than numpy's array repr, which costs tens of microseconds per result record.
    return repr(g.tolist())


# ---------------------------------------------------------------------- transpose family
@dataclass(frozen=True, eq=False)
class JacobianTranspose:
    """The Jacobian-transpose scheme of Fig. 2.1, optionally with the robust gains of Eq. (2.3).

    q̇_i = k_i j_iᵀ e, or with ``robust=True`` q̇_i = k_i j_iᵀ e / max(‖j_i(q)‖, eps)
    (Eq. 2.4): the rate depends on the angle between j_i and e, not on ‖j_i‖, so
    |q̇_i| <= k_i ‖e‖, and a null column (‖j_i‖ = 0) gives q̇_i = 0 without dividing by zero.

    With ``feedforward=True`` the term alpha Jᵀ ẋ̂ is added, alpha = <ẋ̂, J Jᵀ ẋ̂> /
    ‖J Jᵀ ẋ̂‖² (Buss 2004's exact line search, applied to the desired velocity: the
    multiple of Jᵀ ẋ̂ whose task velocity is closest to ẋ̂), capped at 1 / eps². It
    keeps the scheme free of matrix inversions; it cancels the tracking lag exactly only
    when ẋ̂ is an eigenvector of J Jᵀ (always for m = 1), and reduces it otherwise.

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
        object.__setattr__(self, "gains", _gains(self.gains, "JacobianTranspose gains"))
        object.__setattr__(self, "threshold", positive_scalar(self.threshold, "JacobianTranspose threshold", error=SolverError))
        object.__setattr__(self, "robust", bool(self.robust))
        object.__setattr__(self, "feedforward", bool(self.feedforward))

    def __repr__(self) -> str:
        return (f"JacobianTranspose(gains={_fmt(self.gains)}, robust={self.robust}, "  # type: ignore[arg-type]
                f"threshold={self.threshold}, feedforward={self.feedforward})")

    def joint_gains(self, n: int) -> FloatArray:
        """The constant gains k_i (n,) before normalization."""
        return _expand(self.gains, n, "JacobianTranspose gains")  # type: ignore[arg-type]

    def joint_velocity(self, q: FloatArray, J: FloatArray, e: FloatArray, xdot_d: FloatArray) -> FloatArray:
        """q̇ (n,) [joint units/s] from the task Jacobian J (m, n), error e (m,), xdot_d (m,)."""
        J = np.ascontiguousarray(J, dtype=float)
        n = J.shape[1]
        qdot = np.empty(n)
        applied = np.empty(n)
        _laws.transpose_law(J, np.ascontiguousarray(e, dtype=float), np.ascontiguousarray(xdot_d, dtype=float),
                            self.robust, self.threshold, self.feedforward,
                            np.ascontiguousarray(self.joint_gains(n)), qdot, applied)
        return qdot

    def applied_gains(self, J: FloatArray) -> FloatArray:
        """Per-joint gains (n,): k_i, or k_i / max(‖j_i‖, eps) when robust (Eq. 2.3)."""
        J = np.asarray(J, dtype=float)
        k = self.joint_gains(J.shape[1])
        if not self.robust:
            return k.copy()
        return k / np.maximum(np.linalg.norm(J, axis=0), self.threshold)  # type: ignore[no-any-return]

    @classmethod
    def at_fraction(cls, robot: Robot, q: ArrayLike, dt: float, fraction: float, task: Task | None = None,
                    robust: bool = False, threshold: float = 0.01, feedforward: bool = False,
                    weights: ArrayLike | None = None) -> JacobianTranspose:
        """A controller whose scalar gain multiplier is ``fraction`` of the stability bound at q.

        See :func:`kinverse.stability.gain_bound`. ``weights`` (n,) sets the relative joint
        gains (all 1 by default); the result's gains are ``fraction * bound * weights``.
        """
        from kinverse.clik.stability import gain_bound

        frac = positive_scalar(fraction, "fraction", error=SolverError)
        shape = 1.0 if weights is None else _gains(weights, "relative gains")
        unit = cls(shape, robust=robust, threshold=threshold, feedforward=feedforward)
        bound = gain_bound(robot, q, dt, unit, task)
        if not np.isfinite(bound):
            raise SolverError(f"the gain bound at q is not finite ({bound}): the task Jacobian is zero there")
        return cls(frac * bound * np.asarray(shape), robust=robust, threshold=threshold, feedforward=feedforward)


# ---------------------------------------------------------------------- null-space criteria
@dataclass(frozen=True, eq=False)
class JointLimitAvoidance:
    """q̇0 = gain * grad w, w = -1/(2n) Σ ((q_i - q̄_i)/(q_iM - q_im))² (Liégeois 1977).

    Joints without finite limits do not contribute. ``gain`` [1/s] > 0.
    """

    robot: Robot
    gain: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "gain", positive_scalar(self.gain, "JointLimitAvoidance gain", error=SolverError))

    def __repr__(self) -> str:
        return f"JointLimitAvoidance(robot={self.robot.name!r}, gain={self.gain})"

    def __call__(self, q: FloatArray) -> FloatArray:
        """q̇0 (n,) at q (n,)."""
        lo, hi = self.robot.lower, self.robot.upper
        bounded = np.isfinite(lo) & np.isfinite(hi)
        span = np.where(bounded, hi - lo, 1.0)
        mid = np.where(bounded, 0.5 * (np.where(bounded, lo, 0.0) + np.where(bounded, hi, 0.0)), 0.0)
        grad = np.where(bounded, -(np.asarray(q) - mid) / span**2, 0.0) / self.robot.dof
        return self.gain * grad  # type: ignore[no-any-return]


def jacobian_derivative(J: FloatArray, prismatic: NDArray[np.bool_]) -> FloatArray:
    """∂J/∂q_i (n, 6, n) of a geometric Jacobian J (6, n) (rows [v; w], world frame).

    With w_j the angular column (0 for a prismatic joint) and v_j the linear one:
    ∂w_j/∂q_i = w_i × w_j and ∂v_j/∂q_i = w_i × v_j for i < j; ∂w_j/∂q_i = 0 and
    ∂v_j/∂q_i = w_j × v_i for i >= j.
    """
    n = J.shape[1]
    v, w = J[:3].T, J[3:].T.copy()
    w[np.asarray(prismatic)] = 0.0
    dJ = np.zeros((n, 6, n))
    for i in range(n):
        for j in range(n):
            if i < j:
                dJ[i, :3, j] = np.cross(w[i], v[j])
                dJ[i, 3:, j] = np.cross(w[i], w[j])
            else:
                dJ[i, :3, j] = np.cross(w[j], v[i])
    return dJ


@dataclass(frozen=True, eq=False)
class ManipulabilityGradient:
    """q̇0 = gain * grad w, w = sqrt(det(J Jᵀ)) of the task Jacobian (Yoshikawa 1985).

    ∂w/∂q_i = w tr((J Jᵀ)⁻¹ (∂J/∂q_i) Jᵀ), with ∂J/∂q_i from
    :func:`jacobian_derivative` (analytic). Near a singularity, where J Jᵀ cannot be
    inverted, the gradient is taken from the product of the singular values by a
    central difference. Row tasks only (the axis task's Jacobian depends on the target).

    Raises:
        SolverError: for a non-positive gain or an axis task.
    """

    robot: Robot
    task: Task = field(default_factory=Task.position)
    gain: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "gain", positive_scalar(self.gain, "ManipulabilityGradient gain", error=SolverError))
        if self.task.axis is not None:
            raise SolverError("ManipulabilityGradient supports row tasks only (Task.position, pose, select)")

    def __repr__(self) -> str:
        return f"ManipulabilityGradient(robot={self.robot.name!r}, task={self.task.name!r}, gain={self.gain})"

    def _task_jacobian(self, J: FloatArray) -> FloatArray:
        rows = list(self.task.rows)
        return J[rows] * self.task.weights[rows][:, None]  # type: ignore[no-any-return]

    def manipulability(self, q: ArrayLike) -> float:
        """w(q) = product of the singular values of the task Jacobian."""
        Jt = self._task_jacobian(self.robot.jacobian(q))
        return float(np.prod(np.linalg.svd(Jt, compute_uv=False)))

    def gradient(self, q: ArrayLike) -> FloatArray:
        """∂w/∂q (n,)."""
        J = self.robot.jacobian(q)
        Jt = self._task_jacobian(J)
        m, n = Jt.shape
        sv = np.linalg.svd(Jt, compute_uv=False)
        if m > n or sv[-1] < 1e-9 * max(sv[0], 1e-300):
            h = 1e-6
            eye = np.eye(n) * h
            return np.array([(self.manipulability(q + eye[i]) - self.manipulability(q - eye[i])) / (2 * h)
                             for i in range(n)])
        w = float(np.prod(sv))
        dJ = jacobian_derivative(J, self.robot.prismatic)
        rows = list(self.task.rows)
        dJt = dJ[:, rows] * self.task.weights[rows][None, :, None]
        A = np.linalg.solve(Jt @ Jt.T, Jt)  # (J Jᵀ)⁻¹ J
        return w * np.einsum("rk,irk->i", A, dJt)  # type: ignore[no-any-return]

    def __call__(self, q: FloatArray) -> FloatArray:
        """q̇0 (n,) at q (n,)."""
        return self.gain * self.gradient(q)


# ---------------------------------------------------------------------- inverse family
def _task_gains(g: FloatArray, m: int, what: str) -> FloatArray:
    return _expand(g, m, what)


def _null_space_velocity(null_space: object, q: FloatArray, n: int) -> FloatArray | None:
    if null_space is None:
        return None
    q0dot = np.asarray(null_space(q), dtype=float)  # type: ignore[operator]
    if q0dot.shape != (n,) or not np.all(np.isfinite(q0dot)):
        raise InputError(f"the null-space criterion must return a finite (n,) = ({n},) array, got shape "
                         f"{q0dot.shape}")
    return q0dot


@dataclass(frozen=True, eq=False)
class PseudoInverse:
    """Closed-loop pseudo-inverse: q̇ = J†(ẋ̂ + K e) + (I - J†J) q̇0 (Eq. 1.3, Whitney 1969).

    J† is the Moore-Penrose pseudo-inverse (from the SVD; singular values below
    ``damping_floor`` times the largest are treated as zero, so an exactly singular J
    gives a finite rate). In discrete time e_{k+1} ≈ (I - T K) e_k: stable for
    0 < T k_i < 2, T k = 1 is a Newton step (NOTES section 2).

    Args:
        gains: k_i > 0 [1/s], a scalar or one per task row (m,).
        null_space: None, or a callable q (n,) -> q̇0 (n,) such as
            :class:`JointLimitAvoidance` or :class:`ManipulabilityGradient`.
        damping_floor: Relative cut-off of small singular values (rcond), > 0.

    Raises:
        SolverError: for non-positive gains or cut-off, or a null space that is not callable.
    """

    gains: FloatArray | float = 1.0
    null_space: Callable[[FloatArray], FloatArray] | None = None
    damping_floor: float = 1e-10

    def __post_init__(self) -> None:
        object.__setattr__(self, "gains", _gains(self.gains, "PseudoInverse gains"))
        object.__setattr__(self, "damping_floor", positive_scalar(self.damping_floor, "PseudoInverse damping_floor", error=SolverError))
        if self.null_space is not None and not callable(self.null_space):
            raise SolverError(f"null_space must be None or a callable q -> qdot0, got {self.null_space!r}")

    def __repr__(self) -> str:
        return (f"PseudoInverse(gains={_fmt(self.gains)}, null_space={self.null_space!r}, "  # type: ignore[arg-type]
                f"damping_floor={self.damping_floor})")

    def joint_velocity(self, q: FloatArray, J: FloatArray, e: FloatArray, xdot_d: FloatArray) -> FloatArray:
        """q̇ (n,) from the task Jacobian J (m, n), error e (m,), xdot_d (m,) (Eq. 1.3)."""
        J = np.ascontiguousarray(J, dtype=float)
        m, n = J.shape
        k = np.ascontiguousarray(_task_gains(self.gains, m, "PseudoInverse gains"))  # type: ignore[arg-type]
        q0dot = _null_space_velocity(self.null_space, q, n)
        qdot = np.empty(n)
        _laws.pinv_law(J, np.ascontiguousarray(e, dtype=float), np.ascontiguousarray(xdot_d, dtype=float), k,
                       self.damping_floor, qdot if q0dot is None else np.ascontiguousarray(q0dot),
                       q0dot is not None, qdot)
        return qdot

    def applied_gains(self, J: FloatArray) -> FloatArray:
        """Task-row gains (m,)."""
        return _task_gains(self.gains, np.asarray(J).shape[0], "PseudoInverse gains").copy()  # type: ignore[arg-type]


@dataclass(frozen=True, eq=False)
class DampedLeastSquares:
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
            Default 0.01. **Assumed**, as NOTES section 5 gives no value.

    Raises:
        SolverError: for non-positive gains or threshold, negative damping, an unknown rule.
    """

    gains: FloatArray | float = 1.0
    damping: float = 1e-4
    rule: DampingRule = "constant"
    threshold: float = 0.01

    def __post_init__(self) -> None:
        object.__setattr__(self, "gains", _gains(self.gains, "DampedLeastSquares gains"))
        object.__setattr__(self, "damping", positive_scalar(self.damping, "DampedLeastSquares damping", error=SolverError, allow_zero=True))
        object.__setattr__(self, "threshold", positive_scalar(self.threshold, "DampedLeastSquares threshold", error=SolverError))
        if not isinstance(self.rule, str) or self.rule not in _RULES:
            raise SolverError(f"unknown damping rule {self.rule!r}; valid rules are {list(_RULES)}")

    def __repr__(self) -> str:
        return (f"DampedLeastSquares(gains={_fmt(self.gains)}, damping={self.damping}, "  # type: ignore[arg-type]
                f"rule={self.rule!r}, threshold={self.threshold})")

    def damping_at(self, J: FloatArray) -> float:
        """The damping λ² [task units²] the rule gives at task Jacobian J (m, n)."""
        J = np.asarray(J, dtype=float)
        S = np.linalg.svd(J, compute_uv=False) if self.rule != "constant" else np.zeros(1)
        return float(_laws.dls_damping(S, J.shape[0], J.shape[1], _RULES.index(self.rule), self.damping,
                                       self.threshold))

    def joint_velocity(self, q: FloatArray, J: FloatArray, e: FloatArray, xdot_d: FloatArray) -> FloatArray:
        """q̇ (n,) from the task Jacobian J (m, n), error e (m,), xdot_d (m,)."""
        J = np.ascontiguousarray(J, dtype=float)
        m, n = J.shape
        k = np.ascontiguousarray(_task_gains(self.gains, m, "DampedLeastSquares gains"))  # type: ignore[arg-type]
        qdot = np.empty(n)
        _laws.dls_law(J, np.ascontiguousarray(e, dtype=float), np.ascontiguousarray(xdot_d, dtype=float), k,
                      _RULES.index(self.rule), self.damping, self.threshold, m, qdot)
        return qdot

    def applied_gains(self, J: FloatArray) -> FloatArray:
        """Task-row gains (m,)."""
        return _task_gains(self.gains, np.asarray(J).shape[0], "DampedLeastSquares gains").copy()  # type: ignore[arg-type]
