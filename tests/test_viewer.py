"""The viewer without a browser: meshes and URIs, link poses (pinocchio as judge), the loop thread,
the server's lifecycle (port freed, no thread left) and its refusals."""

from __future__ import annotations

import pathlib
import socket
import threading
import time

import numpy as np
import pytest

import kinverse
from kinverse import robots
from kinverse.exceptions import InputError, MissingDependencyError, ModelError, SolverError, URDFError
from kinverse.viewer import LoopSettings, serve
from kinverse.viewer.follow import Follower
from kinverse.viewer.frames import link_frames
from kinverse.viewer.meshes import builtin_description, glb_bytes, read_description, resolve_uri

pytest.importorskip("viser", reason="the viewer extra (viser) is not installed")
trimesh = pytest.importorskip("trimesh", reason="the viewer extra (trimesh) is not installed")


def _two_link_urdf(folder: pathlib.Path, mesh_uri: str) -> pathlib.Path:
    text = f"""<robot name="two">
  <link name="base"><visual><geometry><box size="0.1 0.1 0.05"/></geometry></visual></link>
  <link name="upper"><visual><origin xyz="0 0 0.2"/><geometry><mesh filename="{mesh_uri}"/></geometry></visual></link>
  <link name="fore"><visual><geometry><mesh filename="package://nowhere/meshes/fore.stl"/></geometry></visual></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="upper"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="upper"/><child link="fore"/><origin xyz="0 0 0.4"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" velocity="1"/></joint>
  <joint name="tool" type="fixed"><parent link="fore"/><child link="tip"/><origin xyz="0.3 0 0"/></joint>
</robot>"""
    (folder / "urdf").mkdir(parents=True, exist_ok=True)
    (folder / "meshes").mkdir(exist_ok=True)
    trimesh.creation.box((0.05, 0.05, 0.4)).export(folder / "meshes" / "upper.stl")
    path = folder / "urdf" / "two.urdf"
    path.write_text(text)
    return path


def _port_free(port: int) -> bool:
    with socket.socket() as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind(("127.0.0.1", port))
        except OSError:
            return False
        return True


def _viewer_threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name.startswith("kinverse-viewer")]


# ---------------------------------------------------------------------- meshes and URIs
@pytest.mark.parametrize("uri", ["../meshes/upper.stl", "package://pkg/meshes/upper.stl", "file://{root}/meshes/upper.stl"])
def test_mesh_uris_resolve_against_the_file_and_its_package(tmp_path: pathlib.Path, uri: str) -> None:
    root = tmp_path / "pkg"
    path = _two_link_urdf(root, uri.format(root=root))
    description = read_description(path, roots=[])
    upper = description.visuals["upper"][0]
    assert pathlib.Path(upper.path) == (root / "meshes" / "upper.stl").resolve()
    assert np.allclose(upper.origin[:3, 3], [0, 0, 0.2])
    # The mesh really loads: a GLB whose vertices span the box's 0.4 m.
    loaded = trimesh.load(trimesh.util.wrap_as_stream(glb_bytes(upper)), file_type="glb")
    assert np.isclose(np.ptp(loaded.bounds[:, 2]), 0.4)
    fore = description.visuals["fore"][0]
    assert fore.path is None and description.missing == [fore]
    assert any("fore.stl" in note and "capsule" in note for note in description.notes)
    assert description.visuals["base"][0].kind == "box"


def test_package_roots_find_a_share_folder(tmp_path: pathlib.Path) -> None:
    (tmp_path / "share" / "mypkg" / "m").mkdir(parents=True)
    (tmp_path / "share" / "mypkg" / "m" / "a.stl").write_text("solid a\nendsolid a\n")
    found = resolve_uri("package://mypkg/m/a.stl", None, roots=[tmp_path / "share"])
    assert found == str((tmp_path / "share" / "mypkg" / "m" / "a.stl").resolve())
    assert resolve_uri("package://other/m/a.stl", None, roots=[tmp_path / "share"]) is None
    assert resolve_uri("m/a.stl", None) is None  # relative to URDF text: nothing to resolve against


