"""``--frame`` on the CLI's fk, jacobian, ik and track, over a built-in serial robot, a URDF tree
(example-robot-data's Baxter) and an MJCF tree (gymnasium's pusher). The library's own forward
kinematics judges every number the CLI prints (pinocchio and MuJoCo judge the library in
test_multi.py and test_mjcf.py); the Jacobians are also checked by finite differences."""

from __future__ import annotations

import csv
import importlib.metadata
import os
import sys

import numpy as np
import pytest
from test_cli import run, run_json

import kinverse
from kinverse import Model, robots

PUSHER_TAIL = os.path.join("envs", "mujoco", "assets", "pusher.xml")


def _baxter() -> str:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed")
    for f in dist.files or ():
        if str(f).endswith("baxter_description/urdf/baxter.urdf"):
            return str(dist.locate_file(f))
    pytest.skip("baxter.urdf is not in example-robot-data")


def _pusher() -> str:
    pytest.importorskip("mujoco")
    gymnasium = pytest.importorskip("gymnasium")
    return os.path.join(os.path.dirname(gymnasium.__file__), PUSHER_TAIL)


class Subject:
    """A robot argument, its frames, and the judge: FK and Jacobians of those frames."""

    def __init__(self, kind: str):
        self.kind = kind
        if kind == "serial":
            self.arg, self.frames = "puma560", ["tool"]
            robot = robots.load("puma560")
            self.dof, self.lower, self.upper = robot.dof, robot.lower, robot.upper
            self.fk = lambda q, f: robot.fk(q)
            self.jacobian = lambda q, f: robot.jacobian(q)
        else:
            self.arg = _baxter() if kind == "urdf" else _pusher()
            self.frames = ["left_gripper", "right_gripper"] if kind == "urdf" else ["tips_arm", "object"]
            model = Model.from_urdf(self.arg) if kind == "urdf" else Model.from_mjcf(self.arg)
            self.model = model
            self.dof = model.dof
            self.lower, self.upper = np.maximum(model.lower, -2.5), np.minimum(model.upper, 2.5)
            self.fk = model.fk
            self.jacobian = model.jacobian

    def q(self, rng) -> np.ndarray:
        return rng.uniform(self.lower, self.upper)

    def frame_args(self) -> list[str]:
        return [a for f in self.frames for a in ("--frame", f)]


@pytest.fixture(scope="module", params=["serial", "urdf", "mjcf"])
def subject(request):
    return Subject(request.param)


def one_line_error(capsys, *argv):
    code, out, err = run(capsys, *argv)
    assert code == 2, (code, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    return lines[0]


def q_text(q):
    return [repr(float(v)) for v in q]


# ---------------------------------------------------------------------------- fk and jacobian
def test_fk_gives_the_pose_of_each_frame(subject, capsys, rng):
    q = subject.q(rng)
    code, data = run_json(capsys, "fk", subject.arg, *subject.frame_args(), *q_text(q))
    assert code == 0
    assert list(data["frames"]) == subject.frames
    assert np.allclose(data["q"], q)
    for frame, fields in data["frames"].items():
        T = np.array(fields["matrix"])
        np.testing.assert_allclose(T, subject.fk(q, frame), atol=1e-12)
        np.testing.assert_allclose(fields["xyz"], T[:3, 3], atol=1e-12)
        w, x, y, z = fields["quaternion_wxyz"]
        # The quaternion is the same rotation (the rotation of (w, v) applied to e_x).
        R_x = np.array([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)])
        np.testing.assert_allclose(R_x, T[:3, 0], atol=1e-9)


def test_fk_text_names_each_frame(subject, capsys, rng):
    code, out, _ = run(capsys, "fk", subject.arg, *subject.frame_args(), *q_text(subject.q(rng)))
    assert code == 0
    for frame in subject.frames:
        assert f"pose of frame {frame!r}" in out


def test_fk_degrees_convert_revolute_coordinates_only(capsys, rng):
    s = Subject("mjcf")
    q = s.q(rng)
    prismatic = np.array([n.startswith(("obj_", "goal_")) for n in s.model.joint_names])
    typed = np.where(prismatic, q, np.degrees(q))
    _, data = run_json(capsys, "fk", s.arg, "--frame", "object", "--frame", "tips_arm", "--deg", *q_text(typed))
    np.testing.assert_allclose(data["frames"]["object"]["matrix"], s.fk(q, "object"), atol=1e-9)
    np.testing.assert_allclose(data["frames"]["tips_arm"]["matrix"], s.fk(q, "tips_arm"), atol=1e-9)


