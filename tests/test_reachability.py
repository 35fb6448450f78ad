"""Reachability maps: grid, orientation sets, maps against closed forms and the solver, the store, bad input.

The tests with a real ``dask.distributed`` cluster are in test_reachability_cluster.py.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
import zarr
from helpers import random_q
from hypothesis import given, settings
from hypothesis import strategies as st

import kinverse
from kinverse import cli, robots
from kinverse.clik.tasks import Task
from kinverse.exceptions import InputError, MissingDependencyError, SolverError
from kinverse.plotting.reach import plot_points, plot_slice
from kinverse.reach import (
    MAX_PROBLEMS,
    Grid,
    ReachabilityMap,
    reach_region,
    reachability,
    so3_grid,
    sphere_grid,
    sure_reach,
)
from kinverse.reach.engine import joint_margin
from kinverse.reach.orientations import rotation_with_axis as _rotation_with_axis
from kinverse.solve import solve_batch


def _same(a: ReachabilityMap, b: ReachabilityMap) -> None:
    assert a.grid.shape == b.grid.shape and np.array_equal(a.grid.lower, b.grid.lower)
    assert np.array_equal(a.count, b.count)
    assert np.array_equal(a.manipulability, b.manipulability)
    assert np.array_equal(a.joint_margin, b.joint_margin)
    assert np.array_equal(a.rotations, b.rotations)


PANDA_BOX = [[0.2, -0.3, 0.2], [0.7, 0.3, 0.7]]


@pytest.fixture(scope="module")
def panda():
    return robots.load("panda")


@pytest.fixture(scope="module")
def panda_map(panda):
    return reachability(panda, region=PANDA_BOX, voxel=0.2, orientations=6, scheduler="in-process",
                        chunk_voxels=5)


# ---------------------------------------------------------------------- orientations
def test_so3_grid_is_rotations_and_haar_like():
    R = so3_grid(2000)
    assert R.shape == (2000, 3, 3)
    assert np.allclose(R @ np.swapaxes(R, 1, 2), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(R), 1.0)
    assert np.array_equal(R, so3_grid(2000))  # deterministic
    # Haar measure: E[R] = 0 and the rotation angle has density (1 - cos t) / pi on [0, pi],
    # whose mean is pi/2 + 2/pi and whose CDF is (t - sin t) / pi.
    assert np.abs(R.mean(axis=0)).max() < 0.02
    angle = np.arccos(np.clip((np.trace(R, axis1=1, axis2=2) - 1) / 2, -1, 1))
    assert angle.mean() == pytest.approx(math.pi / 2 + 2 / math.pi, abs=0.01)
    for t in (0.5, 1.5, 2.5):
        assert np.mean(angle < t) == pytest.approx((t - math.sin(t)) / math.pi, abs=0.01)


def test_so3_grid_small_counts_are_distinct():
    R = so3_grid(8)
    gaps = [np.linalg.norm(R[i] - R[j]) for i in range(8) for j in range(i)]
    assert min(gaps) > 0.5


def test_sphere_grid_uniform():
    d = sphere_grid(1000)
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0)
    assert np.abs(d.mean(axis=0)).max() < 0.01
    # Archimedes: a uniform z on [-1, 1] is uniform area on the sphere.
    assert np.mean(d[:, 2] > 0.5) == pytest.approx(0.25, abs=0.01)


@pytest.mark.parametrize("count", [0, -1, 1.5, True, "3"])
def test_orientation_counts_refused(count):
    with pytest.raises(InputError, match="positive integer"):
        so3_grid(count)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(lambda v: np.linalg.norm(v) > 1e-3),
       st.sampled_from([0, 1, 2]))
def test_rotation_with_axis(direction, axis):
    d = np.array(direction) / np.linalg.norm(direction)
    R = _rotation_with_axis(np.array(direction), axis)
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    assert np.allclose(R[:, axis], d)


# ---------------------------------------------------------------------- grid and region
@settings(max_examples=80, deadline=None)
@given(st.lists(st.floats(-3, 3), min_size=3, max_size=3), st.lists(st.floats(0, 2), min_size=3, max_size=3),
       st.floats(0.05, 1.0))
def test_grid_covers_region(lower, extent, voxel):
    box = np.array([lower, np.add(lower, extent)])
    g = Grid.cover(box, voxel)
    assert np.all(g.lower <= box[0] + 1e-12) and np.all(g.upper >= box[1] - 1e-12)
    # minimal: one voxel fewer would not cover an axis of positive extent
    e = box[1] - box[0]
    assert np.all((np.array(g.shape) - 1) * voxel < e + 1e-9 * (1 + e) + (e == 0))
    c = g.centers()
    assert c.shape == (g.size, 3)
    assert np.allclose(c.mean(axis=0), box.mean(axis=0))  # centred on the region


def test_grid_flat_order_is_c_order():
    g = Grid([0.0, 0.0, 0.0], 1.0, (2, 3, 4))
    c = g.centers().reshape(2, 3, 4, 3)
    assert np.array_equal(c[1, 2, 3], [1.5, 2.5, 3.5])
    assert np.array_equal(g.centers(5, 6)[0], c.reshape(-1, 3)[5])


def test_grid_with_no_cells_refused():
    with pytest.raises(InputError, match="no cells"):
        Grid([0, 0, 0], 0.1, (4, 0, 4))


@pytest.mark.parametrize("region, voxel, match", [
    ([[0, 0, 0], [1, -1, 1]], 0.1, "empty"),
    ([[0, 0, 0]], 0.1, "shape"),
    ([[0, 0, np.nan], [1, 1, 1]], 0.1, "finite"),
    ([[0, 0, 0], [1, 1, 1]], 0.0, "positive"),
    ([[0, 0, 0], [1, 1, 1]], -1.0, "positive"),
    ([[0, 0, 0], [1, 1, 1]], "big", "positive"),
])
def test_bad_regions(region, voxel, match):
    with pytest.raises(InputError, match=match):
        Grid.cover(region, voxel)


def test_reach_region_contains_fresh_samples(robot, rng):
    box = reach_region(robot)
    p = robot.fk(random_q(robot, rng, 3000))[:, :3, 3]
    inside = np.all((p >= box[0] - 1e-9) & (p <= box[1] + 1e-9), axis=1)
    assert inside.mean() == 1.0


def test_sure_reach_holds(robot, rng):
    centre, L = sure_reach(robot)
    p = robot.fk(random_q(robot, rng, 3000))[:, :3, 3]
    assert np.linalg.norm(p - centre, axis=1).max() <= L + 1e-12


def test_voxels_beyond_sure_reach_are_unreachable_by_the_solver(panda):
    """The skipped voxels are exactly those the solver cannot reach either."""
    m = reachability(panda, region=[[0.5, -0.2, 0.3], [1.3, 0.2, 0.7]], voxel=0.2, orientations=3,
                     scheduler="in-process")
    centre, L = sure_reach(panda)
    far = np.linalg.norm(m.grid.centers() - centre, axis=1) > L
    assert 0 < far.sum() < far.size and m.summary()["voxels_outside_sure_reach"] == far.sum()
    assert np.all(m.count.ravel()[far] == 0)
    T = np.tile(np.eye(4), (3 * int(far.sum()), 1, 1))
    T[:, :3, :3] = np.tile(m.rotations, (int(far.sum()), 1, 1))
    T[:, :3, 3] = np.repeat(m.grid.centers()[far], 3, axis=0)
    # the position alone is out of reach, whatever the orientation
    assert not solve_batch(panda, T[:, :3, 3], max_restarts=10, max_iterations=1000).success.any()
    assert not solve_batch(panda, T, max_restarts=3, max_iterations=300).success.any()


def test_reach_region_planar_is_flat():
    box = reach_region(robots.load("planar2r"))
    assert box[0, 2] == box[1, 2] == 0.0
    assert np.allclose(box[:, :2], [[-2, -2], [2, 2]])  # clipped to the sure bound l1 + l2


# ---------------------------------------------------------------------- maps
def test_planar2r_position_map_matches_closed_form():
    """Two unit links: a point is reachable iff |p| <= 2, and w = l1 l2 |sin q2|
    with cos q2 = (|p|^2 - 2) / 2 (x, y rows; the z row is not moved)."""
    m = reachability(robots.load("planar2r"), mode="position", voxel=0.25, scheduler="in-process")
    assert m.grid.shape == (16, 16, 1)
    r = np.linalg.norm(m.centers[..., :2], axis=-1)
    clear = np.abs(r - 2.0) > 1e-3
    assert np.array_equal((m.count == 1)[clear], (r <= 2.0)[clear])
    assert m.settings["manipulability_rows"] == [0, 1]
    hit = m.count == 1
    c2 = (r[hit] ** 2 - 2) / 2
    assert np.allclose(m.manipulability[hit], np.sqrt(1 - c2 ** 2), atol=1e-5)
    # the elbow joint alone bounds the margin: (pi - |q2|) / (2 pi)
    assert np.all(m.joint_margin[hit] <= (math.pi - np.arccos(c2)) / (2 * math.pi) + 1e-6)
    assert np.all(m.manipulability[~hit] == 0) and np.all(m.joint_margin[~hit] == 0)


def test_voxel_equals_solver_on_its_targets(panda, panda_map):
    """Problem (v, k) is the target (R_k, c_v) solved with seed seed + v K + k."""
    m = panda_map
    K = m.orientations
    flat = m.count.ravel()
    R = so3_grid(K)
    for v in (int(np.argmax(flat)), int(np.argmin(flat)), m.grid.size // 2):
        c = m.grid.centers(v, v + 1)[0]
        T = np.tile(np.eye(4), (K, 1, 1))
        T[:, :3, :3] = R
        T[:, :3, 3] = c
        res = solve_batch(panda, T, task=Task.pose(), seeds=np.arange(v * K, (v + 1) * K), max_restarts=30)
        assert flat[v] == res.success.sum()
        if res.success.any():
            q = res.q[res.success]
            w = np.prod(np.linalg.svd(panda.jacobian(q), compute_uv=False), axis=-1)
            assert m.manipulability.ravel()[v] == pytest.approx(w.max(), rel=1e-12)


def test_maps_are_independent_of_chunking_and_engine(panda, panda_map):
    kwargs = {"region": PANDA_BOX, "voxel": 0.2, "orientations": 6}
    assert panda_map.chunks == 6  # 27 voxels in chunks of 5
    _same(panda_map, reachability(panda, **kwargs, scheduler="in-process", chunk_voxels=27, workers=1))
    _same(panda_map, reachability(panda, **kwargs, scheduler="threads", workers=2, chunk_voxels=5))
    assert 0 < panda_map.count.sum() < panda_map.count.size * 6  # neither trivial


def test_joint_margin_by_definition(panda, rng):
    q = random_q(panda, rng, 50)
    expected = [min(min(qi - lo, hi - qi) / (hi - lo) for qi, lo, hi in zip(row, panda.lower, panda.upper))
                for row in q]
    assert np.allclose(joint_margin(panda, q), expected)
    ur5 = robots.load("ur5")
    assert np.all(joint_margin(ur5, random_q(ur5, rng, 5)) <= 0.5)


def test_map_values_in_range(panda_map):
    m = panda_map
    assert m.count.dtype.kind == "i" and m.count.min() >= 0 and m.count.max() <= m.orientations
    assert np.all((m.reached >= 0) & (m.reached <= 1))
    assert np.all((m.joint_margin >= 0) & (m.joint_margin <= 0.5))
    assert np.all(np.isfinite(m.manipulability)) and np.all(m.manipulability >= 0)
    assert np.all((m.count > 0) == (m.manipulability > 0))
    with pytest.raises(ValueError):
        m.count[0, 0, 0] = 1  # read-only


def test_axis_mode_fixed_and_sphere(panda):
    down = reachability(panda, region=PANDA_BOX, voxel=0.25, mode="axis", scheduler="in-process")
    assert down.orientations == 1 and np.allclose(down.rotations[0][:, 2], [0, 0, -1])
    assert down.count.max() == 1 and down.count.sum() > 0
    side = reachability(panda, region=PANDA_BOX, voxel=0.25, mode="axis", approach=(1, 0, 0), axis="x",
                        scheduler="in-process")
    assert np.allclose(side.rotations[0][:, 0], [1, 0, 0])
    sphere = reachability(panda, region=PANDA_BOX, voxel=0.25, mode="axis", orientations=5, scheduler="in-process")
    assert np.allclose(sphere.rotations[:, :, 2], sphere_grid(5))
    # the solver on one voxel with the position-and-axis task, by the seed rule
    v = int(np.argmax(sphere.count.ravel()))
    T = np.tile(np.eye(4), (5, 1, 1))
    T[:, :3, :3] = sphere.rotations
    T[:, :3, 3] = sphere.grid.centers(v, v + 1)[0]
    res = solve_batch(panda, T, task=Task.position_and_axis("z"), seeds=np.arange(5 * v, 5 * v + 5),
                      max_restarts=30)
    assert sphere.count.ravel()[v] == res.success.sum()


def test_without_dask_runs_in_process(monkeypatch, panda, panda_map):
    monkeypatch.setitem(sys.modules, "dask", None)
    m = reachability(panda, region=PANDA_BOX, voxel=0.2, orientations=6, chunk_voxels=5)
    assert m.scheduler == "in-process"
    _same(m, panda_map)
    with pytest.raises(MissingDependencyError, match=r"kinverse\[reach\]"):
        reachability(panda, region=PANDA_BOX, voxel=0.2, scheduler="threads")


# ---------------------------------------------------------------------- store and resume
def test_store_resume_and_refusals(tmp_path, panda, panda_map):
    path = str(tmp_path / "panda.zarr")
    kwargs = {"region": PANDA_BOX, "voxel": 0.2, "orientations": 6, "chunk_voxels": 5, "scheduler": "in-process"}
    first = reachability(panda, **kwargs, store=path)
    assert first.chunks_computed == 6
    _same(first, panda_map)
    again = reachability(panda, **kwargs, store=path)
    assert again.chunks_computed == 0
    _same(again, panda_map)
    # Forget two chunks, as if the run had stopped before they were written: only they run again.
    g = zarr.open_group(path, mode="r+")
    g["done"][1] = False
    g["done"][4] = False
    g["count"][5:10] = 0
    resumed = reachability(panda, **kwargs, store=path)
    assert resumed.chunks_computed == 2
    _same(resumed, panda_map)
    meta = dict(zarr.open_group(path, mode="r").attrs)["kinverse_reach"]
    assert meta["robot"]["name"] == "panda" and meta["grid"]["shape"] == [3, 3, 3]
    assert meta["solver"]["max_restarts"] == 30
    for change, key in (({"voxel": 0.25}, "grid"), ({"orientations": 7}, "orientations"),
                        ({"max_restarts": 3}, "solver"), ({"chunk_voxels": 4}, "chunk_voxels"),
                        ({"seed": 1}, "solver")):
        with pytest.raises(InputError, match=f"another {key}"):
            reachability(panda, **{**kwargs, **change}, store=path)
    with pytest.raises(InputError, match="another robot"):
        reachability(panda.lock({0: 0.1}), **{k: v for k, v in kwargs.items()}, store=path)
    replaced = reachability(panda, **{**kwargs, "max_restarts": 3}, store=path, overwrite=True)
    assert replaced.chunks_computed == 6


def test_store_refuses_foreign_paths(tmp_path, panda):
    other = tmp_path / "notes"
    other.mkdir()
    (other / "keep.txt").write_text("mine")
    for overwrite in (False, True):
        with pytest.raises(InputError, match="not a"):
            reachability(panda, region=PANDA_BOX, voxel=0.3, orientations=2, scheduler="in-process",
                         store=str(other), overwrite=overwrite)
    assert (other / "keep.txt").read_text() == "mine"


INTERRUPTED = textwrap.dedent("""
    from kinverse import robots, reachability
    reachability(robots.load("panda"), region={box}, voxel=0.1, orientations=8, chunk_voxels=6,
                 scheduler={scheduler!r}, workers={workers}, store={path!r})
