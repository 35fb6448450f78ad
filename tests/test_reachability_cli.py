"""``kinverse reach`` as a user runs it: figures never replaced without --force, the old
--force meaning under --allow-large, and Ctrl-C ending with one line and exit 130."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

import kinverse
from kinverse import cli
from kinverse.reach import MAX_PROBLEMS

SMALL = ["reach", "planar2r", "--mode", "position", "--voxel", "0.25", "--scheduler", "in-process"]


def test_existing_figures_are_not_replaced_without_force(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    pics = tmp_path / "pics"
    pics.mkdir()
    (pics / "reach_slice.png").write_bytes(b"an older figure")
    assert cli.main([*SMALL, "--plot", str(pics)]) == 2
    err = capsys.readouterr().err
    assert "already exist" in err and "reach_slice.png" in err and "--force" in err
    assert (pics / "reach_slice.png").read_bytes() == b"an older figure"
    assert not (pics / "reach_points.png").exists()
    assert cli.main([*SMALL, "--plot", str(pics), "--force"]) == 0
    assert (pics / "reach_slice.png").read_bytes().startswith(b"\x89PNG")
    assert (pics / "reach_points.png").stat().st_size > 1000


def test_large_maps_need_allow_large_and_help_says_both(capsys):
    assert cli.main(["reach", "panda", "--voxel", "0.004", "--scheduler", "in-process"]) == 2
    err = capsys.readouterr().err
    assert f"limit of {MAX_PROBLEMS}" in err and "--allow-large" in err
    assert cli.main(["reach", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "--allow-large" in text and f"more than {MAX_PROBLEMS:,}" in text
    assert "--force replace existing figures" in text


def _run_and_interrupt(store, wait_for, delay):
    root = os.path.dirname(os.path.dirname(kinverse.__file__))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([root, os.environ.get("PYTHONPATH", "")])}
    argv = [sys.executable, "-m", "kinverse", "reach", "panda", "--voxel", "0.05", "--scheduler", "threads",
            "--workers", "2", "--store", str(store)]
    # Its own session, with SIGINT at its default (a background shell would ignore it), so
    # that the signal reaches every process of the run, as Ctrl-C in a terminal does.
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 120
        while not os.path.exists(store / wait_for) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.005)
        time.sleep(delay)
        assert proc.poll() is None, "the run ended before it could be interrupted"
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    return proc.returncode, err


@pytest.mark.skipif(not hasattr(os, "killpg"), reason="needs POSIX process groups")
@pytest.mark.parametrize("wait_for, delay", [("done", 0.0), ("done/c", 0.3)])
def test_ctrl_c_prints_one_line_and_exits_130(tmp_path, wait_for, delay):
    """While the store is being made (zarr's asyncio tasks in flight) and while chunks run."""
    pytest.importorskip("dask")
    code, err = _run_and_interrupt(tmp_path / "map.zarr", wait_for, delay)
    assert code == 130
    assert err.strip() == "interrupted", err[:2000]