def test_bad_mesh_files_are_reported_not_raised_raw(tmp_path: pathlib.Path) -> None:
    root = tmp_path / "pkg"
    path = _two_link_urdf(root, "../meshes/upper.stl")
    (root / "meshes" / "upper.stl").write_bytes(b"\x00garbage" * 10)
    upper = read_description(path, roots=[]).visuals["upper"][0]
    with pytest.raises(URDFError, match="could not be read"):
        glb_bytes(upper)
    (root / "meshes" / "notes.txt").write_text("hello")
    with pytest.raises(URDFError, match="unknown mesh kind"):
        glb_bytes(type(upper)(upper.link, upper.origin, "mesh", (1, 1, 1), "x.txt", str(root / "meshes" / "notes.txt")))


def test_unsafe_xml_is_refused(tmp_path: pathlib.Path) -> None:
    bomb = '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaa">]><robot name="r"><link name="&a;"/></robot>'
    with pytest.raises(URDFError, match="unsafe"):
        read_description(bomb)
    with pytest.raises(URDFError, match="not a regular file"):
        read_description(tmp_path)


# ---------------------------------------------------------------------- link poses
def test_link_poses_match_pinocchio_on_the_full_panda() -> None:
    pin = pytest.importorskip("pinocchio")
    description, note = builtin_description("panda")
    if description is None:
        pytest.skip(note)
    robot = robots.load("panda")
    frames = link_frames(robot, description)
    assert {"panda_hand", "panda_leftfinger", "panda_link8"} <= set(frames.names)
    model = pin.buildModelFromUrdf(description.source)
    data = model.createData()
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = rng.uniform(robot.lower, robot.upper)
        q_pin = pin.neutral(model)
        for name, value in zip(robot.joint_names, q):
            q_pin[model.joints[model.getJointId(name)].idx_q] = value
        pin.framesForwardKinematics(model, data, q_pin)
        poses = frames.poses(q)
        for name, T in zip(frames.names, poses):
            expected = data.oMf[model.getFrameId(name)].homogeneous
            assert np.allclose(T, expected, atol=1e-9), name


def test_link_poses_of_a_dh_robot_follow_its_frames() -> None:
    robot = robots.load("puma560")
    frames = link_frames(robot)
    q = robot.home
    poses = frames.poses(q)
    assert np.allclose(poses[1:robot.dof + 1], robot.frames(q)[:robot.dof])
    # Capsules chain the joint origins: each segment ends where the next link's frame begins.
    for k, _start, end in frames.segments[1:-1]:
        assert np.allclose((poses[k] @ np.append(end, 1))[:3], robot.frames(q)[k][:3, 3])
    with pytest.raises(ModelError, match="Robot"):
        link_frames("puma560")  # type: ignore[arg-type]


# ---------------------------------------------------------------------- the loop thread
@pytest.mark.parametrize("law, tolerance", [("transpose-robust", 0.02), ("transpose", 0.02),
                                             ("pinv", 1e-4), ("dls", 1e-4)])
def test_the_loop_thread_follows_a_target(law: str, tolerance: float) -> None:
    """Within a few seconds of wall time the arm's tool (by FK) is at the target: the inverse
    laws to 0.1 mm; the transpose laws, which converge linearly (about 2 s of loop time here), to
    2 % of the start error."""
    robot = robots.load("panda")
    follower = Follower(robot, robot.home, settings=LoopSettings(law=law, gain=50.0))
    follower.warm_up()
    target = robot.fk(robot.home)
    target[:3, 3] += [0.05, -0.04, 0.03]
    start_error = np.linalg.norm([0.05, -0.04, 0.03])

    def error() -> float:
        return float(np.linalg.norm(robot.fk(follower.q)[:3, 3] - target[:3, 3]))

    follower.set_target(target)
    follower.start()
    try:
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and error() > tolerance * (start_error if tolerance > 1e-3 else 1):
            time.sleep(0.02)
    finally:
        follower.stop()
    assert not follower.alive
    assert error() <= tolerance * (start_error if tolerance > 1e-3 else 1)
    snap = follower.snapshot()
    assert snap.steps > 0 and snap.history[0].size > 0
    assert np.isclose(snap.time, snap.steps * 1e-3)
    assert np.isclose(snap.history[1][-1], error(), atol=1e-9)


