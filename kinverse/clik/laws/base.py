"""The control-law protocol and the name -> law registry.

A law turns the task error into a joint velocity. It is one object that owns

- its Python step, :meth:`Law.joint_velocity` (what every loop runs when the law has no
  compiled form, or when a subclass overrides the step);
- its compiled form, :meth:`Law.compiled`: a law code and a block of parameters whose
  offsets the law's own module names (None: run the Python step);
- its loop matrix :meth:`Law.loop_matrix` for the discrete-time gain bound
  (:mod:`kinverse.clik.stability` asks the law, it does not test its type);
- its null-space (secondary) terms, :meth:`Law.with_null_space`.

Adding a law means writing one class and registering a factory under a name with
:func:`register`; ``solve(method=name)``, the CLI's ``--controller`` and the loops then
know it. A law without a compiled form runs in the loops through its Python step.

See ``docs/clik.md`` ("Control laws") for the derivations.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray

from kinverse.clik.tasks import Task
from kinverse.exceptions import SolverError
from kinverse.model.robot import Robot

__all__ = ["Adapted", "Compiled", "Entry", "Law", "as_law", "get", "names", "overrides", "register", "registry", "unregister"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Compiled:
    """The compiled form of a law: its code and its parameter block.

    Attributes:
        code: The law's code (its module's ``CODE``), which the loop kernel dispatches on.
        params: The law's parameters (p,), laid out as its module's ``P_*`` offsets say.
        null_space: Whether the law adds the loop's compiled null-space term (pseudo-inverse).
        constant_gains: Whether the law's gains do not depend on J (the inverse family's task
            gains): the loop then records ``applied_gains`` once instead of per step.
    """

    code: int
    params: FloatArray
    null_space: bool = False
    constant_gains: bool = False


def overrides(law: object, base: type, names: tuple[str, ...] = ("joint_velocity", "applied_gains")) -> bool:
    """Whether ``type(law)`` replaces any of ``names`` that ``base`` defines.

    A law whose subclass overrides its step must run that step (the Python path), so a
    built-in law's :meth:`Law.compiled` returns None when this is True.
    """
    cls = type(law)
    return any(getattr(cls, name) is not getattr(base, name) for name in names)


class Law(ABC):
    """A control law of the closed loop: task error -> joint velocity.

    Shapes: q (n,) joint values, J (m, n) the task Jacobian, e (m,) the task error,
    xdot_d (m,) the desired task velocity.
    """

    @abstractmethod
    def joint_velocity(self, q: FloatArray, J: FloatArray, e: FloatArray, xdot_d: FloatArray) -> FloatArray:
        """The joint velocity q̇ (n,) [joint units/s]."""

    @abstractmethod
    def applied_gains(self, J: FloatArray) -> FloatArray:
        """The gains the step applies at J: (n,) joint gains or (m,) task-row gains."""

    @abstractmethod
    def loop_matrix(self, J: FloatArray, q: FloatArray | None = None) -> FloatArray:
        """M (m, m) with e_{k+1} ≈ (I - T M) e_k at task Jacobian J (m, n) (and q, for bound laws)."""

    def bound_rate(self, J: FloatArray, q: FloatArray | None = None) -> float:
        """An upper bound on λ_max(M) cheaper than the eigenvalues: tr(M) unless a law knows better."""
        return float(np.trace(self.loop_matrix(J, q)))

    def compiled(self, n: int, task: Task) -> Compiled | None:
        """The compiled form for n joints and this task, or None to run :meth:`joint_velocity`."""
        return None

    def bind(self, robot: Robot, task: Task) -> Law:
        """The law as the loop runs it for ``robot`` and ``task`` (checks; self by default).

        Raises:
            SolverError: when the law cannot serve this robot or task.
        """
        return self

    def with_null_space(self, term: Callable[[FloatArray], FloatArray]) -> Law:
        """This law with ``term`` (q -> q̇0) added to its null-space velocity.

        Raises:
            SolverError: for a law without a null space (the default).
        """
        raise SolverError(f'limits="null_space" needs a law with a null-space term, such as PseudoInverse '
                          f"(it avoids limits through the null space of J); got {type(self).__name__}; "
                          'use "clamp" or "ignore"')

    def null_space_term(self) -> Callable[[FloatArray], FloatArray] | None:
        """The law's null-space criterion q -> q̇0, if it has one (None by default)."""
        return None

    @property
    def singular_threshold(self) -> float:
        """Column-norm / singular-value level of the loop's ``"singular"`` and ``"rank"`` events."""
        return float(getattr(self, "threshold", 0.01))

    def scaled(self, factor: float) -> Law:
        """This law with every gain multiplied by ``factor`` (for :func:`kinverse.stability.at_fraction`).

        Raises:
            SolverError: for a law that does not say how (the default).
        """
        raise SolverError(f"{type(self).__name__} does not define scaled(factor), so its gains cannot be set "
                          "from the bound")


@dataclass(frozen=True, eq=False)
class Adapted(Law):
    """A plain object with ``joint_velocity`` and ``applied_gains`` run as a law (Python step).

    It has no loop matrix: subclass :class:`Law` to give the gain bound one.
    """

    inner: object

    def __repr__(self) -> str:
        return repr(self.inner)

    def joint_velocity(self, q: FloatArray, J: FloatArray, e: FloatArray, xdot_d: FloatArray) -> FloatArray:
        """The wrapped object's step."""
        return self.inner.joint_velocity(q, J, e, xdot_d)  # type: ignore[attr-defined]

    def applied_gains(self, J: FloatArray) -> FloatArray:
        """The wrapped object's gains."""
        return self.inner.applied_gains(J)  # type: ignore[attr-defined]

    def loop_matrix(self, J: FloatArray, q: FloatArray | None = None) -> FloatArray:
        """Not defined for a plain object.

        Raises:
            SolverError: always.
        """
        raise SolverError(f"{type(self.inner).__name__} is not a kinverse Law, so it has no loop matrix and no gain "
                          "bound; subclass kinverse.clik.laws.Law and define loop_matrix")

    @property
    def singular_threshold(self) -> float:
        """The wrapped object's ``threshold``, else 0.01."""
        return float(getattr(self.inner, "threshold", 0.01))


