"""The exceptions kinverse raises.

Every error that comes from bad input is a :class:`KinverseError` and also a
:class:`ValueError`, so callers may catch either. Not converging is never an
exception: solvers and loops report it in their results.
"""

from __future__ import annotations

from types import ModuleType

__all__ = [
    "InputError",
    "KinverseError",
    "MJCFError",
    "MissingDependencyError",
    "ModelError",
    "SolverError",
    "URDFError",
]


class KinverseError(Exception):
    """Base class of every exception kinverse raises on purpose."""


class ModelError(KinverseError, ValueError):
    """An ill-formed joint, chain, DH table or robot name."""


class URDFError(ModelError):
    """URDF text that cannot be turned into a serial chain, or unsafe XML."""


class MJCFError(ModelError):
    """An MJCF model that cannot be read (unsafe XML, files outside its folder, MuJoCo's refusal,
    joints kinverse does not model)."""


class InputError(KinverseError, ValueError):
    """A bad argument: wrong shape, NaN or infinite values, a target that is not a pose."""


class SolverError(KinverseError, ValueError):
    """Invalid parameters of a controller, solver or loop, or an unknown method name."""


class MissingDependencyError(KinverseError, ImportError):
    """An optional dependency is not installed; the message says which extra to install."""


def require(module: str, extra: str) -> ModuleType:
    """Import an optional module, or raise :class:`MissingDependencyError` with the fix.

    Args:
        module: The module to import, e.g. ``"matplotlib"``.
        extra: The kinverse extra that installs it, e.g. ``"plot"``.
    """
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingDependencyError(
            f"this needs {module.split('.')[0]}, which is not installed: pip install 'kinverse[{extra}]'"
        ) from None