def test_a_target_set_while_the_loop_comes_to_rest_is_followed() -> None:
    """The loop rests once the arm stops; a target set during the tick that found the rest
    must not be lost (it was, before the target carried a version)."""
    robot = robots.load("panda")
    follower = Follower(robot, robot.home, settings=LoopSettings(law="pinv", gain=50.0))
    follower.warm_up()
    follower.start()
    try:
        start = robot.fk(robot.home)
        for k in range(200):  # hammer the rest/target boundary
            target = start.copy()
            target[:3, 3] += [0.0, 0.0005 * (k % 2), 0.0]
            follower.set_target(target)
            time.sleep(0.003)
        final = start.copy()
        final[:3, 3] += [0.05, 0.05, -0.05]
        follower.set_target(final)
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and np.linalg.norm(robot.fk(follower.q)[:3, 3] - final[:3, 3]) > 1e-4:
            time.sleep(0.02)
        assert np.linalg.norm(robot.fk(follower.q)[:3, 3] - final[:3, 3]) < 1e-4, follower.snapshot().status
    finally:
        follower.stop()


def test_loop_settings_are_checked() -> None:
    with pytest.raises(SolverError, match="valid|laws"):
        LoopSettings(law="newton")
    with pytest.raises(SolverError):
        LoopSettings(gain=-1.0)
    follower = Follower(robots.load("planar2r"), [0.1, 0.2])
    with pytest.raises(SolverError):
        follower.update(dt=0.0)
    assert follower.settings.dt == 1e-3  # the old settings stay
    with pytest.raises(InputError):
        follower.set_target(np.ones((4, 4)))


# ---------------------------------------------------------------------- the server
def test_serve_lifecycle_meshes_and_refusals(tmp_path: pathlib.Path) -> None:
    before = set(threading.enumerate())
    path = _two_link_urdf(tmp_path / "pkg", "../meshes/upper.stl")
    viewer = serve(path, block=False)
    try:
        assert viewer.url == f"http://127.0.0.1:{viewer.port}"
        assert not _port_free(viewer.port)
        assert viewer.scene.meshes_drawn == 1  # upper.stl; fore's mesh is missing
        assert any("fore.stl" in n for n in viewer.notes)
        assert any("capsules" in n and "fore" in n for n in viewer.notes)
        with pytest.raises(InputError, match="taken"):
            serve("planar2r", port=viewer.port, block=False)
        assert isinstance(viewer.robot, kinverse.Model) and viewer.frames == ("tip",)  # the whole robot, its leaf
        target = viewer.robot.fk([0.3, 0.4], "tip")  # two joints: a target the arm can reach
        viewer.configure(law="pinv", gain=50.0)
        viewer.set_target(target, "tip")
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and np.linalg.norm(viewer.robot.fk(viewer.q, "tip")[:3, 3] - target[:3, 3]) > 1e-3:
            time.sleep(0.05)
        assert np.linalg.norm(viewer.robot.fk(viewer.q, "tip")[:3, 3] - target[:3, 3]) < 1e-3
        assert viewer.follower.settings.law == "pinv"
    finally:
        viewer.close()
    assert _port_free(viewer.port)
    assert not _viewer_threads()
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and set(threading.enumerate()) - before:
        time.sleep(0.1)
    assert not {t for t in set(threading.enumerate()) - before if t.is_alive()}
    viewer.close()  # idempotent


def test_serve_refuses_bad_arguments() -> None:
    with pytest.raises(ModelError, match="built-in robots"):
        serve("no-such-robot-or-file", block=False)
    with pytest.raises(InputError, match="port"):
        serve("planar2r", port=70000, block=False)
    with pytest.raises(InputError, match="q0"):
        serve("planar2r", q0=[np.nan, 0.0], block=False)
    assert not _viewer_threads()


def test_a_host_that_is_not_loopback_warns() -> None:
    with pytest.warns(UserWarning, match="not on loopback"):
        viewer = serve("planar2r", host="0.0.0.0", block=False)
    viewer.close()
    assert any("loopback" in n for n in viewer.notes)


def test_a_host_it_cannot_listen_on_is_refused_at_once() -> None:
    # viser waits forever for a server that cannot bind (10.255.255.1 is no address of this machine).
    for host, match in (("10.255.255.1", "cannot listen on host '10.255.255.1'"),
                        ("no-such-host.invalid.", "cannot listen on host 'no-such-host.invalid.'")):
        start = time.monotonic()
        with pytest.warns(UserWarning, match="not on loopback"), pytest.raises(InputError, match=match):
            serve("planar2r", host=host, block=False)
        assert time.monotonic() - start < 30.0  # it answered instead of waiting


