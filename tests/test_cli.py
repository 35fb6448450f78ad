"""The command line through main(argv), and once per subcommand as a real process."""

from __future__ import annotations

import argparse
import csv
import errno
import importlib
import json
import os
import pathlib
import subprocess
import sys
import types

import numpy as np
import pytest
from helpers import numeric_jacobian
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kinverse import Robot, cli, robots
from kinverse._outputs import check_outputs
from kinverse.cli import _common as common
from kinverse.cli import bench as cli_bench
from kinverse.cli import robots as cli_robots
from kinverse.cli import track as cli_track
from kinverse.exceptions import ModelError
from kinverse.transforms import quaternion_to_matrix, rpy_to_matrix

ROOT = pathlib.Path(__file__).resolve().parent.parent
DATA = pathlib.Path(__file__).resolve().parent / "data"


def run(capsys, *argv):
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys, *argv):
    code, out, err = run(capsys, *argv, "--json")
    assert err == "" or code != 0, err
    return code, json.loads(out)


def assert_one_line_error(code, err, *fragments):
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ")
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


# ---------------------------------------------------------------------------- robots
def test_robots_lists_every_built_in(capsys):
    code, out, _ = run(capsys, "robots")
    assert code == 0
    for name in robots.names():
        assert name in out
    code, rows = run_json(capsys, "robots")
    assert [r["name"] for r in rows] == robots.names()
    for row in rows:
        robot = robots.load(row["name"])
        assert row["dof"] == robot.dof
        assert row["joints"] == "".join("P" if p else "R" for p in robot.prismatic)


@pytest.mark.parametrize("name", robots.names())
def test_robots_shows_one(capsys, name):
    robot = robots.load(name)
    code, out, _ = run(capsys, "robots", name)
    assert code == 0 and all(j in out for j in robot.joint_names)
    code, data = run_json(capsys, "robots", name)
    assert [j["name"] for j in data["joints"]] == list(robot.joint_names)
    np.testing.assert_allclose(data["home"], robot.home)
    np.testing.assert_allclose(data["home_pose"]["matrix"], robot.fk(robot.home), atol=1e-12)
    for joint, lower in zip(data["joints"], robot.lower):
        assert joint["lower"] == (lower if np.isfinite(lower) else None)


def test_unknown_robot_lists_the_valid_names(capsys):
    code, _, err = run(capsys, "robots", "pumaa")
    assert_one_line_error(code, err, "unknown robot 'pumaa'", "puma560", "panda")
    code, _, err = run(capsys, "fk", "nosuch", "0")
    assert_one_line_error(code, err, "unknown robot 'nosuch'")


# ---------------------------------------------------------------------------- fk
def test_fk_matches_the_closed_form_of_dexter(capsys):
    # docs/paper.md: q = (0.2, 0.3, 0.4, -0.8) -> p = (-0.0178, 0.7039, 0.5).
    code, data = run_json(capsys, "fk", "dexter", 0.2, 0.3, 0.4, -0.8)
    assert code == 0
    q1, q2, q3, q4 = 0.2, 0.3, 0.4, -0.8
    r = 0.4 * np.cos(q3) + 0.4 * np.cos(q3 + q4)
    expected = [q1 - r * np.sin(q2), r * np.cos(q2), 0.5 + 0.4 * np.sin(q3) + 0.4 * np.sin(q3 + q4)]
    np.testing.assert_allclose(data["xyz"], expected, atol=1e-12)
    np.testing.assert_allclose(data["xyz"], [-0.0178, 0.7039, 0.5], atol=1e-4)
    R = np.array(data["matrix"])[:3, :3]
    np.testing.assert_allclose(quaternion_to_matrix(data["quaternion_wxyz"]), R, atol=1e-12)
    np.testing.assert_allclose(rpy_to_matrix(*data["rpy"]), R, atol=1e-12)


def test_fk_text_names_the_conventions(capsys):
    code, out, _ = run(capsys, "fk", "puma560", 0, 0.5, -0.5, 0, 0.3, 0)
    assert code == 0
    assert "quaternion (w, x, y, z)" in out and "Rz(yaw) Ry(pitch) Rx(roll)" in out


def test_fk_degrees_equal_radians_and_leave_prismatic_joints_alone(capsys):
    _, rad = run_json(capsys, "fk", "stanford", 0.1, -0.4, 0.3, 0.2, 0.5, -0.6)
    deg = np.degrees([0.1, -0.4, 0.3, 0.2, 0.5, -0.6])
    deg[2] = 0.3  # the Stanford arm's third joint slides [m]
    _, data = run_json(capsys, "fk", "stanford", *deg, "--deg")
    np.testing.assert_allclose(data["matrix"], rad["matrix"], atol=1e-12)


@pytest.mark.parametrize("bad, fragment", [("abc", "expected a number, got 'abc'"),
                                           ("nan", "expected a finite number"),
                                           ("inf", "expected a finite number"),
                                           ("-inf", "expected a finite number"),
                                           ("-nan", "expected a finite number")])