def as_law(controller: object) -> Law:
    """``controller`` as a :class:`Law`: a Law as it is, a plain object with ``joint_velocity(q, J, e,
    xdot_d)`` and ``applied_gains(J)`` wrapped in :class:`Adapted` (run through its Python step).

    Raises:
        SolverError: for anything else.
    """
    if isinstance(controller, Law):
        return controller
    if isinstance(controller, type):
        # The class itself (PseudoInverse instead of PseudoInverse(10.0)): its methods are unbound.
        raise SolverError(f"controller must be a control law object, got the class {controller.__name__}: "
                          f"build one, e.g. {controller.__name__}(...) with its gains")
    if callable(getattr(controller, "joint_velocity", None)) and callable(getattr(controller, "applied_gains", None)):
        return Adapted(controller)
    raise SolverError("controller must be a kinverse control law (kinverse.clik.laws.Law, e.g. JacobianTranspose) "
                      "or an object with joint_velocity(q, J, e, xdot_d) and applied_gains(J) methods, got "
                      f"{type(controller).__name__}")


# ---------------------------------------------------------------------- registry
@dataclass(frozen=True, eq=False)
class Entry:
    """A registered law.

    Attributes:
        name: Its name (``solve(method=name)``, ``--controller name``).
        factory: ``factory(gain, **options) -> Law`` for a user's gain.
        offline: ``offline(robot, task, q) -> Law`` for an off-line solve at T = 1 from q
            (``solve(method=name)``); ``factory(1.0)`` when None.
        options: The keyword options ``factory`` takes besides the gain.
        attempt_iterations: Default steps per solve attempt.
        description: One line for listings.
    """

    name: str
    factory: Callable[..., Law]
    offline: Callable[[Robot, Task, FloatArray], Law] | None = None
    options: tuple[str, ...] = ()
    attempt_iterations: int = 100
    description: str = ""

    def make(self, gain: float = 1.0, **options: object) -> Law:
        """The law with ``gain`` and the given options (None values mean the default).

        Raises:
            SolverError: for an option this law does not take.
        """
        given = {k: v for k, v in options.items() if v is not None}
        unknown = sorted(set(given) - set(self.options))
        if unknown:
            raise SolverError(f"law {self.name!r} does not take {unknown}; it takes "
                              f"{list(self.options) or 'only a gain'}")
        law = self.factory(gain, **given)
        if not isinstance(law, Law):
            raise SolverError(f"the factory of law {self.name!r} returned {type(law).__name__}, not a Law")
        return law

    def for_solve(self, robot: Robot, task: Task, q: FloatArray) -> Law:
        """The law for an off-line solve attempt from q (T = 1)."""
        law = self.make(1.0) if self.offline is None else self.offline(robot, task, q)
        if not isinstance(law, Law):
            raise SolverError(f"the off-line factory of law {self.name!r} returned {type(law).__name__}, not a Law")
        return law


_REGISTRY: dict[str, Entry] = {}


def register(name: str, factory: Callable[..., Law], *, offline: Callable[[Robot, Task, FloatArray], Law] | None = None,
             options: tuple[str, ...] = (), attempt_iterations: int = 100, description: str = "",
             replace: bool = False) -> Entry:
    """Register a law under ``name``; returns its :class:`Entry`.

    Raises:
        SolverError: for a bad name, a factory that is not callable, or a name already
            taken (unless ``replace``); ``"lm"`` is the solver's own method.
    """
    if not isinstance(name, str) or not name or name != name.strip() or name == "lm":
        raise SolverError(f"a law name must be a non-empty string other than 'lm', got {name!r}")
    if not callable(factory) or (offline is not None and not callable(offline)):
        raise SolverError(f"the factory of law {name!r} must be callable")
    if name in _REGISTRY and not replace:
        raise SolverError(f"a law named {name!r} is already registered; pass replace=True to replace it")
    if isinstance(attempt_iterations, bool) or not isinstance(attempt_iterations, int) or attempt_iterations < 1:
        raise SolverError(f"attempt_iterations must be an integer >= 1, got {attempt_iterations!r}")
    entry = Entry(name, factory, offline, tuple(options), attempt_iterations, description)
    _REGISTRY[name] = entry
    return entry


def unregister(name: str) -> None:
    """Remove a registered law (tests and plug-ins that registered one)."""
    _REGISTRY.pop(name, None)


def get(name: str) -> Entry:
    """The registered law called ``name``.

    Raises:
        SolverError: for an unknown name, listing the registered ones.
    """
    entry = _REGISTRY.get(name) if isinstance(name, str) else None
    if entry is None:
        raise SolverError(f"unknown control law {name!r}; registered laws are {list(_REGISTRY)}")
    return entry


def names() -> tuple[str, ...]:
    """The registered law names, in registration order."""
    return tuple(_REGISTRY)


def registry() -> MappingProxyType[str, Entry]:
    """A read-only view of the registry."""
    return MappingProxyType(_REGISTRY)