def test_jacobian_of_each_frame(subject, capsys, rng):
    q = subject.q(rng)
    code, data = run_json(capsys, "jacobian", subject.arg, *subject.frame_args(), *q_text(q))
    assert code == 0
    h = 1e-6
    for frame in subject.frames:
        J = np.array(data["frames"][frame]["jacobian"])
        assert J.shape == (6, subject.dof)
        np.testing.assert_allclose(J, subject.jacobian(q, frame), atol=1e-12)
        # Linear rows: the derivative of the frame origin, by central differences.
        for i in range(subject.dof):
            dq = np.zeros(subject.dof)
            dq[i] = h
            column = (subject.fk(q + dq, frame)[:3, 3] - subject.fk(q - dq, frame)[:3, 3]) / (2 * h)
            np.testing.assert_allclose(J[:3, i], column, atol=1e-6)
        fields = data["frames"][frame]
        np.testing.assert_allclose(fields["column_norms"], np.linalg.norm(J, axis=0), atol=1e-12)


def test_jacobian_of_a_tree_frame_reports_the_coordinates_that_move_it(capsys, rng):
    s = Subject("urdf")
    q = s.q(rng)
    _, data = run_json(capsys, "jacobian", s.arg, "--frame", "left_gripper", *q_text(q))
    fields = data["frames"]["left_gripper"]
    moving = set(fields["moving"])
    assert moving and all(name.startswith("left_") for name in moving)
    J = s.jacobian(q, "left_gripper")
    columns = [s.model.joint_names.index(n) for n in fields["moving"]]
    np.testing.assert_allclose(fields["singular_values"], np.linalg.svd(J[:, columns], compute_uv=False), atol=1e-12)
    assert fields["rank"] == np.linalg.matrix_rank(J[:, columns])


# ---------------------------------------------------------------------------- ik
def _target_text(frame, T, oriented):
    values = list(T[:3, 3])
    if oriented:
        from kinverse.transforms import matrix_to_quaternion

        values += list(matrix_to_quaternion(T[:3, :3]))
    return f"{frame}={','.join(repr(float(v)) for v in values)}"


def test_ik_puts_every_frame_at_its_target(subject, capsys, rng):
    goal = subject.q(rng)
    targets = {f: subject.fk(goal, f) for f in subject.frames}
    # The first frame a full pose, the second (on trees) a position.
    args = [a for k, f in enumerate(subject.frames) for a in ("--target", _target_text(f, targets[f], k == 0))]
    code, data = run_json(capsys, "ik", subject.arg, *subject.frame_args(), *args, "--seed", 3)
    assert code == 0 and data["success"], data
    q = np.array(data["q"])
    for k, frame in enumerate(subject.frames):
        T = subject.fk(q, frame)
        assert np.linalg.norm(T[:3, 3] - targets[frame][:3, 3]) < 1e-5
        if k == 0:
            R = T[:3, :3].T @ targets[frame][:3, :3]
            assert np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)) < 1e-4
        if subject.kind != "serial":
            np.testing.assert_allclose(data["frames"][frame]["reached"]["matrix"], T, atol=1e-12)


def test_ik_one_frame_of_a_tree_with_xyz(capsys, rng):
    s = Subject("mjcf")
    target = s.fk(s.q(rng), "tips_arm")[:3, 3]
    code, data = run_json(capsys, "ik", s.arg, "--frame", "tips_arm", "--xyz", *q_text(target))
    assert code == 0
    q = np.array(data["q"])
    assert np.linalg.norm(s.fk(q, "tips_arm")[:3, 3] - target) < 1e-5
    # Only the arm moves: the object and goal slides keep their home values.
    home = dict(zip(s.model.joint_names, s.model.home))
    for name, value in zip(s.model.joint_names, q):
        if name.startswith(("obj_", "goal_")):
            assert value == home[name]


def test_ik_text_output_and_exit_code(capsys, rng):
    s = Subject("urdf")
    T = s.fk(s.q(rng), "left_gripper")
    code, out, _ = run(capsys, "ik", s.arg, "--frame", "left_gripper", "--target", _target_text("left_gripper", T, False))
    assert code == 0 and out.startswith("solved") and "left_gripper: position target" in out
    line = [ln for ln in out.splitlines() if ln.startswith("q as a line: ")][0]
    q = np.array(line.split(": ")[1].split(), dtype=float)
    assert np.linalg.norm(s.fk(q, "left_gripper")[:3, 3] - T[:3, 3]) < 1e-5
    far = "left_gripper=9,9,9"
    code, out, _ = run(capsys, "ik", s.arg, "--frame", "left_gripper", "--target", far, "--max-restarts", 2)
    assert code == 1 and out.startswith("NOT solved")