def test_fk_bad_numbers(capsys, bad, fragment):
    code, _, err = run(capsys, "fk", "dexter", 0, 0, bad, 0)
    assert_one_line_error(code, err, fragment)


def test_fk_negative_numbers_in_any_notation(capsys):
    q = [-1e-3, -0.5, -1.5e-1, -2]
    code, data = run_json(capsys, "fk", "dexter", *q)
    assert code == 0
    np.testing.assert_allclose(data["matrix"], robots.load("dexter").fk(q), atol=1e-15)


def test_fk_wrong_number_of_joints(capsys):
    code, _, err = run(capsys, "fk", "dexter", 0, 0)
    assert_one_line_error(code, err, "needs 4 joint values", "q2_waist")


def test_fk_of_a_urdf_path_equals_the_built_in(capsys):
    q = [0.1, 0.4, -0.3, 0.9]
    _, builtin = run_json(capsys, "fk", "dexter", *q)
    code, data = run_json(capsys, "fk", DATA / "dexter.urdf", *q)
    assert code == 0
    np.testing.assert_allclose(data["matrix"], builtin["matrix"], atol=1e-9)


def test_unreadable_urdf_files(capsys, tmp_path):
    code, _, err = run(capsys, "fk", tmp_path / "missing.urdf", 0)
    assert_one_line_error(code, err, "cannot read URDF file", "missing.urdf")
    code, _, err = run(capsys, "fk", str(tmp_path) + "/", 0)
    assert code == 2 and "error:" in err
    junk = tmp_path / "junk.urdf"
    junk.write_bytes(b"\x00\xff<robot")
    code, _, err = run(capsys, "fk", junk, 0)
    assert code == 2 and len(err.strip().splitlines()) == 1
    code, _, err = run(capsys, "fk", DATA / "dexter.urdf", "--tip-link", "nolink", 0, 0, 0, 0)
    assert code == 2 and "nolink" in err
    code, _, err = run(capsys, "fk", "dexter", "--tip-link", "tool", 0, 0, 0, 0)
    assert_one_line_error(code, err, "apply to a URDF or MJCF path")


# ---------------------------------------------------------------------------- jacobian
def test_jacobian_against_finite_differences(capsys):
    robot = robots.load("panda")
    q = robot.home + 0.1
    code, data = run_json(capsys, "jacobian", "panda", *q)
    assert code == 0
    J = np.array(data["jacobian"])
    np.testing.assert_allclose(J, numeric_jacobian(robot, q), atol=1e-6)
    np.testing.assert_allclose(data["column_norms"], np.linalg.norm(J, axis=0), rtol=1e-12)
    assert data["manipulability"] == pytest.approx(np.sqrt(np.linalg.det(J @ J.T)), rel=1e-8)
    assert data["singular"] is False and data["rank"] == 6


def test_jacobian_reports_the_shoulder_singularity(capsys):
    # q3 = pi/2, q4 = 0 puts DEXTER's tool on the q2 axis: ||j2|| = 0 (docs/paper.md).
    code, data = run_json(capsys, "jacobian", "dexter", 0, 0, np.pi / 2, 0, "--rows", 0, 1, 2)
    assert code == 0
    assert data["singular"] is True and data["null_columns"] == ["q2_waist"]
    assert data["condition_number"] is None or data["condition_number"] > 1e12
    code, out, _ = run(capsys, "jacobian", "dexter", 0, 0, np.pi / 2, 0, "--rows", 0, 1, 2)
    assert "null columns" in out and "q2_waist" in out


def test_jacobian_bad_rows(capsys):
    code, _, err = run(capsys, "jacobian", "dexter", 0, 0, 0, 0, "--rows", 0, 7)
    assert_one_line_error(code, err, "0..5")


# ---------------------------------------------------------------------------- conventions
SUBCOMMANDS = list(cli.COMMANDS)


