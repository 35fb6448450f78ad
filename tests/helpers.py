"""Test helpers shared by several test modules."""

from __future__ import annotations

import numpy as np

from kinverse.transforms import so3_log


def random_q(robot, rng, count=None):
    """Configurations uniform within limits (unlimited joints in [-pi, pi])."""
    lower = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    upper = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    size = (robot.dof,) if count is None else (count, robot.dof)
    return rng.uniform(lower, upper, size=size)


def numeric_jacobian(robot, q, step=1e-6):
    """Central finite differences of the tool pose: linear rows from the position, angular
    rows from the rotation vector of R(q + h) R(q - h)^T; independent of the analytic code."""
    J = np.zeros((6, robot.dof))
    for i in range(robot.dof):
        dq = np.zeros(robot.dof)
        dq[i] = step
        Tp, Tm = robot.fk(q + dq), robot.fk(q - dq)
        J[:3, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * step)
        J[3:, i] = so3_log(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * step)
    return J
