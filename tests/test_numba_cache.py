"""Kernel caches: a changed dependency of a kernel's module recompiles it, never loads it stale.

numba checks a cached kernel against its own source file only; a kernel also holds the helpers
it inlines or links and the constants it reads from other modules. ``kinverse._numba_cache``
adds the hashes of those modules to the stamp.
"""

from __future__ import annotations

import pathlib

import numba

from kinverse import _numba_cache
from kinverse.solve import _restarts


def _fresh(py_func):
    return numba.njit(cache=True)(py_func)


def test_the_stamp_holds_the_modules_a_kernel_module_names():
    sources = _numba_cache._sources(_restarts.__name__)
    names = {pathlib.Path(p).name for p in sources}
    assert {"_restarts.py", "_validate.py"} <= names  # _restarts reads _validate's sampling constants


def test_a_changed_dependency_invalidates_the_cached_kernel(tmp_path, monkeypatch):
    monkeypatch.setenv("KINVERSE_CACHE_DIR", str(tmp_path))
    py_func = _restarts.final_reason.py_func
    first = _fresh(py_func)
    assert first(0, 0, False, _restarts.UNREACHABLE) == _restarts.UNREACHABLE  # no restarts left: the best end
    assert pathlib.Path(first._cache._cache_path).is_relative_to(tmp_path)
    assert not first.stats.cache_hits and first.stats.cache_misses
    again = _fresh(py_func)
    again(0, 0, False, 1)
    assert again.stats.cache_hits  # same sources: loaded
    real = _numba_cache._file_hash
    own = _restarts.__file__
    # Another module the kernel's module names changes; the kernel's own file does not.
    monkeypatch.setattr(_numba_cache, "_file_hash", lambda path: real(path) if path == own else "edited " + real(path))
    changed = _fresh(py_func)
    changed(0, 0, False, 1)
    assert not changed.stats.cache_hits and changed.stats.cache_misses  # recompiled, not loaded stale