def test_docstring_lists_every_subcommand_and_the_parser_has_them():
    listed = [line.split("``")[1] for line in cli.__doc__.splitlines() if line.startswith("- ``")]
    assert listed == list(cli.COMMANDS)
    sub = next(a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert list(sub.choices) == list(cli.COMMANDS)
    for name in cli.COMMANDS:
        assert importlib.import_module(f"kinverse.cli.{name}").__doc__.startswith(f"``kinverse {name}``")


def test_a_new_subcommand_is_one_module_and_one_line(capsys, monkeypatch):
    module = types.ModuleType("kinverse.cli.hello")
    module.__doc__ = "``kinverse hello``: say hello."

    def register(sub):
        p = common.add_command(sub, "hello", "say hello", "examples:\n  kinverse hello Ada", hello)
        p.add_argument("name")

    def hello(args):
        if args.json:
            common.print_json({"hello": args.name})
        else:
            print(f"hello {args.name}")
        return 0

    module.register = register
    monkeypatch.setitem(sys.modules, "kinverse.cli.hello", module)
    monkeypatch.setattr(cli, "COMMANDS", (*cli.COMMANDS, "hello"))
    code, out, _ = run(capsys, "hello", "Ada", "--json")
    assert code == 0 and json.loads(out) == {"hello": "Ada"}
    code, out, _ = run(capsys, "hello", "--help")
    assert "--json" in out and "--debug" in out and "kinverse hello Ada" in out


def test_a_module_that_registers_nothing_is_a_bug_found_at_once(monkeypatch):
    module = types.ModuleType("kinverse.cli.broken")
    module.register = lambda sub: None
    monkeypatch.setitem(sys.modules, "kinverse.cli.broken", module)
    monkeypatch.setattr(cli, "COMMANDS", (*cli.COMMANDS, "broken"))
    with pytest.raises(RuntimeError, match="did not add the subcommand 'broken'"):
        cli.build_parser()


@pytest.mark.parametrize("command", SUBCOMMANDS)
def test_help_has_a_worked_example(capsys, command):
    code, out, _ = run(capsys, command, "--help")
    assert code == 0
    assert "example" in out and f"kinverse {command}" in out
    assert "--json" in out and "--debug" in out


def test_usage_errors_exit_2(capsys):
    code, _, err = run(capsys)
    assert code == 2 and "error:" in err
    code, _, err = run(capsys, "frobnicate")
    assert_one_line_error(code, err, "invalid choice")


def test_debug_shows_the_traceback(capsys):
    with pytest.raises(ModelError):
        cli.main(["--debug", "fk", "nosuch", "0"])
    with pytest.raises(ModelError):
        cli.main(["fk", "nosuch", "0", "--debug"])


def test_internal_errors_are_one_line_with_exit_3(capsys, monkeypatch):
    def broken(args):
        raise ZeroDivisionError("oops")

    monkeypatch.setattr(cli_robots, "run", broken)
    code, _, err = run(capsys, "robots")
    assert code == 3 and err.count("\n") == 1 and "ZeroDivisionError: oops" in err and "--debug" in err


# ---------------------------------------------------------------------------- paper, bench
def test_bench_lists_the_checkout_benchmarks(capsys):
    code, out, _ = run(capsys, "bench", "--list")
    assert code == 0 and "kinematics" in out
    code, data = run_json(capsys, "bench", "--list")
    assert "kinematics" in data and pathlib.Path(data["kinematics"]).is_file()
    code, _, err = run(capsys, "bench", "nosuch")
    assert_one_line_error(code, err, "unknown benchmark 'nosuch'", "kinematics")


def test_bench_runs_a_script_and_passes_its_status(capsys, monkeypatch, tmp_path):
    (tmp_path / "benchmarks").mkdir()
    (tmp_path / "benchmarks" / "bench_echo.py").write_text(
        "import sys\nprint('echo', *sys.argv[1:])\nsys.exit(int(sys.argv[1]))\n")
    monkeypatch.setattr(cli_bench, "_source_root", lambda: tmp_path)
    # Everything after the benchmark name goes to the script, --json included.
    code, out, _ = run(capsys, "bench", "--json", "echo", "0", "--quick", "--json")
    data = json.loads(out)
    assert code == 0 and data["returncode"] == 0 and data["stdout"] == "echo 0 --quick --json\n"
    code, out, _ = run(capsys, "bench", "--json", "echo", "3")
    assert code == 1 and json.loads(out)["returncode"] == 3


def test_bench_outside_a_checkout(capsys, monkeypatch):
    monkeypatch.setattr(cli_bench, "_source_root", lambda: None)
    code, _, err = run(capsys, "bench")
    assert_one_line_error(code, err, "not installed", "not in the wheel")


# ---------------------------------------------------------------------------- track
LINE = ["--line", -0.2, 0.3, 0.3, 0.2, 0.3, 0.3, "--duration", 2.0]


def _q_csv(folder):
    with open(folder / "q.csv") as handle:
        header = handle.readline().strip().split(",")
    return header, np.loadtxt(folder / "q.csv", delimiter=",", skiprows=1)


def test_track_a_line_writes_a_consistent_q_csv(capsys, tmp_path):
    robot = robots.load("dexter")
    out = tmp_path / "run"
    code, summary = run_json(capsys, "track", "dexter", *LINE, "--out", out, "--no-plots")
    assert code == 0 and summary["success"] and summary["status"] == "completed"
    header, table = _q_csv(out)
    n = robot.dof
    assert header[0] == "t" and header[1:1 + n] == [f"q_{j}" for j in robot.joint_names]
    assert table.shape == (summary["steps"], 1 + 2 * n + 7)
    q = table[:, 1:1 + n]
    # The actual columns are the FK of the q columns; the error is desired minus actual.
    np.testing.assert_allclose(table[:, -4:-1], robot.fk(q)[:, :3, 3], atol=1e-8)
    np.testing.assert_allclose(table[:, -1], np.linalg.norm(table[:, -7:-4] - table[:, -4:-1], axis=1), atol=1e-8)
    np.testing.assert_allclose(table[[0, -1], -7:-4], [[-0.2, 0.3, 0.3], [0.2, 0.3, 0.3]], atol=1e-12)
    # q[k + 1] = q[k] + T qdot[k] (Euler) where no joint was clamped.
    np.testing.assert_allclose(q[1:], q[:-1] + 1e-3 * table[:-1, 1 + n:1 + 2 * n], atol=1e-8)
    assert summary["final_error"] == pytest.approx(table[-1, -1], rel=1e-6)
    assert json.loads((out / "summary.json").read_text()) == summary


def test_track_refuses_to_overwrite_without_force(capsys, tmp_path):
    args = ["track", "dexter", *LINE, "--out", tmp_path, "--no-plots"]
    assert run(capsys, *args)[0] == 0
    before = (tmp_path / "q.csv").stat().st_mtime_ns
    code, _, err = run(capsys, *args)
    assert_one_line_error(code, err, "already exist", "--force")
    assert (tmp_path / "q.csv").stat().st_mtime_ns == before
    assert run(capsys, *args, "--force")[0] == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["manifest.json", "q.csv", "summary.json"]  # no temporaries


def test_track_exit_1_when_diverged_or_outside_tolerance(capsys, tmp_path):
    # Far past the gain bound of T k sigma_max^2 < 2 (clamping at the limits would contain it).
    code, summary = run_json(capsys, "track", "dexter", *LINE, "--controller", "transpose", "--gain", 1e5,
                             "--limits", "ignore", "--out", tmp_path / "a", "--no-plots")
    assert code == 1 and summary["diverged_at"] is not None and not summary["success"]
    code, summary = run_json(capsys, "track", "dexter", *LINE, "--tolerance", 1e-15,
                             "--out", tmp_path / "b", "--no-plots")
    assert code == 1 and summary["diverged_at"] is None and summary["final_error"] > 1e-15


@pytest.mark.parametrize("controller", ["transpose", "pinv", "dls"])
def test_track_controllers(capsys, tmp_path, controller):
    code, summary = run_json(capsys, "track", "dexter", *LINE, "--controller", controller,
                             "--out", tmp_path, "--no-plots")
    assert code == 0 and summary["controller"] == controller and summary["max_error"] < 0.05


def test_track_a_circle_with_plots_and_gif(capsys, tmp_path):
    import matplotlib.image

    code, out, _ = run(capsys, "track", "panda", "--circle", 0.4, 0.0, 0.5, 0.1, "--duration", 1.0,
                       "--dt", 0.005, "--controller", "dls", "--out", tmp_path, "--gif")
    assert code == 0, out
    for name in ("error", "joints", "conditioning", "arm"):
        image = matplotlib.image.imread(str(tmp_path / f"{name}.png"))
        assert image[..., :3].std() > 0.05
    from PIL import Image

    with Image.open(tmp_path / "run.gif") as gif:
        assert gif.n_frames > 10
    _, table = _q_csv(tmp_path)
    radius = np.linalg.norm(table[:, -7:-4] - [0.4, 0.0, 0.5], axis=1)
    np.testing.assert_allclose(radius, 0.1, atol=1e-12)


def test_track_a_path_file(capsys, tmp_path):
    t = np.linspace(0.0, 1.0, 6)
    xyz = np.column_stack([np.linspace(-0.2, 0.2, 6), np.full(6, 0.3), np.full(6, 0.25)])
    rows = ["t,x,y,z"] + [f"{ti},{x},{y},{z}" for ti, (x, y, z) in zip(t, xyz)]
    (tmp_path / "path.csv").write_text("\n".join(rows) + "\n")
    code, _ = run_json(capsys, "track", "panda", "--path", tmp_path / "path.csv", "--out", tmp_path / "csv",
                       "--controller", "pinv", "--no-plots")
    assert code == 0
    _, table = _q_csv(tmp_path / "csv")
    # Resampled every dt, through the given samples (linear between them).
    np.testing.assert_allclose(table[:, 0], np.arange(1001) * 1e-3, atol=1e-12)
    np.testing.assert_allclose(table[::200, -7:-4], xyz, atol=1e-12)
    samples = [{"t": ti, "x": x, "y": y, "z": z} for ti, (x, y, z) in zip(t, xyz)]
    (tmp_path / "path.json").write_text(json.dumps(samples))
    code, _ = run_json(capsys, "track", "panda", "--path", tmp_path / "path.json", "--out", tmp_path / "json",
                       "--controller", "pinv", "--no-plots")
    assert code == 0
    np.testing.assert_allclose(_q_csv(tmp_path / "json")[1], table)


def test_track_a_timed_pose_path(capsys, tmp_path):
    robot = robots.load("ur5")
    q0 = np.array([0.3, -1.2, 1.5, -1.0, 1.2, 0.4])
    T = robot.fk(q0)
    from kinverse.transforms import matrix_to_quaternion

    w = matrix_to_quaternion(T[:3, :3])
    lines = ["t,x,y,z,qw,qx,qy,qz"] + [f"{s},{T[0, 3] + 0.1 * s},{T[1, 3]},{T[2, 3]},{w[0]},{w[1]},{w[2]},{w[3]}"
                                       for s in (0.0, 0.5, 1.0)]
    (tmp_path / "pose.csv").write_text("\n".join(lines))
    code, summary = run_json(capsys, "track", "ur5", "--path", tmp_path / "pose.csv", "--task", "pose",
                             "--controller", "pinv", "--q0", *q0, "--out", tmp_path / "o", "--no-plots")
    assert code == 0 and summary["task"] == "pose" and summary["max_error"] < 1e-5
    _, table = _q_csv(tmp_path / "o")
    robot_T = robot.fk(table[:, 1:7])
    np.testing.assert_allclose(robot_T[:, :3, :3], np.broadcast_to(T[:3, :3], robot_T[:, :3, :3].shape), atol=1e-5)


HOSTILE = {
    "columns.csv": ("t,x,y\n0,0,0\n1,0,0\n", "columns must be t,x,y,z"),
    "extra.csv": ("t,x,y,z,w\n0,0,0,0,1\n1,0,0,0,1\n", "columns must be"),
    "repeat.csv": ("t,x,x,z\n0,0,0,0\n1,0,0,0\n", "columns must be"),
    "nan.csv": ("t,x,y,z\n0,0.1,0.2,0.3\n1,nan,0.2,0.3\n", "sample 2 has a non-finite x"),
    "inf.csv": ("t,x,y,z\n0,0.1,0.2,0.3\n1,0.1,inf,0.3\n", "non-finite y"),
    "huge.csv": ("t,x,y,z\n0,0.1,0.2,0.3\n1,0.1,0.2,1e9\n", "beyond 1000 m"),
    "backwards.csv": ("t,x,y,z\n0,0.1,0.2,0.3\n1,0.1,0.2,0.3\n0.5,0.1,0.2,0.3\n", "times must strictly increase"),
    "same.csv": ("t,x,y,z\n0,0.1,0.2,0.3\n0,0.1,0.2,0.3\n", "strictly increase"),
    "text.csv": ("t,x,y,z\n0,0.1,0.2,0.3\n1,one,0.2,0.3\n", "not a number"),
    "ragged.csv": ("t,x,y,z\n0,0.1,0.2,0.3\n1,0.1,0.2\n", "line 3 has 3 fields"),
    "empty.csv": ("", "is empty"),
    "single.csv": ("t,x,y,z\n0,0.1,0.2,0.3\n", "at least two samples"),
    "quat.csv": ("t,x,y,z,qw,qx,qy,qz\n0,0,0.3,0.3,1,0,0,0\n1,0,0.3,0.3,2,0,0,0\n", "norm 2"),
    "longtime.csv": ("t,x,y,z\n0,0.1,0.2,0.3\n1e12,0.1,0.2,0.3\n", "within 1e7 s"),
    "list.json": ('{"t": [0, 1], "x": [0, 0], "y": [0, 0], "z": [0, 0]}', "JSON list of objects"),
    "nan.json": ('[{"t": 0, "x": 0, "y": 0, "z": 0}, {"t": 1, "x": NaN, "y": 0, "z": 0}]', "non-finite x"),
    "overflow.json": ('[{"t": 0, "x": 0, "y": 0, "z": 0}, {"t": 1, "x": 1e400, "y": 0, "z": 0}]', "non-finite"),
    "string.json": ('[{"t": 0, "x": "0", "y": 0, "z": 0}, {"t": 1, "x": 0, "y": 0, "z": 0}]', "not a number"),
    "bool.json": ('[{"t": 0, "x": true, "y": 0, "z": 0}, {"t": 1, "x": 0, "y": 0, "z": 0}]', "not a number"),
    "keys.json": ('[{"t": 0, "x": 0, "y": 0, "z": 0}, {"t": 1, "x": 0, "y": 0}]', "sample 2 has keys"),
    "broken.json": ('[{"t": 0, "x": 0,', "not valid JSON"),
    "deep.json": ("[" * 100000 + "]" * 100000, "not valid JSON"),
    "path.txt": ("t,x,y,z\n0,0,0,0\n1,0,0,0\n", "expected a .csv or .json file"),
}


@pytest.mark.parametrize("name", sorted(HOSTILE))
def test_track_rejects_hostile_path_files(capsys, tmp_path, name):
    text, fragment = HOSTILE[name]
    (tmp_path / name).write_text(text)
    out = tmp_path / "out"
    code, _, err = run(capsys, "track", "dexter", "--path", tmp_path / name, "--out", out)
    assert_one_line_error(code, err, fragment)
    assert not out.exists()  # nothing written for bad input


def test_track_unreadable_path_files(capsys, tmp_path):
    code, _, err = run(capsys, "track", "dexter", "--path", tmp_path / "missing.csv", "--out", tmp_path / "o")
    assert_one_line_error(code, err, "cannot read path file", "missing.csv")
    (tmp_path / "binary.csv").write_bytes(b"t,x,y,z\n\xff\xfe\x00\x01")
    code, _, err = run(capsys, "track", "dexter", "--path", tmp_path / "binary.csv", "--out", tmp_path / "o")
    assert_one_line_error(code, err, "not UTF-8")
    (tmp_path / "dir.csv").mkdir()
    code, _, err = run(capsys, "track", "dexter", "--path", tmp_path / "dir.csv", "--out", tmp_path / "o")
    assert_one_line_error(code, err, "cannot read path file")


def test_track_bad_options(capsys, tmp_path):
    base = ["track", "dexter", *LINE, "--out", tmp_path / "o", "--no-plots"]
    for extra, fragment in [(["--gain", 0], "expected a positive number"),
                            (["--dt", "nan"], "expected a finite number"),
                            (["--controller", "magic"], "invalid choice"),
                            (["--q0", 0, 0], "needs 4 joint values"),
                            (["--normal", 0, 0, 1], "--normal applies to --circle only"),
                            (["--threshold", 0.1, "--controller", "pinv"], "--threshold applies"),
                            (["--gif"], "cannot go with --no-plots")]:
        code, _, err = run(capsys, *base, *extra)
        assert_one_line_error(code, err, fragment)
    code, _, err = run(capsys, "track", "dexter", "--out", tmp_path / "o")
    assert_one_line_error(code, err, "one of the arguments --line --circle --path is required")
    code, _, err = run(capsys, "track", "dexter", "--circle", 0, 0, 0.5, -1, "--out", tmp_path / "o")
    assert_one_line_error(code, err, "radius")
    code, _, err = run(capsys, "track", "dexter", "--line", 5, 5, 5, 6, 6, 6, "--out", tmp_path / "o",
                       "--no-plots")
    assert_one_line_error(code, err, "no start configuration", "--q0")


def test_track_without_matplotlib_gives_the_fix(capsys, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)
    code, _, err = run(capsys, "track", "dexter", *LINE, "--out", tmp_path / "o")
    assert_one_line_error(code, err, "pip install 'kinverse[plot]'", "--no-plots")
    assert not (tmp_path / "o").exists()
    code, _, err = run(capsys, "track", "dexter", *LINE, "--out", tmp_path / "o", "--no-plots")
    assert code == 0 and (tmp_path / "o" / "q.csv").exists()


# ---------------------------------------------------------------------------- as a real process
PROCESS_CASES = {
    "robots": (["robots", "--json"], 0),
    "fk": (["fk", "puma560", "0", "0.5", "-0.5", "0", "0.3", "0", "--json"], 0),
    "jacobian": (["jacobian", "dexter", "0", "0", "1.2", "0.4", "--rows", "0", "1", "2", "--json"], 0),
    "track": (["track", "dexter", "--line", "-0.2", "0.3", "0.3", "0.2", "0.3", "0.3", "--duration", "2",
               "--no-plots", "--json", "--out", "{tmp}/track"], 0),
    "bench": (["bench", "--json", "--list"], 0),
    "ik": (["ik", "panda", "--xyz", "0.4", "0.1", "0.5", "--rpy", "3.14159", "0", "0", "--json"], 0),
    "bad-robot": (["fk", "nosuch", "0"], 2),
    "paper": (["paper", "--help"], 0),
}


def test_every_subcommand_as_a_process(tmp_path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
               MPLBACKEND="Agg")
    procs = {}
    for name, (argv, _) in PROCESS_CASES.items():
        argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
        procs[name] = subprocess.Popen([sys.executable, "-m", "kinverse", *argv], stdout=subprocess.PIPE,
                                       stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path)
    for name, proc in procs.items():
        out, err = proc.communicate(timeout=120)
        expected = PROCESS_CASES[name][1]
        assert proc.returncode == expected, (name, err)
        if "--json" in PROCESS_CASES[name][0]:
            json.loads(out)
        if expected == 2:
            assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err


# ---------------------------------------------------------------------------- ik
def test_ik_full_pose_checked_by_fk(capsys):
    robot = robots.load("panda")
    q_ref = np.array([0.3, -0.5, 0.2, -2.0, 0.1, 1.8, 0.4])
    T = robot.fk(q_ref)
    from kinverse.transforms import matrix_to_rpy, so3_log

    rpy = matrix_to_rpy(T[:3, :3])
    code, data = run_json(capsys, "ik", "panda", "--xyz", *T[:3, 3], "--rpy", *rpy, "--seed", 3)
    assert code == 0 and data["success"] and data["task"] == "pose" and data["reason"] == "converged"
    reached = robot.fk(data["q"])
    assert np.linalg.norm(reached[:3, 3] - T[:3, 3]) < 1e-5
    assert np.linalg.norm(so3_log(T[:3, :3] @ reached[:3, :3].T)) < 1e-4
    assert robot.within_limits(np.array(data["q"]))
    # The same target as a matrix, and as a quaternion, give the same answer for the same seed.
    _, by_matrix = run_json(capsys, "ik", "panda", "--matrix", *T.ravel(), "--seed", 3)
    from kinverse.transforms import matrix_to_quaternion

    _, by_quat = run_json(capsys, "ik", "panda", "--xyz", *T[:3, 3], "--quat", *matrix_to_quaternion(T[:3, :3]),
                          "--seed", 3)
    np.testing.assert_allclose(by_matrix["q"], data["q"], atol=1e-6)
    np.testing.assert_allclose(by_quat["q"], data["q"], atol=1e-6)
    # --deg for the rpy angles.
    _, by_deg = run_json(capsys, "ik", "panda", "--xyz", *T[:3, 3], "--rpy", *np.degrees(rpy), "--deg",
                         "--seed", 3)
    np.testing.assert_allclose(by_deg["q"], data["q"], atol=1e-6)


def test_ik_position_only_text_output(capsys):
    robot = robots.load("puma560")
    target = robot.fk([0.2, 0.4, -0.3, 0.1, 0.5, 0.0])[:3, 3]
    code, out, _ = run(capsys, "ik", "puma560", "--xyz", *target)
    assert code == 0 and out.startswith("solved")
    assert "position error" in out and "orientation error" not in out and "iterations" in out
    q = np.array(out.split("q as a line:")[1].split(), dtype=float)
    np.testing.assert_allclose(robot.fk(q)[:3, 3], target, atol=1e-5)


def test_ik_seed_is_deterministic_and_q0_is_used(capsys):
    target = ["--xyz", 0.3, 0.2, 0.5]
    _, a = run_json(capsys, "ik", "ur5", *target, "--seed", 11)
    _, b = run_json(capsys, "ik", "ur5", *target, "--seed", 11)
    assert a["q"] == b["q"]
    code, _, err = run(capsys, "ik", "ur5", *target, "--q0", 0, 0)
    assert_one_line_error(code, err, "needs 6 joint values")


def test_ik_unreachable_exits_1_with_a_reason(capsys):
    code, data = run_json(capsys, "ik", "panda", "--xyz", 3.0, 0.0, 0.5, "--max-restarts", 3)
    assert code == 1 and data["success"] is False and data["reason"] != "converged"
    assert data["position_error"] > 1.0
    code, out, _ = run(capsys, "ik", "panda", "--xyz", 3.0, 0.0, 0.5, "--max-restarts", 3)
    assert code == 1 and out.startswith("NOT solved")


def test_ik_bad_input(capsys):
    cases = [
        (["--xyz", 0.3, 0.2, 0.5, "--method", "magic"], "magic"),
        ([], "a target is needed"),
        (["--xyz", 0.3, 0.2], "expected 3 arguments"),
        (["--xyz", 0.3, 0.2, "nan"], "expected a finite number"),
        (["--xyz", 0.3, 0.2, 0.5, "--quat", 1, 1, 0, 0], "unit norm"),
        (["--xyz", 0.3, 0.2, 0.5, "--rpy", 0, 0, 0, "--quat", 1, 0, 0, 0], "not allowed with"),
        (["--matrix", *([1.0] * 16)], "--matrix"),
        (["--matrix", *np.eye(4).ravel(), "--xyz", 0, 0, 0], "not both"),
        (["--xyz", 0.3, 0.2, 0.5, "--tolerance", 1e-3, 1e-3, 1e-3], "--tolerance takes"),
        (["--xyz", 0.3, 0.2, 0.5, "--tolerance", -1], "expected a positive number"),
        (["--xyz", 0.3, 0.2, 0.5, "--seed", -1], "non-negative whole number"),
    ]
    for extra, fragment in cases:
        code, _, err = run(capsys, "ik", "panda", *extra)
        assert_one_line_error(code, err, fragment)
    code, _, err = run(capsys, "ik", "panda", "--xyz", 0.3, 0.2, 0.5, "--method", "magic")
    assert "lm" in err  # the valid methods are listed


# ---------------------------------------------------------------------------- properties
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.sampled_from(robots.names()), st.data())
def test_fk_json_equals_the_library_for_any_configuration(capsys, name, data):
    robot = robots.load(name)
    lower = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    upper = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    q = [data.draw(st.floats(lo, hi)) for lo, hi in zip(lower, upper)]
    code, out, _ = run(capsys, "fk", name, *[repr(v) for v in q], "--json")
    assert code == 0
    np.testing.assert_allclose(json.loads(out)["matrix"], robot.fk(q), atol=1e-12)