# ---------------------------------------------------------------------------- track
def _rows(path):
    with open(path) as handle:
        rows = list(csv.reader(handle))
    return rows[0], np.array(rows[1:], dtype=float)


def test_track_one_frame_runs_on_its_chain(capsys, tmp_path):
    s = Subject("urdf")
    out = tmp_path / "one"
    code, data = run_json(capsys, "track", s.arg, "--frame", "left_gripper", "--line", 0.6, 0.3, 0.3, 0.6, 0.4, 0.3,
                          "--duration", 0.5, "--controller", "pinv", "--out", out)
    assert code == 0 and data["success"] and data["frame"] == "left_gripper"
    assert all(name.startswith("left_") for name in data["joint_names"])
    header, table = _rows(out / "q.csv")
    chain = s.model.chain("left_gripper")
    assert tuple(data["joint_names"]) == chain.joint_names
    q = table[:, 1:1 + chain.dof]
    x = table[:, header.index("x"):header.index("x") + 3]
    # The chain's q, put into the tree's coordinates, moves the tree's frame to the recorded positions.
    full = np.tile(s.model.home, (len(q), 1))
    full[:, [s.model.joint_names.index(n) for n in chain.joint_names]] = q
    np.testing.assert_allclose(s.model.fk(full, "left_gripper")[:, :3, 3], x, atol=1e-9)
    desired = table[:, header.index("x_desired"):header.index("x_desired") + 3]
    np.testing.assert_allclose(desired[[0, -1]], [[0.6, 0.3, 0.3], [0.6, 0.4, 0.3]], atol=1e-9)
    assert (out / "arm.png").stat().st_size > 0


# The transpose law has no feed-forward: it lags a moving target by a few millimetres.
@pytest.mark.parametrize("law, tolerance, gif", [("transpose-robust", 1e-2, []), ("pinv", 1e-3, ["--gif"])])
def test_track_several_frames_holds_the_others(capsys, tmp_path, law, tolerance, gif):
    s = Subject("urdf")
    q0 = s.model.home
    start = s.fk(q0, "left_gripper")[:3, 3]
    end = start + [0.0, 0.05, 0.02]
    out = tmp_path / "two"
    code, data = run_json(capsys, "track", s.arg, "--frame", "left_gripper", "--frame", "right_gripper",
                          "--line", *start, *end, "--duration", 0.5, "--dt", 0.005, "--q0", *q_text(q0), "--out", out,
                          "--controller", law, "--tolerance", tolerance, *gif)
    assert code == 0 and data["success"] and data["frames"] == ["left_gripper", "right_gripper"]
    assert data["controller"] == law and data["status"] == "completed"
    header, table = _rows(out / "q.csv")
    n = s.model.dof
    q = table[:, 1:1 + n]
    poses = s.model.fk(q, ["left_gripper", "right_gripper"])
    for k, frame in enumerate(("left_gripper", "right_gripper")):
        col = header.index(f"x_{frame}")
        np.testing.assert_allclose(poses[:, k, :3, 3], table[:, col:col + 3], atol=1e-9)
        desired = table[:, header.index(f"x_desired_{frame}"):header.index(f"x_desired_{frame}") + 3]
        error = np.linalg.norm(desired - poses[:, k, :3, 3], axis=1)
        np.testing.assert_allclose(table[:, header.index(f"error_{frame}")], error, atol=1e-9)
    assert np.linalg.norm(poses[-1, 0, :3, 3] - end) <= tolerance
    np.testing.assert_allclose(poses[:, 1, :3, 3], np.tile(s.fk(q0, "right_gripper")[:3, 3], (len(q), 1)), atol=1e-6)
    files = ["arm.png", "error.png", "manifest.json", "q.csv", "summary.json"] + (["run.gif"] if gif else [])
    assert sorted(p.name for p in out.iterdir()) == sorted(files)
    assert sorted(os.path.basename(f) for f in data["files"]) == sorted(files)  # as a one-chain run lists them