def test_serve_and_replay_name_arguments_of_the_wrong_kind(tmp_path: pathlib.Path) -> None:
    with pytest.raises(SolverError, match="settings must be a kinverse.viewer.LoopSettings .*got dict"):
        serve("planar2r", settings={"gain": 1.0}, block=False)
    with pytest.raises(ModelError, match="'ur5' is a built-in robot, drawn whole: base_link and tip_link"):
        serve("ur5", tip_link="tool0", block=False)
    with pytest.raises(ModelError, match="nor a URDF or MJCF file"):
        serve(str(tmp_path / "missing.urdf"), block=False)
    with pytest.raises(InputError, match="folder must be the path of a kinverse track or paper output folder"):
        kinverse.viewer.replay(None, block=False)  # type: ignore[arg-type]


def test_loop_settings_refuse_a_running_flag_that_is_not_a_bool() -> None:
    for bad in ("yes", 1, None):
        with pytest.raises(SolverError, match="running must be True or False"):
            LoopSettings(running=bad)  # type: ignore[arg-type]
    assert LoopSettings(running=False).running is False


def test_the_viewer_extra_is_named_when_missing(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(__import__("sys").modules, "viser", None)  # import viser now fails
    with pytest.raises(MissingDependencyError, match=r"kinverse\[viewer\]"):
        serve("planar2r", block=False)


def test_core_import_does_not_load_viser() -> None:
    import subprocess
    import sys

    code = "import sys, kinverse, kinverse.viewer; print('viser' in sys.modules, 'trimesh' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "False"]
    assert kinverse.__version__


# ---------------------------------------------------------------------- the command line
def test_kinverse_view_prints_the_url_serves_the_page_and_stops_on_ctrl_c(tmp_path: pathlib.Path) -> None:
    import json
    import os
    import signal
    import subprocess
    import sys
    import urllib.request

    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(pathlib.Path(__file__).parents[1]),
                                                       os.environ.get("PYTHONPATH", "")]))
    urdf = _two_link_urdf(tmp_path / "pkg", "../meshes/upper.stl")
    process = subprocess.Popen([sys.executable, "-m", "kinverse", "view", str(urdf), "--frame", "tip", "--frame", "upper",
                                "--no-browser", "--json"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path)
    try:
        assert process.stdout is not None
        line = process.stdout.readline()
        assert line, process.stderr.read() if process.stderr else ""
        started = json.loads(line)
        assert started["url"] == f"http://127.0.0.1:{started['port']}"
        assert any("capsules" in n and "fore" in n for n in started["notes"])
        assert started["frames"] == ["tip", "upper"]  # a gizmo per --frame, in order
        with urllib.request.urlopen(started["url"], timeout=30) as page:
            assert page.status == 200 and b"<html" in page.read(4096).lower()
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=60) == 0
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert _port_free(started["port"])


def test_kinverse_view_refuses_bad_usage(capsys: pytest.CaptureFixture[str], tmp_path: pathlib.Path) -> None:
    from kinverse.cli import main

    assert main(["view"]) == 2
    assert "needs a robot" in capsys.readouterr().err
    assert main(["view", "no-such-robot", "--no-browser"]) == 2
    assert "built-in robots" in capsys.readouterr().err
    assert main(["view", "--run", str(tmp_path / "nothing"), "--no-browser"]) == 2
    assert "no such folder" in capsys.readouterr().err
    assert main(["view", "puma560", "--frame", "link3", "--no-browser"]) == 2
    assert "frames need a URDF or MJCF file" in capsys.readouterr().err
    urdf = _two_link_urdf(tmp_path / "pkg", "../meshes/upper.stl")
    assert main(["view", str(urdf), "--frame", "tipp", "--no-browser"]) == 2
    assert "tipp" in capsys.readouterr().err
    assert main(["view", str(urdf), "--frame", "tip", "--tip-link", "tip", "--no-browser"]) == 2
    assert "not both" in capsys.readouterr().err


