"""The discrete-time gain bound of the closed loop (NOTES section 2) and gains set from it.

With Euler integration at sampling time T the error obeys, to first order,
e_{k+1} ≈ (I - T M) e_k with M = J K Jᵀ for the transpose family, M = J J† K for the
pseudo-inverse (= K at full rank) and M = J J* K for damped least squares. The loop is
stable iff every eigenvalue of T M lies in (0, 2) (self-motion directions of a
redundant arm are neutral). For gains c * K, the largest stable multiplier is

    c* = 2 / (T λ_max(M))                                       (:func:`gain_bound`)

and the cheap sufficient bound, from λ_max <= trace, is

    c_tr = 2 / (T tr(M)),  tr(J K Jᵀ) = Σ k_i ‖j_i‖²  (plain)
                           tr(J K_n Jᵀ) = Σ k_i ‖j_i‖² / max(‖j_i‖, eps)  (robust, <= Σ k_i ‖j_i‖)

(:func:`trace_bound`). For the pseudo-inverse, c* = 2 / (T max k_i).

The design-tool argument of Section 2.2: with plain gains the bound follows ‖j_i‖²,
which changes along a trajectory, so a gain safe at one point may be unstable at
another; normalized, the bound follows ‖j_i‖ and its trace form Σ k_i ‖j_i‖ is bounded by
the link lengths, so the k_i can be set once "regardless of the desired end-effector
trajectory". :func:`bounds_along` evaluates both along a path; ``docs/clik.md`` has the
numbers.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import positive_scalar
from kinverse.clik.controllers import DampedLeastSquares, JacobianTranspose, PseudoInverse
from kinverse.clik.tasks import Task
from kinverse.exceptions import SolverError
from kinverse.model.robot import Robot

__all__ = ["bounds_along", "gain_bound", "loop_matrix", "trace_bound"]

FloatArray = NDArray[np.float64]


def _task_jacobian(robot: Robot, q: ArrayLike, task: Task | None) -> FloatArray:
    if not isinstance(robot, Robot):
        raise SolverError(f"robot must be a kinverse Robot, got {type(robot).__name__}")
    task = Task.position() if task is None else task
    if not isinstance(task, Task):
        raise SolverError(f"task must be a kinverse Task or None, got {type(task).__name__}")
    T, J = robot.fk_jacobian(robot.check_q(q))
    if np.ndim(T) != 2:
        raise SolverError("the gain bound takes one configuration q (n,); use bounds_along for a path")
    return task.linearize(T, T, J)[1]


def loop_matrix(J: ArrayLike, controller: object) -> FloatArray:
    """M (m, m) with e_{k+1} ≈ (I - T M) e_k for the controller at task Jacobian J (m, n).

    Raises:
        SolverError: for a controller of unknown kind.
    """
    J = np.asarray(J, dtype=float)
    m = J.shape[0]
    if isinstance(controller, JacobianTranspose):
        k = controller.applied_gains(J)
        return (J * k) @ J.T  # type: ignore[no-any-return]
    if isinstance(controller, PseudoInverse):
        k = controller.applied_gains(J)
        return J @ np.linalg.pinv(J, rcond=controller.damping_floor) @ np.diag(k)  # type: ignore[no-any-return]
    if isinstance(controller, DampedLeastSquares):
        k = controller.applied_gains(J)
        A = J @ J.T
        return A @ np.linalg.solve(A + controller.damping_at(J) * np.eye(m), np.diag(k))  # type: ignore[no-any-return]
    raise SolverError("controller must be a JacobianTranspose, PseudoInverse or DampedLeastSquares "
                      f"(gain bounds are defined for these), got {type(controller).__name__}")


def gain_bound(robot: Robot, q: ArrayLike, dt: float, controller: object, task: Task | None = None) -> float:
    """The largest stable multiplier c* = 2 / (T λ_max(M)) of the controller's gains at q.

    The loop with gains c K is stable (to first order) for 0 < c < c*. For the robust
    transpose scheme K is the normalized k_i / max(‖j_i(q)‖, eps) at q. ``inf`` when the
    task Jacobian is zero.

    Args:
        robot: The robot.
        q: Configuration (n,).
        dt: Sampling time T > 0 [s].
        controller: JacobianTranspose, PseudoInverse or DampedLeastSquares.
        task: The task; the tool position by default.

    Examples:
        >>> from kinverse import robots, JacobianTranspose
        >>> robot = robots.load("planar2r")
        >>> from kinverse import Task
        >>> c = gain_bound(robot, [0.0, 0.5], 0.01, JacobianTranspose(1.0), Task.select(["x", "y"]))
        >>> J = robot.jacobian([0.0, 0.5])[:2]
        >>> bool(np.isclose(c, 2 / (0.01 * np.linalg.eigvalsh(J @ J.T).max())))
        True
    """
    T = positive_scalar(dt, "sampling time dt [s]", error=SolverError)
    eig = np.linalg.eigvals(loop_matrix(_task_jacobian(robot, q, task), controller))
    lam = float(np.max(np.abs(eig)))
    return float("inf") if lam <= 0 else 2.0 / (T * lam)


def trace_bound(robot: Robot, q: ArrayLike, dt: float, controller: object, task: Task | None = None) -> float:
    """The sufficient bound c_tr = 2 / (T tr(M)) <= :func:`gain_bound` (exact for the pseudo-inverse).

    For the transpose family tr(M) = Σ k_i ‖j_i‖² with the applied (plain or normalized)
    k_i; for the inverse family the bound is 2 / (T max k_i), exact at full rank.
    """
    T = positive_scalar(dt, "sampling time dt [s]", error=SolverError)
    J = _task_jacobian(robot, q, task)
    if isinstance(controller, JacobianTranspose):
        tr = float(np.sum(controller.applied_gains(J) * np.sum(J * J, axis=0)))
    elif isinstance(controller, (PseudoInverse, DampedLeastSquares)):
        tr = float(np.max(controller.applied_gains(J)))
    else:
        raise SolverError("controller must be a JacobianTranspose, PseudoInverse or DampedLeastSquares "
                          f"(gain bounds are defined for these), got {type(controller).__name__}")
    return float("inf") if tr <= 0 else 2.0 / (T * tr)


def bounds_along(robot: Robot, q: ArrayLike, dt: float, controller: object,
                 task: Task | None = None) -> tuple[FloatArray, FloatArray]:
    """:func:`gain_bound` and :func:`trace_bound` at every configuration of a path q (N, n).

    Returns:
        ``(exact, trace)``, each (N,).
    """
    Q = robot.check_q(q)
    if Q.ndim != 2:
        raise SolverError(f"bounds_along takes a path q of shape (N, {robot.dof}), got {Q.shape}")
    exact = np.array([gain_bound(robot, qk, dt, controller, task) for qk in Q])
    trace = np.array([trace_bound(robot, qk, dt, controller, task) for qk in Q])
    return exact, trace
