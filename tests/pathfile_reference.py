"""The per-sample loops path files took before they were vectorized: the references the tests
hold the vectorized code to (``test_pathfile.py``, ``test_trajectories.py``) and the "before"
that ``benchmarks/bench_pathfile.py`` times beside it."""

from __future__ import annotations

import numpy as np

from kinverse.transforms import so3_exp, so3_log


def resample_per_sample(t, poses, dt):
    """``pathfile.resample`` as a loop: one so3_exp per output sample, one so3_log per segment."""
    span = float(t[-1] - t[0])
    count = int(np.floor(span / dt + 1e-9)) + 1
    times = t[0] + dt * np.arange(count)
    if times[-1] < t[-1] - 1e-9 * max(1.0, span):
        times = np.append(times, t[-1])
    out = np.tile(np.eye(4), (times.size, 1, 1))
    for axis in range(3):
        out[:, axis, 3] = np.interp(times, t, poses[:, axis, 3])
    segment = np.clip(np.searchsorted(t, times, side="right") - 1, 0, t.size - 2)
    s = (times - t[segment]) / (t[segment + 1] - t[segment])
    logs = [so3_log(poses[k, :3, :3].T @ poses[k + 1, :3, :3]) for k in range(t.size - 1)]
    for i, (k, sk) in enumerate(zip(segment, s)):
        out[i, :3, :3] = poses[k, :3, :3] @ so3_exp(sk * logs[k])
    return times - t[0], out


def rotation_rates_per_sample(t, R):
    """``trajectories.sampled``'s angular rates (N, 3) [rad/s] as a loop: one so3_log per sample."""
    N = t.size
    w = np.zeros((N, 3))
    for k in range(N):
        a, b = max(k - 1, 0), min(k + 1, N - 1)
        w[k] = so3_log(R[b] @ R[a].T) / (t[b] - t[a])
    return w