""")


@pytest.mark.parametrize("scheduler, workers", [("in-process", 1), ("threads", 2)])
def test_interrupted_run_resumes_only_missing_chunks(tmp_path, panda, scheduler, workers):
    """A run killed (SIGKILL) in the middle keeps what it stored; the rerun computes only the rest."""
    path = str(tmp_path / "killed.zarr")
    root = os.path.dirname(os.path.dirname(kinverse.__file__))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([root, os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen([sys.executable, "-c", INTERRUPTED.format(box=PANDA_BOX, path=path, scheduler=scheduler,
                                                                           workers=workers)], env=env)
    try:
        deadline = time.monotonic() + 60
        done = 0
        while done < 3 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
            try:
                done = int(zarr.open_group(path, mode="r")["done"][:].sum())
            except Exception:  # noqa: BLE001  # the store is still being created
                done = 0
        assert proc.poll() is None, "the run ended before it could be interrupted"
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    stored = int(zarr.open_group(path, mode="r")["done"][:].sum())
    kwargs = {"region": PANDA_BOX, "voxel": 0.1, "orientations": 8, "chunk_voxels": 6, "scheduler": "in-process"}
    resumed = reachability(panda, **kwargs, store=path)
    assert 3 <= stored < resumed.chunks
    assert resumed.chunks_computed == resumed.chunks - stored
    _same(resumed, reachability(panda, **kwargs))


# ---------------------------------------------------------------------- bad input
def test_too_many_problems_refused_before_work(panda):
    start = time.perf_counter()
    with pytest.raises(InputError, match=f"limit of {MAX_PROBLEMS}.*force"):
        reachability(panda, voxel=0.005, scheduler="in-process")
    assert time.perf_counter() - start < 5


@pytest.mark.parametrize("kwargs, error, match", [
    ({"mode": "wrist"}, SolverError, r"valid modes are \['pose', 'axis', 'position'\]"),
    ({"scheduler": "gpu"}, SolverError, "valid schedulers are"),
    ({"scheduler": 3}, SolverError, "scheduler must be"),
    ({"axis": "w", "mode": "axis"}, SolverError, "axis must be one of"),
    ({"method": "newton"}, SolverError, "valid methods"),
    ({"max_restarts": -1}, SolverError, "max_restarts"),
    ({"position_tolerance": 0.0}, SolverError, "position_tolerance"),
    ({"workers": 0}, SolverError, "workers"),
    ({"chunk_voxels": 0}, SolverError, "chunk_voxels"),
    ({"seed": -2}, SolverError, "seed"),
    ({"orientations": 0}, InputError, "positive integer"),
    ({"mode": "position", "orientations": 4}, InputError, "one problem per voxel"),
    ({"approach": (0, 0, 1)}, InputError, "axis"),
    ({"mode": "axis", "approach": (0, 0, 0)}, InputError, "non-zero"),
    ({"mode": "axis", "approach": (0, 0, 1), "orientations": 3}, InputError, "not both"),
    ({"region": [[0, 0, 0], [0, 0, 0]], "voxel": None}, InputError, "zero extent"),
    ({"scheduler": "tcp://127.0.0.1:1", "workers": 2}, SolverError, "local schedulers only"),
])
def test_bad_options(panda, kwargs, error, match):
    kwargs = {"region": PANDA_BOX, "voxel": 0.3, **kwargs}
    with pytest.raises(error, match=match):
        reachability(panda, **kwargs)


def test_scheduler_that_does_not_answer(panda):
    start = time.perf_counter()
    with pytest.raises(InputError, match=r"no Dask scheduler answers at 'tcp://127.0.0.1:9' within 1 s"):
        reachability(panda, region=PANDA_BOX, voxel=0.3, scheduler="tcp://127.0.0.1:9", connect_timeout=1.0)
    assert time.perf_counter() - start < 10


def test_something_that_is_not_a_scheduler(panda):
    """A port that accepts the connection and says nothing a scheduler would."""
    import socket
    import threading

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen()
    port = server.getsockname()[1]

    def answer() -> None:
        for _ in range(10):
            try:
                conn, _ = server.accept()
            except OSError:
                return
            conn.sendall(b"HTTP/1.0 200 OK\r\n\r\nhello")
            conn.close()

    threading.Thread(target=answer, daemon=True).start()
    start = time.perf_counter()
    try:
        with pytest.raises(InputError, match=f"no Dask scheduler answers at 'tcp://127.0.0.1:{port}'"):
            reachability(panda, region=PANDA_BOX, voxel=0.3, scheduler=f"tcp://127.0.0.1:{port}",
                         connect_timeout=1.0)
    finally:
        server.close()
    assert time.perf_counter() - start < 10


def test_unknown_quantity(panda_map):
    with pytest.raises(InputError, match="valid quantities"):
        panda_map.quantity("speed")


# ---------------------------------------------------------------------- pictures, CLI, API
def test_plots(panda_map):
    image = plot_slice(panda_map, "y", 1, quantity="manipulability")
    assert np.array_equal(image.get_array(), panda_map.manipulability[:, 1, :].T)
    points = plot_points(panda_map)
    assert len(points.get_offsets()) == int((panda_map.count > 0).sum())
    with pytest.raises(InputError, match="slice index"):
        plot_slice(panda_map, "z", 3)
    assert image.figure is not points.figure  # each call draws its own figure


def test_cli_reach(tmp_path, capsys):
    store = str(tmp_path / "cli.zarr")
    argv = ["reach", "planar2r", "--mode", "position", "--voxel", "0.25", "--scheduler", "in-process",
            "--store", store, "--json"]
    assert cli.main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["voxels"] == 256 and summary["chunks_computed"] == summary["chunks"] == 1
    direct = reachability(robots.load("planar2r"), mode="position", voxel=0.25, scheduler="in-process")
    assert summary["reached_problems"] == int(direct.count.sum())
    assert cli.main(argv) == 0
    assert json.loads(capsys.readouterr().out)["chunks_computed"] == 0
    assert cli.main(["reach", "planar2r", "--mode", "position", "--voxel", "0.25", "--scheduler", "in-process",
                     "--plot", str(tmp_path / "pics")]) == 0
    assert "reached:" in capsys.readouterr().out
    assert (tmp_path / "pics" / "reach_slice.png").stat().st_size > 1000
    assert cli.main(["reach", "planar2r", "--mode", "wrist"]) == 2
    assert "valid modes" in capsys.readouterr().err
    assert cli.main(["reach", "planar2r", "--colour", "red"]) == 2
    assert "unrecognized arguments" in capsys.readouterr().err


def test_cli_help_follows_the_conventions(capsys):
    assert cli.main(["reach", "--help"]) == 0
    out = capsys.readouterr().out
    assert "example" in out and "kinverse reach" in out and "--json" in out and "--debug" in out
    assert "reach" in cli.build_parser().format_help()


def test_public_api():
    assert kinverse.reachability is reachability
    assert "reachability" in kinverse.__all__ and "ReachabilityMap" in kinverse.__all__
    assert kinverse.ReachabilityMap is ReachabilityMap


def test_progress_bar_over_chunks(panda, capsys):
    reachability(panda, region=PANDA_BOX, voxel=0.2, orientations=6, chunk_voxels=5, scheduler="in-process",
                 show_progress=True)
    err = capsys.readouterr().err
    assert "reach chunks" in err and "6/6" in err and err.endswith("\n")


def test_open_a_finished_store(tmp_path, panda, panda_map):
    path = str(tmp_path / "open.zarr")
    with pytest.raises(InputError, match="not a kinverse"):
        ReachabilityMap.open(path)
    reachability(panda, region=PANDA_BOX, voxel=0.2, orientations=6, chunk_voxels=5, scheduler="in-process",
                 store=path)
    opened = ReachabilityMap.open(path)
    _same(opened, panda_map)
    assert opened.robot == "panda" and opened.mode == "pose" and opened.chunks == 6
    zarr.open_group(path, mode="r+")["done"][2] = False
    with pytest.raises(InputError, match="incomplete: 1 of 6 chunks missing"):
        ReachabilityMap.open(path)


def test_region_and_sure_reach_check_their_arguments():
    robot = robots.load("ur5")
    with pytest.raises(InputError, match=r"samples \(configurations drawn\) must be an integer >= 1, got 0"):
        reach_region(robot, 0)
    with pytest.raises(InputError, match="robot must be a kinverse Robot, got str"):
        sure_reach("ur5")
    with pytest.raises(InputError, match="robot must be a kinverse Robot, got NoneType"):
        reach_region(None)


def test_a_map_and_its_plots_name_arguments_of_the_wrong_kind():
    rmap = reachability(robots.load("planar2r"), voxel=0.5, mode="position", show_progress=False)
    with pytest.raises(InputError, match="unknown map quantity"):
        rmap.quantity(np.zeros(2))
    for bad in (None, 5, np.zeros(2)):
        with pytest.raises(InputError, match="store must be the path of a kinverse reachability store"):
            ReachabilityMap.open(bad)
    pytest.importorskip("matplotlib")
    for plot in (plot_points, plot_slice):
        with pytest.raises(InputError, match=r"result must be a kinverse.ReachabilityMap, got NoneType"):
            plot(None)