def test_planar_arm_with_rows(capsys, tmp_path):
    # Planar 2R, a1 = a2 = 1, target (1, 1): solutions (0, pi/2) and (pi/2, -pi/2): the elbow up and down.
    code, data = run_json(capsys, "ik", "planar2r", "--xyz", 1, 1, 0, "--rows", 0, 1)
    assert code == 0 and data["rows"] == [0, 1]
    q = np.array(data["q"])
    assert np.allclose(q, [0, np.pi / 2], atol=1e-6) or np.allclose(q, [np.pi / 2, -np.pi / 2], atol=1e-6)
    code, _, err = run(capsys, "ik", "planar2r", "--xyz", 1, 1, 0, "--rows", 0, 5)
    assert_one_line_error(code, err, "orientation rows")
    code, _, err = run(capsys, "track", "planar2r", "--circle", 1, 0.5, 0, 0.2, "--out", tmp_path / "a")
    assert_one_line_error(code, err, "cannot move", "--rows 0 1")
    assert not (tmp_path / "a").exists()
    code, summary = run_json(capsys, "track", "planar2r", "--circle", 1, 0.5, 0, 0.2, "--rows", 0, 1,
                             "--controller", "pinv", "--out", tmp_path / "b", "--no-plots")
    assert code == 0 and summary["rows"] == [0, 1] and summary["max_error"] < 1e-4


