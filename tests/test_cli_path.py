"""``kinverse path``: files written, breaks reported, exit codes (1 on a break, 2 on bad input)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from kinverse import cli, robots
from kinverse.transforms import matrix_to_quaternion

Q0 = [0.0, -1.2, 1.4, -1.6, -1.5, 0.0]


def run(capsys, *argv):
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def write_path(folder, name, reach, orientation=True, N=30, times=None):
    robot = robots.load("ur5")
    T = robot.fk(np.array(Q0))
    w = matrix_to_quaternion(T[:3, :3])
    path = folder / name
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["t", "x", "y", "z", *(["qw", "qx", "qy", "qz"] if orientation else [])])
        for k, s in enumerate(np.linspace(0.0, reach, N)):
            t = k * 0.05 if times is None else times[k]
            writer.writerow([t, T[0, 3] + s, T[1, 3], T[2, 3], *(w if orientation else [])])
    return path


def test_a_path_out_of_reach_breaks_exit_1_with_its_files(capsys, tmp_path):
    path = write_path(tmp_path, "out.csv", 0.8)
    code, out, err = run(capsys, "path", "ur5", "--path", path, "--q0", *Q0, "--out", tmp_path / "run")
    assert code == 1, err
    assert "break at sample" in out and "out_of_reach" in out
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    reasons = [b["reason"] for b in summary["breaks"]]
    assert not summary["continuous"] and reasons[-1] == "out_of_reach", reasons
    steps = np.abs(np.diff(np.array(json.loads((tmp_path / "run" / "path.json").read_text())["q"]), axis=0)).max(1)
    jumps = {b["index"] for b in summary["breaks"] if b["q_after"] is not None}
    assert all(steps[k - 1] <= 0.2 for k in range(1, 30) if k not in jumps), "only breaks jump"
    with open(tmp_path / "run" / "q.csv", newline="") as handle:
        rows = list(csv.reader(handle))
    assert rows[0][:2] == ["t", "q_shoulder_pan_joint"] and len(rows) == 31
    k = summary["breaks"][-1]["index"]
    assert rows[1 + k - 1][7] == "1" and rows[1 + k][7] == "0"  # the success column
    for name in ("joints.png", "error.png", "comparison.png", "path.json"):
        assert (tmp_path / "run" / name).stat().st_size > 1000
    data = json.loads((tmp_path / "run" / "path.json").read_text())
    assert np.array(data["q"]).shape == (30, 6)


def test_a_continuous_position_path_exits_0(capsys, tmp_path):
    path = write_path(tmp_path, "ok.csv", 0.1, orientation=False)
    code, out, err = run(capsys, "path", "ur5", "--path", path, "--q0", *Q0, "--out", tmp_path / "run",
                         "--no-plots", "--json")
    assert code == 0, err
    summary = json.loads(out)
    assert summary["continuous"] and summary["task"] == "position" and summary["breaks"] == []
    q = np.array(json.loads((tmp_path / "run" / "path.json").read_text())["q"])
    robot = robots.load("ur5")
    T0 = robot.fk(np.array(Q0))
    for k, s in enumerate(np.linspace(0.0, 0.1, 30)):
        assert np.linalg.norm(robot.fk(q[k])[:3, 3] - (T0[:3, 3] + [s, 0, 0])) < 1e-6


@pytest.mark.parametrize("case", ["duplicate", "q0", "step"])
def test_bad_input_exits_2_in_one_line(capsys, tmp_path, case):
    times = [0.0, 0.1, 0.1] + [0.2 + 0.1 * i for i in range(27)] if case == "duplicate" else None
    path = write_path(tmp_path, "p.csv", 0.1, times=times)
    q0 = [9.0, *Q0[1:]] if case == "q0" else Q0
    extra = ["--max-step", "0"] if case == "step" else []
    code, _, err = run(capsys, "path", "ur5", "--path", path, "--q0", *q0, "--out", tmp_path / "run", *extra)
    assert code == 2 and len(err.strip().splitlines()) == 1 and err.startswith("error: "), err
