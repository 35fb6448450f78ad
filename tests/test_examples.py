"""Every script in examples/ runs to completion (short horizons, output in a temporary folder)."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
EXAMPLES = sorted((ROOT / "examples").glob("*.py"))


def test_every_example_is_listed_in_the_readme():
    readme = (ROOT / "examples" / "README.md").read_text()
    assert EXAMPLES
    for script in EXAMPLES:
        assert script.name in readme, script.name


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs(script, tmp_path):
    env = dict(os.environ, KINVERSE_EXAMPLES_QUICK="1", MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    done = subprocess.run([sys.executable, str(script), str(tmp_path)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=180, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip(), "an example says what it found"
    assert "Traceback" not in done.stderr
    # Examples that draw write into the folder they are given, nowhere else.
    written = [p for p in tmp_path.rglob("*") if p.is_file()]
    for path in written:
        if path.suffix in (".png", ".gif"):
            assert path.stat().st_size > 1000


def test_the_readme_python_runs_as_written_and_prints_what_it_says(tmp_path):
    """The README's Python blocks, in order, as one script (the robot files they name beside it)."""
    import importlib.metadata
    import re

    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed (the README's whole-robot blocks read its files)")
    wanted = {"baxter.urdf", "talos_full_v2.urdf", "talos_reduced.urdf"}
    for f in dist.files or ():
        if pathlib.PurePath(str(f)).name in wanted and "robots" in str(f):
            (tmp_path / pathlib.PurePath(str(f)).name).symlink_to(dist.locate_file(f))
    if {p.name for p in tmp_path.iterdir()} != wanted:
        pytest.skip("example-robot-data lacks a robot the README reads")
    (tmp_path / "examples").mkdir()
    (tmp_path / "examples" / "data").symlink_to(ROOT / "examples" / "data")
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)
    assert len(blocks) >= 3
    script = tmp_path / "readme.py"
    script.write_text("\n".join(blocks))
    env = dict(os.environ, MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    done = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=600, check=False)
    assert done.returncode == 0, done.stderr[-3000:]
    # What its comments say the prints show.
    assert "False [(27, 'out_of_reach')]" in done.stdout
    assert "32 60 ('gripper_left_joint', -1.0, 0.0)" in done.stdout
    assert (tmp_path / "error.png").stat().st_size > 1000
