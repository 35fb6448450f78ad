"""A joint path through the PUMA 560's wrist singularity: ``kinverse.solve_path`` versus per-sample solves.

The tool follows a path on which q5 passes through 0 (the wrist singularity: axes 4 and 6
line up). ``solve_path`` follows it step by step from the start configuration and gives a
continuous joint path; solving every sample on its own from random seeds lands on either
wrist branch (and on other arm branches) and jumps. A second path is pushed outwards until
the arm cannot follow it within its limits, and
the breaks say where and why. Figure: the joint paths of both, in the output folder.
"""

import os
import sys
from pathlib import Path

import numpy as np

import kinverse
from kinverse import robots

out = Path(sys.argv[1] if len(sys.argv) > 1 else "example-output")
N = 60 if os.environ.get("KINVERSE_EXAMPLES_QUICK") else 200
puma = robots.load("puma560")
qa = np.array([0.3, -0.6, 0.4, 0.5, 0.4, -0.3])
qb = np.array([0.6, -0.3, 0.2, 0.5, -0.4, -0.3])  # q5: 0.4 -> -0.4
source = qa + np.linspace(0.0, 1.0, N)[:, None] * (qb - qa)
poses = puma.fk(source)

path = kinverse.solve_path(puma, poses, qa)
print(f"solve_path: continuous {path.continuous}, largest step {path.steps.max():.4f} rad, "
      f"largest deviation from the source path {np.abs(path.q - source).max():.1e} rad")
assert path.continuous and path.steps.max() < 0.05

rng = np.random.default_rng(0)
independent = np.array([kinverse.solve(puma, T, rng.uniform(puma.lower, puma.upper), seed=k).q
                        for k, T in enumerate(poses)])
jumps = np.abs(np.diff(independent, axis=0)).max(axis=1)
print(f"per-sample solves from random seeds: {int((jumps > 0.2).sum())} jumps above 0.2 rad, "
      f"largest {jumps.max():.2f} rad")

# The same arm pushed out of reach: a break with its sample, time and reason.
far = np.tile(poses[0], (40, 1, 1))
far[:, 0, 3] += np.linspace(0.0, 1.0, 40)
broken = kinverse.solve_path(puma, far, qa, t=np.linspace(0.0, 2.0, 40))
for b in broken.breaks:
    print(f"break at sample {b.index} (t = {b.time:.2f} s): {b.reason}")

try:
    from kinverse import plotting
except ImportError:
    plotting = None
if plotting is not None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        plt = None
    if plt is not None:
        out.mkdir(parents=True, exist_ok=True)
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.5), sharey=True)
        s = np.arange(N)
        for j in range(6):
            axes[0].plot(s, path.q[:, j], label=f"q{j + 1}")
            axes[1].plot(s, independent[:, j], label=f"q{j + 1}")
        axes[0].set_title("solve_path: continuous through q5 = 0")
        axes[1].set_title("solve per sample, random seeds: jumps")
        for ax in axes:
            ax.set_xlabel("sample")
        axes[0].set_ylabel("joint value [rad]")
        axes[1].legend(loc="upper right", fontsize=7)
        fig.tight_layout()
        fig.savefig(out / "path_through_singularity.png", dpi=110)
        print(f"figure: {out / 'path_through_singularity.png'}")
