"""The restart policy shared by every solver method: budgets, restart draws, final reasons.

Private. A solve is a sequence of attempts. Each attempt starts from q0 (the first) or
from a configuration drawn uniformly within the joint limits by a counter-based generator (SplitMix64) keyed on (seed, attempt), so no
generator state is shared between targets or threads and a seed gives the same bits in
every process. The LM kernels draw in the window of the one sampling rule
(:func:`kinverse._validate.sample_within_limits`: [-pi, pi] rad or [-1, 1] m where a joint is
unlimited, a window of width 2 pi or 2 m from a one-sided limit), :func:`draw_within_limits`;
:func:`draw_configuration` takes [-pi, pi] wherever a limit is missing. Attempts go on until one succeeds, the iteration budget
(:func:`budget_reason`), the wall-clock budget or the restart cap; after the last
attempt the reason is that of the best attempt (:func:`final_reason`).

The compiled Levenberg-Marquardt kernels (:mod:`kinverse.solve._lm`) and the off-line CLIK
methods (:mod:`kinverse.solve._clik`) both call these functions, so the two cannot drift
apart. The clock is libc ``clock_gettime`` (monotonic), callable without the GIL.
"""

from __future__ import annotations

import math
import sys

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

# The module, not its names: the kernel cache's stamp follows imported modules (kinverse._numba_cache).
from kinverse import _validate

OPTIONS = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}

#: Reason codes, in the order of :data:`kinverse.solve.REASONS`.
CONVERGED, UNREACHABLE, JOINT_LIMITS, ITERATION_BUDGET, TIME_BUDGET, MAX_JUMP = 0, 1, 2, 3, 4, 5
#: "Go on": returned by :func:`budget_reason` and :func:`final_reason` when nothing ends the solve.
CONTINUE = -1

# CLOCK_MONOTONIC differs between Linux and macOS; resolved once per compilation.
_CLOCK_MONOTONIC = 6 if sys.platform == "darwin" else 1

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)


@intrinsic
def clock_ns(typingctx):  # type: ignore[no-untyped-def]
    """Monotonic clock [ns] from libc ``clock_gettime``, callable without the GIL.

    An intrinsic rather than a ctypes call: it names the symbol instead of embedding
    its address, so the kernels that use it can still be cached.
    """
    sig = types.int64()

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        i64, i32 = ir.IntType(64), ir.IntType(32)
        timespec = ir.LiteralStructType([i64, i64])
        fnty = ir.FunctionType(i32, [i32, timespec.as_pointer()])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "clock_gettime")
        ts = cgutils.alloca_once(builder, timespec)
        builder.call(fn, [ir.Constant(i32, _CLOCK_MONOTONIC), ts])
        sec = builder.load(cgutils.gep_inbounds(builder, ts, 0, 0))
        nsec = builder.load(cgutils.gep_inbounds(builder, ts, 0, 1))
        return builder.add(builder.mul(sec, ir.Constant(i64, 1_000_000_000)), nsec)

    return sig, codegen


@njit(**OPTIONS)
def monotonic_ns():
    """The kernels' monotonic clock [ns], callable from Python (the CLIK methods, tests)."""
    return clock_ns()


@njit(**OPTIONS)
def _mix(x):
    """SplitMix64 finalizer (Steele, Lea and Flood 2014): a counter-based generator."""
    z = x + _GOLDEN
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


@njit(**OPTIONS)
def draw_configuration(seed, attempt, limits, q_out):
    """q_out (n,) uniform within the limits ([-pi, pi] where unlimited), keyed on (seed, attempt)."""
    key = _mix(_mix(seed) ^ np.uint64(attempt))
    for j in range(q_out.shape[0]):
        z = _mix(key + np.uint64(j) * _GOLDEN)
        u = np.float64(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)
        lo = limits[0, j]
        hi = limits[1, j]
        if not (lo > -math.inf):
            lo = -math.pi
        if not (hi < math.inf):
            hi = math.pi
        q_out[j] = lo + u * (hi - lo)


@njit(**OPTIONS)
def draw_within_limits(seed, attempt, limits, prismatic, q_out):
    """q_out (n,) uniform in the sampling window of :func:`kinverse._validate.sampling_window`.

    The one sampling rule of :func:`kinverse._validate.sample_within_limits`: a finite limit
    is kept; a joint without limits is drawn in [-h, h] (h = pi rad revolute, 1 m prismatic),
    one limited on one side only in a window of width 2 h from its finite limit. The draws
    are those of :func:`draw_configuration` (keyed on (seed, attempt)); on joints with two
    finite limits the two give the same bits.
    """
    key = _mix(_mix(seed) ^ np.uint64(attempt))
    for j in range(q_out.shape[0]):
        z = _mix(key + np.uint64(j) * _GOLDEN)
        u = np.float64(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)
        lo = limits[0, j]
        hi = limits[1, j]
        half = _validate.UNLIMITED_PRISMATIC_HALF_RANGE if prismatic[j] else _validate.UNLIMITED_REVOLUTE_HALF_RANGE
        lo_finite = lo > -math.inf
        hi_finite = hi < math.inf
        if not lo_finite:
            lo = hi - 2.0 * half if hi_finite else -half
        if not hi_finite:
            hi = lo + 2.0 * half if lo_finite else half
        q_out[j] = lo + u * (hi - lo)


@njit(**OPTIONS)
def budget_reason(iterations, max_iterations, start_ns, budget_ns):
    """ITERATION_BUDGET or TIME_BUDGET when that budget is spent (checked in this order), else CONTINUE.

    Args: iterations and max_iterations (steps over all attempts), start_ns the clock at
    the start of the solve [ns], budget_ns the wall-clock budget [ns] (inf for none).
    """
    if iterations >= max_iterations:
        return ITERATION_BUDGET
    if clock_ns() - start_ns > budget_ns:
        return TIME_BUDGET
    return CONTINUE


@njit(**OPTIONS)
def final_reason(attempt, max_restarts, outside_limits, best_end):
    """CONTINUE while restarts remain, else why the solve failed.

    Args: attempt the index of the attempt that just ended (0 for q0), max_restarts the cap,
    outside_limits whether any attempt met the tolerances outside the joint limits (the
    target is reachable, only not within them: JOINT_LIMITS), best_end how the attempt
    that came closest ended (UNREACHABLE: stalled; JOINT_LIMITS: stalled against a limit;
    ITERATION_BUDGET: hit its step cap while improving).
    """
    if attempt < max_restarts:
        return CONTINUE
    return JOINT_LIMITS if outside_limits else best_end
