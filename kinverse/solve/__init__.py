"""Positional inverse kinematics: which joint values put the tool at a target pose.

:func:`solve` answers it for one target and :func:`solve_batch` for many, compiled and
on several threads: q such that f(q) = x_d (Eq. 1.1). The default method is
Levenberg-Marquardt with error-dependent damping (Sugihara 2011)::

    dq = (J^T W_E J + W_N)^-1 J^T W_E e,   W_N = lambda E I + W_bar,   E = 1/2 e^T W_E e,

e the task error (the pose error of :mod:`kinverse.tasks`), W_E = diag(w^2) from the
task weights, lambda = 0.1 and W_bar = 1e-9 I (see ``_DAMPING_SCALE`` and
``_DAMPING_BIAS`` for why not Sugihara's lambda = 1, W_bar = 1e-3 l^2). E is the
Lyapunov function of Eq. (2.1). The CLIK schemes of the paper run off-line through
:func:`kinverse.converge` (sampling time T = 1, limits clamped) are the other methods:
``"transpose"`` (Fig. 2.1, q_dot = K J^T e, gains half the trace bound of
``docs/clik.md``), ``"transpose-robust"`` (the gains k_i / max(|j_i|, eps) of Eq. 2.3-2.4),
``"pinv"`` (a Newton step, T k = 1) and ``"dls"``; they share LM's restart policy.

Joint limits: a configuration outside the limits is never a success. With
``joint_limits="reject"`` (default) LM steps are free, revolute joints are shifted by
whole turns into their limits, and an attempt that converges outside the limits goes on
from the nearest point within them: a redundant arm with bounded steps (an active set:
a joint on a limit that the step would push out is held there and the others compensate),
a non-redundant arm once clipped, then rejected. With ``"project"`` every step is bounded
that way from the start. Attempts that stall are restarted from configurations drawn
uniformly within the limits ([-pi, pi] for unlimited joints) until success, the iteration
budget, the restart cap or the wall-clock budget, as TRAC-IK does. ``docs/solve.md`` gives
the reasons and the figures (targets with joints on their stops).

Determinism: the restart configurations come from a counter-based generator keyed on
(seed, restart), so a given seed gives bitwise identical results across runs, processes
and threads, and :func:`solve_batch` target i with seed s gives exactly what
:func:`solve` gives for that target with seed s. The one exception is a wall-clock
``time_budget`` that actually binds: where it stops depends on the machine's speed.

Units: positions [m], angles [rad], time [s].

Modules: :mod:`~kinverse.solve.single` (:func:`solve`), :mod:`~kinverse.solve.batch`
(:func:`solve_batch`), :mod:`~kinverse.solve.results`, :mod:`~kinverse.solve.settings`
(methods and the frozen :class:`SolverSettings`); private: ``_lm`` (the compiled attempt and
polish), ``_steps`` (one LM step), ``_restarts`` (the restart policy every method shares),
``_clik`` (the CLIK methods), ``_checks``.
"""

from kinverse.solve.batch import solve_batch
from kinverse.solve.directions import TaskDirections, task_directions
from kinverse.solve.path import BREAK_REASONS, PathBreak, PathResult, solve_path
from kinverse.solve.results import REASONS, BatchResult, SolveResult
from kinverse.solve.retime import TimedPath, retime
from kinverse.solve.settings import ATTEMPT_ITERATIONS, METHODS, JointLimitMode, Method, SolverSettings
from kinverse.solve.single import solve
from kinverse.solve.solution_set import solutions

__all__ = ["ATTEMPT_ITERATIONS", "BREAK_REASONS", "METHODS", "REASONS", "BatchResult", "JointLimitMode", "Method",
           "PathBreak", "PathResult", "SolveResult", "SolverSettings", "TaskDirections", "TimedPath", "retime", "solutions",
           "solve", "solve_batch", "solve_path", "task_directions"]
