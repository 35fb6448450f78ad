"""Reachability maps on a real dask.distributed cluster (two worker processes) and on Dask's
local process scheduler: same maps as in one process, a worker killed mid-run, resume."""

from __future__ import annotations

import logging
import os
import signal
import threading
import time

import numpy as np
import pytest
import zarr
from distributed import Client, LocalCluster

from kinverse import robots
from kinverse.reach import reachability

BOX = [[0.2, -0.3, 0.2], [0.7, 0.3, 0.7]]
# 27 voxels x 6 orientations in 6 chunks: small, but each chunk is real work.
SMALL = {"region": BOX, "voxel": 0.2, "orientations": 6, "chunk_voxels": 5}
# Longer chunks (~0.3-0.5 s: a box at the edge of the workspace, inside the sure-reach
# sphere but mostly out of reach, where problems spend their whole budget) so that a
# worker can be caught in the middle of one.
LONG = {"region": [[0.7, -0.25, 0.15], [0.95, 0.25, 0.55]], "voxel": 0.05, "orientations": 8, "chunk_voxels": 100,
            "max_restarts": 30}


def _same(a, b) -> None:
    assert np.array_equal(a.count, b.count)
    assert np.array_equal(a.manipulability, b.manipulability)
    assert np.array_equal(a.joint_margin, b.joint_margin)


@pytest.fixture(scope="module")
def panda():
    return robots.load("panda")


@pytest.fixture(scope="module")
def reference(panda):
    # Computed first, in this process, so that the compiled kernels are cached on disk
    # before the workers start and load them.
    return {name: reachability(panda, **kw, scheduler="in-process") for name, kw in
            (("small", SMALL), ("long", LONG))}


@pytest.fixture(scope="module")
def cluster(reference):
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.ERROR) as c:
        yield c


def test_cluster_map_equals_in_process(panda, reference, cluster):
    m = reachability(panda, **SMALL, scheduler=cluster.scheduler_address)
    assert m.scheduler.startswith("dask.distributed tcp://")
    assert m.chunks_computed == m.chunks == 6
    _same(m, reference["small"])
    with Client(cluster.scheduler_address) as client:
        # every worker took part: each ran in its own process
        assert len(set(client.run(os.getpid).values())) == 2
        _same(reachability(panda, **SMALL, scheduler=client), reference["small"])


def test_cluster_resume_computes_only_missing(tmp_path, panda, reference, cluster):
    path = str(tmp_path / "cluster.zarr")
    reachability(panda, **SMALL, scheduler="in-process", store=path)
    g = zarr.open_group(path, mode="r+")
    g["done"][0] = g["done"][5] = False
    g["manipulability"][:] = 0.0  # stale data in forgotten chunks must not survive; the rest is read back
    g["manipulability"][5:25] = reference["small"].manipulability.ravel()[5:25]
    m = reachability(panda, **SMALL, scheduler=cluster.scheduler_address, store=path)
    assert m.chunks_computed == 2
    _same(m, reference["small"])


def test_worker_killed_mid_run(panda, reference, cluster):
    """SIGKILL a worker while it runs a chunk: the scheduler reruns its chunk elsewhere."""
    killed: dict[str, int] = {}

    def kill_a_busy_worker() -> None:
        with Client(cluster.scheduler_address) as client:
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline:
                busy = {w: keys for w, keys in client.processing().items()
                        if any("kinverse-reach" in str(k) for k in keys)}
                if busy:
                    worker = min(busy)
                    pid = client.run(os.getpid, workers=[worker])[worker]
                    time.sleep(0.1)  # inside the chunk, not at its start
                    os.kill(pid, signal.SIGKILL)
                    killed[worker] = pid
                    return
                time.sleep(0.02)

    killer = threading.Thread(target=kill_a_busy_worker)
    killer.start()
    m = reachability(panda, **LONG, scheduler=cluster.scheduler_address)
    killer.join()
    assert killed, "no worker was caught running a chunk"
    _same(m, reference["long"])
    with Client(cluster.scheduler_address) as client:
        # the nanny restarts the killed worker; wait for it so the next test has two
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            pids = list(client.run(os.getpid, on_error="ignore").values())
            if len(pids) == 2 and next(iter(killed.values())) not in pids:
                break
            time.sleep(0.1)
        assert len(pids) == 2 and next(iter(killed.values())) not in pids


def test_dask_local_processes_equal_in_process(panda, reference):
    m = reachability(panda, **SMALL, scheduler="processes", workers=2)
    assert m.scheduler == "processes"
    _same(m, reference["small"])