# ---------------------------------------------------------------------------- output integrity
ODD_NAMES_URDF = """<robot name="odd">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="tool"/>
  <joint name="shoulder, left" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="2"/></joint>
  <joint name="elbow&#10;&quot;2&quot;" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="2"/></joint>
  <joint name="tip" type="fixed"><parent link="l2"/><child link="tool"/><origin xyz="0.25 0 0"/></joint>
</robot>
"""


def test_q_csv_reads_back_with_joint_names_holding_a_comma_a_quote_and_a_newline(capsys, tmp_path):
    urdf = tmp_path / "odd.urdf"
    urdf.write_text(ODD_NAMES_URDF)
    robot = Robot.from_urdf(urdf)
    assert robot.joint_names == ("shoulder, left", 'elbow\n"2"')
    code, _, err = run(capsys, "track", urdf, "--line", 0.3, 0.2, 0.1, 0.2, 0.3, 0.1, "--duration", 0.5,
                       "--rows", 0, 1, "--q0", 0.2, 0.5, "--no-plots", "--out", tmp_path / "o")
    assert code in (0, 1), err
    with open(tmp_path / "o" / "q.csv", newline="") as handle:
        rows = list(csv.reader(handle))
    header = rows[0]
    assert header[:5] == ["t", "q_shoulder, left", 'q_elbow\n"2"', "qdot_shoulder, left", 'qdot_elbow\n"2"']
    assert all(len(row) == len(header) == 12 for row in rows)
    table = np.array(rows[1:], dtype=float)
    np.testing.assert_allclose(table[0, 1:3], [0.2, 0.5])


