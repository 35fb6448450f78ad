"""Quantities of the Jacobian that the paper works with, and a singularity report.

Forward kinematics and the Jacobian themselves are :meth:`Robot.fk` and
:meth:`Robot.jacobian`. The functions here take a Jacobian of shape (..., 6, n) (or
already reduced to the task rows, (..., m, n)) and an optional selection of rows, so
the same measures serve a position task (rows 0-2, the paper's m = 3), a full-pose
task, or any other selection.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import real_array, real_scalar
from kinverse.exceptions import InputError
from kinverse.model.checks import check_robot
from kinverse.model.robot import Robot

__all__ = [
    "ORIENTATION_ROWS",
    "POSITION_ROWS",
    "SingularityReport",
    "column_norms",
    "condition_number",
    "manipulability",
    "singular_values",
    "singularity_report",
]

FloatArray = NDArray[np.float64]

#: Rows of the linear (position) part of a Jacobian [linear; angular].
POSITION_ROWS = (0, 1, 2)
#: Rows of the angular part.
ORIENTATION_ROWS = (3, 4, 5)


def _select(J: ArrayLike, rows: Sequence[int] | None) -> FloatArray:
    J = real_array(J, "Jacobian J")
    if J.ndim < 2:
        raise InputError(f"a Jacobian must have shape (..., m, n), got {J.shape}")
    if rows is None:
        return J
    return J[..., _row_index(rows, J.shape[-2]), :]


def _row_index(rows: object, m: int) -> NDArray[np.intp]:
    """Row indices (k,) from a sequence of indices or a boolean mask of m entries."""
    if rows is None or isinstance(rows, (str, bytes, dict, set)):
        raise InputError(f"rows must be a non-empty sequence of row indices, got {rows!r}")
    try:
        index = np.asarray(rows)
    except (ValueError, TypeError):
        raise InputError(f"rows must be a non-empty sequence of row indices, got {rows!r}") from None
    if index.dtype == bool:
        if index.shape != (m,):
            raise InputError(f"row mask must have {m} entries, got {index.shape}")
        index = np.flatnonzero(index)
    if index.ndim != 1 or index.size == 0 or not np.issubdtype(index.dtype, np.integer):
        raise InputError(f"rows must be a non-empty sequence of row indices, got {rows!r}"[:200])
    if index.min() < 0 or index.max() >= m:
        raise InputError(f"rows {list(index)} out of range for a Jacobian with {m} rows")
    return index


def column_norms(J: ArrayLike, rows: Sequence[int] | None = None) -> FloatArray:
    """Norms ||j_i|| of the Jacobian columns, the quantities of Eq. (2.3).

    Args:
        J: Jacobian, shape (..., m, n).
        rows: Task rows to keep (indices or a boolean mask); all rows by default.

    Returns:
        Array (..., n). For a position task (rows 0-2) a revolute column's norm is the
        distance [m] from the joint axis to the tool point.

    Examples:
        >>> column_norms([[3.0, 0.0], [4.0, 1.0]])
        array([5., 1.])
    """
    return np.linalg.norm(_select(J, rows), axis=-2)  # type: ignore[no-any-return]


def singular_values(J: ArrayLike, rows: Sequence[int] | None = None) -> FloatArray:
    """Singular values of the (selected rows of the) Jacobian, largest first, shape (..., min(m, n))."""
    return np.linalg.svd(_select(J, rows), compute_uv=False).astype(np.float64, copy=False)


def manipulability(J: ArrayLike, rows: Sequence[int] | None = None) -> FloatArray | float:
    """Yoshikawa's manipulability w = sqrt(det(J J^T)) of the selected rows.

    Computed as the product of the singular values, which equals sqrt(det(J J^T)) and
    stays accurate near singularities. For m > n (more rows than joints) it is 0.

    Args:
        J: Jacobian, shape (..., m, n).
        rows: Task rows to keep; all rows by default.

    Returns:
        A float for one Jacobian, an array (...) for a batch.
    """
    Js = _select(J, rows)
    sigma = np.linalg.svd(Js, compute_uv=False)
    with np.errstate(over="ignore"):  # huge entries: inf, as the determinant would be
        w = np.prod(sigma, axis=-1)
    if Js.shape[-2] > Js.shape[-1]:
        w = np.zeros_like(w)
    return float(w) if np.ndim(w) == 0 else w


def condition_number(J: ArrayLike, rows: Sequence[int] | None = None) -> FloatArray | float:
    """Ratio sigma_max / sigma_min of the selected rows; ``inf`` at a singularity."""
    sigma = singular_values(J, rows)
    if sigma.shape[-1] == 0:  # a Jacobian without columns (or rows) moves nothing: singular
        kappa = np.full(sigma.shape[:-1], np.inf)
        return float(kappa) if np.ndim(kappa) == 0 else kappa
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        kappa = np.where(sigma[..., -1] > 0, sigma[..., 0] / sigma[..., -1], np.inf)
    return float(kappa) if np.ndim(kappa) == 0 else kappa


@dataclass(frozen=True, eq=False)
class SingularityReport:
    """What the Jacobian says about a configuration.

    Attributes:
        q: The configuration (n,).
        rows: The task rows examined.
        rank: Numerical rank of the selected rows of J.
        full_rank: ``min(m, n)``, the rank away from singularities.
        singular: Whether ``rank < full_rank``.
        singular_values: Singular values, largest first.
        manipulability: sqrt(det(J J^T)).
        condition_number: sigma_max / sigma_min (``inf`` when singular).
        column_norms: ||j_i|| per joint (n,).
        null_columns: Joints whose column is (near) null: moving them does not move the
            task (the paper's "shoulder" kind of singularity).
        collinear_pairs: Pairs of joints whose columns are (near) parallel: two joints
            produce the same task motion (the paper's "elbow" kind).
        tolerance: The relative tolerance used.
    """

    q: FloatArray
    rows: tuple[int, ...]
    rank: int
    full_rank: int
    singular: bool
    singular_values: FloatArray
    manipulability: float
    condition_number: float
    column_norms: FloatArray
    null_columns: tuple[int, ...]
    collinear_pairs: tuple[tuple[int, int], ...]
    tolerance: float

    def describe(self, joint_names: Sequence[str] | None = None) -> str:
        """A few lines of plain text for people."""
        if joint_names is not None and len(joint_names) != len(self.column_norms):
            raise InputError(f"describe needs one joint name per column ({len(self.column_norms)}), "
                             f"got {len(joint_names)}")
        name = (lambda i: joint_names[i]) if joint_names else (lambda i: f"joint {i}")
        lines = [
            f"rank {self.rank} of {self.full_rank} ({'singular' if self.singular else 'regular'})",
            f"manipulability {self.manipulability:.6g}, condition number {self.condition_number:.6g}",
        ]
        if self.null_columns:
            lines.append("null columns (shoulder kind): " + ", ".join(name(i) for i in self.null_columns))
        if self.collinear_pairs:
            lines.append("collinear columns (elbow kind): "
                         + ", ".join(f"{name(i)} ~ {name(k)}" for i, k in self.collinear_pairs))
        return "\n".join(lines)


def _ratio(largest: float, smallest: float) -> float:
    """sigma_max / sigma_min, ``inf`` when sigma_min is 0 or the ratio overflows."""
    with np.errstate(over="ignore", divide="ignore"):
        return float(np.float64(largest) / smallest) if smallest > 0 else math.inf


def singularity_report(
    robot: Robot,
    q: ArrayLike,
    rows: Sequence[int] | None = None,
    tolerance: float = 1e-6,
) -> SingularityReport:
    """Rank, null columns and collinear columns of the Jacobian at ``q``.

    Thresholds are relative so that metres and radians mix: a singular value counts
    toward the rank when it exceeds ``tolerance * sigma_max``; a column is null when its
    norm is at most ``tolerance`` times the largest column norm; two columns are
    collinear when ``1 - |cos angle| <= tolerance``.

    Args:
        robot: The robot.
        q: Configuration (n,).
        rows: Task rows examined (default all six: full pose).
        tolerance: Relative tolerance, in (0, 1).

    Raises:
        InputError: for a bad configuration, rows or tolerance.
    """
    check_robot(robot)
    tolerance = real_scalar(tolerance, "tolerance")
    if not 0 < tolerance < 1:
        raise InputError(f"tolerance must lie in (0, 1), got {tolerance}")
    q = robot.check_q(q)
    if q.ndim != 1:
        raise InputError(f"singularity_report takes one configuration (n,), got shape {q.shape}")
    row_list = tuple(range(6)) if rows is None else tuple(int(r) for r in _row_index(rows, 6))
    J = _select(robot.jacobian(q), row_list)
    sigma = np.linalg.svd(J, compute_uv=False).astype(np.float64, copy=False)
    full = min(J.shape)
    rank = int(np.sum(sigma > tolerance * sigma[0])) if sigma[0] > 0 else 0
    norms = np.linalg.norm(J, axis=0)
    scale = norms.max()
    null = tuple(int(i) for i in np.flatnonzero(norms <= tolerance * scale)) if scale > 0 \
        else tuple(range(robot.dof))
    pairs = []
    # Unit columns first: a product of two tiny norms would underflow to zero.
    unit = J / np.where(norms > 0, norms, 1.0)
    for i, k in itertools.combinations(range(robot.dof), 2):
        if i in null or k in null:
            continue
        cosine = abs(float(unit[:, i] @ unit[:, k]))
        if 1.0 - cosine <= tolerance:
            pairs.append((i, k))
    w = float(np.prod(sigma)) if J.shape[0] <= J.shape[1] else 0.0
    return SingularityReport(
        q=q.copy(),
        rows=row_list,
        rank=rank,
        full_rank=full,
        singular=rank < full,
        singular_values=sigma,
        manipulability=w,
        # A ratio of a regular to a subnormal singular value overflows to inf: singular.
        condition_number=_ratio(sigma[0], sigma[-1]),
        column_norms=norms,
        null_columns=null,
        collinear_pairs=tuple(pairs),
        tolerance=tolerance,
    )
