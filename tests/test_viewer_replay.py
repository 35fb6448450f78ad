"""Replays of `kinverse track` and `kinverse paper` folders, and the reachability overlay."""

from __future__ import annotations

import json
import pathlib
import threading

import numpy as np
import pytest

import kinverse
from kinverse import paper, robots
from kinverse.cli import main
from kinverse.exceptions import InputError
from kinverse.viewer import replay, serve
from kinverse.viewer.overlay import VIRIDIS, colors
from kinverse.viewer.replay import read_paper_folder, read_track_folder

pytest.importorskip("viser", reason="the viewer extra (viser) is not installed")
pytest.importorskip("trimesh", reason="the viewer extra (trimesh) is not installed")


@pytest.fixture(scope="module")
def track_folder(tmp_path_factory: pytest.TempPathFactory) -> pathlib.Path:
    folder = tmp_path_factory.mktemp("run") / "out"
    code = main(["track", "puma560", "--line", "0.4", "-0.1", "0.3", "0.4", "0.1", "0.3", "--duration", "0.5",
                 "--out", str(folder), "--no-plots"])
    assert code in (0, 1) and (folder / "q.csv").is_file()
    return folder


def test_a_track_folder_replays_the_recorded_joints(track_folder: pathlib.Path) -> None:
    robot = robots.load("puma560")
    track = read_track_folder(track_folder)
    assert track.robot.name == "puma560" and track.q.shape == (track.t.size, 6)
    # Judge: the tool positions the run recorded beside the joints (x, y, z columns).
    header = (track_folder / "q.csv").read_text().splitlines()[0].split(",")
    table = np.loadtxt(track_folder / "q.csv", delimiter=",", skiprows=1)
    actual = table[:, [header.index(c) for c in ("x", "y", "z")]]
    assert np.allclose(robot.fk(track.q)[:, :3, 3], actual, atol=1e-8)
    k = track.t.size // 2
    assert np.array_equal(track.at(track.t[k] + 1e-12), track.q[k])
    assert np.array_equal(track.at(-1.0), track.q[0]) and np.array_equal(track.at(1e9), track.q[-1])


def test_bad_run_folders_are_refused(tmp_path: pathlib.Path, track_folder: pathlib.Path) -> None:
    with pytest.raises(InputError, match="no such folder"):
        replay(tmp_path / "missing", block=False)
    with pytest.raises(InputError, match="neither"):
        replay(tmp_path, block=False)
    with pytest.raises(InputError, match="lacks columns"):
        read_track_folder(track_folder, robots.load("panda"))
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "q.csv").write_text((track_folder / "q.csv").read_text().replace("\n0", "\nnot-a-number", 1))
    (broken / "summary.json").write_text((track_folder / "summary.json").read_text())
    with pytest.raises(InputError, match="not .* numbers"):
        read_track_folder(broken)
    (broken / "summary.json").write_text(json.dumps({"robot": "my-own-arm"}))
    with pytest.raises(InputError, match="not built in"):
        read_track_folder(broken)
    (broken / "summary.json").write_text("{")
    with pytest.raises(InputError, match="not JSON"):
        read_track_folder(broken)


def test_a_paper_folder_reruns_both_sets_as_recorded(tmp_path: pathlib.Path) -> None:
    settings = paper.Settings(sweep=False, context=False)
    report = paper.run(settings, show_progress=False)
    (tmp_path / "summary.json").write_text(json.dumps(paper.summary(report)))
    tracks = read_paper_folder(tmp_path)
    assert [t.label.split(" (")[0] for t in tracks] == ["set1 plain", "set1 robust", "set2 plain", "set2 robust"]
    recorded = {(r["set"], r["scheme"]): r["max_error_m"] for r in paper.summary(report)["runs"]}
    peaks = [float(t.error.max()) for t in tracks]
    assert np.allclose(peaks, [recorded["set1", "plain"], recorded["set1", "adjusted"],
                               recorded["set2", "plain"], recorded["set2", "adjusted"]], rtol=1e-12)
    assert [t.ghost for t in tracks] == [True, False, True, False]
    assert tracks[0].offset != tracks[2].offset  # the sets stand side by side
    session = replay(tmp_path, block=False)
    try:
        assert len(session.scenes) == 4 and session.duration == max(float(t.t[-1]) for t in tracks)
        session.set_time(1.5)
        assert session.time == 1.5
    finally:
        session.close()
    assert not [t for t in threading.enumerate() if t.name.startswith("kinverse-viewer")]


