"""The files of one run written as a set: an output folder holds the old run or the new one.

A run (``kinverse paper``, ``kinverse track``) writes several files that belong together:
figures, tables and a summary made with the same settings. Writing them one by one into
the folder would leave, after an interruption or a full disk, new figures beside an old
summary. So :class:`OutputSet`:

1. checks the folder first (created if needed, writable, and none of the run's files present
   unless ``force``), before any work is done;
2. writes every file into a hidden staging folder inside the output folder (same file
   system, so the final renames are atomic); a failure there (a full disk) leaves the old
   run untouched, removes the staging folder, and names the file that failed;
3. when every file is written, commits: removes the old ``manifest.json``, renames each file
   into place, removes files the previous run listed in its manifest that this run does not
   write, and writes the new ``manifest.json`` last. Ctrl-C is held back during the commit
   (a few renames).

``manifest.json`` lists each file with its size and SHA-256; :func:`check_outputs` verifies a
folder against it. A folder without a valid manifest, or whose files do not match it, is not a
complete run. Files in the folder that no run wrote are never touched.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import pathlib
import shutil
import signal
import threading
import types
import uuid
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from kinverse._version import __version__
from kinverse.exceptions import InputError

__all__ = ["MANIFEST", "OutputSet", "check_outputs"]

MANIFEST = "manifest.json"
_STAGING_PREFIX = ".kinverse-staging-"


def _digest(path: pathlib.Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _read_manifest(folder: pathlib.Path) -> dict[str, Any] | None:
    try:
        data = json.loads((folder / MANIFEST).read_text())
    except (OSError, ValueError):
        return None
    files = data.get("files") if isinstance(data, dict) else None
    if not isinstance(files, dict) or not all(isinstance(k, str) and isinstance(v, dict) for k, v in files.items()):
        return None
    return data


def check_outputs(folder: str | os.PathLike[str]) -> list[str]:
    """The files of the complete run in ``folder``, checked against its manifest.

    Args:
        folder: An output folder of ``kinverse paper`` or ``kinverse track``.

    Returns:
        The file names the manifest lists, in order.

    Raises:
        InputError: if there is no readable manifest, or a listed file is missing or differs
            from it (the folder does not hold one complete run).
    """
    path = pathlib.Path(folder)
    data = _read_manifest(path)
    if data is None:
        raise InputError(f"{str(path)!r} holds no complete run: {MANIFEST} is missing or unreadable")
    for name, entry in data["files"].items():
        file = path / name
        if os.sep in name or "/" in name or not file.is_file():
            raise InputError(f"{str(path)!r} is not a complete run: {name} is missing")
        if file.stat().st_size != entry.get("size") or _digest(file) != entry.get("sha256"):
            raise InputError(f"{str(path)!r} is not a complete run: {name} differs from {MANIFEST}")
    return list(data["files"])


@contextlib.contextmanager
def _sigint_held() -> Iterator[None]:
    """Hold Ctrl-C back for the duration (main thread only), then deliver it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[Any] = []

    def hold(signum: int, frame: types.FrameType | None) -> None:
        received.append(signum)

    previous = signal.signal(signal.SIGINT, hold)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if received:
        raise KeyboardInterrupt