# ---------------------------------------------------------------------------- bad input
def test_track_frames_starts_far_from_the_limits(capsys, tmp_path):
    """Without --q0 the start is, on the frame's chain, of 8 starts the one farthest from the limits
    (as for one chain), the other joints at home: from the first solution found from home, this
    circle clamps left_s0 at its limit and the gripper falls 5 cm behind under the pseudo-inverse."""
    from kinverse.solve.starts import limit_margin
    s = Subject("urdf")
    out = tmp_path / "circle"
    code, data = run_json(capsys, "track", s.arg, "--frame", "left_gripper", "--frame", "right_gripper",
                          "--circle", 0.7, 0.3, 0.3, 0.05, "--controller", "pinv", "--duration", 2, "--task", "pose",
                          "--out", out, "--no-plots")
    assert code == 0 and data["success"]
    assert data["frame_errors"]["left_gripper"]["max"] < 1e-3
    assert not any(e["kind"] in ("limit", "clamped") for e in data["events"])
    q0 = np.array(data["q0"])
    chain = s.model.chain("left_gripper")
    on_chain = [s.model.joint_names.index(name) for name in chain.joint_names]
    off = np.setdiff1d(np.arange(s.model.dof), on_chain)
    np.testing.assert_array_equal(q0[off], s.model.home[off])
    first = kinverse.solve(s.model, {"left_gripper": s.fk(q0, "left_gripper")}, s.model.home, seed=0,
                           time_budget=2.0, max_restarts=50)
    assert first.success
    assert limit_margin(chain, q0[on_chain]) > limit_margin(chain, np.asarray(first.q)[on_chain])


def test_unknown_frame_lists_near_matches(subject, capsys):
    line = one_line_error(capsys, "fk", subject.arg, "--frame", subject.frames[0] + "x", *["0"] * subject.dof)
    assert f"did you mean {subject.frames[0]!r}" in line


def test_a_serial_robot_has_one_frame_named_tool(capsys):
    line = one_line_error(capsys, "jacobian", "puma560", "--frame", "tol", *["0"] * 6)
    assert "serial robot" in line and "'tool'" in line


def test_tree_without_frame_says_to_give_one(capsys):
    line = one_line_error(capsys, "fk", _baxter(), *["0"] * 17)
    assert "several leaf links" in line and "--frame" in line


@pytest.mark.parametrize("argv, fragment", [
    (["--frame", "left_gripper", "--target", "right_gripper=0.6,0,0.3"], "not given with --frame"),
    (["--frame", "left_gripper", "--frame", "right_gripper", "--target", "left_gripper=0.6,0.3,0.3"],
     "--frame right_gripper has no --target"),
    (["--frame", "left_gripper", "--frame", "right_gripper", "--xyz", "0.6", "0.3", "0.3"], "need a --target"),
    (["--frame", "left_gripper", "--target", "left_gripper=0.6,0.3"], "FRAME=X,Y,Z"),
    (["--frame", "left_gripper", "--target", "left_gripper=0.6,0.3,0.3,2,0,0,0"], "unit norm"),
    (["--frame", "left_gripper", "--target", "left_gripper=0.6,0.3,0.3", "--xyz", "1", "1", "1"], "not both"),
    (["--frame", "left_gripper", "--xyz", "0.6", "0.3", "0.3", "--method", "pinv"], "--method lm"),
    (["--frame", "left_gripper", "--tip-link", "left_gripper", "--xyz", "0.6", "0.3", "0.3"], "--tip-link"),
    (["--frame", "left_gripper", "--frame", "left_gripper", "--xyz", "0.6", "0.3", "0.3"], "twice"),
    (["--frame", "left_gripper", "--xyz", "0.6", "0.3", "0.3", "--q0", "0", "0"], "17 values"),
])
def test_bad_ik_frame_input(capsys, argv, fragment):
    assert fragment in one_line_error(capsys, "ik", _baxter(), *argv)


def test_target_on_a_serial_robot_needs_its_frame(capsys):
    assert "goes with --frame" in one_line_error(capsys, "ik", "puma560", "--target", "tool=0.4,0,0.4")


@pytest.mark.parametrize("argv, fragment", [
    (["--gif", "--no-plots"], "--gif"),
    (["--damping", "0.1"], "--damping applies to --controller dls"),
    (["--controller", "pinv", "--threshold", "0.1"], "--threshold applies to --controller"),
    (["--controller", "dls", "--limits", "null_space"], "null-space term"),
    (["--q0", "0"], "17 values"),
])
def test_bad_track_frames_input(capsys, tmp_path, argv, fragment):
    line = one_line_error(capsys, "track", _baxter(), "--frame", "left_gripper", "--frame", "right_gripper",
                          "--line", 0.6, 0.3, 0.3, 0.6, 0.4, 0.3, "--out", tmp_path / "x", *argv)
    assert fragment in line
    assert not (tmp_path / "x").exists()


