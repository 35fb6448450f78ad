"""The compiled path follower: each sample solved from the previous one's solution, within a step bound.

Private, used by :mod:`kinverse.solve.path`. One call runs the samples from ``k0`` on,
so a path of N samples costs one dispatch, not N.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from kinverse.model._layout import coordinate_prismatic
from kinverse.solve._lm import N_STATS, S_REASON, solve_one
from kinverse.solve._restarts import CONVERGED
from kinverse.solve._restarts import OPTIONS as _OPTIONS
from kinverse.solve._steps import jump_box


@njit(**_OPTIONS)
def follow(chain, targets, q_start, k0, limits, jump, task, params, q_out, stats_out):
    """Solve targets[k0:] (N, 4, 4) in order, row k from row k - 1's q (row k0 from q_start (n,)).

    Every row is confined to |q_k - q_{k-1}| <= jump (n,) (the LM solver on the limits
    intersected with that box, its restarts drawn in it, seeded with the row index), so
    consecutive rows never jump; its first attempt starts from 2 q_{k-1} - q_{k-2}. Stops
    at the first row that does not converge.

    Returns:
        The index of that row (its q_out and stats_out hold the closest configuration found
        within the box and why it failed), or -1 when every row converged.
    """
    n = q_start.shape[0]
    ws = (np.empty((4, 4)), np.empty((6, n)), np.empty((n, n)), np.empty((3, 3)), np.empty(6), np.empty(n),
          np.empty(n), np.empty(n), np.empty(2))
    q = np.empty(n)
    best = np.empty(3)
    box = np.empty((2, n))
    prismatic = np.empty(n, dtype=np.bool_)
    coordinate_prismatic(chain, prismatic)
    stats = np.empty(N_STATS)
    guess = np.empty(n)
    for k in range(k0, targets.shape[0]):
        prev = q_start if k == k0 else q_out[k - 1]
        jump_box(prev, jump, limits, box)
        for j in range(n):
            guess[j] = prev[j]
        if k > k0:
            # Predictor-corrector: start from the first-order extrapolation of the path, so
            # that where two branches meet (at a singularity both continuations are near)
            # the solver takes the one that goes on in the same direction.
            prev2 = q_start if k == k0 + 1 else q_out[k - 2]
            for j in range(n):
                guess[j] = min(max(2.0 * prev[j] - prev2[j], box[0, j]), box[1, j])
        solve_one(chain, targets[k], guess, np.uint64(k), box, task, params, q_out[k], stats,
                  prismatic, q, best, ws)
        for i in range(N_STATS):
            stats_out[k, i] = stats[i]
        if stats[S_REASON] != CONVERGED:
            return k
    return -1
