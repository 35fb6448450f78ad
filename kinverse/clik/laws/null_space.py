"""Null-space (secondary) criteria of the pseudo-inverse law: q̇0 in Eq. (1.3).

A criterion is a callable q (n,) -> q̇0 (n,). The built-in ones also have a compiled form
(:meth:`Criterion.compiled`), so the pseudo-inverse step runs compiled with them: the loop
kernel evaluates joint-limit avoidance and the manipulability gradient itself. Any other
callable runs the law's Python step; what it returns is checked (:func:`evaluate`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import positive_scalar
from kinverse.clik.tasks import Task
from kinverse.exceptions import InputError, SolverError
from kinverse.model.robot import Robot

__all__ = ["CompiledTerm", "Criterion", "JointLimitAvoidance", "ManipulabilityGradient", "Sum", "evaluate",
           "jacobian_derivative"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class CompiledTerm:
    """What the loop kernel evaluates as q̇0: gain_limits * joint-limit gradient + gain_manip * ∂w/∂q.

    Attributes:
        limit_gain: Gain of the joint-limit gradient (0: none).
        manip_gain: Gain of the manipulability gradient (0: none).
        manip_weights: (6,) row weights of the manipulability's task.
    """

    limit_gain: float = 0.0
    manip_gain: float = 0.0
    manip_weights: FloatArray = field(default_factory=lambda: np.zeros(6))


def _merge(a: CompiledTerm | None, b: CompiledTerm | None) -> CompiledTerm | None:
    if a is None or b is None:
        return None
    if a.manip_gain and b.manip_gain and not np.array_equal(a.manip_weights, b.manip_weights):
        return None
    weights = a.manip_weights if a.manip_gain else b.manip_weights
    return CompiledTerm(a.limit_gain + b.limit_gain, a.manip_gain + b.manip_gain, weights)


class Criterion(ABC):
    """A null-space criterion with a compiled form."""

    @abstractmethod
    def __call__(self, q: FloatArray) -> FloatArray:
        """q̇0 (n,) at q (n,)."""

    def compiled(self, robot: Robot) -> CompiledTerm | None:
        """The compiled form for a loop on ``robot``, or None (run the Python step)."""
        return None


def evaluate(term: Callable[[FloatArray], FloatArray], q: FloatArray, n: int) -> FloatArray:
    """q̇0 = term(q), checked: (n,) finite real numbers.

    Raises:
        InputError: naming the criterion, for text, mappings, complex values (whose imaginary
            part would be dropped), a wrong shape or non-finite values.
    """
    value = term(q)
    name = f"the null-space criterion {term!r}"
    if value is None or isinstance(value, (str, bytes, dict, set)):
        raise InputError(f"{name} must return ({n},) real numbers, got {type(value).__name__}"[:300])
    try:
        raw = np.asarray(value)
    except (ValueError, TypeError):
        raise InputError(f"{name} must return ({n},) real numbers, got a ragged or irregular value"[:300]) from None
    if raw.dtype.kind not in "iuf":
        kind = {"b": "booleans", "c": "complex numbers", "O": "objects", "U": "text", "S": "bytes"}
        raise InputError(f"{name} must return ({n},) real numbers, got {kind.get(raw.dtype.kind, raw.dtype.name)}"
                         [:300])
    if raw.shape != (n,):
        raise InputError(f"{name} must return an array of shape ({n},), got shape {raw.shape}"[:300])
    out = raw.astype(np.float64)
    if not np.all(np.isfinite(out)):
        bad = np.flatnonzero(~np.isfinite(out)).tolist()
        raise InputError(f"{name} returned NaN or infinite values at joints {bad}"[:300])
    return out


@dataclass(frozen=True, eq=False)
class Sum(Criterion):
    """q̇0 = the sum of several criteria."""

    terms: Sequence[Callable[[FloatArray], FloatArray]]

    def __post_init__(self) -> None:
        flat: list[Callable[[FloatArray], FloatArray]] = []
        for t in self.terms:
            if not callable(t):
                raise SolverError(f"a null-space term must be a callable q -> qdot0, got {t!r}")
            flat.extend(t.terms if isinstance(t, Sum) else [t])
        object.__setattr__(self, "terms", tuple(flat))

    def __call__(self, q: FloatArray) -> FloatArray:
        """Σ term(q), each checked."""
        n = np.shape(q)[0]
        return sum((evaluate(t, q, n) for t in self.terms), np.zeros(n))

    def __repr__(self) -> str:
        return " + ".join(repr(t) for t in self.terms)

    def compiled(self, robot: Robot) -> CompiledTerm | None:
        """The merged compiled form, when every term has one (and manipulability tasks agree)."""
        out: CompiledTerm | None = CompiledTerm()
        for t in self.terms:
            out = _merge(out, t.compiled(robot) if isinstance(t, Criterion) else None)
        return out


@dataclass(frozen=True, eq=False)
class JointLimitAvoidance(Criterion):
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
        return self.gain * grad

    def compiled(self, robot: Robot) -> CompiledTerm | None:
        """Compiled on a robot with the same limits (the loop's kernel reads the loop robot's)."""
        same = robot is self.robot or (robot.dof == self.robot.dof and np.array_equal(robot.lower, self.robot.lower)
                                       and np.array_equal(robot.upper, self.robot.upper))
        return CompiledTerm(limit_gain=self.gain) if same else None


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
class ManipulabilityGradient(Criterion):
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
        if not isinstance(self.task, Task) or self.task.axis is not None:
            raise SolverError("ManipulabilityGradient supports row tasks only (Task.position, pose, select)")

    def __repr__(self) -> str:
        return f"ManipulabilityGradient(robot={self.robot.name!r}, task={self.task.name!r}, gain={self.gain})"

    def _task_jacobian(self, J: FloatArray) -> FloatArray:
        rows = list(self.task.rows)
        return J[rows] * self.task.weights[rows][:, None]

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
        return w * np.einsum("rk,irk->i", A, dJt)

    def __call__(self, q: FloatArray) -> FloatArray:
        """q̇0 (n,) at q (n,)."""
        return self.gain * self.gradient(q)

    def compiled(self, robot: Robot) -> CompiledTerm | None:
        """Compiled when the loop runs on this very robot (the kernel uses the loop's Jacobian)."""
        if robot is not self.robot:
            return None
        return CompiledTerm(manip_gain=self.gain, manip_weights=np.array(self.task.weights))
