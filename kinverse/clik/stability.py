"""The discrete-time gain bound of the closed loop and gains set from it.

With Euler integration at sampling time T the error obeys, to first order,
e_{k+1} ≈ (I - T M) e_k with M the law's loop matrix (:meth:`Law.loop_matrix
<kinverse.clik.laws.Law.loop_matrix>`): J K Jᵀ for the transpose family, J J† K for the
pseudo-inverse (= K at full rank), J J* K for damped least squares. The loop is stable iff
every eigenvalue of T M lies in (0, 2) (self-motion directions of a redundant arm are
neutral). For gains c * K, the largest stable multiplier is

    c* = 2 / (T λ_max(M))                                       (:func:`gain_bound`)

and the cheap sufficient bound, from λ_max <= the law's :meth:`bound_rate
<kinverse.clik.laws.Law.bound_rate>` (the trace Σ k_i ‖j_i‖² for the transpose family,
max k_i for the inverse family), is c_tr = 2 / (T rate) (:func:`trace_bound`).

The derivation, and the design-tool argument of Section 2.2 (with plain gains the bound
follows ‖j_i‖², normalized it follows ‖j_i‖), are in ``docs/clik.md`` ("The gain bound").
:func:`bounds_along` evaluates both bounds along a path.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import positive_scalar, real_array
from kinverse.clik.laws import _params
from kinverse.clik.laws.base import Law
from kinverse.clik.laws.transpose import JacobianTranspose
from kinverse.clik.tasks import Task
from kinverse.exceptions import SolverError
from kinverse.model.checks import check_robot
from kinverse.model.robot import Robot

__all__ = ["at_fraction", "bounds_along", "gain_bound", "loop_matrix", "trace_bound", "transpose_at_fraction"]

FloatArray = NDArray[np.float64]


def _law(law: object) -> Law:
    if not isinstance(law, Law):
        raise SolverError("the gain bound needs the controller to be a kinverse control law (a Law: "
                          "JacobianTranspose, PseudoInverse, DampedLeastSquares or one of its own), got "
                          f"{type(law).__name__}")
    return law


def _task_jacobian(robot: Robot, q: ArrayLike, task: Task | None) -> tuple[FloatArray, FloatArray]:
    check_robot(robot)
    task = Task.position() if task is None else task
    if not isinstance(task, Task):
        raise SolverError(f"task must be a kinverse Task or None, got {type(task).__name__}")
    q = robot.check_q(q)
    T, J = robot.fk_jacobian(q)
    if np.ndim(T) != 2:
        raise SolverError("the gain bound takes one configuration q (n,); use bounds_along for a path")
    return task.linearize(T, T, J)[1], q


def _bound_law(robot: Robot, law: Law, task: Task | None) -> Law:
    return law.bind(robot, Task.position() if task is None else task)


def loop_matrix(J: ArrayLike, controller: Law, q: ArrayLike | None = None) -> FloatArray:
    """M (m, m) with e_{k+1} ≈ (I - T M) e_k for the law at task Jacobian J (m, n).

    Raises:
        SolverError: for an object that is not a Law.
        InputError: for a J that is not a finite (m, n) array, or a q that is not finite (n,).
    """
    law = _law(controller)
    J_arr = real_array(J, "J (the task Jacobian)", (-1, -1))
    q_arr = None if q is None else real_array(q, "q", (J_arr.shape[1],))
    return law.loop_matrix(J_arr, q_arr)


def gain_bound(robot: Robot, q: ArrayLike, dt: float, controller: Law, task: Task | None = None) -> float:
    """The largest stable multiplier c* = 2 / (T λ_max(M)) of the law's gains at q.

    The loop with gains c K is stable (to first order) for 0 < c < c*. For the robust
    transpose scheme K is the normalized k_i / max(‖j_i(q)‖, eps) at q. ``inf`` when the
    task Jacobian is zero.

    Args:
        robot: The robot.
        q: Configuration (n,).
        dt: Sampling time T > 0 [s].
        controller: A control law (it supplies its loop matrix).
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
    law = _bound_law(robot, _law(controller), task)
    J, qv = _task_jacobian(robot, q, task)
    eig = np.linalg.eigvals(law.loop_matrix(J, qv))
    lam = float(np.max(np.abs(eig)))
    return float("inf") if lam <= 0 else 2.0 / (T * lam)


def trace_bound(robot: Robot, q: ArrayLike, dt: float, controller: Law, task: Task | None = None) -> float:
    """The sufficient bound c_tr = 2 / (T rate) <= :func:`gain_bound` (exact for the pseudo-inverse).

    ``rate`` is the law's :meth:`~kinverse.clik.laws.Law.bound_rate`: for the transpose
    family tr(M) = Σ k_i ‖j_i‖² with the applied (plain or normalized) k_i; for the inverse
    family max k_i, exact at full rank.
    """
    T = positive_scalar(dt, "sampling time dt [s]", error=SolverError)
    law = _bound_law(robot, _law(controller), task)
    J, qv = _task_jacobian(robot, q, task)
    rate = float(law.bound_rate(J, qv))
    return float("inf") if rate <= 0 else 2.0 / (T * rate)


def bounds_along(robot: Robot, q: ArrayLike, dt: float, controller: Law,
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


def at_fraction(robot: Robot, q: ArrayLike, dt: float, fraction: float, law: Law, task: Task | None = None) -> Law:
    """``law`` with its gains scaled to ``fraction`` of the stability bound at q: c = fraction * c*.

    Raises:
        SolverError: for a non-positive fraction, a law that cannot be scaled
            (:meth:`~kinverse.clik.laws.Law.scaled`), or a zero task Jacobian (infinite bound).
    """
    frac = positive_scalar(fraction, "fraction", error=SolverError)
    bound = gain_bound(robot, q, dt, law, task)
    if not np.isfinite(bound):
        raise SolverError(f"the gain bound at q is not finite ({bound}): the task Jacobian is zero there")
    return _law(law).scaled(frac * bound)


def transpose_at_fraction(robot: Robot, q: ArrayLike, dt: float, fraction: float, task: Task | None = None,
                          robust: bool = False, threshold: float = 0.01, feedforward: bool = False,
                          weights: ArrayLike | None = None) -> JacobianTranspose:
    """A Jacobian-transpose law whose gain multiplier is ``fraction`` of the stability bound at q.

    ``weights`` (n,) sets the relative joint gains (all 1 by default); the result's gains
    are ``fraction * bound * weights``.
    """
    shape = 1.0 if weights is None else _params.gains(weights, "relative gains")
    unit = JacobianTranspose(shape, robust=robust, threshold=threshold, feedforward=feedforward)
    return at_fraction(robot, q, dt, fraction, unit, task)  # type: ignore[return-value]
