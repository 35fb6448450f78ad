"""The law seam: subclasses honoured, a new law by one class and one registration, compiled
null-space terms and axis tasks against the Python step, the clock-checked budget, bad
null-space returns."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pytest

import kinverse as kv
from kinverse import laws, robots, stability
from kinverse import trajectories as tr
from kinverse.clik.laws import JointLimitAvoidance, ManipulabilityGradient
from kinverse.clik.laws.null_space import Sum
from kinverse.exceptions import InputError, SolverError

PANDA = robots.load("panda")


def _circle(robot, seconds=0.3, dt=1e-3):
    T0 = robot.fk(robot.home)
    return tr.circle(T0[:3, 3] - [0.05, 0, 0], 0.05, [0, 0, 1], seconds, dt, orientation=T0[:3, :3])


class Python(kv.Law):
    """Runs a law through its own Python step: the judge of the compiled loop."""

    def __init__(self, law):
        self.law = law

    def __repr__(self):
        return f"Python({self.law!r})"

    def joint_velocity(self, q, J, e, xdot_d):
        return self.law.joint_velocity(q, J, e, xdot_d)

    def applied_gains(self, J):
        return self.law.applied_gains(J)

    def loop_matrix(self, J, q=None):
        return self.law.loop_matrix(J, q)


# ---------------------------------------------------------------------- subclasses
class Frozen(kv.JacobianTranspose):
    def joint_velocity(self, q, J, e, xdot_d):
        return np.zeros(J.shape[1])


def test_a_subclass_override_is_run_not_replaced_by_the_kernel():
    law = Frozen(5.0, robust=True)
    traj = _circle(PANDA, 0.05)
    run = kv.track(PANDA, traj, PANDA.home, law)
    assert np.all(run.q == PANDA.home) and np.all(run.qdot == 0.0)
    assert kv.converge(PANDA, PANDA.fk(PANDA.home + 0.1), PANDA.home, law, max_iterations=20).q[-1].tolist() \
        == PANDA.home.tolist()
    loop = kv.ClosedLoop(PANDA, law)
    assert not loop.compiled
    qdot, q_next = loop.step(PANDA.home, PANDA.fk(PANDA.home + 0.1))
    assert np.all(qdot == 0.0) and np.all(q_next == PANDA.home)
    # The parent itself still runs compiled and moves the arm.
    plain = kv.ClosedLoop(PANDA, kv.JacobianTranspose(5.0, robust=True))
    assert plain.compiled and np.abs(plain.step(PANDA.home, PANDA.fk(PANDA.home + 0.1))[0]).max() > 0


# ---------------------------------------------------------------------- a toy law
@dataclass(frozen=True, eq=False)
class Newton(kv.Law):
    """q̇ = J⁺ (ẋ + k e), written with numpy only."""

    gain: float = 1.0

    def joint_velocity(self, q, J, e, xdot_d):
        return np.linalg.pinv(J) @ (xdot_d + self.gain * e)

    def applied_gains(self, J):
        return np.full(J.shape[0], self.gain)

    def loop_matrix(self, J, q=None):
        return self.gain * J @ np.linalg.pinv(J)

    def scaled(self, factor):
        return Newton(self.gain * factor)


@pytest.fixture
def toy():
    laws.register("toy-newton", lambda gain: Newton(gain), attempt_iterations=50)
    yield
    laws.unregister("toy-newton")


def test_a_new_law_is_one_class_and_one_registration(toy):
    assert "toy-newton" in laws.names()
    law = laws.get("toy-newton").make(20.0)
    traj = _circle(PANDA, 0.2)
    run = kv.track(PANDA, traj, PANDA.home, law, task=kv.Task.pose())
    judge = kv.track(PANDA, traj, PANDA.home, kv.PseudoInverse(20.0), task=kv.Task.pose())
    np.testing.assert_allclose(run.q, judge.q, atol=1e-9)
    T_d = PANDA.fk(PANDA.home + 0.2)
    assert kv.converge(PANDA, T_d, PANDA.home, Newton(1.0), task=kv.Task.pose()).status == "converged"
    qdot, _ = kv.ClosedLoop(PANDA, Newton(1.0), kv.Task.pose(), dt=1.0).step(PANDA.home, T_d)
    np.testing.assert_allclose(qdot, kv.ClosedLoop(PANDA, kv.PseudoInverse(1.0), kv.Task.pose(), dt=1.0)
                               .step(PANDA.home, T_d)[0], atol=1e-10)
    # The gain bound asks the law: 2 / (T k) at full rank.
    assert stability.gain_bound(PANDA, PANDA.home, 0.01, Newton(4.0)) == pytest.approx(2 / (0.01 * 4.0))
    assert stability.at_fraction(PANDA, PANDA.home, 0.01, 0.5, Newton(1.0)).gain == pytest.approx(100.0)
    result = kv.solve(PANDA, T_d, method="toy-newton", seed=0)
    assert result.success and np.allclose(PANDA.fk(result.q), T_d, atol=1e-5)


def test_registry_names_and_refusals():
    assert laws.names()[:4] == ("transpose", "transpose-robust", "pinv", "dls")
    with pytest.raises(SolverError, match="registered laws are"):
        laws.get("nope")
    with pytest.raises(SolverError, match="already registered"):
        laws.register("pinv", lambda gain: kv.PseudoInverse(gain))
    with pytest.raises(SolverError, match="does not take"):
        laws.get("pinv").make(1.0, damping=0.1)
    with pytest.raises(SolverError, match="unknown IK method"):
        kv.solve(PANDA, PANDA.fk(PANDA.home), method="nope")
    with pytest.raises(SolverError, match="controller must be"):
        kv.ClosedLoop(PANDA, object())
    with pytest.raises(SolverError, match="Law"):
        stability.gain_bound(PANDA, PANDA.home, 1e-3, object())


# ---------------------------------------------------------------------- compiled terms
NULL_SPACES = {
    "limits": lambda: JointLimitAvoidance(PANDA, 10.0),
    "manipulability": lambda: ManipulabilityGradient(PANDA, gain=5.0),
    "both": lambda: Sum((JointLimitAvoidance(PANDA, 10.0), ManipulabilityGradient(PANDA, kv.Task.pose(), 2.0))),
}


@pytest.mark.parametrize("name", NULL_SPACES)
def test_null_space_terms_run_compiled_and_agree_with_the_python_step(name):
    law = kv.PseudoInverse(20.0, null_space=NULL_SPACES[name]())
    assert kv.ClosedLoop(PANDA, law, kv.Task.pose()).compiled
    traj = _circle(PANDA, 0.2)
    q0 = PANDA.home + 0.3
    fast = kv.track(PANDA, traj, q0, law, task=kv.Task.pose())
    slow = kv.track(PANDA, traj, q0, Python(law), task=kv.Task.pose())
    np.testing.assert_allclose(fast.q, slow.q, atol=1e-9)
    np.testing.assert_allclose(fast.qdot, slow.qdot, atol=1e-7)


def test_limits_null_space_runs_compiled():
    loop = kv.ClosedLoop(PANDA, kv.PseudoInverse(5.0), kv.Task.pose(), limits="null_space", limit_gain=50.0)
    assert loop.compiled
    traj = _circle(PANDA, 0.1)
    fast = kv.track(PANDA, traj, PANDA.home + 0.3, kv.PseudoInverse(5.0), task=kv.Task.pose(), limits="null_space")
    slow = kv.track(PANDA, traj, PANDA.home + 0.3, Python(kv.PseudoInverse(5.0, null_space=JointLimitAvoidance(
        PANDA, 100.0))), task=kv.Task.pose())
    np.testing.assert_allclose(fast.q, slow.q, atol=1e-9)


def test_compiled_manipulability_gradient_matches_numpy_near_a_singularity():
    """At the stretched-out UR5 (a rank drop) the kernel takes its central-difference branch."""
    ur5 = robots.load("ur5")
    for q in (np.array([0.0, -1.0, 1e-9, -1.0, 1.0, 0.0]), np.array([0.3, -1.2, 1.5, -1.0, 1.2, 0.0])):
        term = ManipulabilityGradient(ur5, gain=1.0)
        law = kv.PseudoInverse(1.0, null_space=term)
        T_d = ur5.fk(q)  # zero error: q̇ is the projected gradient alone
        fast = kv.ClosedLoop(ur5, law, kv.Task.pose(), dt=1.0, limits="ignore").step(q, T_d)[0]
        slow = kv.ClosedLoop(ur5, Python(law), kv.Task.pose(), dt=1.0, limits="ignore").step(q, T_d)[0]
        np.testing.assert_allclose(fast, slow, atol=1e-7)


@pytest.mark.parametrize("law", [kv.JacobianTranspose(20.0, robust=True), kv.PseudoInverse(20.0),
                                 kv.DampedLeastSquares(20.0, damping=1e-2, rule="singular_value", threshold=0.1)])
def test_axis_tasks_run_compiled_and_agree_with_the_python_step(law):
    task = kv.Task.position_and_axis("z")
    assert kv.ClosedLoop(PANDA, law, task).compiled
    T0 = PANDA.fk(PANDA.home)
    traj = tr.line(T0, PANDA.fk(PANDA.home + 0.15), 0.2, 1e-3)
    fast = kv.track(PANDA, traj, PANDA.home, law, task=task)
    slow = kv.track(PANDA, traj, PANDA.home, Python(law), task=task)
    np.testing.assert_allclose(fast.q, slow.q, atol=1e-9)
    np.testing.assert_allclose(fast.error, slow.error, atol=1e-10)


# ---------------------------------------------------------------------- budget and bad returns
def test_python_path_budget_reads_the_clock():
    def slow(q):
        time.sleep(0.02)
        return np.zeros(q.shape)

    start = time.perf_counter()
    run = kv.converge(PANDA, PANDA.fk(PANDA.home + 0.3), PANDA.home, kv.PseudoInverse(0.01, null_space=slow),
                      task=kv.Task.pose(), max_iterations=1000, time_budget=0.05)
    assert run.status == "time_budget"
    assert time.perf_counter() - start < 0.5


@pytest.mark.parametrize("value,match", [
    ("abc", "str"), ({"a": 1}, "dict"), (np.ones(7) * (1 + 1j), "complex"), (np.full(7, np.nan), "NaN"),
    (np.ones(3), r"shape \(3,\)"), ([[1.0, 2.0], [3.0]], "ragged")])
def test_bad_null_space_returns_name_the_criterion(value, match):
    def criterion(q):
        return value

    loop = kv.ClosedLoop(PANDA, kv.PseudoInverse(1.0, null_space=criterion), kv.Task.pose())
    with pytest.raises(InputError, match=match) as info:
        loop.step(PANDA.home, PANDA.fk(PANDA.home))
    assert "criterion" in str(info.value) and "null-space" in str(info.value)


class Tuned(kv.PseudoInverse):
    def __init__(self, k):  # its own signature: dataclasses.replace cannot rebuild it
        super().__init__(gains=k)


class TunedStep(Tuned):
    def joint_velocity(self, q, J, e, xdot_d):
        return 0.5 * super().joint_velocity(q, J, e, xdot_d)


@pytest.mark.parametrize("cls", [Tuned, TunedStep])
def test_limits_null_space_with_a_subclass_that_has_its_own_init(cls):
    traj = _circle(PANDA, 0.05)
    run = kv.track(PANDA, traj, PANDA.home + 0.3, cls(5.0), task=kv.Task.pose(), limits="null_space")
    assert run.status == "completed"
    loop = kv.ClosedLoop(PANDA, cls(5.0), kv.Task.pose(), limits="null_space")
    assert type(loop.law) is cls and isinstance(loop.law.null_space, JointLimitAvoidance)
    assert loop.compiled == (cls is Tuned)
    ref = kv.ClosedLoop(PANDA, kv.PseudoInverse(5.0), kv.Task.pose(), limits="null_space")
    T_d = PANDA.fk(PANDA.home + 0.31)
    scale = 1.0 if cls is Tuned else 0.5
    np.testing.assert_allclose(loop.step(PANDA.home + 0.3, T_d)[0], scale * ref.step(PANDA.home + 0.3, T_d)[0],
                               atol=1e-12)


def test_null_space_limits_refused_for_a_law_without_a_null_space():
    with pytest.raises(SolverError, match="null-space term"):
        kv.ClosedLoop(PANDA, kv.JacobianTranspose(1.0), limits="null_space")


def test_a_law_class_instead_of_a_law_object_is_named():
    robot = robots.load("ur5")
    q = robot.home + 0.3
    line = tr.line(robot.fk(q)[:3, 3], robot.fk(q)[:3, 3] + 0.01, 0.05, 0.01)
    for cls in (kv.PseudoInverse, kv.JacobianTranspose):
        with pytest.raises(SolverError, match=rf"the class {cls.__name__}: build one"):
            kv.track(robot, line, q, cls)
        with pytest.raises(SolverError, match=rf"the class {cls.__name__}"):
            kv.ClosedLoop(robot, cls)
