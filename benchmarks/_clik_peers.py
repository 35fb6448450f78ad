"""Peer timings for benchmarks/bench_clik.py, run in the peers' venv; prints JSON.

One step of the robust Jacobian-transpose CLIK law written with each peer's own forward
kinematics and Jacobian (the peers have no such controller): pose, Jacobian, task error,
normalized gains, q_next. Position task on the Panda, tool frame panda_link8.
"""

import json
import sys
import timeit

import numpy as np

urdf = sys.argv[1]
out = {}
q = np.array([0.1, -0.3, 0.2, -1.8, 0.1, 1.6, 0.3])
k, eps, dt = 5.0, 0.01, 1e-3
p_d = np.array([0.4, 0.1, 0.5])

import pinocchio as pin

model = pin.buildModelFromUrdf(urdf)
data = model.createData()
fid = model.getFrameId("panda_link8")


def pin_step(q):
    pin.framesForwardKinematics(model, data, q)
    J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
    e = p_d - data.oMf[fid].translation
    gains = k / np.maximum(np.sqrt((J * J).sum(axis=0)), eps)
    qdot = gains * (J.T @ e)
    return qdot, q + dt * qdot


n = 20000
out["pinocchio"] = min(timeit.repeat(lambda: pin_step(q), number=n, repeat=5)) / n * 1e6
out["pinocchio_version"] = pin.__version__

import roboticstoolbox as rtb

panda = rtb.models.Panda()
ets = panda.ets(end="panda_link8")


def rtb_step(q):
    T = ets.fkine(q).A
    J = ets.jacob0(q)[:3]
    e = p_d - T[:3, 3]
    gains = k / np.maximum(np.sqrt((J * J).sum(axis=0)), eps)
    qdot = gains * (J.T @ e)
    return qdot, q + dt * qdot


out["roboticstoolbox"] = min(timeit.repeat(lambda: rtb_step(q), number=n, repeat=5)) / n * 1e6
out["roboticstoolbox_version"] = rtb.__version__
# Cross-check: the three implementations take the same step.
out["pin_q_next"] = pin_step(q)[1].tolist()
out["rtb_q_next"] = rtb_step(q)[1].tolist()
print(json.dumps(out))
