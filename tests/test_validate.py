"""The argument checks: whatever a caller passes, a public call answers or raises a kinverse error.

A hypothesis property over hostile values (wrong shapes, 0-d and empty arrays, lists, text,
None, booleans, complex, int and float32 dtypes, NaN and inf, huge numbers, read-only and
non-contiguous arrays) fed to the boundary of the main entry points: the only exceptions
allowed out are :class:`kinverse.KinverseError`s (never a numpy, numba, Key, Attribute, Index
or Type error from inside), and what is accepted gives the documented shape.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import kinverse
from kinverse import KinverseError, robots
from kinverse._validate import _shape_text, real_array

UR5 = robots.load("ur5")
LINE = kinverse.trajectories.line(UR5.fk(UR5.home + 0.3)[:3, 3], UR5.fk(UR5.home + 0.3)[:3, 3] + 0.01, 0.03, 0.01)

_SHAPES = st.sampled_from([(), (0,), (3,), (6,), (7,), (2, 6), (3, 3), (4, 4), (2, 4, 4), (1, 4, 4), (0, 4, 4), (4, 4, 1), (6, 0)])
_DTYPES = st.sampled_from([np.float64, np.float32, np.int64, np.bool_, np.complex128])
_FILL = st.sampled_from([0.0, 0.3, 1.0, -1.0, np.nan, np.inf, -np.inf, 1e300, 5.0])


@st.composite
def hostile(draw):
    """A value a careless or hostile caller might pass."""
    kind = draw(st.sampled_from(["array", "array", "array", "list", "scalar", "other"]))
    if kind == "other":
        return draw(st.sampled_from([None, "abc", b"x", {"a": 1}, {1, 2}, [[0.0], [0.0, 1.0]], object(), ["a"] * 6]))
    if kind == "scalar":
        return draw(st.one_of(_FILL, st.booleans(), st.just(1j)))
    shape = draw(_SHAPES)
    base = np.full(shape, draw(_FILL))
    if shape == (4, 4) or shape[-2:] == (4, 4):
        base[..., :, :] = np.eye(4) if draw(st.booleans()) else base[..., :, :]
    with np.errstate(invalid="ignore", over="ignore"):  # NaN or 1e300 cast to int or float32
        arr = base.astype(draw(_DTYPES)) if draw(st.booleans()) else base
    if draw(st.booleans()):
        arr = np.array(arr)
        arr.flags.writeable = False
    if draw(st.booleans()) and arr.ndim >= 1 and arr.shape[-1] > 0:
        arr = np.repeat(arr, 2, axis=-1)[..., ::2]  # the same values, not contiguous
    return arr.tolist() if kind == "list" else arr


CALLS = {
    "fk": lambda v: UR5.fk(v),
    "jacobian": lambda v: UR5.jacobian(v),
    "solve q0": lambda v: kinverse.solve(UR5, UR5.fk(UR5.home + 0.3), v, max_iterations=20, max_restarts=1),
    "solve target": lambda v: kinverse.solve(UR5, v, max_iterations=20, max_restarts=1),
    "solve_batch": lambda v: kinverse.solve_batch(UR5, v, max_iterations=20, max_restarts=1),
    "analytic": lambda v: kinverse.analytic.all_solutions(UR5, v),
    "solutions": lambda v: kinverse.solutions(UR5, v, count=1),
    "track q0": lambda v: kinverse.track(UR5, LINE, v, kinverse.PseudoInverse(10.0)),
    "converge": lambda v: kinverse.converge(UR5, v, UR5.home + 0.3, kinverse.PseudoInverse(1.0), max_iterations=3),
    "line": lambda v: kinverse.trajectories.line(v, v, 0.05, 0.01),
    "report": lambda v: kinverse.singularity_report(UR5, v),
    "manipulability": lambda v: kinverse.manipulability(v),
    "condition": lambda v: kinverse.condition_number(v),
    "gain": lambda v: kinverse.PseudoInverse(v),
    "solve_path": lambda v: kinverse.solve_path(UR5, v, UR5.home + 0.3, max_iterations=20, max_restarts=0),
}


@pytest.mark.parametrize("name", sorted(CALLS))
@settings(max_examples=30, deadline=None, derandomize=True)  # the same hostile cases every run
@given(value=hostile())
def test_a_hostile_argument_gets_a_kinverse_error_or_an_answer(name, value):
    try:
        out = CALLS[name](value)
    except KinverseError:
        return
    if name in ("fk", "jacobian"):  # accepted: the documented shape, finite numbers
        q = np.asarray(value, dtype=float)
        tail = (4, 4) if name == "fk" else (6, UR5.dof)
        assert out.shape == q.shape[:-1] + tail and np.all(np.isfinite(out))


def test_shape_texts_name_free_lengths_apart():
    assert _shape_text((-1, -1)) == "(m, n)"
    assert _shape_text((-1,)) == "(n,)"
    assert _shape_text((..., -1, 4, 4)) == "(..., n, 4, 4)"
    with pytest.raises(kinverse.InputError, match=r"J must have shape \(m, n\), got \(3,\)"):
        real_array(np.zeros(3), "J", (-1, -1))


MODEL_CALLS = {
    "fk": lambda m, v: m.fk(v, ["left_gripper", "right_gripper"]),
    "jacobian": lambda m, v: m.jacobian(v, "left_gripper"),
    "solve target": lambda m, v: kinverse.solve(m, {"left_gripper": v}, max_iterations=20, max_restarts=1),
    "solve q0": lambda m, v: kinverse.solve(m, {"left_gripper": m.fk(m.home, "left_gripper")}, v,
                                            max_iterations=20, max_restarts=1),
    "locked": lambda m, v: kinverse.solve_frames(m, {"left_gripper": m.fk(m.home, "left_gripper")},
                                                 locked={"left_e1": v}, max_iterations=20, max_restarts=1),
    "batch": lambda m, v: kinverse.solve_frames_batch(m, {"left_gripper": v}, max_iterations=20, max_restarts=1),
    "step": lambda m, v: kinverse.ClosedLoop(m, kinverse.PseudoInverse(1.0), dt=0.01).step(m.home,
                                                                                          {"left_gripper": v}),
    "converge": lambda m, v: kinverse.converge(m, {"left_gripper": v}, m.home, kinverse.PseudoInverse(1.0),
                                               max_iterations=3),
}


@pytest.mark.parametrize("name", sorted(MODEL_CALLS))
@settings(max_examples=30, deadline=None, derandomize=True)  # the same hostile cases every run
@given(value=hostile())
def test_a_hostile_argument_to_a_whole_model_gets_a_kinverse_error_or_an_answer(baxter, name, value):
    _, model = baxter
    try:
        MODEL_CALLS[name](model, value)
    except KinverseError:
        pass