class OutputSet:
    """The files of one run, written together (see the module docstring).

    Use as a context manager; inside it, :meth:`write` each file; leaving the block without
    an exception commits the set, with one the old run stays as it was::

        outputs = OutputSet("run1", ["q.csv", "summary.json"], force=False)   # checks now
        with outputs:
            outputs.write("q.csv", lambda tmp: write_table(tmp))
            outputs.write("summary.json", lambda tmp: pathlib.Path(tmp).write_text(text))

    Args:
        folder: The output folder (created if needed).
        names: Every file name the run may write (plain names, no folders);
            ``manifest.json`` is added.
        force: Allow replacing the files of an earlier run.

    Raises:
        InputError: if the folder cannot be created or written, a name is not a plain file
            name, or one of the files exists and ``force`` is false.
    """

    def __init__(self, folder: str | os.PathLike[str], names: Iterable[str], force: bool) -> None:
        self.folder = pathlib.Path(folder)
        planned = list(dict.fromkeys([*names, MANIFEST]))
        for name in planned:
            if not name or name in (".", "..") or "/" in name or os.sep in name or name.startswith(_STAGING_PREFIX):
                raise InputError(f"output file names must be plain names, got {name!r}")
        self._planned = planned
        self._written: list[str] = []
        self._staging: pathlib.Path | None = None
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except FileExistsError:
            raise InputError(f"output path {str(self.folder)!r} exists and is not a folder") from None
        except OSError as exc:
            raise InputError(f"cannot create output folder {str(self.folder)!r}: {exc.strerror or exc}") from None
        if not self.folder.is_dir():
            raise InputError(f"output path {str(self.folder)!r} is not a folder")
        if not os.access(self.folder, os.W_OK | os.X_OK):
            raise InputError(f"output folder {str(self.folder)!r} is not writable")
        existing = sorted(name for name in planned if (self.folder / name).exists())
        if existing and not force:
            raise InputError(f"{len(existing)} output files already exist in {str(self.folder)!r} "
                             f"({', '.join(existing[:4])}{', ...' if len(existing) > 4 else ''}); "
                             "use --force (force=True) to replace them")

    @property
    def names(self) -> list[str]:
        """The files written so far in this set, and the manifest."""
        return [*self._written, MANIFEST]

    def __enter__(self) -> OutputSet:
        self._staging = self.folder / f"{_STAGING_PREFIX}{uuid.uuid4().hex}"
        try:
            self._staging.mkdir()
        except OSError as exc:
            raise OSError(exc.errno, f"cannot write in the output folder: {exc.strerror}", str(self.folder)) from exc
        return self

    def write(self, name: str, fill: Callable[[str], object]) -> pathlib.Path:
        """Write one file of the set through ``fill(temporary_path)``.

        Returns:
            The file's final path (it exists there only after the commit).

        Raises:
            InputError: if ``name`` was not announced or is written twice.
            OSError: if writing fails (a full disk), naming the file.
        """
        if self._staging is None:
            raise RuntimeError("OutputSet.write outside its with block")
        if name not in self._planned or name == MANIFEST or name in self._written:
            raise InputError(f"{name!r} is not a file this run announced, or was written twice")
        temporary = self._staging / name
        final = self.folder / name
        try:
            fill(str(temporary))
        except OSError as exc:
            raise OSError(exc.errno, f"cannot write {final}: {exc.strerror or exc}") from exc
        if not temporary.is_file():
            raise RuntimeError(f"writing {final} produced no file")
        self._written.append(name)
        return final

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 traceback: types.TracebackType | None) -> None:
        staging, self._staging = self._staging, None
        if staging is None:
            return
        try:
            if kind is None:
                self._commit(staging)
        finally:
            shutil.rmtree(staging, ignore_errors=True)

    def _commit(self, staging: pathlib.Path) -> None:
        entries = {name: {"size": (staging / name).stat().st_size, "sha256": _digest(staging / name)}
                   for name in self._written}
        manifest = json.dumps({"kinverse": __version__, "files": entries}, indent=2) + "\n"
        try:
            (staging / MANIFEST).write_text(manifest)
        except OSError as exc:
            raise OSError(exc.errno, f"cannot write {self.folder / MANIFEST}: {exc.strerror or exc}") from exc
        previous = _read_manifest(self.folder)
        stale = [] if previous is None else [n for n in previous["files"] if n not in entries]
        with _sigint_held():
            # Without a manifest the folder is visibly not a complete run while files move.
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.folder / MANIFEST)
            for name in self._written:
                os.replace(staging / name, self.folder / name)
            for name in stale:
                if "/" not in name and os.sep not in name and name != MANIFEST:
                    with contextlib.suppress(OSError):
                        os.unlink(self.folder / name)
            os.replace(staging / MANIFEST, self.folder / MANIFEST)
