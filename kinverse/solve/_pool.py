"""The batch helpers every batch solver shares: the thread pool's shape and the per-target seeds.

Private, used by :func:`kinverse.solve_batch` and :func:`kinverse.solve.multi.solve_frames_batch`, so
the two follow one rule (a module of its own: ``multi`` cannot import ``batch``, which dispatches to it).
"""

from __future__ import annotations

import os

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse.exceptions import SolverError
from kinverse.solve._checks import check_seed

__all__ = ["batch_seeds", "pool_shape"]


def pool_shape(workers: int | None, chunk_size: int | None, N: int) -> tuple[int, int]:
    """(workers, chunk_size) checked, with their defaults."""
    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise SolverError(f"workers must be a positive integer, got {workers!r}")
    if chunk_size is None:
        chunk_size = max(1, min(1024, -(-N // (4 * int(workers)))))
    elif isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer)) or chunk_size < 1:
        raise SolverError(f"chunk_size must be a positive integer, got {chunk_size!r}")
    return int(workers), int(chunk_size)


def batch_seeds(seeds: ArrayLike | None, seed: int, N: int) -> NDArray[np.uint64]:
    if seeds is None:
        base = int(check_seed(seed))
        if base + N > 2**64:
            raise SolverError(f"seed + N must stay below 2**64, got seed {seed} and N {N}")
        return np.arange(N, dtype=np.uint64) + np.uint64(base)
    try:
        arr = np.asarray(seeds)
    except (TypeError, ValueError):
        raise SolverError(f"seeds must be N = {N} non-negative integers, got {type(seeds).__name__}") from None
    if arr.shape != (N,) or not (np.issubdtype(arr.dtype, np.integer) or arr.dtype == object):
        raise SolverError(f"seeds must be N = {N} integers, got shape {arr.shape} and dtype {arr.dtype}")
    if np.issubdtype(arr.dtype, np.signedinteger) and (arr < 0).any():
        raise SolverError("seeds must be non-negative integers")
    if arr.dtype == object:
        return np.array([check_seed(s, "seeds[i]") for s in arr], dtype=np.uint64)
    return np.ascontiguousarray(arr.astype(np.uint64))