def _track_args(folder):
    return ["track", "dexter", *LINE, "--out", folder, "--no-plots"]


def test_a_disk_full_track_names_the_file_and_keeps_the_old_run(capsys, tmp_path, monkeypatch):
    assert run(capsys, *_track_args(tmp_path))[0] == 0
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}

    def full(path, robot, result):
        with open(path, "w") as handle:
            handle.write("t,q")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(cli_track, "_write_q_csv", full)
    code, _, err = run(capsys, *_track_args(tmp_path), "--force")
    assert_one_line_error(code, err, "No space left on device", str(tmp_path / "q.csv"))
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_an_interrupted_track_keeps_the_old_run(capsys, tmp_path, monkeypatch):
    folder = tmp_path / "run"
    assert run(capsys, "track", "dexter", *LINE, "--out", folder)[0] == 0
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    from kinverse import plotting

    calls = []

    def interrupted(fig, path, dpi=100):
        calls.append(path)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(fig, path, dpi)

    real = plotting.save_figure
    monkeypatch.setattr(plotting, "save_figure", interrupted)
    code, _, err = run(capsys, "track", "dexter", *LINE, "--out", folder, "--force", "--gain", 80)
    assert code == 130 and "interrupted" in err
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before
    assert check_outputs(folder) == ["q.csv", "error.png", "joints.png", "conditioning.png", "arm.png",
                                     "summary.json"]


