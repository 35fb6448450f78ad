"""Two-stage CLIK for 6-joint arms with a spherical wrist (Section 2.1, after Sciavicco and Siciliano).

Stage 1 drives the wrist centre p_w = p + R c (c: the centre in the tool frame) with the
first three joints, on its own 3x3 Jacobian J_w = J_v - S(R c) J_ω (the last three axes
pass through p_w, so their columns of J_w vanish); stage 2 drives the orientation error
log(R_d Rᵀ) with the last three joints on the wrist's 3x3 angular Jacobian, with the
desired angular velocity ω_d - J_ω,123 q̇_123 so that the rotation the first stage causes
is fed forward (laws without a feed-forward term ignore it). Each stage runs any
one-Jacobian law (transpose, robust transpose, pseudo-inverse, DLS). The wrist is found
from the model's geometry (:func:`wrist_centre`), never from the robot's name.

Compiled form: law code :data:`CODE`; parameter block (offsets ``P_*``)::

    P_WRIST      (3,) the wrist centre in the tool frame [m]
    P_POS_CODE   the position stage's law code      P_ORI_CODE   the orientation stage's
    P_POS_AT     offset of its block in this one    P_ORI_AT     offset of its block
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import NDArray

from kinverse.clik.laws._dispatch import simple_law
from kinverse.clik.laws.base import Compiled, Law, as_law
from kinverse.clik.tasks import Task
from kinverse.exceptions import SolverError
from kinverse.model import _kernels
from kinverse.model.robot import Robot
from kinverse.transforms import so3_exp

__all__ = ["CODE", "TwoStage", "wrist_centre"]

FloatArray = NDArray[np.float64]

#: Law code of the compiled loop.
CODE = 4
P_WRIST, P_POS_CODE, P_ORI_CODE, P_POS_AT, P_ORI_AT = 0, 3, 4, 5, 6
_HEAD = 7
# Relative tolerance on the axes' closest approach to their common point.
_MEET = 1e-9


def wrist_centre(robot: Robot) -> FloatArray:
    """The point (3,) in the tool frame where the last three joint axes meet [m].

    Raises:
        SolverError: for a robot that is not 6-joint, whose last three joints are not all
            revolute, or whose last three axes do not meet in one point.
    """
    if not isinstance(robot, Robot):
        raise SolverError(f"TwoStage needs a kinverse Robot, got {type(robot).__name__}")
    if robot.dof != 6:
        raise SolverError(f"TwoStage needs a 6-joint arm with a spherical wrist; {robot.name!r} has {robot.dof} joints")
    if any(k != "revolute" for k in robot.joint_kinds[3:]):
        raise SolverError(f"TwoStage needs the last three joints of {robot.name!r} to be revolute, got "
                          f"{list(robot.joint_kinds[3:])}")
    T, J = robot.fk_jacobian(np.asarray(robot.home, dtype=float))
    p = T[:3, 3]
    A = np.zeros((3, 3))
    b = np.zeros(3)
    lines = []
    for i in range(3, 6):
        w, v = J[3:, i], J[:3, i]
        x0 = p + np.cross(w, v) / (w @ w)  # the point of axis i closest to the tool origin
        P = np.eye(3) - np.outer(w, w) / (w @ w)
        A += P
        b += P @ x0
        lines.append((x0, P))
    if np.linalg.cond(A) > 1e12:
        raise SolverError(f"the last three joint axes of {robot.name!r} are parallel: no spherical wrist")
    x = np.linalg.solve(A, b)
    scale = 1.0 + float(np.linalg.norm(x - p)) + max(float(np.linalg.norm(x0 - p)) for x0, _ in lines)
    miss = max(float(np.linalg.norm(P @ (x - x0))) for x0, P in lines)
    if miss > _MEET * scale:
        raise SolverError(f"the last three joint axes of {robot.name!r} do not meet in a point (they miss by "
                          f"{miss:.3g} m): TwoStage needs a spherical wrist")
    return T[:3, :3].T @ (x - p)


def _stage(law: Law, what: str) -> Law:
    law = as_law(law)
    if law.null_space_term() is not None:
        raise SolverError(f"the {what} stage of TwoStage has a null-space term; a 3x3 stage has no null space")
    return law


@dataclass(frozen=True, eq=False)
class TwoStage(Law):
    """Two-stage CLIK: a position law on the wrist centre, an orientation law on the wrist.

    Use it with a pose task (``Task.pose()``, unit weights) on a 6-joint arm with a
    spherical wrist; the loops bind it to the robot (:meth:`bind`), which finds the wrist
    centre. Gains are those of each stage's law (per joint of the stage for the transpose
    family, per task row for the inverse family).

    Args:
        position_law: The law of stage 1 (wrist centre, joints 1-3).
        orientation_law: The law of stage 2 (orientation, joints 4-6).

    Raises:
        SolverError: for stages that are not laws or have a null-space term.
    """

    position_law: Law
    orientation_law: Law
    robot: Robot | None = field(default=None, repr=False)
    wrist: FloatArray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "position_law", _stage(self.position_law, "position"))
        object.__setattr__(self, "orientation_law", _stage(self.orientation_law, "orientation"))

    def __repr__(self) -> str:
        return f"TwoStage({self.position_law!r}, {self.orientation_law!r})"

    def bind(self, robot: Robot, task: Task) -> TwoStage:
        """This law for ``robot``: finds its wrist centre.

        Raises:
            SolverError: for a robot without a spherical wrist or a task other than the pose.
        """
        if not (task.axis is None and np.array_equal(task.weights, np.ones(6))):
            raise SolverError(f"TwoStage controls the full pose: use Task.pose() (unit weights), got {task.name!r}")
        if self.robot is robot:
            return self
        return TwoStage(self.position_law, self.orientation_law, robot, wrist_centre(robot))

    def _bound(self) -> tuple[Robot, FloatArray]:
        if self.robot is None or self.wrist is None:
            raise SolverError("TwoStage needs its robot: run it through track, converge or ClosedLoop, or bind it")
        return self.robot, self.wrist

    def _stage_jacobians(self, q: FloatArray, J: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        robot, c = self._bound()
        T = robot.fk(q)
        r = T[:3, :3] @ c
        Jw = J[:3, :3] + np.cross(J[3:, :3].T, r).T  # v_w = v + ω × r
        return T, r, Jw, np.ascontiguousarray(J[3:, 3:])

    def joint_velocity(self, q: FloatArray, J: FloatArray, e: FloatArray, xdot_d: FloatArray) -> FloatArray:
        """q̇ (6,) from the pose-task Jacobian J (6, 6), error e (6,) and desired twist xdot_d (6,)."""
        _, c = self._bound()
        T, r, Jw, Jo = self._stage_jacobians(q, J)
        R_d = so3_exp(e[3:]) @ T[:3, :3]
        r_d = R_d @ c
        e_w = e[:3] + r_d - r
        x_w = xdot_d[:3] + np.cross(xdot_d[3:], r_d)
        q1 = np.asarray(self.position_law.joint_velocity(q, Jw, e_w, x_w), dtype=float)
        q2 = np.asarray(self.orientation_law.joint_velocity(q, Jo, e[3:], xdot_d[3:] - J[3:, :3] @ q1), dtype=float)
        return np.concatenate([q1, q2])

    def applied_gains(self, J: FloatArray) -> FloatArray:
        """The stages' gains, position stage first (6,)."""
        return np.concatenate([self.position_law.applied_gains(np.asarray(J)[:3, :3]),
                               self.orientation_law.applied_gains(np.asarray(J)[3:, 3:])])

    def loop_matrix(self, J: FloatArray, q: FloatArray | None = None) -> FloatArray:
        """blockdiag(M_position(J_w), M_orientation(J_o)) (6, 6), in the stages' error coordinates.

        The orientation error also sees the first stage's rotation, a block below the
        diagonal, so the eigenvalues are those of the two blocks.
        """
        if q is None:
            raise SolverError("TwoStage's loop matrix needs the configuration q")
        _, _, Jw, Jo = self._stage_jacobians(np.asarray(q, float), np.asarray(J, float))
        M = np.zeros((6, 6))
        M[:3, :3] = self.position_law.loop_matrix(Jw)
        M[3:, 3:] = self.orientation_law.loop_matrix(Jo)
        return M

    def bound_rate(self, J: FloatArray, q: FloatArray | None = None) -> float:
        """The larger of the two stages' rates."""
        if q is None:
            raise SolverError("TwoStage's bound needs the configuration q")
        _, _, Jw, Jo = self._stage_jacobians(np.asarray(q, float), np.asarray(J, float))
        return max(self.position_law.bound_rate(Jw), self.orientation_law.bound_rate(Jo))

    def compiled(self, n: int, task: Task) -> Compiled | None:
        """Compiled when both stages are (and the law is bound); else the Python step."""
        if self.wrist is None or type(self) is not TwoStage:
            return None
        stage_task = Task.position()
        a = self.position_law.compiled(3, stage_task)
        b = self.orientation_law.compiled(3, stage_task)
        if a is None or b is None:
            return None
        p = np.zeros(_HEAD + a.params.size + b.params.size)
        p[P_WRIST:P_WRIST + 3] = self.wrist
        p[P_POS_CODE], p[P_ORI_CODE] = a.code, b.code
        p[P_POS_AT], p[P_ORI_AT] = _HEAD, _HEAD + a.params.size
        p[_HEAD:_HEAD + a.params.size] = a.params
        p[_HEAD + a.params.size:] = b.params
        return Compiled(CODE, p)

    def scaled(self, factor: float) -> TwoStage:
        """Both stages' gains times ``factor``."""
        return TwoStage(self.position_law.scaled(factor), self.orientation_law.scaled(factor), self.robot, self.wrist)


