"""Plots render under Agg into real images and draw the numbers they are given."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from kinverse import KinverseError, MissingDependencyError, manipulability, plotting, robots, singular_values
from kinverse.exceptions import InputError

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")
pytest.importorskip("matplotlib.image")


def _pixels(path):
    image = matplotlib.image.imread(str(path))
    assert image.ndim == 3 and image.shape[0] > 100 and image.shape[1] > 100
    return image[..., :3]


def _assert_drawn(path):
    """A real picture: many distinct colours and a fair share of non-background pixels."""
    rgb = _pixels(path)
    assert rgb.std() > 0.05
    assert np.mean(np.any(rgb < 0.9, axis=-1)) > 0.01
    assert len(np.unique(rgb.reshape(-1, 3).round(2), axis=0)) > 20


@pytest.fixture
def run():
    robot = robots.load("panda")
    t = np.linspace(0.0, 2.0, 120)
    q = robot.home + 0.4 * np.sin(t)[:, None] * np.linspace(0.5, 1.0, robot.dof)
    qdot = 0.4 * np.cos(t)[:, None] * np.linspace(0.5, 1.0, robot.dof)
    return robot, t, q, qdot


def test_tracking_error_plot(tmp_path):
    t = np.linspace(0, 1, 50)
    e = 1e-3 * np.exp(-3 * t)
    ax = plotting.plot_tracking_error(t, e, label="plain", tolerance=1e-4)
    plotting.plot_tracking_error(t, 0.5 * e, ax=ax, label="robust")
    lines = [line for line in ax.get_lines() if line.get_label() in ("plain", "robust")]
    assert len(lines) == 2
    np.testing.assert_allclose(lines[1].get_ydata(), 0.5 * e)
    path = plotting.save_figure(ax.figure, tmp_path / "error.png")
    _assert_drawn(path)


def test_series_plot_images_differ_with_data(tmp_path):
    t = np.linspace(0, 1, 50)
    a = plotting.plot_series(t, np.sin(6 * t), ylabel="a")
    b = plotting.plot_series(t, np.column_stack([np.cos(6 * t), t]), labels=["cos", "t"], limits=(-0.5, 0.5))
    pa = plotting.save_figure(a.figure, tmp_path / "a.png")
    pb = plotting.save_figure(b.figure, tmp_path / "b.png")
    _assert_drawn(pa)
    _assert_drawn(pb)
    assert not np.array_equal(_pixels(pa), _pixels(pb))
    with pytest.raises(InputError, match="labels"):
        plotting.plot_series(t, np.column_stack([t, t]), labels=["one"])


def test_joint_plot_shades_limits(run, tmp_path):
    robot, t, q, qdot = run
    fig = plotting.plot_joints(robot, t, q, qdot)
    axes = fig.axes
    assert len(axes) == 2 * robot.dof
    for i in range(robot.dof):
        pos, vel = axes[2 * i], axes[2 * i + 1]
        np.testing.assert_allclose(pos.get_lines()[0].get_ydata(), q[:, i])
        # One shaded band beyond each finite limit, drawn at the limit.
        limits = sorted(line.get_ydata()[0] for line in pos.get_lines()[1:])
        np.testing.assert_allclose(limits, [robot.lower[i], robot.upper[i]])
        vlimits = sorted(line.get_ydata()[0] for line in vel.get_lines()[1:])
        np.testing.assert_allclose(vlimits, [-robot.velocity_limits[i], robot.velocity_limits[i]])
        assert len(pos.patches) == 2
    _assert_drawn(plotting.save_figure(fig, tmp_path / "joints.png"))
    fig2 = plotting.plot_joints(robot, t, q)  # positions only
    assert len(fig2.axes) == robot.dof


def test_joint_plot_without_limits_draws_no_band():
    robot = robots.load("planar2r")
    t = np.linspace(0, 1, 10)
    q = np.zeros((10, 2))
    fig = plotting.plot_joints(robot, t, q)
    for i, ax in enumerate(fig.axes):
        assert len(ax.patches) == int(np.isfinite(robot.lower[i])) + int(np.isfinite(robot.upper[i]))


def test_conditioning_plot_matches_kinematics(run, tmp_path):
    robot, t, q, _ = run
    fig = plotting.plot_conditioning(robot, t, q, rows=[0, 1, 2])
    top, bottom = fig.axes
    J = robot.jacobian(q)
    np.testing.assert_allclose(top.get_lines()[0].get_ydata(), manipulability(J, [0, 1, 2]), rtol=1e-9)
    np.testing.assert_allclose(bottom.get_lines()[0].get_ydata(), singular_values(J, [0, 1, 2])[:, -1], rtol=1e-9)
    _assert_drawn(plotting.save_figure(fig, tmp_path / "cond.png"))


def test_arm_plot_ends_at_the_tool(run, tmp_path):
    robot, _, q, _ = run
    T = robot.fk(q)
    ax = plotting.plot_arm(robot, q[-1], desired=T, actual=T[:, :3, 3] + 0.01)
    arm = ax.get_lines()[0]
    xs, ys, zs = arm.get_data_3d()
    np.testing.assert_allclose([xs[-1], ys[-1], zs[-1]], T[-1, :3, 3], atol=1e-12)
    np.testing.assert_allclose([xs[0], ys[0], zs[0]], robot.base[:3, 3], atol=1e-12)
    labels = [line.get_label() for line in ax.get_lines()]
    assert "desired path" in labels and "actual path" in labels
    _assert_drawn(plotting.save_figure(ax.figure, tmp_path / "arm.png"))
    with pytest.raises(InputError, match="poses"):
        plotting.plot_arm(robot, q[-1], desired=np.zeros((5, 2)))


def test_animation_writes_a_gif(run, tmp_path):
    from PIL import Image

    robot, t, q, _ = run
    path = tmp_path / "run.gif"
    plotting.save_animation(robot, t, q, path, desired=robot.fk(q), frames=6, dpi=40)
    with Image.open(path) as gif:
        assert gif.n_frames == 6
        frames = []
        for k in (0, gif.n_frames - 1):
            gif.seek(k)
            frames.append(np.asarray(gif.convert("RGB"), dtype=float))
    assert frames[0].std() > 5
    assert not np.array_equal(frames[0], frames[1])  # the arm moved
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.gif"]  # no temporary left


def test_track_figures_of_a_real_run(tmp_path):
    import kinverse
    from kinverse import trajectories

    robot = robots.load("planar2r")
    q0 = np.array([0.3, 1.2])
    p0 = robot.fk(q0)[:3, 3]
    trajectory = trajectories.line(p0, p0 + [0.2, 0.1, 0.0], duration=0.5, dt=0.005)
    result = kinverse.track(robot, trajectory, q0, kinverse.JacobianTranspose(20.0, robust=True),
                            task=kinverse.Task.select([0, 1]))
    figures = plotting.track_figures(robot, result, tolerance=1e-3)
    assert sorted(figures) == ["arm", "conditioning", "error", "joints"]
    np.testing.assert_allclose(figures["error"].axes[0].get_lines()[0].get_ydata(), result.error_norm)
    desired = next(line for line in figures["arm"].axes[0].get_lines() if line.get_label() == "desired path")
    np.testing.assert_allclose(desired.get_data_3d()[0], trajectory.positions[:, 0])
    for name, fig in figures.items():
        _assert_drawn(plotting.save_figure(fig, tmp_path / f"{name}.png"))


def test_bad_shapes_are_input_errors(run):
    robot, t, q, _ = run
    with pytest.raises(InputError, match="columns"):
        plotting.plot_joints(robot, t, q[:, :3])
    with pytest.raises(InputError, match="match t"):
        plotting.plot_tracking_error(t, np.zeros(3))
    with pytest.raises(InputError, match="frames"):
        plotting.save_animation(robot, t, q, "/nonexistent/x.gif", frames=1)


def test_missing_matplotlib_gives_the_fix(monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)
    with pytest.raises(MissingDependencyError) as info:
        plotting.plot_tracking_error([0, 1], [0, 1])
    assert isinstance(info.value, ImportError) and isinstance(info.value, KinverseError)
    assert "pip install 'kinverse[plot]'" in str(info.value)


def test_animation_progress_bar_only_when_asked(run, tmp_path, capsys):
    robot, t, q, _ = run
    plotting.save_animation(robot, t, q, tmp_path / "a.gif", frames=3, dpi=30)
    assert capsys.readouterr().err == ""
    plotting.save_animation(robot, t, q, tmp_path / "b.gif", frames=3, dpi=30, show_progress=True)
    assert "rendering b.gif" in capsys.readouterr().err


def _tree_models():
    """A URDF tree (example-robot-data's Baxter) and an MJCF tree (gymnasium's pusher), as available."""
    import importlib.metadata
    import os

    from kinverse import Model

    models = []
    try:
        dist = importlib.metadata.distribution("example-robot-data")
        path = next(str(dist.locate_file(f)) for f in dist.files or () if str(f).endswith("baxter_description/urdf/baxter.urdf"))
        models.append(pytest.param(lambda: Model.from_urdf(path), ["left_gripper", "right_gripper"], id="baxter"))
    except (importlib.metadata.PackageNotFoundError, StopIteration):
        pass
    try:
        import gymnasium
        import mujoco  # noqa: F401

        pusher = os.path.join(os.path.dirname(gymnasium.__file__), "envs", "mujoco", "assets", "pusher.xml")
        models.append(pytest.param(lambda: Model.from_mjcf(pusher), ["tips_arm", "object"], id="pusher-mjcf"))
    except ImportError:
        pass
    return models


@pytest.mark.parametrize("make, frames", _tree_models())
def test_tree_plot_draws_every_segment_at_the_frames(make, frames, tmp_path, rng):
    model = make()
    q = rng.uniform(np.maximum(model.lower, -2.0), np.minimum(model.upper, 2.0))
    ax = plotting.plot_model(model, q, frames, desired=model.fk(q[None], frames[0]), title="tree")
    lines = {line.get_gid(): line for line in ax.get_lines() if line.get_gid()}
    drawn = np.column_stack(lines["links"].get_data_3d())
    ends = drawn.reshape(-1, 3, 3)
    assert np.all(np.isnan(ends[:, 2]))  # NaN rows separate the segments
    poses = model.fk(q)
    # Every frame but the root is the child end of exactly one segment, starting at its parent frame.
    children = [model.frames.index(name) for name in model.frames[1:]]
    assert len(ends) == len(children)
    for start, end in ends[:, :2]:
        k = int(np.argmin(np.linalg.norm(poses[:, :3, 3] - end, axis=1)))
        np.testing.assert_allclose(end, poses[k, :3, 3], atol=1e-12)
        assert np.min(np.linalg.norm(poses[:, :3, 3] - start, axis=1)) < 1e-12
    _, pairs = plotting.tree_segments(model, q)
    np.testing.assert_allclose(ends[:, 0], poses[pairs[:, 0], :3, 3], atol=1e-12)
    np.testing.assert_allclose(ends[:, 1], poses[pairs[:, 1], :3, 3], atol=1e-12)
    assert sorted(pairs[:, 1].tolist()) == children
    # Each segment joins a link to its parent as the file says (the joint whose child it is; through
    # the unnamed links between the joints of one MJCF body).
    by_child = model.description.by_child
    for parent, child in pairs:
        above = by_child[model.frames[child]].parent
        while above not in model.frames:
            above = by_child[above].parent
        assert above == model.frames[parent]
    for name in frames:
        marker = np.array([v[0] for v in lines[f"frame:{name}"].get_data_3d()])
        np.testing.assert_allclose(marker, model.fk(q, name)[:3, 3], atol=1e-12)
    np.testing.assert_allclose(np.column_stack(lines["frames"].get_data_3d()), poses[:, :3, 3], atol=1e-12)
    _assert_drawn(plotting.save_figure(ax.figure, tmp_path / "tree.png"))
    with pytest.raises(KinverseError, match="did you mean"):
        plotting.plot_model(model, q, [frames[0] + "x"])
    with pytest.raises(InputError, match="one configuration"):
        plotting.plot_model(model, np.tile(q, (2, 1)))


@pytest.mark.parametrize("make, frames", _tree_models()[:1])
def test_tree_animation_writes_a_gif(make, frames, tmp_path):
    model = make()
    t = np.linspace(0.0, 1.0, 20)
    q = model.home + 0.3 * np.sin(t)[:, None]
    q = np.clip(q, model.lower, model.upper)
    fig = plotting.save_animation(model, t, q, tmp_path / "tree.gif", frame=frames[0], frames=4)
    ax = fig.axes[0]
    links = next(line for line in ax.get_lines() if line.get_label() == "arm")
    drawn = np.column_stack(links.get_data_3d()).reshape(-1, 3, 3)
    poses, pairs = plotting.tree_segments(model, q[-1])
    np.testing.assert_allclose(drawn[:, 1], poses[pairs[:, 1], :3, 3], atol=1e-12)  # the last frame drawn
    assert (tmp_path / "tree.gif").read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    with pytest.raises(InputError, match="frame=NAME"):
        plotting.save_animation(model, t, q, tmp_path / "x.gif")


def test_save_figure_names_what_is_wrong(tmp_path):
    t = np.linspace(0.0, 3.0, 50)
    fig = plotting.plot_series(t, np.c_[np.sin(t), np.cos(t)], labels=["sin", "cos"]).figure
    with pytest.raises(InputError, match="fig must be a matplotlib Figure, got NoneType"):
        plotting.save_figure(None, tmp_path / "a.png")
    with pytest.raises(InputError, match=r"cannot save a figure as 'a.xyz'.*'png'"):
        plotting.save_figure(fig, tmp_path / "a.xyz")
    with pytest.raises(InputError, match="cannot write figure .*No such file or directory"):
        plotting.save_figure(fig, tmp_path / "missing" / "a.png")
    (tmp_path / "file").write_text("")
    with pytest.raises(InputError, match="cannot write figure .*Not a directory"):
        plotting.save_figure(fig, tmp_path / "file" / "a.png")
    assert list(tmp_path.iterdir()) == [tmp_path / "file"]  # no temporary left behind
    _assert_drawn(plotting.save_figure(fig, tmp_path / "a.png", dpi=80))


def test_figures_of_a_run_refuse_a_result_of_another_kind():
    import kinverse

    robot = robots.load("ur5")
    q = robot.home + 0.3
    line = kinverse.trajectories.line(robot.fk(q)[:3, 3], robot.fk(q)[:3, 3] + 0.01, 0.05, 0.01)
    run = kinverse.track(robot, line, q, kinverse.PseudoInverse(10.0))
    with pytest.raises(InputError, match="result must be a kinverse.TrackResult, got NoneType"):
        plotting.track_figures(robot, None)
    with pytest.raises(InputError, match=r"kinverse.PathResult .*got TrackResult \(it has no position_error"):
        plotting.path_figures(robot, run)
    path = kinverse.solve_path(robot, np.tile(robot.fk(q), (4, 1, 1)), q)
    with pytest.raises(InputError, match=r"q_independent .* must have shape \(4, 6\), got \(3, 6\)"):
        plotting.path_figures(robot, path, np.zeros((3, 6)))
    assert set(plotting.path_figures(robot, path, path.q)) == {"joints", "error", "comparison"}


def test_series_of_objects_or_text_are_named():
    for bad in (object(), "abc", [[0.0], [0.0, 1.0]], None):
        with pytest.raises(InputError, match="values"):
            plotting.plot_series(np.arange(2.0), bad)
        with pytest.raises(InputError, match=r"t \(times \[s\]\)"):
            plotting.plot_series(bad, np.zeros(2))


def test_a_tolerance_line_must_be_a_positive_number():
    for bad in (-1.0, 0.0, np.nan, "a"):
        with pytest.raises(InputError, match="tolerance"):
            plotting.plot_tracking_error(np.arange(3.0), np.ones(3), tolerance=bad)
    assert plotting.plot_tracking_error(np.arange(3.0), np.ones(3), tolerance=1e-3).get_legend() is not None
