"""The viewer in a real browser: headless Chromium (Debian's ``chromium``) loads the page and
takes screenshots; the robot must be drawn, follow a target set through the handle, survive a
second browser connecting after the first closed, and the server must shut down cleanly."""

from __future__ import annotations

import pathlib
import shutil
import socket
import subprocess
import threading
import time

import numpy as np
import pytest

from kinverse import robots
from kinverse.viewer import serve
from kinverse.viewer.scene import CAPSULE_COLOR

pytest.importorskip("viser", reason="the viewer extra (viser) is not installed")
pytest.importorskip("trimesh", reason="the viewer extra (trimesh) is not installed")
Image = pytest.importorskip("PIL.Image", reason="pillow (with matplotlib, in the test extra) reads the screenshots")

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="Debian's chromium is not installed here (.ci/run installs it: apt-get install chromium)")


def screenshot(url: str, path: pathlib.Path, budget_ms: int = 5000) -> np.ndarray:
    """The page at ``url`` as an (H, W, 3) uint8 image, rendered by headless Chromium (software GL)."""
    assert CHROMIUM is not None
    command = [CHROMIUM, "--headless", "--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader",
               "--hide-scrollbars", "--no-first-run", f"--user-data-dir={path.parent / 'profile'}",
               "--window-size=1000,600", f"--virtual-time-budget={budget_ms}", f"--screenshot={path}", url]
    subprocess.run(command, capture_output=True, timeout=180, check=False)
    assert path.is_file(), "chromium wrote no screenshot"
    return np.asarray(Image.open(path).convert("RGB"))


def robot_pixels(image: np.ndarray) -> int:
    """Pixels of the capsules' orange (any shading): red high, blue low, green between."""
    # The left edge holds the browser's software-GL notice (an orange bar) and the axes icon.
    r, g, b = (image[:, 60:, i].astype(int) for i in range(3))
    ref = np.array(CAPSULE_COLOR)
    assert ref[0] > ref[1] > ref[2]
    # The gizmo's pink ring (blue too high) and red arrow (green too low) are left out.
    return int(np.sum((r > 90) & (g > 0.35 * r) & (g < 0.75 * r) & (b < 0.3 * r)))


def test_the_robot_is_drawn_follows_the_target_and_the_server_shuts_down(tmp_path: pathlib.Path) -> None:
    before = {t.ident for t in threading.enumerate()}
    robot = robots.load("puma560")  # no meshes: drawn as orange capsules
    viewer = serve(robot, block=False)
    try:
        target = robot.fk(robot.home)
        target[:3, 3] += [0.0, 0.1, -0.15]
        viewer.configure(law="pseudo-inverse", gain=50.0)
        viewer.set_target(target)
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and np.linalg.norm(robot.fk(viewer.q)[:3, 3] - target[:3, 3]) > 1e-4:
            time.sleep(0.05)
        error = np.linalg.norm(robot.fk(viewer.q)[:3, 3] - target[:3, 3])
        assert error < 1e-4, f"the arm did not follow the target (error {error:.3g} m)"
        first = screenshot(viewer.url, tmp_path / "first.png")
        drawn = robot_pixels(first)
        assert drawn > 2000, f"only {drawn} robot-coloured pixels: the robot was not drawn"
        # A second browser after the first closed: the server still serves, and the same
        # page without the robot has (almost) none of its colour.
        viewer.scene.set_visible(False)
        second = screenshot(viewer.url, tmp_path / "second.png")
        assert robot_pixels(second) < 0.05 * drawn
        assert np.abs(first.astype(int) - second.astype(int)).sum(axis=2).astype(bool).sum() > 2000
    finally:
        viewer.close()
    with socket.socket() as probe:
        # Free: a server can bind it again (browser connections may linger in TIME_WAIT,
        # which SO_REUSEADDR, as every server sets it, allows), and nothing accepts on it.
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        probe.bind(("127.0.0.1", viewer.port))
    with socket.socket() as probe:
        assert probe.connect_ex(("127.0.0.1", viewer.port)) != 0
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and {t.ident for t in threading.enumerate() if t.is_alive()} - before:
        time.sleep(0.1)
    left = [t.name for t in threading.enumerate() if t.ident not in before and t.is_alive()]
    assert not left, f"threads left running: {left}"