@njit(cache=True, nogil=True, fastmath=False, error_model="numpy")
def step(p, T_d, T, twist, J, qdot, applied):
    """q̇ (6,) of the two stages from the pose T, its Jacobian J (6, 6) and the target; False on an unknown code."""
    c0, c1, c2 = p[P_WRIST], p[P_WRIST + 1], p[P_WRIST + 2]
    r = np.empty(3)
    rd = np.empty(3)
    for a in range(3):
        r[a] = T[a, 0] * c0 + T[a, 1] * c1 + T[a, 2] * c2
        rd[a] = T_d[a, 0] * c0 + T_d[a, 1] * c1 + T_d[a, 2] * c2
    Jw = np.empty((3, 3))
    for i in range(3):
        w0, w1, w2 = J[3, i], J[4, i], J[5, i]
        Jw[0, i] = J[0, i] + w1 * r[2] - w2 * r[1]
        Jw[1, i] = J[1, i] + w2 * r[0] - w0 * r[2]
        Jw[2, i] = J[2, i] + w0 * r[1] - w1 * r[0]
    e_w = np.empty(3)
    x_w = np.empty(3)
    for a in range(3):
        e_w[a] = T_d[a, 3] + rd[a] - T[a, 3] - r[a]
    o0, o1, o2 = twist[3], twist[4], twist[5]
    x_w[0] = twist[0] + o1 * rd[2] - o2 * rd[1]
    x_w[1] = twist[1] + o2 * rd[0] - o0 * rd[2]
    x_w[2] = twist[2] + o0 * rd[1] - o1 * rd[0]
    q1 = np.empty(3)
    g1 = np.empty(3)
    if not simple_law(int(p[P_POS_CODE]), p, int(p[P_POS_AT]), Jw, e_w, x_w, 3, q1, False, q1, g1):
        return False
    e6 = np.empty(6)
    _kernels.pose_error(T_d, T, e6)
    Jo = np.empty((3, 3))
    e_o = np.empty(3)
    x_o = np.empty(3)
    for a in range(3):
        e_o[a] = e6[3 + a]
        s = twist[3 + a]
        for i in range(3):
            Jo[a, i] = J[3 + a, 3 + i]
            s -= J[3 + a, i] * q1[i]
        x_o[a] = s
    q2 = np.empty(3)
    g2 = np.empty(3)
    if not simple_law(int(p[P_ORI_CODE]), p, int(p[P_ORI_AT]), Jo, e_o, x_o, 3, q2, False, q2, g2):
        return False
    for i in range(3):
        qdot[i] = q1[i]
        qdot[3 + i] = q2[i]
        applied[i] = g1[i]
        applied[3 + i] = g2[i]
    return True