def _no_run(*args, **kwargs):
    raise AssertionError("the run started before its output folder was checked")


@pytest.mark.parametrize("several", [False, True])
@pytest.mark.parametrize("case", ["earlier run", "a file", "under a file"])
def test_track_frames_checks_its_output_folder_before_the_run(capsys, tmp_path, monkeypatch, several, case):
    from kinverse.cli import _track_frames
    from kinverse.cli import track as track_command

    # One frame of a tree runs on its chain (kinverse.cli.track), several as one task (_track_frames).
    monkeypatch.setattr(_track_frames if several else track_command, "track", _no_run)
    out = tmp_path / "out"
    if case == "earlier run":
        out.mkdir()
        (out / "q.csv").write_text("an earlier run\n")
    elif case == "a file":
        out.write_text("not a folder\n")
    else:
        (tmp_path / "file").write_text("")
        out = tmp_path / "file" / "out"
    frames = ["--frame", "left_gripper", *(["--frame", "right_gripper"] if several else [])]
    line = one_line_error(capsys, "track", _baxter(), *frames, "--line", 0.6, 0.3, 0.3, 0.6, 0.4, 0.3,
                          "--q0", *["0"] * 17, "--no-plots", "--out", out)
    fragment = {"earlier run": "--force", "a file": "exists and is not a folder", "under a file": "cannot create"}[case]
    assert fragment in line
    if case == "earlier run":
        assert sorted(p.name for p in out.iterdir()) == ["q.csv"]
        assert (out / "q.csv").read_text() == "an earlier run\n"


def test_mjcf_without_mujoco_is_a_kinverse_error(capsys, monkeypatch):
    path = _pusher()
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco now raises ImportError
    for argv in (["fk", path, "--frame", "tips_arm", "0"], ["fk", path, "0"]):
        line = one_line_error(capsys, *argv)
        assert "pip install 'kinverse[mjcf]'" in line


# ---------------------------------------------------------------------------- floating base
def _ant() -> str:
    return os.path.join(os.path.dirname(_pusher()), "ant.xml")


def test_floating_base_coordinates_come_first(capsys, rng):
    path = _ant()
    model = Model.from_mjcf(path, floating=True)
    q = rng.uniform(np.maximum(model.lower, -1.0), np.minimum(model.upper, 1.0))
    _, data = run_json(capsys, "fk", path, "--floating", "--frame", "torso", "--frame", "body4", *q_text(q))
    assert data["joint_names"][:6] == ["floating_x", "floating_y", "floating_z", "floating_yaw", "floating_pitch",
                                       "floating_roll"]
    for frame in ("torso", "body4"):
        np.testing.assert_allclose(data["frames"][frame]["matrix"], model.fk(q, frame), atol=1e-12)
    _, data = run_json(capsys, "jacobian", path, "--floating", "--frame", "body4", *q_text(q))
    np.testing.assert_allclose(data["frames"]["body4"]["jacobian"], model.jacobian(q, "body4"), atol=1e-12)


def test_floating_base_track_runs_the_whole_tree_for_one_frame(capsys, tmp_path):
    path = _ant()
    model = Model.from_mjcf(path, floating=True)
    start = model.fk(model.home, "body4")[:3, 3]
    end = start + [0.0, 0.1, 0.0]
    out = tmp_path / "ant"
    code, data = run_json(capsys, "track", path, "--floating", "--frame", "body4", "--line", *start, *end,
                          "--duration", 0.5, "--dt", 0.005, "--controller", "pinv", "--q0", *q_text(model.home),
                          "--out", out, "--no-plots")
    assert code == 0 and data["frames"] == ["body4"]
    header, table = _rows(out / "q.csv")
    q = table[:, 1:1 + model.dof]
    col = header.index("x_body4")
    np.testing.assert_allclose(model.fk(q, "body4")[:, :3, 3], table[:, col:col + 3], atol=1e-9)
    assert np.linalg.norm(table[-1, col:col + 3] - end) < 1e-3


def test_a_free_joint_needs_floating(capsys):
    path = _ant()
    assert "--floating" in one_line_error(capsys, "fk", path, "--frame", "torso", "0")
    assert "goes with --frame" in one_line_error(capsys, "fk", path, "--floating", "0")
    assert "goes with --frame" in one_line_error(capsys, "fk", "puma560", "--floating", "--frame", "tool",
                                                 *["0"] * 6)
