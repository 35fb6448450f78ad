"""Errors are useful: the public API walked with wrong types and shapes.

Every entry point in ``ENTRY_POINTS`` is called with every value in ``BAD_VALUES`` in
place of one argument. What may come out: a normal return with finite numbers (some bad
values are legitimate for some arguments), a :class:`kinverse.KinverseError`, or a
``TypeError`` (a wrong type, by Python convention); and an exception's message must name
the argument at fault. Never an ``IndexError``, ``KeyError``, ``AttributeError``, a numpy
``LinAlgError`` or a numba ``TypingError`` from the inside.

To cover a new module (the solvers), add rows to ``ENTRY_POINTS``: an id, a regular
expression the message must match (the argument's name, or the words the message uses
for it), and a function of the bad value that makes the call.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from kinverse import (
    ClosedLoop,
    DampedLeastSquares,
    DHRow,
    JacobianTranspose,
    Joint,
    KinverseError,
    PseudoInverse,
    Robot,
    cli,
    column_norms,
    condition_number,
    converge,
    manipulability,
    paper,
    robots,
    singular_values,
    singularity_report,
    solve,
    solve_batch,
    stability,
    track,
    transforms,
)
from kinverse import trajectories as tr
from kinverse.clik.tasks import Task

PUMA = robots.load("puma560")
Q0 = PUMA.home.copy()
T0 = PUMA.fk(Q0)
J0 = PUMA.jacobian(Q0)
ROWS = [DHRow(a=0.3), DHRow(a=0.2)]
JOINTS = (Joint("a", "revolute"), Joint("b", "prismatic", lower=0.0, upper=1.0))
URDF_TEXT = ('<robot name="r"><link name="l0"/><link name="l1"/><joint name="j" type="revolute">'
             '<parent link="l0"/><child link="l1"/><limit lower="-1" upper="1"/></joint></robot>')
POSE = Task.pose()
AXIS = Task.position_and_axis("z")
P0 = T0[:3, 3]
TARGETS = np.stack([T0, T0])
LINE = tr.line(P0, P0 + [0.01, 0.0, 0.0], 0.01, 1e-3)
JT = JacobianTranspose(1.0)
LOOP = ClosedLoop(PUMA, JT)
SHORT = {"max_iterations": 20, "max_restarts": 1}


class _Weird:
    """An object numpy turns into an object array."""


BAD_VALUES = {
    "None": None,
    "str": "abc",
    "empty-str": "",
    "ragged": [[1.0, 2.0], [3.0]],
    "wrong-length": [0.1] * 7,
    "short": [0.1, 0.2],
    "0-d": np.array(0.5),
    "complex": 1 + 2j,
    "complex-array": np.full(6, 1j),
    "object-array": np.array([_Weird()] * 6, dtype=object),
    "bool": True,
    "bool-array": np.ones(6, dtype=bool),
    "nan": math.nan,
    "nan-array": np.full(6, np.nan),
    "inf": math.inf,
    "dict": {"a": 1},
    "negative": -1,
    "empty-list": [],
    "nested-4x4-of-3": [[0.0] * 3] * 4,
    "huge": np.ones((1000, 1000)),
}

# id, message pattern (the argument at fault), call
ENTRY_POINTS = [
    # Robot methods
    ("Robot.fk", r"\bq\b", lambda v: PUMA.fk(v)),
    ("Robot.jacobian", r"\bq\b", lambda v: PUMA.jacobian(v)),
    ("Robot.fk_jacobian", r"\bq\b", lambda v: PUMA.fk_jacobian(v)),
    ("Robot.frames", r"\bq\b", lambda v: PUMA.frames(v)),
    ("Robot.check_q", r"\bq\b", lambda v: PUMA.check_q(v)),
    ("Robot.within_limits.q", r"\bq\b", lambda v: PUMA.within_limits(v)),
    ("Robot.within_limits.tolerance", r"tolerance", lambda v: PUMA.within_limits(Q0, tolerance=v)),
    ("Robot.lock", r"lock|joint", lambda v: PUMA.lock(v)),
    ("Robot.lock.value", r"lock value|joint1", lambda v: PUMA.lock({"joint1": v})),
    ("Robot.with_tool", r"tool", lambda v: PUMA.with_tool(v)),
    ("Robot.with_base", r"base", lambda v: PUMA.with_base(v)),
    # constructors
    ("Robot", r"joints", lambda v: Robot(v)),
    ("Robot.base", r"base", lambda v: Robot(JOINTS, base=v)),
    ("Robot.tool", r"tool", lambda v: Robot(JOINTS, tool=v)),
    ("Robot.home", r"home", lambda v: Robot(JOINTS, home=v)),
    ("Joint.kind", r"kind", lambda v: Joint("j", v)),
    ("Joint.origin", r"origin", lambda v: Joint("j", "revolute", origin=v)),
    ("Joint.axis", r"axis", lambda v: Joint("j", "revolute", axis=v)),
    ("Joint.lower", r"limit|lower", lambda v: Joint("j", "revolute", lower=v)),
    ("Joint.upper", r"limit|upper", lambda v: Joint("j", "revolute", upper=v)),
    ("Joint.velocity", r"velocity", lambda v: Joint("j", "revolute", velocity=v)),
    ("Robot.from_dh.rows", r"DH|rows?\b", lambda v: Robot.from_dh(v)),
    ("Robot.from_dh.row", r"DH row", lambda v: Robot.from_dh([v])),
    ("Robot.from_dh.a", r"\ba\b", lambda v: Robot.from_dh([{"a": v}])),
    ("Robot.from_dh.kind", r"type|kind", lambda v: Robot.from_dh([{"kind": v}])),
    ("Robot.from_dh.lower", r"limit|lower", lambda v: Robot.from_dh([{"lower": v}])),
    ("Robot.from_dh.convention", r"convention", lambda v: Robot.from_dh(ROWS, convention=v)),
    ("Robot.from_dh.base", r"base", lambda v: Robot.from_dh(ROWS, base=v)),
    ("Robot.from_dh.tool", r"tool", lambda v: Robot.from_dh(ROWS, tool=v)),
    ("Robot.from_dh.home", r"home", lambda v: Robot.from_dh(ROWS, home=v)),
    ("Robot.from_urdf", r"URDF", lambda v: Robot.from_urdf(v)),
    ("Robot.from_urdf.base_link", r"base_link", lambda v: Robot.from_urdf(URDF_TEXT, base_link=v)),
    ("Robot.from_urdf.tip_link", r"tip_link", lambda v: Robot.from_urdf(URDF_TEXT, tip_link=v)),
    ("robots.load", r"robot", lambda v: robots.load(v)),
    ("robots.info", r"robot", lambda v: robots.info(v)),
    # kinematics
    ("column_norms.J", r"Jacobian|\bJ\b", lambda v: column_norms(v)),
    ("column_norms.rows", r"rows?\b", lambda v: column_norms(J0, rows=v)),
    ("manipulability.J", r"Jacobian|\bJ\b", lambda v: manipulability(v)),
    ("manipulability.rows", r"rows?\b", lambda v: manipulability(J0, rows=v)),
    ("singular_values.J", r"Jacobian|\bJ\b", lambda v: singular_values(v)),
    ("condition_number.J", r"Jacobian|\bJ\b", lambda v: condition_number(v)),
    ("condition_number.rows", r"rows?\b", lambda v: condition_number(J0, rows=v)),
    ("singularity_report.robot", r"robot", lambda v: singularity_report(v, Q0)),
    ("singularity_report.q", r"\bq\b|configuration", lambda v: singularity_report(PUMA, v)),
    ("singularity_report.rows", r"rows?\b", lambda v: singularity_report(PUMA, Q0, rows=v)),
    ("singularity_report.tolerance", r"tolerance", lambda v: singularity_report(PUMA, Q0, tolerance=v)),
    # transforms
    ("rot_x", r"angle", lambda v: transforms.rot_x(v)),
    ("rot_y", r"angle", lambda v: transforms.rot_y(v)),
    ("rot_z", r"angle", lambda v: transforms.rot_z(v)),
    ("transform.rotation", r"rotation", lambda v: transforms.transform(rotation=v)),
    ("transform.position", r"position", lambda v: transforms.transform(position=v)),
    ("translation", r"\bx\b", lambda v: transforms.translation(v, 0.0, 0.0)),
    ("invert", r"\bT\b|transform", lambda v: transforms.invert(v)),
    ("rpy_to_matrix", r"roll", lambda v: transforms.rpy_to_matrix(v, 0.0, 0.0)),
    ("matrix_to_rpy", r"\bR\b|rotation", lambda v: transforms.matrix_to_rpy(v)),
    ("quaternion_to_matrix", r"quaternion", lambda v: transforms.quaternion_to_matrix(v)),
    ("matrix_to_quaternion", r"\bR\b|rotation", lambda v: transforms.matrix_to_quaternion(v)),
    ("so3_exp", r"\bw\b|rotation vector", lambda v: transforms.so3_exp(v)),
    ("so3_log", r"\bR\b|rotation", lambda v: transforms.so3_log(v)),
    ("as_rotation", r"rotation", lambda v: transforms.as_rotation(v)),
    ("as_pose", r"pose", lambda v: transforms.as_pose(v)),
    # tasks
    ("Task.weights", r"weights", lambda v: Task(v)),
    ("Task.axis", r"axis", lambda v: Task(np.ones(6), axis=v)),
    ("Task.position", r"weight", lambda v: Task.position(v)),
    ("Task.orientation", r"weight", lambda v: Task.orientation(v)),
    ("Task.pose.position_weight", r"weight", lambda v: Task.pose(position_weight=v)),
    ("Task.pose.orientation_weight", r"weight", lambda v: Task.pose(orientation_weight=v)),
    ("Task.select.rows", r"rows?\b", lambda v: Task.select(v)),
    ("Task.select.weights", r"weights?", lambda v: Task.select(["x", "y"], weights=v)),
    ("Task.position_and_axis.axis", r"axis", lambda v: Task.position_and_axis(v)),
    ("Task.position_and_axis.weight", r"weight", lambda v: Task.position_and_axis("z", position_weight=v)),
    ("Task.error.T_d", r"T_d|desired", lambda v: POSE.error(v, T0)),
    ("Task.error.T", r"\bT\b|current", lambda v: POSE.error(T0, v)),
    ("Task.error.axis.T_d", r"T_d|desired", lambda v: AXIS.error(v, T0)),
    ("Task.linearize.T_d", r"T_d|desired", lambda v: POSE.linearize(v, T0, J0)),
    ("Task.linearize.T", r"\bT\b|current", lambda v: POSE.linearize(T0, v, J0)),
    ("Task.linearize.J", r"\bJ\b|Jacobian", lambda v: POSE.linearize(T0, T0, v)),
    ("Task.linearize.twist_d", r"twist_d", lambda v: POSE.linearize(T0, T0, J0, twist_d=v)),
    ("Task.linearize.axis.J", r"\bJ\b|Jacobian", lambda v: AXIS.linearize(T0, T0, v)),
    ("Task.linearize.axis.twist_d", r"twist_d", lambda v: AXIS.linearize(T0, T0, J0, twist_d=v)),
    ("Task.check_robot.robot", r"robot", lambda v: POSE.check_robot(v)),
    # solvers (issue 7, second part)
    ("solve.target", r"target", lambda v: solve(PUMA, v, **SHORT)),
    ("solve.target.pinv", r"target", lambda v: solve(PUMA, v, method="pinv", **SHORT)),
    ("solve.q0", r"\bq0\b", lambda v: solve(PUMA, T0, v, **SHORT)),
    ("solve.q0.dls", r"\bq0\b", lambda v: solve(PUMA, T0, v, method="dls", **SHORT)),
    ("solve.task", r"task", lambda v: solve(PUMA, T0, task=v, **SHORT)),
    ("solve.method", r"method", lambda v: solve(PUMA, T0, method=v, **SHORT)),
    ("solve.position_tolerance", r"position_tolerance", lambda v: solve(PUMA, T0, position_tolerance=v)),
    ("solve.orientation_tolerance", r"orientation_tolerance",
     lambda v: solve(PUMA, T0, orientation_tolerance=v)),
    ("solve.max_iterations", r"max_iterations", lambda v: solve(PUMA, T0, max_iterations=v)),
    ("solve.max_restarts", r"max_restarts", lambda v: solve(PUMA, T0, max_restarts=v)),
    ("solve.attempt_iterations", r"attempt_iterations", lambda v: solve(PUMA, T0, attempt_iterations=v)),
    ("solve.time_budget", r"time_budget", lambda v: solve(PUMA, T0, time_budget=v)),
    ("solve.joint_limits", r"joint_limits", lambda v: solve(PUMA, T0, joint_limits=v)),
    ("solve.seed", r"seed", lambda v: solve(PUMA, T0, seed=v)),
    ("solve.robot", r"robot", lambda v: solve(v, T0)),
    ("solve_batch.targets", r"targets", lambda v: solve_batch(PUMA, v, **SHORT)),
    ("solve_batch.targets.pinv", r"targets", lambda v: solve_batch(PUMA, v, method="pinv", **SHORT)),
    ("solve_batch.q0", r"\bq0\b", lambda v: solve_batch(PUMA, TARGETS, v, **SHORT)),
    ("solve_batch.seeds", r"seeds", lambda v: solve_batch(PUMA, TARGETS, seeds=v, **SHORT)),
    ("solve_batch.seed", r"seed", lambda v: solve_batch(PUMA, TARGETS, seed=v, **SHORT)),
    ("solve_batch.workers", r"workers", lambda v: solve_batch(PUMA, TARGETS, workers=v, **SHORT)),
    ("solve_batch.chunk_size", r"chunk_size", lambda v: solve_batch(PUMA, TARGETS, chunk_size=v, **SHORT)),
    ("solve_batch.method", r"method", lambda v: solve_batch(PUMA, TARGETS, method=v, **SHORT)),
    ("solve_batch.time_budget", r"time_budget", lambda v: solve_batch(PUMA, TARGETS, time_budget=v)),
    ("solve_batch.robot", r"robot", lambda v: solve_batch(v, TARGETS)),
    # loops
    ("track.robot", r"robot", lambda v: track(v, LINE, Q0, JT)),
    ("track.trajectory", r"trajectory", lambda v: track(PUMA, v, Q0, JT)),
    ("track.q0", r"\bq0\b", lambda v: track(PUMA, LINE, v, JT)),
    ("track.controller", r"controller", lambda v: track(PUMA, LINE, Q0, v)),
    ("track.dt", r"\bdt\b|sampling time", lambda v: track(PUMA, LINE, Q0, JT, dt=v)),
    ("track.task", r"task", lambda v: track(PUMA, LINE, Q0, JT, task=v)),
    ("track.limits", r"limits", lambda v: track(PUMA, LINE, Q0, JT, limits=v)),
    ("track.divergence", r"divergence", lambda v: track(PUMA, LINE, Q0, JT, divergence=v)),
    ("converge.target_pose", r"target_pose", lambda v: converge(PUMA, v, Q0, JT, max_iterations=5)),
    ("converge.q0", r"\bq0\b", lambda v: converge(PUMA, T0, v, JT, max_iterations=5)),
    ("converge.controller", r"controller", lambda v: converge(PUMA, T0, Q0, v, max_iterations=5)),
    ("converge.dt", r"\bdt\b|sampling time", lambda v: converge(PUMA, T0, Q0, JT, dt=v, max_iterations=5)),
    ("converge.tolerance", r"tolerance", lambda v: converge(PUMA, T0, Q0, JT, tolerance=v)),
    ("converge.max_iterations", r"max_iterations", lambda v: converge(PUMA, T0, Q0, JT, max_iterations=v)),
    ("converge.time_budget", r"time_budget", lambda v: converge(PUMA, T0, Q0, JT, time_budget=v)),
    ("converge.limits", r"limits", lambda v: converge(PUMA, T0, Q0, JT, limits=v, max_iterations=5)),
    ("ClosedLoop.controller", r"controller", lambda v: ClosedLoop(PUMA, v)),
    ("ClosedLoop.dt", r"\bdt\b|sampling time", lambda v: ClosedLoop(PUMA, JT, dt=v)),
    ("ClosedLoop.task", r"task", lambda v: ClosedLoop(PUMA, JT, task=v)),
    ("ClosedLoop.limits", r"limits", lambda v: ClosedLoop(PUMA, JT, limits=v)),
    ("ClosedLoop.limit_gain", r"limit_gain", lambda v: ClosedLoop(PUMA, PseudoInverse(), limits="null_space",
                                                                   limit_gain=v)),
    ("ClosedLoop.step.q", r"\bq\b", lambda v: LOOP.step(v, T0)),
    ("ClosedLoop.step.T_d", r"T_d", lambda v: LOOP.step(Q0, v)),
    ("ClosedLoop.step.twist_d", r"twist_d", lambda v: LOOP.step(Q0, T0, v)),
    # controllers
    ("JacobianTranspose.gains", r"gains", lambda v: JacobianTranspose(v)),
    ("JacobianTranspose.threshold", r"threshold", lambda v: JacobianTranspose(1.0, threshold=v)),
    ("PseudoInverse.gains", r"gains", lambda v: PseudoInverse(v)),
    ("PseudoInverse.null_space", r"null_space", lambda v: PseudoInverse(1.0, null_space=v)),
    ("PseudoInverse.damping_floor", r"damping_floor", lambda v: PseudoInverse(1.0, damping_floor=v)),
    ("DampedLeastSquares.gains", r"gains", lambda v: DampedLeastSquares(v)),
    ("DampedLeastSquares.damping", r"damping", lambda v: DampedLeastSquares(1.0, damping=v)),
    ("DampedLeastSquares.rule", r"rule", lambda v: DampedLeastSquares(1.0, rule=v)),
    ("DampedLeastSquares.threshold", r"threshold", lambda v: DampedLeastSquares(1.0, threshold=v)),
    # trajectories
    ("line.start", r"start", lambda v: tr.line(v, P0, 0.01, 1e-3)),
    ("line.end", r"end", lambda v: tr.line(P0, v, 0.01, 1e-3)),
    ("line.duration", r"duration", lambda v: tr.line(P0, P0, v, 1e-3)),
    ("line.dt", r"\bdt\b", lambda v: tr.line(P0, P0, 0.01, v)),
    ("line.profile", r"profile", lambda v: tr.line(P0, P0, 0.01, 1e-3, profile=v)),
    ("line.orientation", r"orientation", lambda v: tr.line(P0, P0, 0.01, 1e-3, orientation=v)),
    ("circle.center", r"center", lambda v: tr.circle(v, 0.1, [0, 0, 1], 0.01, 1e-3)),
    ("circle.radius", r"radius", lambda v: tr.circle(P0, v, [0, 0, 1], 0.01, 1e-3)),
    ("circle.normal", r"normal", lambda v: tr.circle(P0, 0.1, v, 0.01, 1e-3)),
    ("circle.turns", r"turns|angle", lambda v: tr.circle(P0, 0.1, [0, 0, 1], 0.01, 1e-3, turns=v)),
    ("circle.orientation", r"orientation", lambda v: tr.circle(P0, 0.1, [0, 0, 1], 0.01, 1e-3, orientation=v)),
    ("arc.center", r"center", lambda v: tr.arc(v, P0 + [0.1, 0, 0], 1.0, [0, 0, 1], 0.01, 1e-3)),
    ("arc.start", r"start", lambda v: tr.arc(P0, v, 1.0, [0, 0, 1], 0.01, 1e-3)),
    ("arc.angle", r"angle", lambda v: tr.arc(P0, P0 + [0.1, 0, 0], v, [0, 0, 1], 0.01, 1e-3)),
    ("arc.normal", r"normal", lambda v: tr.arc(P0, P0 + [0.1, 0, 0], 1.0, v, 0.01, 1e-3)),
    ("arc.duration", r"duration", lambda v: tr.arc(P0, P0 + [0.1, 0, 0], 1.0, [0, 0, 1], v, 1e-3)),
    ("sampled.t", r"\bt\b|times", lambda v: tr.sampled(v, [P0, P0])),
    ("sampled.samples", r"samples|poses|positions", lambda v: tr.sampled([0.0, 1.0], v)),
    ("joint_path.robot", r"robot", lambda v: tr.joint_path(v, [0.0, 1.0], [Q0, Q0])),
    ("joint_path.t", r"\bt\b|times", lambda v: tr.joint_path(PUMA, v, [Q0, Q0])),
    ("joint_path.q", r"\bq\b", lambda v: tr.joint_path(PUMA, [0.0, 1.0], v)),
    ("Trajectory.t", r"\bt\b|times", lambda v: tr.Trajectory(v, LINE.poses[:2], LINE.twists[:2])),
    ("Trajectory.poses", r"poses", lambda v: tr.Trajectory(LINE.t[:2], v, LINE.twists[:2])),
    # stability
    ("gain_bound.robot", r"robot", lambda v: stability.gain_bound(v, Q0, 1e-3, JT)),
    ("gain_bound.q", r"\bq\b", lambda v: stability.gain_bound(PUMA, v, 1e-3, JT)),
    ("gain_bound.dt", r"\bdt\b|sampling time", lambda v: stability.gain_bound(PUMA, Q0, v, JT)),
    ("gain_bound.controller", r"controller", lambda v: stability.gain_bound(PUMA, Q0, 1e-3, v)),
    ("gain_bound.task", r"task", lambda v: stability.gain_bound(PUMA, Q0, 1e-3, JT, task=v)),
    ("trace_bound.controller", r"controller", lambda v: stability.trace_bound(PUMA, Q0, 1e-3, v)),
    ("stability.transpose_at_fraction.fraction", r"fraction",
     lambda v: stability.transpose_at_fraction(PUMA, Q0, 1e-3, v)),
    # paper
    ("paper.Settings.dt", r"\bdt\b", lambda v: paper.Settings(dt=v, sweep=False)),
    ("paper.Settings.gain", r"gain", lambda v: paper.Settings(gain=v, sweep=False)),
    ("paper.Settings.distance", r"distance", lambda v: paper.Settings(distance=v, sweep=False)),
    ("paper.Settings.height", r"height|set [12] line", lambda v: paper.Settings(height=v, sweep=False)),
    ("paper.Settings.sweep_gains", r"sweep_gains", lambda v: paper.Settings(sweep_gains=v)),
]

FORBIDDEN_INSIDE = (IndexError, KeyError, AttributeError, np.linalg.LinAlgError)


def _finite(result) -> bool:
    """Whether a returned value is free of NaN (recursing into tuples and dataclasses;
    infinities are legitimate in limits and condition numbers)."""
    if isinstance(result, (tuple, list)):
        return all(_finite(r) for r in result)
    if isinstance(result, (bool, str)) or result is None:
        return True
    if hasattr(result, "__dataclass_fields__"):
        return all(_finite(getattr(result, f)) for f in result.__dataclass_fields__)
    arr = np.asarray(result)
    if arr.dtype.kind in "fc":
        return not bool(np.any(np.isnan(arr)))
    return True


def _check(call, pattern, value):
    try:
        result = call(value)
    except FORBIDDEN_INSIDE as exc:  # pragma: no cover - the failure being tested for
        pytest.fail(f"internal {type(exc).__name__} leaked: {exc}")
    except (KinverseError, TypeError) as exc:
        if type(exc).__module__.startswith("numba"):
            pytest.fail(f"numba {type(exc).__name__} leaked: {str(exc)[:200]}")
        assert re.search(pattern, str(exc), re.IGNORECASE), (
            f"{type(exc).__name__} does not name the argument ({pattern!r}): {exc}")
        return
    except Exception as exc:
        pytest.fail(f"{type(exc).__name__} is not a kinverse error: {str(exc)[:300]}")
    assert _finite(result), f"accepted and returned non-finite values: {result!r}"[:300]


# Known gaps in modules this campaign may not edit, kept visible: each must fail (strict),
# so fixing it makes the test suite ask for the entry to be removed from here.
# (entry point, bad value) pairs known to fail, each an xfail(strict=True) so that a fix
# shows up as a failure until its row is removed. Empty: robots.load's functools.cache
# leaked "unhashable type" until load checked its argument first.
KNOWN_GAPS: dict[tuple[str, str], str] = {}


def _cases():
    for entry_id, pattern, call in ENTRY_POINTS:
        for value_id in sorted(BAD_VALUES):
            marks = ()
            if (entry_id, value_id) in KNOWN_GAPS:
                marks = pytest.mark.xfail(strict=True, reason=KNOWN_GAPS[entry_id, value_id])
            yield pytest.param(call, pattern, BAD_VALUES[value_id], id=f"{entry_id}-{value_id}", marks=marks)


@pytest.mark.parametrize("call, pattern, value", list(_cases()))
def test_bad_arguments_give_kinverse_errors_naming_the_argument(call, pattern, value):
    _check(call, pattern, value)


def test_entry_points_work_with_good_arguments():
    """The table calls real functions: with good values they return (so the bad-value
    test above fails only for the value, not for a broken call)."""
    good = {
        "Robot.fk": Q0, "Robot.within_limits.tolerance": 0.0, "Robot.lock": {"joint1": 0.0},
        "Robot.with_tool": np.eye(4), "Robot": JOINTS, "Joint.kind": "prismatic",
        "Robot.from_dh.rows": ROWS, "Robot.from_dh.convention": "modified", "Robot.from_urdf": URDF_TEXT,
        "robots.load": "panda", "column_norms.J": J0, "column_norms.rows": (0, 1, 2),
        "singularity_report.robot": PUMA, "rot_x": 0.3, "so3_log": np.eye(3), "as_pose": T0,
        "Task.weights": np.ones(6), "Task.select.rows": ["x"], "Task.error.T_d": T0,
        "Task.linearize.J": J0, "Task.linearize.twist_d": np.zeros(6), "Task.check_robot.robot": PUMA,
    }
    table = {e[0]: e[2] for e in ENTRY_POINTS}
    for entry_id, value in good.items():
        result = table[entry_id](value)
        assert _finite(result)


BAD_ARGV = [
    [],
    ["nosuch"],
    ["fk"],
    ["fk", "puma560"],
    ["fk", "puma560", "0", "0"],
    ["fk", "puma560", *["abc"] * 6],
    ["fk", "puma560", *["nan"] * 6],
    ["fk", "puma560", *["1e400"] * 6],
    ["fk", "nosuch", "0"],
    ["fk", "/no/such/file.urdf", "0"],
    ["fk", "puma560", "0", "0", "0", "0", "0", "0", "0"],
    ["jacobian", "puma560", *["0"] * 6, "--rows", "9"],
    ["jacobian", "puma560", *["0"] * 6, "--rows", "-1"],
    ["jacobian", "puma560", *["0"] * 6, "--tolerance", "2"],
    ["jacobian", "puma560", *["0"] * 6, "--tolerance", "nan"],
    ["robots", "nosuch"],
    ["robots", "--json", "nosuch"],
]


@pytest.mark.parametrize("argv", BAD_ARGV, ids=" ".join)
def test_cli_bad_input_exits_2_with_one_line(argv, capsys):
    code = cli.main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("error:") and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
