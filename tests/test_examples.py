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
