"""Where numba keeps kinverse's compiled-kernel caches: a per-user folder, never the package.

The kernels are compiled with ``cache=True`` so a new process loads them instead of
compiling for seconds. numba's default puts those cache files (``*.nbi``, ``*.nbc``) in the
``__pycache__`` folder beside the source. For an installed kinverse that is
``site-packages/kinverse/**/__pycache__``: files pip never recorded, so uninstalling or
replacing the install (``pip install .`` then ``pip install -e .``) leaves the folders behind,
and the left-over ``site-packages/kinverse/`` is then imported as a namespace package ahead of
the editable install, which breaks ``kinverse`` in every other folder.

So this module adds one numba cache locator, first after the user's own ``NUMBA_CACHE_DIR``,
that claims only functions defined in files under this package and puts their caches in
``<user cache dir>/kinverse/numba-<kinverse version>/<source folder>_<hash of its path>/``.
The user cache dir is ``$KINVERSE_CACHE_DIR`` when set, else the platform's
(``$XDG_CACHE_HOME/kinverse`` or ``~/.cache/kinverse`` on Linux, ``~/Library/Caches/kinverse``
on macOS, ``%LOCALAPPDATA%\\kinverse`` on Windows). The folder name carries the version and
the source path, so two installs (a venv, a checkout) never share an index; numba itself
checks each entry against the source file's hash and its own version. Kernels inline
kernels of other files (``inline="always"``), and numba hashes the file of the function it
caches only: an edited ``model/_kernels.py`` would leave the loop kernels that inline it
running the old code. So the stamp here also holds the hash of every kinverse file the
function's module names (modules, compiled functions), and of theirs in turn. Functions of any other
package are left to numba's usual locators, and nothing global (``NUMBA_CACHE_DIR``) is set.
When that folder cannot be written, numba's own locators apply, as before.

``docs/install.md`` gives the same reasons and how to clear the cache.
"""

from __future__ import annotations

import hashlib
import os
import pathlib
import sys
import types
from functools import cache

from numba.core import caching
from numba.misc.appdirs import AppDirs

from kinverse._version import __version__

__all__ = ["KinverseCacheLocator", "cache_root", "register"]

_PACKAGE = pathlib.Path(__file__).resolve().parent


def cache_root() -> pathlib.Path:
    """The folder holding this kinverse version's kernel caches (not created here)."""
    base = os.environ.get("KINVERSE_CACHE_DIR") or AppDirs("kinverse", appauthor=False).user_cache_dir
    return pathlib.Path(base) / f"numba-{__version__}"


def _inside_package(py_file: str) -> bool:
    try:
        return pathlib.Path(py_file).resolve().is_relative_to(_PACKAGE)
    except (OSError, ValueError):
        return False


@cache
def _sources(module_name: str | None) -> tuple[str, ...]:
    """The kinverse files a module's compiled code may come from: its own, and those of the
    modules and compiled functions it names, transitively (sorted)."""
    found: set[str] = set()
    pending = [sys.modules.get(module_name or "")]
    while pending:
        module = pending.pop()
        path = getattr(module, "__file__", None)
        if module is None or path is None or path in found or not _inside_package(path):
            continue
        found.add(path)
        for value in list(vars(module).values()):
            if isinstance(value, types.ModuleType):
                pending.append(value)
            elif hasattr(value, "py_func"):  # a numba dispatcher
                pending.append(sys.modules.get(getattr(value.py_func, "__module__", "")))
    return tuple(sorted(found))


def _file_hash(path: str) -> str:
    try:
        st = os.stat(path)
    except OSError:
        return ""
    return _hash_of(path, st.st_mtime_ns, st.st_size)


@cache
def _hash_of(path: str, mtime_ns: int, size: int) -> str:
    # Keyed by time and size too, so that a file edited while the process runs is hashed again.
    try:
        with open(path, "rb") as f:
            return hashlib.sha256(f.read()).hexdigest()
    except OSError:
        return ""


class KinverseCacheLocator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
    """numba cache locator for functions defined in kinverse's own source files."""

    def __init__(self, py_func: object, py_file: str) -> None:
        self._py_file = py_file
        self._module = getattr(py_func, "__module__", None)
        self._lineno = py_func.__code__.co_firstlineno  # type: ignore[attr-defined]
        source_folder = os.path.dirname(os.path.abspath(py_file))
        digest = hashlib.sha1(source_folder.encode()).hexdigest()[:16]
        self._cache_path = str(cache_root() / f"{os.path.basename(source_folder)}_{digest}")

    def get_cache_path(self) -> str:
        return self._cache_path

    def get_source_stamp(self) -> object:
        own = super().get_source_stamp()  # type: ignore[misc]
        return (own, tuple(_file_hash(path) for path in _sources(self._module) if path != self._py_file))

    @classmethod
    def from_function(cls, py_func: object, py_file: str) -> KinverseCacheLocator | None:
        if not _inside_package(py_file):
            return None
        # The mixin returns None when the folder cannot be made or written.
        return super().from_function(py_func, py_file)


def register() -> None:
    """Put :class:`KinverseCacheLocator` in numba's list (idempotent).

    Must run before any kinverse kernel is decorated: numba picks the locator when a
    ``cache=True`` function is defined. ``kinverse/__init__.py`` calls it first.
    """
    # The class is CacheImpl in recent numba, _CacheImpl in older ones; its list is shared by the
    # subclasses numba instantiates.
    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl
    classes = impl._locator_classes
    if KinverseCacheLocator in classes:
        return
    # After UserProvidedCacheLocator, so a user's NUMBA_CACHE_DIR still wins.
    position = 1 if classes and classes[0] is caching.UserProvidedCacheLocator else 0
    classes.insert(position, KinverseCacheLocator)


register()