def test_the_reach_overlay_draws_the_reached_voxels(tmp_path: pathlib.Path) -> None:
    robot = robots.load("planar2r")
    store = tmp_path / "map.zarr"
    region = [[-2.2, -2.2, -0.1], [2.2, 2.2, 0.1]]
    reach_map = kinverse.reachability(robot, region=region, voxel=0.8, mode="position", store=store,
                                      show_progress=False, scheduler="in-process")
    viewer = serve(robot, block=False, reach=store)
    try:
        overlay = viewer.reach
        assert overlay is not None
        reached = np.asarray(reach_map.reached)
        assert overlay.points == int(np.count_nonzero(reached)) > 0
        assert np.allclose(np.sort(np.asarray(overlay.handle.points), axis=0),
                           np.sort(np.asarray(reach_map.centers)[reached > 0], axis=0), atol=1e-6)
        assert any("reachability map" in n for n in viewer.notes)
    finally:
        viewer.close()
    with pytest.raises(InputError):
        serve(robot, block=False, reach=tmp_path / "not-a-store")


def test_reach_colours_run_through_the_stops() -> None:
    assert np.array_equal(colors(np.array([0.0, 0.5, 1.0])), VIRIDIS[[0, 2, 4]].astype(np.uint8))
    mid = colors(np.array([0.125]))[0].astype(float)
    assert np.allclose(mid, 0.5 * (VIRIDIS[0] + VIRIDIS[1]), atol=0.5)


def test_a_run_of_several_frames_replays_on_the_whole_robot(tmp_path: pathlib.Path) -> None:
    """kinverse track FILE --frame A --frame B: replayed on the whole Baxter (its file given);
    FK of the replayed coordinates against the frames' positions the run recorded."""
    import sysconfig

    urdf = (pathlib.Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix/share/example-robot-data/robots"
            / "baxter_description/urdf/baxter.urdf")
    if not urdf.is_file():
        pytest.skip("example-robot-data is not installed")
    folder = tmp_path / "two"
    code = main(["track", str(urdf), "--frame", "left_gripper", "--frame", "right_gripper", "--circle", "0.7", "0.3",
                 "0.3", "0.05", "--duration", "0.3", "--out", str(folder), "--no-plots"])
    assert code in (0, 1) and (folder / "q.csv").is_file()
    with pytest.raises(InputError, match="URDF or MJCF file"):
        replay(folder, block=False)
    session = replay(folder, urdf, block=False)
    try:
        track = session.tracks[0]
        model = track.robot
        assert isinstance(model, kinverse.Model) and track.q.shape == (track.t.size, model.dof)
        header = (folder / "q.csv").read_text().splitlines()[0].split(",")
        table = np.loadtxt(folder / "q.csv", delimiter=",", skiprows=1)
        for frame in ("left_gripper", "right_gripper"):
            actual = table[:, [header.index(f"{axis}_{frame}") for axis in "xyz"]]
            assert np.allclose(model.fk(track.q, frame)[:, :3, 3], actual, atol=1e-8), frame
        errors = table[:, [header.index(f"error_{f}") for f in ("left_gripper", "right_gripper")]]
        assert np.allclose(track.error, errors.max(axis=1))
        assert session.scenes[0].frames.names == model.frames and session.scenes[0].meshes_drawn > 10
        session.set_time(0.5 * track.t[-1])
    finally:
        session.close()
