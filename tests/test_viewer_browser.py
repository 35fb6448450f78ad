"""The viewer in a real browser: headless Chromium (Debian's ``chromium``) loads the page and
takes screenshots; the robot must be drawn, follow a target set through the handle, survive a
second browser connecting after the first closed, and the server must shut down cleanly.

Chromium is driven over its DevTools protocol (a websocket, through the ``websockets``
package viser brings) in real time: the page is shot once its panel shows the robot's name
and the scene has settled, rather than after a guessed virtual-time budget.

Run as a script, it writes the README's screenshot: ``python tests/test_viewer_browser.py
docs/viewer.png``.
"""

from __future__ import annotations

import base64
import json
import pathlib
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any

import numpy as np
import pytest

from kinverse import robots
from kinverse.viewer import serve
from kinverse.viewer.scene import CAPSULE_COLOR

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
SKIP = "Debian's chromium is not installed here (.ci/run installs it: apt-get install chromium)"


class Browser:
    """One headless Chromium, one tab, driven over the DevTools protocol."""

    def __init__(self, width: int = 1000, height: int = 600) -> None:

        assert CHROMIUM is not None, SKIP
        self._profile = tempfile.TemporaryDirectory(prefix="kinverse-chromium-")
        self._process = subprocess.Popen(
            [CHROMIUM, "--headless", "--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader",
             "--hide-scrollbars", "--no-first-run", "--remote-debugging-port=0",
             f"--user-data-dir={self._profile.name}", f"--window-size={width},{height}", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            self._connect(width, height)
        except BaseException:
            # Never leave a browser behind when it could not be driven.
            self._process.kill()
            self._process.wait()
            self._profile.cleanup()
            raise

    def _connect(self, width: int, height: int) -> None:
        from websockets.sync.client import connect

        assert self._process.stderr is not None
        address = None
        deadline = time.monotonic() + 60
        while address is None and time.monotonic() < deadline:
            line = self._process.stderr.readline()
            found = re.search(r"DevTools listening on (ws://\S+)", line)
            address = found.group(1) if found else None
            if not line and self._process.poll() is not None:
                break
        assert address, "chromium did not start its DevTools server"
        threading.Thread(target=self._process.stderr.read, daemon=True).start()  # keep its pipe drained
        self._ws = connect(address, max_size=64 * 1024 * 1024, open_timeout=30)
        self._id = 0
        target = self._call("Target.createTarget", url="about:blank")["targetId"]
        self._session = self._call("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
        self._call("Page.enable", session=True)

    def _call(self, method: str, session: bool = False, **params: Any) -> Any:
        self._id += 1
        message: dict[str, Any] = {"id": self._id, "method": method, "params": params}
        if session:
            message["sessionId"] = self._session
        self._ws.send(json.dumps(message))
        while True:
            reply = json.loads(self._ws.recv(timeout=120))
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})

    def evaluate(self, expression: str) -> Any:
        """The value of a JavaScript expression in the page."""
        result = self._call("Runtime.evaluate", session=True, expression=expression, returnByValue=True)
        return result.get("result", {}).get("value")

    def open(self, url: str, text: str, settle: float = 0.5, timeout: float = 120.0) -> None:
        """Load ``url``, wait until the page shows ``text``, dismiss notices, wait ``settle`` [s]."""
        self._call("Page.navigate", session=True, url=url)
        deadline = time.monotonic() + timeout
        while not self.evaluate(f"document.body && document.body.innerText.includes({json.dumps(text)})"):
            assert time.monotonic() < deadline, f"the page never showed {text!r}"
            time.sleep(0.25)
        # The browser's own "software WebGL" notice is not the viewer's: close it.
        self.evaluate("document.querySelectorAll('.mantine-Notification-root button').forEach(b => b.click())")
        time.sleep(settle)

    def screenshot(self, path: pathlib.Path | None = None) -> np.ndarray:
        """The tab as an (H, W, 3) uint8 image (and a PNG file at ``path``)."""
        from PIL import Image

        data = base64.b64decode(self._call("Page.captureScreenshot", session=True, format="png")["data"])
        if path is not None:
            path.write_bytes(data)
        return np.asarray(Image.open(__import__("io").BytesIO(data)).convert("RGB"))

    def settled(self, path: pathlib.Path | None = None, timeout: float = 150.0) -> np.ndarray:
        """A screenshot once the drawing stopped changing: software GL fades new objects in over
        many frames, so two shots a second apart must agree and differ from a blank page."""
        deadline = time.monotonic() + timeout
        last = self.screenshot()
        while True:
            time.sleep(1.0)
            image = self.screenshot(path)
            moving = int((np.abs(image.astype(int) - last.astype(int)).sum(axis=2) > 30).sum())
            drawn = int((image.min(axis=2) < 200).sum())
            if (moving < 50 and drawn > 5000) or time.monotonic() > deadline:
                return image
            last = image

    def text(self) -> str:
        """The page's visible text."""
        return str(self.evaluate("document.body.innerText"))

    def close(self) -> None:
        """Quit the browser and remove its profile."""
        try:
            self._ws.close()
        finally:
            self._process.terminate()
            try:
                self._process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self._process.kill()
                self._process.wait()
            self._profile.cleanup()


def robot_pixels(image: np.ndarray) -> int:
    """Pixels of the capsules' orange (any shading): green between red and blue, blue low."""
    r, g, b = (image[..., i].astype(int) for i in range(3))
    ref = np.array(CAPSULE_COLOR)
    assert ref[0] > ref[1] > ref[2]
    # The gizmo's pink ring (blue too high) and red arrow (green too low) are left out.
    return int(np.sum((r > 90) & (g > 0.35 * r) & (g < 0.75 * r) & (b < 0.3 * r)))


def _wait_for(condition: Any, timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not condition():
        time.sleep(0.05)


@pytest.mark.skipif(CHROMIUM is None, reason=SKIP)
def test_the_robot_is_drawn_follows_the_target_and_the_server_shuts_down(tmp_path: pathlib.Path) -> None:
    pytest.importorskip("viser", reason="the viewer extra (viser) is not installed")
    pytest.importorskip("PIL", reason="pillow (with matplotlib, in the test extra) reads the screenshots")
    before = {t.ident for t in threading.enumerate()}
    robot = robots.load("puma560")  # no meshes: drawn as orange capsules
    viewer = serve(robot, block=False)
    browser = Browser()
    try:
        browser.open(viewer.url, "puma560")
        assert "drawn as capsules" in browser.text()  # the panel's note on the missing meshes
        start = browser.settled(tmp_path / "start.png")
        drawn = robot_pixels(start)
        assert drawn > 2000, f"only {drawn} robot-coloured pixels: the robot was not drawn"
        # Drive the target through the handle while the browser watches; the arm follows.
        target = robot.fk(robot.home)
        target[:3, 3] += [0.0, 0.15, -0.2]
        viewer.configure(law="pinv", gain=50.0)
        viewer.set_target(target)
        _wait_for(lambda: np.linalg.norm(robot.fk(viewer.q)[:3, 3] - target[:3, 3]) < 1e-4)
        error = np.linalg.norm(robot.fk(viewer.q)[:3, 3] - target[:3, 3])
        assert error < 1e-4, f"the arm did not follow the target (error {error:.3g} m)"
        moved = browser.settled(tmp_path / "moved.png")
        changed = np.abs(moved.astype(int) - start.astype(int)).sum(axis=2) > 60
        assert changed.sum() > 1000, "the drawing did not move with the arm"
        assert robot_pixels(moved) > 0.3 * drawn  # still the arm, seen from another side
        # The browser closes; a new one connects and is served the same scene, without the robot.
        browser.close()
        browser = Browser()
        viewer.scene.set_visible(False)
        browser.open(viewer.url, "puma560")
        hidden = browser.settled(tmp_path / "hidden.png")
        assert robot_pixels(hidden) < 0.05 * drawn
    finally:
        browser.close()
        viewer.close()
    with socket.socket() as probe:
        # Free: a server can bind it again (browser connections may linger in TIME_WAIT,
        # which SO_REUSEADDR, as every server sets it, allows), and nothing accepts on it.
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        probe.bind(("127.0.0.1", viewer.port))
    with socket.socket() as probe:
        assert probe.connect_ex(("127.0.0.1", viewer.port)) != 0
    _wait_for(lambda: not ({t.ident for t in threading.enumerate() if t.is_alive()} - before), 10.0)
    left = [t.name for t in threading.enumerate() if t.ident not in before and t.is_alive()]
    assert not left, f"threads left running: {left}"


_ORANGE = " ".join(f"{c / 255:.3f}" for c in CAPSULE_COLOR) + " 1"
_TWO_ARMS = """<mujoco model="twoarms">
  <compiler angle="radian"/>
  <worldbody>
    <body name="torso" pos="0 0 0.3">
      <geom type="box" size="0.05 0.12 0.12" rgba="{c}"/>
      <body name="{s}_upper" pos="0 {y} 0.1">
        <joint name="{s}1" type="hinge" axis="0 0 1" range="-2 2"/>
        <joint name="{s}2" type="hinge" axis="0 1 0" range="-2 2"/>
        <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.03" rgba="{c}"/>
        <body name="{s}_fore" pos="0.25 0 0">
          <joint name="{s}3" type="hinge" axis="0 1 0" range="-2.5 2.5"/>
          <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.025" rgba="{c}"/>
          <body name="{s}_hand" pos="0.2 0 0"><geom type="sphere" size="0.035" rgba="{c}"/></body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>"""


def _two_arms(folder: pathlib.Path) -> pathlib.Path:
    """A small MJCF tree: a torso with two three-joint arms, every geom in the capsules' orange."""
    arm = _TWO_ARMS[_TWO_ARMS.index('      <body name="{s}_upper"'):_TWO_ARMS.index("    </body>\n  </worldbody>")]
    text = _TWO_ARMS.replace(arm, arm.format(s="left", y=0.16, c=_ORANGE) + arm.format(s="right", y=-0.16, c=_ORANGE))
    path = folder / "twoarms.xml"
    path.write_text(text.replace("{c}", _ORANGE))
    return path


@pytest.mark.skipif(CHROMIUM is None, reason=SKIP)
def test_a_whole_mjcf_tree_is_drawn_and_both_hands_follow(tmp_path: pathlib.Path) -> None:
    """A tree in the browser: its MJCF geoms drawn, a gizmo per hand, both hands driven at once."""
    pytest.importorskip("viser", reason="the viewer extra (viser) is not installed")
    pytest.importorskip("PIL", reason="pillow (with matplotlib, in the test extra) reads the screenshots")
    pytest.importorskip("mujoco", reason="MJCF needs the mujoco package (the mjcf extra)")
    viewer = serve(_two_arms(tmp_path), block=False)
    model = viewer.robot
    browser = Browser()
    try:
        assert viewer.frames == ("left_hand", "right_hand")
        browser.open(viewer.url, "2 target frames: left_hand, right_hand")
        assert "geoms from the MJCF model" in browser.text()
        start = browser.settled(tmp_path / "tree-start.png")
        drawn = robot_pixels(start)
        assert drawn > 2000, f"only {drawn} robot-coloured pixels: the geoms were not drawn"
        goal_q = model.home + np.array([0.6, -0.5, 0.9, -0.6, 0.5, -0.9])
        goals = {f: model.fk(goal_q, f) for f in viewer.frames}
        viewer.configure(law="pinv", gain=50.0)
        for frame, T in goals.items():
            viewer.set_target(T, frame)

        def worst() -> float:
            return max(float(np.linalg.norm(model.fk(viewer.q, f)[:3, 3] - T[:3, 3])) for f, T in goals.items())
        _wait_for(lambda: worst() < 1e-4)
        assert worst() < 1e-4, f"the hands did not follow their targets (error {worst():.3g} m)"
        moved = browser.settled(tmp_path / "tree-moved.png")
        changed = np.abs(moved.astype(int) - start.astype(int)).sum(axis=2) > 60
        assert changed.sum() > 1000, "the drawing did not move with the arms"
    finally:
        browser.close()
        viewer.close()


def readme_screenshot(path: pathlib.Path) -> None:
    """The README's picture: Panda with its meshes, the robust loop having followed a drag."""
    from PIL import Image

    robot = robots.load("panda")
    q = np.array([0.3, -0.4, 0.2, -2.0, 0.1, 1.8, 0.9])
    from kinverse.viewer import LoopSettings

    viewer = serve(robot, block=False, q0=q, settings=LoopSettings(gain=60.0))
    browser = Browser(1280, 760)
    try:
        target = robot.fk(q)
        target[:3, 3] += [0.08, 0.15, -0.1]
        viewer.set_target(target)
        _wait_for(lambda: "rest" in viewer.follower.snapshot().status, 60.0)
        browser.open(viewer.url, "panda")
        image = Image.fromarray(browser.settled())
    finally:
        browser.close()
        viewer.close()
    image.convert("P", palette=Image.Palette.ADAPTIVE, colors=128).save(path, optimize=True)


if __name__ == "__main__":
    readme_screenshot(pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "docs/viewer.png"))