def test_a_client_that_never_reads_does_not_stall_the_loop() -> None:
    """A browser that connects and then reads nothing (a frozen tab, a slow link) fills its
    socket; the loop still follows the target at its own rate."""
    import viser
    from websockets.sync.client import connect

    robot = robots.load("panda")
    viewer = serve(robot, block=False, settings=LoopSettings(law="pinv", gain=50.0))
    stalled = connect(f"ws://127.0.0.1:{viewer.port}", subprotocols=[f"viser-v{viser.__version__}"],
                      open_timeout=30)
    try:
        q = np.array(robot.home) + 0.3
        target = robot.fk(np.clip(q, robot.lower, robot.upper))
        for _ in range(3):  # move the target a few times so the scene keeps sending poses
            steps = viewer.follower.snapshot().steps
            viewer.set_target(target)
            deadline = time.monotonic() + 20
            while time.monotonic() < deadline and np.linalg.norm(robot.fk(viewer.q)[:3, 3] - target[:3, 3]) > 1e-4:
                time.sleep(0.02)
            assert np.linalg.norm(robot.fk(viewer.q)[:3, 3] - target[:3, 3]) < 1e-4, viewer.follower.snapshot().status
            assert viewer.follower.snapshot().steps > steps
            target = target.copy()
            target[:3, 3] += [0.0, 0.05, -0.03]
    finally:
        stalled.close()
        viewer.close()
    assert not _viewer_threads()


def test_a_robot_whose_links_are_not_in_its_description_is_drawn_as_capsules() -> None:
    dh = kinverse.Robot.from_dh([kinverse.DHRow(a=0.3), kinverse.DHRow(a=0.2)], name="panda")  # not the Panda
    viewer = serve(kinverse.Robot(dh.joints, name="panda", base_link="panda_link0"), block=False)
    try:
        assert viewer.scene.meshes_drawn == 0
        assert any("no links" in n and "capsules" in n for n in viewer.notes)
    finally:
        viewer.close()


SHARE = "cmeel.prefix/share/example-robot-data/robots"


def _example_robot(rest: str) -> pathlib.Path:
    import sysconfig

    path = pathlib.Path(sysconfig.get_paths()["purelib"]) / SHARE / rest
    if not path.is_file():
        pytest.skip(f"example-robot-data is not installed ({rest})")
    return path


def _pose(handle: object) -> np.ndarray:
    """The pose (4, 4) of a viser node relative to its parent."""
    from kinverse.transforms import quaternion_to_matrix, transform

    return transform(quaternion_to_matrix(np.asarray(handle.wxyz, dtype=float)),  # type: ignore[attr-defined]
                     np.asarray(handle.position, dtype=float))  # type: ignore[attr-defined]


def _hold(viewer: object, q: np.ndarray) -> None:
    """Put the robot at q and pose the scene there (the loop rests: the targets sit on the frames)."""
    viewer.configure(running=False)  # type: ignore[attr-defined]
    viewer.set_q(q)  # type: ignore[attr-defined]
    viewer.scene.set_q(q)  # type: ignore[attr-defined]


def test_a_whole_urdf_tree_is_drawn_and_every_frame_follows_its_target() -> None:
    """Baxter whole: every link node where the model's FK puts it, a gizmo per frame, sliders for
    the independent coordinates only (the mimic fingers follow), and both hands driven at once."""
    path = _example_robot("baxter_description/urdf/baxter.urdf")
    viewer = serve(path, frames=["left_gripper", "right_gripper"], block=False)
    model = viewer.robot
    try:
        assert isinstance(model, kinverse.Model) and model.mimic  # two mimic finger joints
        assert viewer.frames == ("left_gripper", "right_gripper") and set(viewer.gizmos) == set(viewer.frames)
        assert viewer.scene.frames.names == model.frames and viewer.scene.meshes_drawn > 10
        assert [s.label for s in viewer.panel.sliders] == list(model.joint_names)
        rng = np.random.default_rng(5)
        q = rng.uniform(model.lower, model.upper)
        _hold(viewer, q)
        expected = model.fk(q)
        for name, handle, T in zip(model.frames, viewer.scene.links, expected):
            assert np.allclose(_pose(handle), T, atol=1e-6), name
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and not all(
                np.allclose(_pose(viewer.gizmos[f]), model.fk(q, f), atol=1e-6) for f in viewer.frames):
            time.sleep(0.05)
        for frame in viewer.frames:
            assert np.allclose(_pose(viewer.gizmos[frame]), model.fk(q, frame), atol=1e-6), frame
        # Both hands at once: targets a few cm off, reached together by the multi-frame loop.
        viewer.set_q(model.home)
        viewer.configure(running=True, law="pinv", gain=50.0)
        goals = {}
        for frame, shift in zip(viewer.frames, ([0.04, 0.03, -0.05], [-0.03, -0.04, 0.04])):
            goals[frame] = model.fk(model.home, frame)
            goals[frame][:3, 3] += shift
            viewer.set_target(goals[frame], frame)

        def worst() -> float:
            return max(float(np.linalg.norm(model.fk(viewer.q, f)[:3, 3] - T[:3, 3])) for f, T in goals.items())
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and worst() > 1e-4:
            time.sleep(0.05)
        assert worst() < 1e-4, viewer.follower.snapshot().status
        assert np.all(viewer.q >= model.lower) and np.all(viewer.q <= model.upper)
        with pytest.raises(InputError, match="no target"):
            viewer.set_target(np.eye(4), "head")
    finally:
        viewer.close()
    assert not _viewer_threads()


