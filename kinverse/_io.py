"""Files written safely, and a progress display for long runs.

Every output file is written to a temporary name in its folder and renamed when complete,
so an interrupted run never leaves a truncated file that looks complete; an existing file
is replaced only when the caller says so (``force``).
"""

from __future__ import annotations

import os
import pathlib
import sys
import time
import uuid
from collections.abc import Callable, Iterable, Iterator
from typing import TextIO, TypeVar

from kinverse.exceptions import InputError

__all__ = ["prepare_folder", "progress", "write_atomic"]

T = TypeVar("T")


def prepare_folder(folder: str | os.PathLike[str], names: Iterable[str], force: bool) -> pathlib.Path:
    """Create ``folder`` if needed and check that the files to be written may be written.

    Args:
        folder: Output folder.
        names: File names (inside the folder) the run will write.
        force: Allow replacing existing files.

    Raises:
        InputError: if the folder cannot be created or written, or a file exists and
            ``force`` is false.
    """
    path = pathlib.Path(folder)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create output folder {str(path)!r}: {exc.strerror or exc}") from None
    if not path.is_dir():
        raise InputError(f"output path {str(path)!r} is not a folder")
    if not os.access(path, os.W_OK | os.X_OK):
        raise InputError(f"output folder {str(path)!r} is not writable")
    existing = sorted(name for name in names if (path / name).exists())
    if existing and not force:
        raise InputError(f"{len(existing)} output files already exist in {str(path)!r} "
                         f"({', '.join(existing[:4])}{', ...' if len(existing) > 4 else ''}); "
                         "use --force (force=True) to replace them")
    return path


def write_atomic(path: str | os.PathLike[str], write: Callable[[str], None]) -> pathlib.Path:
    """Write a file through ``write(temporary_path)``, then rename it into place.

    Args:
        path: Final file path.
        write: Called with a temporary path in the same folder; it writes the content.

    Returns:
        The final path.
    """
    final = pathlib.Path(path)
    # A unique name created exclusively, with the mode (0666 less the umask) any new file
    # gets; mkstemp would leave the result readable by its owner only.
    temporary = str(final.parent / f".{final.name}.{uuid.uuid4().hex}.part")
    os.close(os.open(temporary, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666))
    try:
        write(temporary)
        os.replace(temporary, final)
    except BaseException:
        try:
            os.unlink(temporary)
        except OSError:
            pass
        raise
    return final


def progress(items: Iterable[T], total: int, label: str, stream: TextIO | None = None,
             enabled: bool | None = None) -> Iterator[T]:
    """Yield ``items`` while drawing a one-line progress bar on a terminal.

    The bar is drawn only when ``stream`` (stderr by default) is a terminal, unless
    ``enabled`` says otherwise, so logs and pipes get no control characters.
    """
    stream = sys.stderr if stream is None else stream
    show = stream.isatty() if enabled is None else enabled
    start = time.perf_counter()
    done = 0
    for item in items:
        yield item
        done += 1
        if show:
            width = 30
            filled = int(width * done / max(total, 1))
            elapsed = time.perf_counter() - start
            stream.write(f"\r{label} [{'#' * filled}{'.' * (width - filled)}] {done}/{total} {elapsed:5.1f} s")
            stream.flush()
    if show:
        stream.write("\n")
        stream.flush()