def test_track_a_law_the_loop_refuses_leaves_no_folder(capsys, tmp_path):
    out = tmp_path / "o"
    code, _, err = run(capsys, "track", "dexter", *LINE, "--controller", "dls", "--limits", "null_space", "--out", out)
    assert_one_line_error(code, err, "null-space term")
    assert not out.exists()  # the loop is built before its folder is made


def test_a_start_outside_the_limits_is_refused_before_the_folder_is_made(capsys, tmp_path):
    out = tmp_path / "o"
    code, _, err = run(capsys, "track", "ur5", "--line", 0.4, 0.1, 0.4, 0.45, 0.1, 0.4, "--duration", 0.2,
                       "--q0", 9, 0, 0, 0, 0, 0, "--no-plots", "--out", out)
    assert_one_line_error(code, err, "--q0 is outside the joint limits at joints ['shoulder_pan_joint']",
                          "--limits ignore")
    assert not out.exists()
    path = tmp_path / "p.csv"
    path.write_text("t,x,y,z\n0,0.4,0.1,0.4\n1,0.45,0.1,0.4\n")
    code, _, err = run(capsys, "path", "ur5", "--path", path, "--q0", 0, 0, 9, 0, 0, 0, "--no-plots", "--out", out)
    assert_one_line_error(code, err, "--q0 is outside the joint limits at joints ['elbow_joint']")
    assert not out.exists()