def test_tree_frames_are_checked_and_chosen(tmp_path: pathlib.Path) -> None:
    from kinverse.viewer.tree_frames import default_frames

    viewer = serve(_two_link_urdf(tmp_path / "pkg", "../meshes/upper.stl"), frames="upper", block=False)
    try:
        assert viewer.frames == ("upper",)  # one name, not its letters
    finally:
        viewer.close()

    path = _example_robot("baxter_description/urdf/baxter.urdf")
    with pytest.raises(ModelError, match="left_grippr"):
        serve(path, frames=["left_grippr"], block=False)
    with pytest.raises(InputError, match="not both"):
        serve(path, frames=["left_gripper"], tip_link="left_gripper", block=False)
    with pytest.raises(InputError, match="built-in"):
        serve("panda", frames=["panda_hand"], block=False)
    assert not _viewer_threads()
    model = kinverse.Model.from_urdf(path)
    chosen = default_frames(model)
    # One end per branch: the head and the two grippers (not the elbows' visual leaves, not two fingers).
    assert len(chosen) == 3 and sum("gripper" in f for f in chosen) == 2


_MESH_MJCF = """<mujoco model="shapes">
  <compiler angle="radian"/>
  <asset><mesh name="wedge" file="wedge.stl" scale="1 2 1"/></asset>
  <worldbody>
    <geom type="plane" size="1 1 0.1"/>
    <body name="base" pos="0 0 0.1">
      <geom type="box" size="0.1 0.05 0.02" rgba="1 0 0 1"/>
      <body name="arm" pos="0.1 0 0.05" quat="0.9 0.1 0.3 0.2">
        <joint name="j1" type="hinge" axis="0 0 1" pos="0.02 0 0" range="-2 2"/>
        <joint name="j2" type="hinge" axis="0 1 0" range="-1 1"/>
        <geom type="mesh" mesh="wedge" pos="0.1 0.02 0" euler="0.3 0 0.5"/>
        <geom type="ellipsoid" size="0.03 0.02 0.01" pos="0 0.05 0"/>
        <geom type="capsule" fromto="0 0 0 0.2 0.05 0" size="0.01" group="3"/>
        <body name="hand" pos="0.2 0 0">
          <joint name="j3" type="slide" axis="1 0 0" range="0 0.1"/>
          <geom type="cylinder" fromto="0 0 0 0 0.1 0.1" size="0.02"/>
          <geom type="sphere" size="0.02" pos="0 0 0.05"/>
          <site name="tool" pos="0.05 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>"""


