"""Two-stage CLIK for arms with a spherical wrist (placeholder until the law lands)."""

from __future__ import annotations

from numba import njit

CODE = 4


@njit(cache=True, nogil=True)
def step(p, T_d, T, twist, J, qdot, applied):
    return False
