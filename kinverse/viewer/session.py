"""What every viewer session shares: opening the viser server, the display thread, closing.

:func:`open_server` binds viser to the host and port asked (loopback by default, a free
port when none is given), refuses a port that is taken instead of silently taking the next
one, keeps viser's own banner off the terminal and hides its share button (which would send
the scene through a relay on the internet). :class:`Session` runs the display thread at
screen rate (:data:`FRAME`) calling :meth:`Session._frame`, and :meth:`Session.close` stops
it, then whatever the subclass runs (:meth:`Session._stop_work`), then viser, and returns
when the port can be bound again.
"""

from __future__ import annotations

import contextlib
import errno
import io
import ipaddress
import socket
import sys
import threading
import time
import warnings
from typing import TYPE_CHECKING, Any

import numpy as np

from kinverse.exceptions import InputError, require

if TYPE_CHECKING:
    from typing_extensions import Self

__all__ = ["FRAME", "Session", "add_stage", "is_loopback", "open_server", "stop_quietly"]

#: Period of the display thread [s] (screen rate, 30 Hz).
FRAME = 1.0 / 30.0


def is_loopback(host: str) -> bool:
    """True for an address only this machine can reach (127.0.0.0/8, ::1, localhost)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def open_server(host: str, port: int | None, notes: list[str]) -> Any:
    """A started ``viser.ViserServer`` on ``host``:``port`` (a free port when None).

    A host that is not loopback warns (and the warning joins ``notes``, for the panel).

    Raises:
        MissingDependencyError: without the ``viewer`` extra.
        InputError: for a bad host, a port out of range, or a port that is taken.
    """
    viser = require("viser", "viewer")
    require("trimesh", "viewer")
    if port is not None and (isinstance(port, bool) or not isinstance(port, int) or not 0 < port < 65536):
        raise InputError(f"port must be an integer in 1..65535 or None, got {port!r}")
    if not isinstance(host, str) or not host:
        raise InputError(f"host must be an address, got {host!r}")
    if not is_loopback(host):
        message = (f"the viewer listens on {host}, not on loopback: anyone who can reach this machine "
                   "can see and steer it")
        warnings.warn(message, stacklevel=3)
        notes.append(message)
    _check_listen(host, port)
    with contextlib.redirect_stdout(io.StringIO()):  # viser prints its own banner; the CLI prints the URL
        server = viser.ViserServer(host=host, port=0 if port is None else port, verbose=False)  # type: ignore[attr-defined]
    if port is not None and server.get_port() != port:
        stop_quietly(server)
        raise InputError(f"port {port} is taken; choose another, or leave the port out for a free one")
    server.gui.configure_theme(show_share_button=False, control_width="large")
    return server


def _check_listen(host: str, port: int | None) -> None:
    """InputError unless a socket can listen on ``host``:``port`` (viser would wait forever otherwise)."""
    try:
        family, kind, _, _, address = socket.getaddrinfo(host, port or 0, type=socket.SOCK_STREAM)[0]
    except (OSError, UnicodeError) as exc:
        raise InputError(f"cannot listen on host {host!r}: {getattr(exc, 'strerror', None) or exc}") from None
    with socket.socket(family, kind) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind(address)
        except OSError as exc:
            if port is not None and exc.errno == errno.EADDRINUSE:
                raise InputError(f"port {port} is taken; choose another, or leave the port out for a free one") from None
            raise InputError(f"cannot listen on host {host!r}: {exc.strerror or exc} "
                             "(use an address of this machine, such as 127.0.0.1 or 0.0.0.0)") from None


def add_stage(server: Any, size: float, center_height: float = 0.4) -> None:
    """A ground grid and an initial camera framing a robot of reach ``size`` [m] at the origin."""
    server.scene.add_grid("/ground", width=4 * size, height=4 * size, cell_size=0.1)
    # Looking at a point right of the robot (in screen terms) keeps it clear of the panel.
    right = 0.3 * size * np.array([1.3, 1.1, 0.0]) / np.hypot(1.3, 1.1)
    look_at = np.array([0.0, 0.0, center_height * size]) + right
    server.initial_camera.position = tuple(look_at + size * np.array([1.1, -1.3, 0.5]))
    server.initial_camera.look_at = tuple(look_at)


def stop_quietly(server: Any) -> None:
    """Stop viser without its "Server stopped" line (it joins its thread, so the line falls inside)."""
    with contextlib.redirect_stdout(io.StringIO()):
        server.stop()


def _wait_port_free(host: str, port: int, timeout: float = 5.0) -> None:
    """Return once ``port`` can be bound again on ``host`` (or after ``timeout`` [s])."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with socket.socket(family, socket.SOCK_STREAM) as probe:
            probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # closed browser sockets may linger
            try:
                probe.bind((host, port))
                return
            except OSError:
                pass
        time.sleep(0.05)


class Session:
    """A running viewer session: the server, its URL, the display thread, and closing.

    Attributes:
        url: The page to open, e.g. ``http://127.0.0.1:8080``.
        port: The port the server listens on.
        host: The address it is bound to.
        notes: What the panel says (meshes found or missing, the host warning, the map).
    """

    def __init__(self, server: Any, host: str, notes: list[str]) -> None:
        self._server = server
        self.host = host
        self.port = int(server.get_port())
        self.url = f"http://{f'[{host}]' if ':' in host else host}:{self.port}"
        self.notes = notes
        self._closed = threading.Event()
        self._display = threading.Thread(target=self._show, name="kinverse-viewer-display", daemon=True)

    @property
    def server(self) -> Any:
        """The ``viser.ViserServer``, for adding to the scene or the panel."""
        return self._server

    @property
    def closed(self) -> bool:
        """True once :meth:`close` ran."""
        return self._closed.is_set()

    def _start(self) -> None:
        self._display.start()

    def _frame(self, index: int) -> None:
        """One display frame (subclasses)."""

    def _stop_work(self) -> None:
        """Stop the subclass's own threads (called by :meth:`close` after the display stopped)."""

    def _show(self) -> None:
        index, complained = 0, False
        while not self._closed.wait(FRAME):
            try:
                self._frame(index)
            except Exception as exc:  # the display must outlive a bad frame; say it once
                if not complained:
                    print(f"kinverse viewer: display error {type(exc).__name__}: {exc}", file=sys.stderr)
                    complained = True
            index += 1

    def wait(self) -> None:
        """Block until :meth:`close` or Ctrl-C (which closes)."""
        try:
            while not self._closed.wait(0.25):
                pass
        except KeyboardInterrupt:
            self.close()

    def close(self) -> None:
        """Stop the threads and the server; the port is free when this returns. Idempotent."""
        if self._closed.is_set():
            return
        self._closed.set()
        if self._display.is_alive():
            self._display.join(30.0)
        self._stop_work()
        stop_quietly(self._server)
        _wait_port_free(self.host, self.port)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"{type(self).__name__}(url={self.url!r}, {'closed' if self.closed else 'running'})"