def _mesh_model(folder: pathlib.Path) -> pathlib.Path:
    wedge = trimesh.Trimesh([[0, 0, 0], [0.1, 0, 0], [0, 0.05, 0], [0, 0, 0.08]], [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    wedge.export(folder / "wedge.stl")
    (folder / "shapes.xml").write_text(_MESH_MJCF)
    return folder / "shapes.xml"


def _gym(name: str) -> pathlib.Path:
    gymnasium = pytest.importorskip("gymnasium")
    return pathlib.Path(gymnasium.__file__).parent / "envs" / "mujoco" / "assets" / name


@pytest.mark.parametrize("which", ["shapes", "shapes-chain", "pusher.xml", "ant.xml"])
def test_mjcf_geoms_are_placed_where_mujoco_puts_them(tmp_path: pathlib.Path, which: str) -> None:
    """Every geom MuJoCo's viewer shows is drawn, at MuJoCo's geom_xpos / geom_xmat after
    mj_kinematics (the ant on its floating base too, one chain of a model too), meshes with
    MuJoCo's own vertices."""
    mujoco = pytest.importorskip("mujoco", reason="MJCF needs the mujoco package (the mjcf extra)")
    path = _mesh_model(tmp_path) if which.startswith("shapes") else _gym(which)
    viewer = serve(path, block=False, **({"tip_link": "hand"} if which == "shapes-chain" else {}))
    model = viewer.robot
    try:
        mm = mujoco.MjModel.from_xml_path(str(path))
        data = mujoco.MjData(mm)
        shown = {g for g in range(mm.ngeom) if mm.geom_group[g] <= 2 and mm.geom_rgba[g][3] > 0
                 and mm.geom_type[g] != mujoco.mjtGeom.mjGEOM_PLANE}
        assert {visual.tag for _, visual, _ in viewer.scene.visuals} == shown
        rng = np.random.default_rng(11)
        q = rng.uniform(np.where(np.isfinite(model.lower), model.lower, -1.0),
                        np.where(np.isfinite(model.upper), model.upper, 1.0))
        _hold(viewer, q)
        qpos = mm.qpos0.copy()
        for j in range(mm.njnt):
            if mm.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:  # the floating base: the root body's pose
                T = model.fk(q, mujoco.mj_id2name(mm, mujoco.mjtObj.mjOBJ_BODY, int(mm.jnt_bodyid[j])))
                quat = np.empty(4)
                mujoco.mju_mat2Quat(quat, T[:3, :3].reshape(-1))
                qpos[mm.jnt_qposadr[j]:mm.jnt_qposadr[j] + 7] = np.concatenate([T[:3, 3], quat])
            else:
                qpos[mm.jnt_qposadr[j]] = q[list(model.joint_names).index(
                    mujoco.mj_id2name(mm, mujoco.mjtObj.mjOBJ_JOINT, j))]
        data.qpos[:] = qpos
        mujoco.mj_kinematics(mm, data)
        links = viewer.scene.links
        for k, visual, handle in viewer.scene.visuals:
            world = _pose(links[k]) @ _pose(handle)
            g = visual.tag
            assert np.allclose(world[:3, 3], data.geom_xpos[g], atol=1e-6), (which, g)
            assert np.allclose(world[:3, :3], data.geom_xmat[g].reshape(3, 3), atol=1e-6), (which, g)
            if visual.kind == "triangles":
                mesh = int(mm.geom_dataid[g])
                va, vn = mm.mesh_vertadr[mesh], mm.mesh_vertnum[mesh]
                assert np.allclose(np.asarray(handle.vertices), mm.mesh_vert[va:va + vn], atol=1e-6)
        if which.startswith("shapes"):
            assert viewer.scene.meshes_drawn == 1 and viewer.frames == ("hand",)
            assert isinstance(model, kinverse.Robot) == (which == "shapes-chain")
            assert any("plane" in n for n in viewer.notes)
    finally:
        viewer.close()
    assert not _viewer_threads()


def test_every_registered_law_is_offered_and_runs_in_the_viewer() -> None:
    """The panel's laws are the registry's; a law a user registers is offered and drives the arm."""
    from kinverse.clik import laws

    class Halved(laws.PseudoInverse):  # a user's law: half the pseudo-inverse step
        def joint_velocity(self, q, J, e, xdot_d):  # type: ignore[no-untyped-def, override]
            return 0.5 * np.linalg.pinv(J) @ (xdot_d + 50.0 * e)

    laws.register("halved", lambda gain: Halved(gain), description="test law")
    try:
        robot = robots.load("panda")
        viewer = serve(robot, block=False)
        try:
            assert tuple(viewer.panel.law.options) == laws.names()
            viewer.configure(law="halved")
            target = robot.fk(robot.home)
            target[:3, 3] += [0.03, -0.02, 0.02]
            viewer.set_target(target)
            deadline = time.monotonic() + 15
            while time.monotonic() < deadline and np.linalg.norm(robot.fk(viewer.q)[:3, 3] - target[:3, 3]) > 1e-4:
                time.sleep(0.05)
            assert np.linalg.norm(robot.fk(viewer.q)[:3, 3] - target[:3, 3]) < 1e-4
        finally:
            viewer.close()
    finally:
        laws.unregister("halved")
    with pytest.raises(SolverError, match="halved"):
        LoopSettings(law="halved")


@pytest.mark.parametrize("task", ["position", "pose"])
def test_the_tree_loop_steps_the_library_multi_frame_task(task: str) -> None:
    """The viewer's stacked rows are kinverse.clik.multi's (FrameTargets.stacked) at random q."""
    from kinverse.clik.multi import frame_targets
    from kinverse.viewer.plant import FramesPlant

    model = kinverse.Model.from_urdf(_example_robot("baxter_description/urdf/baxter.urdf"))
    frames = ("left_gripper", "right_gripper", "head")
    plant = FramesPlant(model, frames)
    rng = np.random.default_rng(8)
    targets = plant.poses(rng.uniform(model.lower, model.upper))
    made = kinverse.Task.position() if task == "position" else kinverse.Task.pose()
    goal = frame_targets(model, {f: T if task == "pose" else T[:3, 3] for f, T in zip(frames, targets)},
                         {f: made for f in frames})
    for q in rng.uniform(model.lower, model.upper, (3, model.dof)):
        e, J = plant.stacked(q, targets, task)
        e_ref, J_ref, _ = goal.stacked(model, q)
        assert np.allclose(e, e_ref, atol=1e-12) and np.allclose(J, J_ref, atol=1e-12)


def test_the_tree_loop_moves_as_the_library_closed_loop_on_a_model() -> None:
    """Every registered law: the viewer's step (the library's step without its checks, FramesLoop.step_of)
    follows the checked kinverse.ClosedLoop on the Model step for step."""
    from kinverse.clik import laws
    from kinverse.viewer.plant import FramesPlant, law_for

    model = kinverse.Model.from_urdf(_example_robot("baxter_description/urdf/baxter.urdf"))
    frames = ("left_gripper", "right_gripper")
    plant = FramesPlant(model, frames)
    rng = np.random.default_rng(9)
    targets = plant.poses(rng.uniform(model.lower, model.upper))
    for law in laws.names():
        for task in ("position", "pose"):
            settings = LoopSettings(law=law, gain=30.0, task=task)  # type: ignore[arg-type]
            step = plant.stepper(settings)
            made = kinverse.Task.position() if task == "position" else kinverse.Task.pose()
            loop = kinverse.ClosedLoop(model, law_for(settings), {f: made for f in frames},
                                       dt=settings.dt)
            goal = {f: T if task == "pose" else T[:3, 3] for f, T in zip(frames, targets)}
            q_viewer = q_library = np.array(model.home, dtype=float)
            for _ in range(60):
                q_viewer = step(q_viewer, targets)
                q_library = loop.step(q_library, goal)[1]
            assert np.abs(q_viewer - model.home).max() > 1e-3, (law, task)  # it moved
            assert np.allclose(q_viewer, q_library, atol=1e-10), (law, task)


def test_the_solve_button_solves_every_frame_of_a_tree() -> None:
    """"solve" on a whole robot: kinverse.solve of every frame at once; the robot jumps there (FK)."""
    path = _example_robot("baxter_description/urdf/baxter.urdf")
    viewer = serve(path, frames=["left_gripper", "right_gripper"], block=False)
    model = viewer.robot
    try:
        viewer.configure(running=False)
        reachable = np.random.default_rng(4).uniform(model.lower, model.upper)
        for frame in viewer.frames:
            viewer.set_target(model.fk(reachable, frame), frame)
        assert viewer.solve(), viewer.panel.solve_text.content
        for frame in viewer.frames:
            assert np.linalg.norm(model.fk(viewer.q, frame)[:3, 3] - viewer.targets[frame][:3, 3]) < 1e-5, frame
        assert "solved" in viewer.panel.solve_text.content
    finally:
        viewer.close()


@pytest.mark.parametrize("law", ["transpose-robust", "transpose", "dls"])
def test_the_tree_gain_bound_is_the_chain_bound_for_one_frame(law: str) -> None:
    """One target frame of a Model: the panel's bound equals kinverse.stability.gain_bound on the
    serial chain to that frame (Model.chain), at the same joint values."""
    from kinverse.clik.stability import gain_bound
    from kinverse.viewer.plant import FramesPlant, law_for

    model = kinverse.Model.from_urdf(_example_robot("baxter_description/urdf/baxter.urdf"))
    chain = model.chain("left_gripper")
    plant = FramesPlant(model, ("left_gripper",))
    settings = LoopSettings(law=law, gain=30.0)
    rng = np.random.default_rng(2)
    for q in rng.uniform(model.lower, model.upper, (3, model.dof)):
        q_chain = np.array([q[model.joint_names.index(name)] for name in chain.joint_names])
        expected = gain_bound(chain, q_chain, settings.dt, law_for(settings), kinverse.Task.position())
        assert np.isclose(plant.bound(q, settings), expected, rtol=1e-9)
