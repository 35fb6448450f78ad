"""The paper's gain adjustment: plain against singularity-robust Jacobian transpose.

Set 1 of Section 3 (with the geometry kinverse assumes for DEXTER, docs/paper.md): the
rail q1 is locked, and the tool follows a horizontal line 0.15 m from the shoulder axis q2,
where the column j2 shrinks to ||j2|| = 0.15 m. With constant gains (Fig. 2.1) joint 2 lags
and the error grows; with k_i / max(||j_i||, eps) (Eq. 2.3) it stays small (Fig. 3.2).

Run: python examples/gain_adjustment.py [OUTPUT_FOLDER]     (writes gain_adjustment.png)
Set KINVERSE_EXAMPLES_QUICK=1 for a shorter line.
"""

import os
import pathlib
import sys

import numpy as np

import kinverse
from kinverse import robots, trajectories

quick = os.environ.get("KINVERSE_EXAMPLES_QUICK") == "1"
out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "example-output")

arm = robots.load("dexter").lock({"q1_rail": 0.0})  # q2 waist, q3 shoulder, q4 elbow
half = 0.2 if quick else 0.4  # [m]
start, end = np.array([-half, 0.15, 0.2]), np.array([half, 0.15, 0.2])
dt = 1e-3  # sampling time T [s]
line = trajectories.line(start, end, duration=2 * half / 0.1, dt=dt, profile="linear")  # 0.1 m/s

# Start on the line: the off-line use of the same loop (converge to a constant target).
T0 = np.eye(4)
T0[:3, 3] = start
q0 = kinverse.converge(arm, T0, [0.0, 0.5, -1.0], kinverse.DampedLeastSquares(0.5, damping=1e-2)).q[-1]

k, eps = 50.0, 0.02  # gain [1/s] and the column-norm threshold [m]
runs = {
    "plain transpose (K = kI)": kinverse.JacobianTranspose(k),
    "robust transpose (k / max(||j_i||, eps))": kinverse.JacobianTranspose(k, robust=True, threshold=eps),
}
results = {name: kinverse.track(arm, line, q0, controller, dt=dt) for name, controller in runs.items()}
for name, result in results.items():
    peak = result.error_norm.max()
    rate = np.abs(result.qdot[:, 0]).max()
    print(f"{name:42s} peak error {peak * 1e3:7.2f} mm, peak |q2dot| {rate:.3f} rad/s")
plain, robust = (r.error_norm.max() for r in results.values())
print(f"the gain adjustment lowers the peak error {plain / robust:.1f}x")
assert robust < plain

try:
    from matplotlib.figure import Figure

    from kinverse import plotting
except ImportError:  # matplotlib is the optional 'plot' extra
    sys.exit(0)
fig = Figure(figsize=(10, 4), layout="constrained")
error_ax, rate_ax = fig.subplots(1, 2)
for name, result in results.items():
    plotting.plot_tracking_error(result.t, result.error_norm * 1e3, ax=error_ax, label=name, unit="mm")
    plotting.plot_series(result.t, result.qdot[:, 0], ax=rate_ax, labels=[name],
                         ylabel="shoulder rate q2dot [rad/s]")
error_ax.set_title("Fig. 3.2a: tool position error")
rate_ax.set_title("Fig. 3.2b: q2 rate")
out.mkdir(parents=True, exist_ok=True)
print("wrote", plotting.save_figure(fig, out / "gain_adjustment.png"))
